/* vecmath: inline 3-vector, orthonormal frame and affine transform math (single precision).
 *
 * Contract: header-only, value types, no state. Angles are radians unless a name says degrees.
 * A Frame's axes are orthonormal; frame_to_local/frame_to_world convert directions between world
 * space and the frame whose z axis is `n`. Xform is an affine 3x4 map (row-major rows m[0..2],
 * column 3 the translation).
 */
#ifndef SRC_VECMATH_H
#define SRC_VECMATH_H

#include <math.h>

#include "common.h"

#define PI_F 3.14159265358979323846f
#define INV_PI_F 0.31830988618379067154f

typedef struct Vec3 {
    float x, y, z;
} Vec3;

static inline Vec3 v3(float x, float y, float z)
{
    Vec3 r = {x, y, z};
    return r;
}
static inline Vec3 v3_add(Vec3 a, Vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
static inline Vec3 v3_sub(Vec3 a, Vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
static inline Vec3 v3_mul(Vec3 a, Vec3 b) { return v3(a.x * b.x, a.y * b.y, a.z * b.z); }
static inline Vec3 v3_scale(Vec3 a, float s) { return v3(a.x * s, a.y * s, a.z * s); }
static inline Vec3 v3_neg(Vec3 a) { return v3(-a.x, -a.y, -a.z); }
static inline float v3_dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static inline Vec3 v3_cross(Vec3 a, Vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
static inline float v3_length(Vec3 a) { return sqrtf(v3_dot(a, a)); }
/* Unit vector along a; a must be non-zero. */
static inline Vec3 v3_normalize(Vec3 a) { return v3_scale(a, 1.0f / v3_length(a)); }
/* a + b * s */
static inline Vec3 v3_madd(Vec3 a, Vec3 b, float s)
{
    return v3(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s);
}
static inline Vec3 v3_min(Vec3 a, Vec3 b)
{
    return v3(minf(a.x, b.x), minf(a.y, b.y), minf(a.z, b.z));
}
static inline Vec3 v3_max(Vec3 a, Vec3 b)
{
    return v3(maxf(a.x, b.x), maxf(a.y, b.y), maxf(a.z, b.z));
}
/* Largest absolute component. */
static inline float v3_max_abs(Vec3 a)
{
    return maxf(fabsf(a.x), maxf(fabsf(a.y), fabsf(a.z)));
}
static inline bool v3_is_finite(Vec3 a)
{
    return isfinite(a.x) && isfinite(a.y) && isfinite(a.z);
}

/* Orthonormal basis with z = n (n unit length). */
typedef struct Frame {
    Vec3 s, t, n;
} Frame;

/* Branchless construction (Duff et al. 2017, "Building an orthonormal basis, revisited"). */
static inline Frame frame_from_normal(Vec3 n)
{
    float sign = copysignf(1.0f, n.z);
    float a = -1.0f / (sign + n.z);
    float b = n.x * n.y * a;
    Frame f;
    f.s = v3(1.0f + sign * n.x * n.x * a, sign * b, -sign * n.x);
    f.t = v3(b, sign + n.y * n.y * a, -n.y);
    f.n = n;
    return f;
}
static inline Vec3 frame_to_local(const Frame *f, Vec3 w)
{
    return v3(v3_dot(w, f->s), v3_dot(w, f->t), v3_dot(w, f->n));
}
static inline Vec3 frame_to_world(const Frame *f, Vec3 w)
{
    return v3_add(v3_add(v3_scale(f->s, w.x), v3_scale(f->t, w.y)), v3_scale(f->n, w.z));
}

/* Affine transform: p' = M p + t, rows m[i][0..2], translation m[i][3]. */
typedef struct Xform {
    float m[3][4];
} Xform;

static inline Xform xform_identity(void)
{
    Xform x = {{{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}}};
    return x;
}
/* a ∘ b: apply b first, then a. */
static inline Xform xform_compose(const Xform *a, const Xform *b)
{
    Xform r;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 4; j++) {
            float v = a->m[i][0] * b->m[0][j] + a->m[i][1] * b->m[1][j] + a->m[i][2] * b->m[2][j];
            r.m[i][j] = v + (j == 3 ? a->m[i][3] : 0.0f);
        }
    }
    return r;
}
static inline Xform xform_scale(Vec3 s)
{
    Xform x = {{{s.x, 0, 0, 0}, {0, s.y, 0, 0}, {0, 0, s.z, 0}}};
    return x;
}
static inline Xform xform_translate(Vec3 t)
{
    Xform x = {{{1, 0, 0, t.x}, {0, 1, 0, t.y}, {0, 0, 1, t.z}}};
    return x;
}
/* Rotation about a principal axis (0 = x, 1 = y, 2 = z) by `degrees`, right-handed. */
static inline Xform xform_rotate_axis(int axis, float degrees)
{
    float a = degrees * (PI_F / 180.0f);
    float c = cosf(a);
    float s = sinf(a);
    Xform x = xform_identity();
    int i = (axis + 1) % 3;
    int j = (axis + 2) % 3;
    x.m[i][i] = c;
    x.m[i][j] = -s;
    x.m[j][i] = s;
    x.m[j][j] = c;
    return x;
}
static inline Vec3 xform_point(const Xform *x, Vec3 p)
{
    return v3(x->m[0][0] * p.x + x->m[0][1] * p.y + x->m[0][2] * p.z + x->m[0][3],
              x->m[1][0] * p.x + x->m[1][1] * p.y + x->m[1][2] * p.z + x->m[1][3],
              x->m[2][0] * p.x + x->m[2][1] * p.y + x->m[2][2] * p.z + x->m[2][3]);
}

#endif
