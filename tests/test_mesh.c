/* test_mesh: mesh_load on PLY (ASCII, binary), OBJ, Collada node transforms, the glmark2 bunny,
 * and every input error it reports.
 *
 * Expected coordinates are computed here in double precision from the file contents with a
 * hand-written scale-rotate-translate, independently of xform_point. Vertex order after Assimp's
 * re-indexing is not part of the contract, so vertices are matched by position.
 */
#include <criterion/criterion.h>
#include <criterion/redirect.h>

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "arena.h"
#include "diag.h"
#include "mesh.h"
#include "testutil.h"
#include "vecmath.h"

#define BUNNY_PATH "/usr/share/glmark2/models/bunny.obj"

static const SrcLoc test_loc = {"scene.yaml", 7, 5};

/* A file's vertices and polygons (up to 4 corners; corners[3] == -1 for a triangle). */
typedef struct ExpectMesh {
    int vertex_count;
    const double (*vertices)[3];
    int face_count;
    const int (*faces)[4];
    int triangle_count;
} ExpectMesh;

static const double quad_tri_ply_vertices[][3] = {
    {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0.5, 1},
};
static const int quad_tri_ply_faces[][4] = {{0, 1, 2, 3}, {1, 4, 2, -1}};

static const double quad_tri_obj_vertices[][3] = {
    {-1, -1, 0.5}, {1, -1, 0.5}, {1, 1, 0.5}, {-1, 1, 0.5}, {0, 0, 2},
};
static const int quad_tri_obj_faces[][4] = {{0, 1, 2, 3}, {0, 4, 1, -1}};

/* Eight vertices (a multiple of four, so an unpadded float array would end on a 16-byte
 * boundary and the next arena allocation would start right after it). */
static const double binary_vertices[][3] = {
    {0, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 2},
};
static const int binary_faces[][4] = {{0, 1, 2, 3}, {4, 5, 6, -1}, {5, 7, 6, -1}};

/* The transform under test: translate(1, -2, 3) after rotate 30 degrees about y after
 * scale(2, 3, 0.5). */
static Xform test_xform(void)
{
    Xform s = xform_scale(v3(2.0f, 3.0f, 0.5f));
    Xform r = xform_rotate_axis(1, 30.0f);
    Xform t = xform_translate(v3(1.0f, -2.0f, 3.0f));
    Xform rs = xform_compose(&r, &s);
    return xform_compose(&t, &rs);
}

/* Same map written out by hand: a right-handed rotation about y maps (x, z) to
 * (c x + s z, -s x + c z). */
static void test_xform_expect(const double p[3], double out[3])
{
    double c = sqrt(3.0) / 2.0;
    double s = 0.5;
    double x = 2.0 * p[0];
    double y = 3.0 * p[1];
    double z = 0.5 * p[2];
    out[0] = c * x + s * z + 1.0;
    out[1] = y - 2.0;
    out[2] = -s * x + c * z + 3.0;
}

static double tri_area(const double a[3], const double b[3], const double c[3])
{
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                   u[0] * v[1] - u[1] * v[0]};
    return 0.5 * sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
}

static void mesh_vertex(const Mesh *mesh, int i, double out[3])
{
    for (int k = 0; k < 3; k++) {
        out[k] = (double)mesh->positions[3 * i + k];
    }
}

/* Index of the mesh vertex within `tol` of p (every component), or -1. */
static int find_vertex(const Mesh *mesh, const double p[3], double tol)
{
    int found = -1;
    for (int i = 0; i < mesh->vertex_count; i++) {
        double q[3];
        mesh_vertex(mesh, i, q);
        if (fabs(q[0] - p[0]) <= tol && fabs(q[1] - p[1]) <= tol && fabs(q[2] - p[2]) <= tol) {
            cr_assert_eq(found, -1, "two mesh vertices at (%g, %g, %g)", p[0], p[1], p[2]);
            found = i;
        }
    }
    return found;
}

static bool face_has(const int face[4], int v)
{
    for (int k = 0; k < 4; k++) {
        if (face[k] >= 0 && face[k] == v) {
            return true;
        }
    }
    return false;
}

/* `world` holds 3 doubles per vertex. */
static double face_area(const double *world, const int face[4])
{
    double area = tri_area(world + 3 * face[0], world + 3 * face[1], world + 3 * face[2]);
    if (face[3] >= 0) {
        /* Planar convex quad: either diagonal gives the same total. */
        area += tri_area(world + 3 * face[0], world + 3 * face[2], world + 3 * face[3]);
    }
    return area;
}

static bool load(const char *path, const Xform *xform, Arena *arena, Mesh *mesh, Diag *diag)
{
    diag_init(diag);
    memset(mesh, 0, sizeof(*mesh));
    return mesh_load(path, &test_loc, xform, arena, mesh, diag);
}

/* Load `path` with test_xform and check counts, positions, indices, areas and the padding float
 * against `expect`. */
static void check_mesh_file(const char *path, const ExpectMesh *expect)
{
    Arena arena;
    arena_init(&arena);
    Diag diag;
    Mesh mesh;
    Xform xform = test_xform();
    cr_assert(load(path, &xform, &arena, &mesh, &diag), "%s", diag.error);
    cr_assert_eq(diag.kind, DIAG_NONE);
    cr_assert_eq(diag.warning_count, 0);
    cr_assert_str_eq(mesh.path, path);
    cr_assert_eq(mesh.triangle_count, expect->triangle_count);
    cr_assert_eq(mesh.vertex_count, expect->vertex_count);

    double world[16][3];
    cr_assert(expect->vertex_count <= 16);
    int file_of_mesh[16];
    for (int i = 0; i < 16; i++) {
        file_of_mesh[i] = -1;
    }
    for (int v = 0; v < expect->vertex_count; v++) {
        test_xform_expect(expect->vertices[v], world[v]);
        int i = find_vertex(&mesh, world[v], 1e-5);
        cr_assert_neq(i, -1, "%s: vertex %d expected at (%.7g, %.7g, %.7g) not found", path, v,
                      world[v][0], world[v][1], world[v][2]);
        file_of_mesh[i] = v;
    }

    double expect_area = 0.0;
    for (int f = 0; f < expect->face_count; f++) {
        expect_area += face_area(&world[0][0], expect->faces[f]);
    }
    double area = 0.0;
    for (int t = 0; t < mesh.triangle_count; t++) {
        const uint32_t *tri = &mesh.indices[3 * t];
        int corner[3];
        for (int k = 0; k < 3; k++) {
            cr_assert_lt(tri[k], (uint32_t)mesh.vertex_count);
            corner[k] = file_of_mesh[tri[k]];
        }
        cr_assert(corner[0] != corner[1] && corner[1] != corner[2] && corner[0] != corner[2]);
        bool in_face = false;
        for (int f = 0; f < expect->face_count; f++) {
            const int *face = expect->faces[f];
            in_face = in_face || (face_has(face, corner[0]) && face_has(face, corner[1]) &&
                                  face_has(face, corner[2]));
        }
        cr_assert(in_face, "%s: triangle %d (%d %d %d) is not part of a file face", path, t,
                  corner[0], corner[1], corner[2]);
        double a[3];
        double b[3];
        double c[3];
        mesh_vertex(&mesh, (int)tri[0], a);
        mesh_vertex(&mesh, (int)tri[1], b);
        mesh_vertex(&mesh, (int)tri[2], c);
        area += tri_area(a, b, c);
    }
    cr_assert_float_eq(area, expect_area, 1e-5 * expect_area, "%s: area %.9g, expected %.9g",
                       path, area, expect_area);

    /* The padding float: readable (ASan would flag a read past an arena block), still zero, and
     * not shared with the index array. */
    volatile float pad = mesh.positions[3 * mesh.vertex_count];
    cr_assert_eq(pad, 0.0f);
    uintptr_t pos_begin = (uintptr_t)mesh.positions;
    uintptr_t pos_end = pos_begin + sizeof(float) * (3 * (size_t)mesh.vertex_count + 1);
    uintptr_t idx_begin = (uintptr_t)mesh.indices;
    cr_assert(idx_begin >= pos_end || idx_begin + 3 * sizeof(uint32_t) <= pos_begin,
              "index array overlaps the padded position array");
    arena_free(&arena);
}

/* Bytes of a binary PLY body, built in the byte order the test names. */
typedef struct Body {
    unsigned char data[512];
    size_t len;
    bool big_endian;
} Body;

/* Append the low `size` bytes of v. */
static void body_put(Body *body, uint32_t v, int size)
{
    cr_assert_leq(body->len + (size_t)size, sizeof(body->data));
    for (int i = 0; i < size; i++) {
        int shift = 8 * (body->big_endian ? size - 1 - i : i);
        body->data[body->len++] = (unsigned char)((v >> shift) & 0xff);
    }
}

static void body_put_f32(Body *body, float f)
{
    uint32_t bits;
    memcpy(&bits, &f, sizeof(bits));
    body_put(body, bits, 4);
}

/* Write `header` and then the body to `path`. */
static void write_ply_file(const char *path, const char *header, const Body *body)
{
    FILE *file = fopen(path, "wb");
    cr_assert_not_null(file, "cannot write %s", path);
    cr_assert_eq(fwrite(header, 1, strlen(header), file), strlen(header));
    cr_assert_eq(fwrite(body->data, 1, body->len, file), body->len);
    cr_assert_eq(fclose(file), 0);
}

/* binary_vertices and binary_faces as a binary PLY (float x y z, a uchar count of int corners). */
static void write_binary_ply(const char *path, bool big_endian)
{
    int vertex_count = (int)ARRAY_LEN(binary_vertices);
    int face_count = (int)ARRAY_LEN(binary_faces);
    char header[512];
    snprintf(header, sizeof(header),
             "ply\nformat binary_%s_endian 1.0\ncomment tristim test\n"
             "element vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
             "element face %d\nproperty list uchar int vertex_indices\nend_header\n",
             big_endian ? "big" : "little", vertex_count, face_count);
    Body body = {{0}, 0, big_endian};
    for (int v = 0; v < vertex_count; v++) {
        for (int k = 0; k < 3; k++) {
            body_put_f32(&body, (float)binary_vertices[v][k]);
        }
    }
    for (int f = 0; f < face_count; f++) {
        int n = binary_faces[f][3] >= 0 ? 4 : 3;
        body_put(&body, (uint32_t)n, 1);
        for (int k = 0; k < n; k++) {
            body_put(&body, (uint32_t)binary_faces[f][k], 4);
        }
    }
    write_ply_file(path, header, &body);
}

static void tmp_file(char *path, size_t len, const char *name, const char *text)
{
    tu_tmp_path(path, len, name);
    cr_assert(tu_write_file(path, text), "cannot write %s", path);
}

/* Expect mesh_load to fail with an input error at test_loc whose text (after the location and
 * "error: ") starts with `prefix` and contains `fragment`. The Mesh must be left as it was. */
static void expect_error(const char *path, const Xform *xform, const char *prefix,
                         const char *fragment)
{
    Arena arena;
    arena_init(&arena);
    Diag diag;
    diag_init(&diag);
    Mesh mesh;
    memset(&mesh, 0x5a, sizeof(mesh));
    Mesh before = mesh;
    Xform identity = xform_identity();
    bool ok = mesh_load(path, &test_loc, xform ? xform : &identity, &arena, &mesh, &diag);
    cr_assert_not(ok, "%s loaded", path);
    cr_assert_eq(diag.kind, DIAG_INPUT, "%s: kind %d: %s", path, (int)diag.kind, diag.error);
    const char *head = "scene.yaml:7:5: error: ";
    cr_assert_eq(strncmp(diag.error, head, strlen(head)), 0, "%s", diag.error);
    const char *text = diag.error + strlen(head);
    cr_assert_eq(strncmp(text, prefix, strlen(prefix)), 0, "got \"%s\", expected prefix \"%s\"",
                 diag.error, prefix);
    cr_assert_not_null(strstr(diag.error, path), "%s", diag.error);
    if (fragment) {
        cr_assert_not_null(strstr(diag.error, fragment), "\"%s\" lacks \"%s\"", diag.error,
                           fragment);
    }
    cr_assert_eq(memcmp(&mesh, &before, sizeof(mesh)), 0, "mesh written on failure");
    arena_free(&arena);
}

Test(mesh, ascii_ply_quad_and_triangle)
{
    ExpectMesh expect = {5, quad_tri_ply_vertices, 2, quad_tri_ply_faces, 3};
    check_mesh_file("tests/data/meshes/quad_tri.ply", &expect);
}

Test(mesh, obj_quad_and_triangle_reindexed)
{
    /* Five vertices, not seven: the OBJ importer emits one vertex per face corner and
     * aiProcess_JoinIdenticalVertices must merge them back. */
    ExpectMesh expect = {5, quad_tri_obj_vertices, 2, quad_tri_obj_faces, 3};
    check_mesh_file("tests/data/meshes/quad_tri.obj", &expect);
}

Test(mesh, binary_ply_in_both_byte_orders)
{
    for (int big_endian = 0; big_endian < 2; big_endian++) {
        char path[512];
        tu_tmp_path(path, sizeof(path), big_endian ? "mesh_binary_be.ply" : "mesh_binary.ply");
        write_binary_ply(path, big_endian);
        ExpectMesh expect = {8, binary_vertices, 3, binary_faces, 4};
        check_mesh_file(path, &expect);
    }
}

/* The binary PLYs the repository ships pass the body check: the example scenes' models and the
 * big-endian test mesh (one of the fuzzer's seeds). */
Test(mesh, shipped_binary_plys_load)
{
    static const struct {
        const char *path;
        int vertex_count;
        int triangle_count;
    } FILES[] = {
        {"scenes/models/polyhedron.ply", 41, 78},
        {"scenes/models/torus.ply", 8192, 16384},
        {"tests/data/meshes/tetra_be.ply", 4, 4},
    };
    for (size_t i = 0; i < ARRAY_LEN(FILES); i++) {
        Arena arena;
        arena_init(&arena);
        Diag diag;
        Mesh mesh;
        Xform identity = xform_identity();
        cr_assert(load(FILES[i].path, &identity, &arena, &mesh, &diag), "%s", diag.error);
        cr_assert_eq(mesh.vertex_count, FILES[i].vertex_count, "%s", FILES[i].path);
        cr_assert_eq(mesh.triangle_count, FILES[i].triangle_count, "%s", FILES[i].path);
        arena_free(&arena);
    }
}

Test(mesh, obj_objects_with_two_materials_are_concatenated)
{
    /* Assimp makes one aiMesh per material: indices of the second must be offset. */
    char path[512];
    tmp_file(path, sizeof(path), "mesh_two_objects.obj",
             "o a\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n"
             "o b\nv 5 0 0\nv 6 0 0\nv 5 1 0\nv 6 1 0\nusemtl blue\nf 4 5 7 6\n");
    static const double vertices[][3] = {
        {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 0, 0}, {6, 0, 0}, {5, 1, 0}, {6, 1, 0},
    };
    static const int faces[][4] = {{0, 1, 2, -1}, {3, 4, 6, 5}};
    ExpectMesh expect = {7, vertices, 2, faces, 3};
    check_mesh_file(path, &expect);
}

Test(mesh, collada_node_transforms_and_instances)
{
    /* One triangle instanced by node a (x + 10) and by its child b (scale 2, z + 5), then
     * test_xform on top. */
    char path[512];
    tmp_file(path, sizeof(path), "mesh_nodes.dae",
             "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n"
             "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">\n"
             "<asset><unit name=\"meter\" meter=\"1\"/><up_axis>Y_UP</up_axis></asset>\n"
             "<library_geometries><geometry id=\"tri\" name=\"tri\"><mesh>\n"
             "<source id=\"tri-pos\">\n"
             "<float_array id=\"tri-pos-array\" count=\"9\">0 0 0 1 0 0 0 1 0</float_array>\n"
             "<technique_common><accessor source=\"#tri-pos-array\" count=\"3\" stride=\"3\">\n"
             "<param name=\"X\" type=\"float\"/><param name=\"Y\" type=\"float\"/>"
             "<param name=\"Z\" type=\"float\"/>\n"
             "</accessor></technique_common></source>\n"
             "<vertices id=\"tri-vtx\"><input semantic=\"POSITION\" source=\"#tri-pos\"/>"
             "</vertices>\n"
             "<triangles count=\"1\"><input semantic=\"VERTEX\" source=\"#tri-vtx\" offset=\"0\"/>"
             "<p>0 1 2</p></triangles>\n"
             "</mesh></geometry></library_geometries>\n"
             "<library_visual_scenes><visual_scene id=\"scene\" name=\"scene\">\n"
             "<node id=\"a\" name=\"a\"><matrix>1 0 0 10 0 1 0 0 0 0 1 0 0 0 0 1</matrix>\n"
             "<instance_geometry url=\"#tri\"/>\n"
             "<node id=\"b\" name=\"b\"><matrix>2 0 0 0 0 2 0 0 0 0 2 5 0 0 0 1</matrix>\n"
             "<instance_geometry url=\"#tri\"/></node></node>\n"
             "</visual_scene></library_visual_scenes>\n"
             "<scene><instance_visual_scene url=\"#scene\"/></scene>\n"
             "</COLLADA>\n");
    static const double vertices[][3] = {
        {10, 0, 0}, {11, 0, 0}, {10, 1, 0}, {10, 0, 5}, {12, 0, 5}, {10, 2, 5},
    };
    static const int faces[][4] = {{0, 1, 2, -1}, {3, 4, 5, -1}};
    ExpectMesh expect = {6, vertices, 2, faces, 2};
    check_mesh_file(path, &expect);
}

Test(mesh, glmark2_bunny)
{
    cr_assert(tu_file_exists(BUNNY_PATH), BUNNY_PATH " is missing: install glmark2-data");
    Arena arena;
    arena_init(&arena);
    Diag diag;
    Mesh mesh;
    Xform identity = xform_identity();
    cr_assert(load(BUNNY_PATH, &identity, &arena, &mesh, &diag), "%s", diag.error);
    cr_assert_eq(mesh.triangle_count, 69666);
    cr_assert_eq(mesh.vertex_count, 34835);
    Vec3 lo = v3(INFINITY, INFINITY, INFINITY);
    Vec3 hi = v3(-INFINITY, -INFINITY, -INFINITY);
    for (int i = 0; i < mesh.vertex_count; i++) {
        const float *p = &mesh.positions[3 * i];
        lo = v3_min(lo, v3(p[0], p[1], p[2]));
        hi = v3_max(hi, v3(p[0], p[1], p[2]));
    }
    /* glmark2-data's bunny.obj is normalised to x in [-1, 1]: its bounding box is
     * (-1, -0.9912, -0.775) to (1, 0.9912, 0.775). */
    cr_assert_float_eq(lo.x, -1.0f, 1e-4f);
    cr_assert_float_eq(hi.x, 1.0f, 1e-4f);
    cr_assert_float_eq(lo.y, -0.9912f, 1e-4f);
    cr_assert_float_eq(hi.y, 0.9912f, 1e-4f);
    cr_assert_float_eq(lo.z, -0.775f, 1e-3f);
    cr_assert_float_eq(hi.z, 0.775f, 1e-3f);
    for (int t = 0; t < 3 * mesh.triangle_count; t++) {
        cr_assert_lt(mesh.indices[t], (uint32_t)mesh.vertex_count);
    }
    volatile float pad = mesh.positions[3 * mesh.vertex_count];
    cr_assert_eq(pad, 0.0f);
    arena_free(&arena);
}

Test(mesh, missing_file)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "mesh_does_not_exist.ply");
    remove(path);
    Arena arena;
    arena_init(&arena);
    Diag diag;
    Mesh mesh;
    Xform identity = xform_identity();
    cr_assert_not(load(path, &identity, &arena, &mesh, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    char expect[1024];
    snprintf(expect, sizeof(expect), "scene.yaml:7:5: error: cannot read mesh '%s': %s", path,
             strerror(ENOENT));
    cr_assert_str_eq(diag.error, expect);
    arena_free(&arena);
}

Test(mesh, directory)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "");
    expect_error(path, NULL, "cannot read mesh ", strerror(EISDIR));
}

Test(mesh, ply_without_faces)
{
    char path[512];
    tmp_file(path, sizeof(path), "mesh_no_faces.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n");
    char expect[1024];
    snprintf(expect, sizeof(expect), "mesh '%s' has no triangles", path);
    expect_error(path, NULL, expect, NULL);
}

Test(mesh, obj_with_lines_and_points_only)
{
    char path[512];
    tmp_file(path, sizeof(path), "mesh_lines.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\np 1\n");
    char expect[1024];
    snprintf(expect, sizeof(expect), "mesh '%s' has no triangles", path);
    expect_error(path, NULL, expect, NULL);
}

Test(mesh, garbage_file)
{
    char path[512];
    tu_tmp_path(path, sizeof(path), "mesh_garbage.ply");
    FILE *file = fopen(path, "wb");
    cr_assert_not_null(file);
    uint32_t state = 12345u;
    for (int i = 0; i < 512; i++) {
        state = state * 1664525u + 1013904223u;
        fputc((int)(state >> 24), file);
    }
    cr_assert_eq(fclose(file), 0);
    char expect[1024];
    snprintf(expect, sizeof(expect), "cannot load mesh '%s': ", path);
    /* Assimp 5.2: "Invalid .ply file: Incorrect magic number (expected 'ply' or 'PLY')." */
    expect_error(path, NULL, expect, "ply");
}

Test(mesh, empty_file)
{
    char path[512];
    tmp_file(path, sizeof(path), "mesh_empty.obj", "");
    char expect[1024];
    snprintf(expect, sizeof(expect), "cannot load mesh '%s': ", path);
    expect_error(path, NULL, expect, NULL);
}

Test(mesh, obj_nan_coordinate)
{
    /* Assimp parses "nan" and, left alone, JoinIdenticalVertices would merge the NaN vertex into
     * vertex 1 and hand back a degenerate but finite triangle; the scan before Assimp refuses
     * it. */
    char path[512];
    tmp_file(path, sizeof(path), "mesh_nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n");
    char expect[2048];
    snprintf(expect, sizeof(expect), "cannot load mesh '%s': %s:2:5: ", path, path);
    expect_error(path, NULL, expect, "expected a finite number, got \"nan\"");
}

Test(mesh, ply_face_index_out_of_range)
{
    char path[512];
    tmp_file(path, sizeof(path), "mesh_bad_index.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
             "end_header\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2 7\n");
    char expect[1024];
    snprintf(expect, sizeof(expect),
             "mesh '%s': face 0 refers to vertex 7, but there are only 3 vertices", path);
    expect_error(path, NULL, expect, NULL);
}

/* An element count no file of this size could hold is refused before Assimp sees it (Assimp
 * would try to allocate for every element: 30 GB for this one, found by fuzzing). */
Test(mesh, ply_element_count_beyond_the_file)
{
    char path[512];
    tmp_file(path, sizeof(path), "mesh_huge_count.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nelement face 12345678901234567890123456789012345678901234567890\n"
             "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
             "3 0 1 2\n");
    char expect[1024];
    snprintf(expect, sizeof(expect), "cannot load mesh '%s': line 7 declares more elements", path);
    expect_error(path, NULL, expect, "bytes could hold");
    /* The count is the third word, whatever follows it (Assimp ran for minutes on this one). */
    tmp_file(path, sizeof(path), "mesh_count_then_text.ply",
             "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
             "property float z\nelement face 12345678901234 int5678\n"
             "property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
             "3 0 1 2\n");
    snprintf(expect, sizeof(expect), "cannot load mesh '%s': line 7 declares more elements", path);
    expect_error(path, NULL, expect, "bytes could hold");
}

/* The OBJ statements Assimp 5.2.5 misreads are refused before it sees them, at the mesh file's
 * line and column (scenes/FORMAT.md, "Meshes"); its reader corrupted the heap after
 * one-coordinate v lines and stray text (found by fuzzing). */
Test(mesh, obj_statements_assimp_misreads_are_refused)
{
    static const struct {
        const char *text;
        const char *at;         /* "line:col: " */
        const char *fragment;
    } CASES[] = {
        {"v 1\nv 0 0 0\nv 1 0 0\nf 1 2 3\n", "1:4: ",
         "expected 3, 4 or 6 numbers after \"v\", got 1"},
        {"v 0 0 0 x\n", "1:9: ", "expected a finite number, got \"x\""},
        {"v 0 .5 0\n", "1:5: ", "expected a finite number, got \".5\""},
        {"v 0 0 1e999\n", "1:7: ", "got \"1e999\""},
        {"v 0 0 0 # 1 1 1\n", "1:9: ", "a comment after a statement"},
        {"v 0 0 0 0\n", "1:9: ", "expected a w other than 0"},
        {"v 0 0 0\nv 1 0 0 1 1 1\n", "2:1: ", "as on line 1 (vertex colours on every v line"},
        {"vt 0.5\n", "1:7: ", "expected 2 or 3 numbers after \"vt\", got 1"},
        {"vn 0 1\nf 1 2 3\n", "1:7: ", "expected 3 numbers after \"vn\", got 2"},
        {"v 0 0 0\nvtx 0 0\n", "2:1: ", "unknown statement \"vtx\""},
        {"cstype bspline\nv 0 0 0\nend\n", "1:1: ", "unknown statement \"cstype\""},
        {"v 0 0 0\n  v 1 0 0\n", "2:3: ", "expected a statement at column 1"},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "4:7: ", "\"4\" refers to vertex 4, but 3 are"},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n", "4:3: ", "texture coordinate 1, but 0"},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 x\n", "4:9: ", "expected a corner v, v/vt"},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf /1 2 3\n", "4:3: ", "got \"/1\""},
        {"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n", "5:7: ",
         "expected every corner in the form of the first"},
        {"v 0 0 0\nv 1 0 0\nf 1 2\n", "3:6: ", "expected at least 3 corners after \"f\", got 2"},
        {"v 0 0 0\r1 0 0\n", "1:8: ", "a carriage return not followed by a line feed"},
        {"# a comment \\\nv 0 0 0\n", "1:13: ", "a '\\' at the end of a line"},
    };
    for (size_t i = 0; i < ARRAY_LEN(CASES); i++) {
        char path[512];
        tmp_file(path, sizeof(path), "mesh_refused.obj", CASES[i].text);
        char expect[2048];
        snprintf(expect, sizeof(expect), "cannot load mesh '%s': %s:%s", path, path, CASES[i].at);
        expect_error(path, NULL, expect, CASES[i].fragment);
    }
}

/* What the OBJ scan accepts: w and vertex colours, v//vn and negative corners, CRLF line ends,
 * comments on lines of their own (indented too), names and materials. */
Test(mesh, obj_statements_the_scan_accepts)
{
    char path[512];
    tmp_file(path, sizeof(path), "mesh_accepted.obj",
             "# exporter 1.0\r\nmtllib none.mtl\r\no quad\r\ng part\r\ns off\r\n"
             "v -1 -1 0 1\r\nv 1 -1 0 1\r\nv 1 1 0 1\r\nv -1 1 0 1\r\n   # indented\r\n"
             "vn 0 0 1\r\nvt 0 0\r\nvt 1 0 0\r\nusemtl any\r\nf 1//1 2//1 3//1\r\n"
             "f -4//-1 -2//1 -1//1\r\n");
    static const double vertices[][3] = {{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
    static const int faces[][4] = {{0, 1, 2, -1}, {0, 2, 3, -1}};
    ExpectMesh expect = {4, vertices, 2, faces, 2};
    check_mesh_file(path, &expect);
    tmp_file(path, sizeof(path), "mesh_colours.obj",
             "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n");
    static const double tri[][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    static const int tri_faces[][4] = {{0, 1, 2, -1}};
    ExpectMesh expect_tri = {3, tri, 1, tri_faces, 1};
    check_mesh_file(path, &expect_tri);
}

/* Assimp reserves a list's items as soon as it reads the count: an ASCII body's numbers are at
 * most the file's size or 2^24, and a list's count has an integer type (a 26-digit corner count
 * ran it out of memory; found by fuzzing). */
Test(mesh, ply_list_counts_assimp_would_allocate_for)
{
    static const char *const HEADER =
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\n";
    static const struct {
        const char *rest;
        const char *at;
        const char *fragment;
    } CASES[] = {
        {"property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
         "30666666666666666666666661 0 1 2\n", "13:1: ", "expected a number below 16777217"},
        {"property list float int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
         "8:15: ", "integer type for the list's count"},
    };
    for (size_t i = 0; i < ARRAY_LEN(CASES); i++) {
        char text[512];
        snprintf(text, sizeof(text), "%s%s", HEADER, CASES[i].rest);
        char path[512];
        tmp_file(path, sizeof(path), "mesh_list_count.ply", text);
        char expect[2048];
        snprintf(expect, sizeof(expect), "cannot load mesh '%s': %s:%s", path, path, CASES[i].at);
        expect_error(path, NULL, expect, CASES[i].fragment);
    }
}

/* The header of the binary triangle the body tests share: three float vertices and one face of
 * a COUNT_TYPE count of int corners (%s: little or big, %s: the count's type). */
static const char *const TRIANGLE_HEADER =
    "ply\nformat binary_%s_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list %s int vertex_indices\nend_header\n";

/* The triangle (0 0 0) (1 0 0) (0 1 0), its face's count `count` in `count_size` bytes (written
 * in the order `count_big_endian` says), then the corners 0 1 2. */
static Body triangle_body(bool big_endian, int count_size, uint32_t count, bool count_big_endian)
{
    static const float VERTICES[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    Body body = {{0}, 0, big_endian};
    for (int i = 0; i < 9; i++) {
        body_put_f32(&body, VERTICES[i]);
    }
    body.big_endian = count_big_endian;
    body_put(&body, count, count_size);
    body.big_endian = big_endian;
    for (uint32_t k = 0; k < 3; k++) {
        body_put(&body, k, 4);
    }
    return body;
}

/* Assimp 5.2.5 reads a binary PLY body without bounds (a list count is an allocation size, a
 * negative one 2^32 - 1; past the end it reads whatever its buffer holds), so the body must be
 * exactly what the header declares, refused at its byte offset (scenes/FORMAT.md, "Meshes"). */
Test(mesh, binary_ply_bodies_the_header_does_not_describe)
{
    static const struct {
        bool big_endian;
        const char *count_type;
        int count_size;
        uint32_t count;
        bool count_big_endian;
        long cut;              /* bytes to drop from the end (negative: zero bytes to add) */
        long at;               /* byte offset of the refusal, from the body's start */
        const char *fragment;
    } CASES[] = {
        /* A valid body first, in both byte orders. */
        {false, "uchar", 1, 3, false, 0, -1, NULL},
        {true, "ushort", 2, 3, true, 0, -1, NULL},
        /* Truncated: inside the corners, inside the count, inside the vertices. */
        {false, "uchar", 1, 3, false, 3, 36, "face 0 has 3 items of 4 bytes, but the file holds "
         "9 more bytes"},
        {false, "int", 4, 3, false, 14, 36, "the file ends inside face 0 of 1 (property "
         "'vertex_indices')"},
        {false, "uchar", 1, 3, false, 20, 24, "the file ends inside vertex 2 of 3 (12 bytes each)"},
        /* A count past the end, a huge one, a negative one. */
        {false, "uchar", 1, 200, false, 0, 36, "has 200 items of 4 bytes, but the file holds 12"},
        {false, "uint", 4, 0xffffffffu, false, 0, 36, "has 4294967295 items"},
        {true, "int", 4, 0xffffffffu, true, 0, 36, "has -1 items, expected 0 or more"},
        {false, "char", 1, 0xfe, false, 0, 36, "has -2 items, expected 0 or more"},
        /* A big-endian file whose count was written little endian: 3 reads as 50331648. */
        {true, "int", 4, 3, false, 0, 36, "has 50331648 items of 4 bytes"},
        {false, "short", 2, 3, true, 0, 36, "has 768 items of 4 bytes"},
        /* Bytes after the last element. */
        {false, "uchar", 1, 3, false, -7, 49, "7 bytes after the last element the header "
         "declares"},
    };
    for (size_t i = 0; i < ARRAY_LEN(CASES); i++) {
        char header[512];
        snprintf(header, sizeof(header), TRIANGLE_HEADER, CASES[i].big_endian ? "big" : "little",
                 CASES[i].count_type);
        Body body = triangle_body(CASES[i].big_endian, CASES[i].count_size, CASES[i].count,
                                  CASES[i].count_big_endian);
        if (CASES[i].cut >= 0) {
            body.len -= (size_t)CASES[i].cut;
        } else {
            body.len += (size_t)-CASES[i].cut;   /* data[] is zero past len */
        }
        char path[512];
        tu_tmp_path(path, sizeof(path), "mesh_binary_body.ply");
        write_ply_file(path, header, &body);
        if (!CASES[i].fragment) {
            static const double vertices[][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
            static const int faces[][4] = {{0, 1, 2, -1}};
            ExpectMesh expect = {3, vertices, 1, faces, 1};
            check_mesh_file(path, &expect);
            continue;
        }
        char expect[2048];
        snprintf(expect, sizeof(expect), "cannot load mesh '%s': %s: byte offset %ld: ", path,
                 path, (long)strlen(header) + CASES[i].at);
        expect_error(path, NULL, expect, CASES[i].fragment);
    }
}

/* Header lines Assimp 5.2.5 reads otherwise than the PLY format says are refused at their line
 * and column: in any PLY a second vertex or face element (Assimp writes its instances into the
 * first one's arrays: the heap corruption fuzz_mesh found), in a binary one anything that would
 * make Assimp lay the body out differently from the header. */
Test(mesh, ply_headers_assimp_misreads_are_refused)
{
    static const char *const VERTEX =
        "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
    static const char *const FACE = "element face 1\nproperty list uchar int vertex_indices\n";
    static const char *const ASCII_BODY = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    static const struct {
        const char *format;
        const char *before;    /* header lines before the vertex element */
        const char *between;   /* header lines between the vertex and the face element */
        const char *at;        /* "line:col: " */
        const char *fragment;
    } CASES[] = {
        {"ascii", "", "element vertex 40\nproperty float x\n", "7:9: ",
         "a second vertex element (the first is on line 3"},
        {"binary_little_endian", "element vertex 1\nproperty uchar x\n", "", "5:9: ",
         "a second vertex element"},
        {"ascii", "", "element tristrips 1\nproperty list int int vertex_indices\n", "9:9: ",
         "a second face or tristrips element (the first is on line 7"},
        {"binary_little_endian", "element foo 2\nproperty float q\n", "", "3:13: ",
         "element \"foo\" declares 2 instances, but Assimp reads 0"},
        {"binary_big_endian", "element vertex_extra 1\nproperty float q\n", "", "3:22: ",
         "but Assimp reads 0 for an element it does not know"},
        {"ascii", "element 666666666666face 0\n", "", "3:26: ",
         "declares 0 instances, but Assimp reads over 4294967295"},
        {"ascii", "element camera 1\nproperty float q\n", "", "3:16: ",
         "element \"camera\" declares 1 instances, but Assimp reads 0"},
        {"binary_little_endian", "", "element edge 1x\n", "7:14: ", "expected \"element NAME "
         "COUNT\""},
        {"binary_little_endian", "comment 2\nproperty float q\n", "", "4:1: ",
         "a property line that does not follow its element line"},
        {"binary_little_endian", "", "comment normals\nproperty float nx\n", "8:1: ",
         "a property line that does not follow"},
        {"binary_little_endian", "", "element edge 0\nproperty half q\n", "8:10: ",
         "expected a PLY type"},
        {"binary_little_endian", "", "element edge 0\nproperty list uchar\n", "8:20: ",
         "expected a PLY type"},
        {"binary_little_endian", "", "element edge 0\nproperty float\n", "8:15: ",
         "expected a property name after its type"},
        {"binary_middle_endian", "", "", "2:8: ", "expected a format ascii, "
         "binary_little_endian or binary_big_endian"},
    };
    for (size_t i = 0; i < ARRAY_LEN(CASES); i++) {
        char text[1024];
        snprintf(text, sizeof(text), "ply\nformat %s 1.0\n%s%s%s%send_header\n%s",
                 CASES[i].format, CASES[i].before, VERTEX, CASES[i].between, FACE,
                 strcmp(CASES[i].format, "ascii") == 0 ? ASCII_BODY : "");
        char path[512];
        tmp_file(path, sizeof(path), "mesh_refused_header.ply", text);
        char expect[2048];
        snprintf(expect, sizeof(expect), "cannot load mesh '%s': %s:%s", path, path, CASES[i].at);
        expect_error(path, NULL, expect, CASES[i].fragment);
    }
    /* CRLF line ends in a binary header load; a carriage return inside a header line ends the
     * line for Assimp (it would read two properties here), so it is refused. */
    char header[512];
    snprintf(header, sizeof(header), TRIANGLE_HEADER, "little", "uchar");
    Body body = triangle_body(false, 1, 3, false);
    char path[512];
    tu_tmp_path(path, sizeof(path), "mesh_binary_crlf.ply");
    char crlf[600];
    size_t len = 0;
    for (const char *c = header; *c && len + 2 < sizeof(crlf); c++) {
        if (*c == '\n') {
            crlf[len++] = '\r';
        }
        crlf[len++] = *c;
    }
    crlf[len] = '\0';
    write_ply_file(path, crlf, &body);
    static const double vertices[][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    static const int faces[][4] = {{0, 1, 2, -1}};
    ExpectMesh expect_mesh = {3, vertices, 1, faces, 1};
    check_mesh_file(path, &expect_mesh);
    char lone_cr[600];
    snprintf(lone_cr, sizeof(lone_cr), "%s", header);
    char *y = strstr(lone_cr, "\nproperty float y");
    cr_assert_not_null(y);
    *y = '\r';
    tu_tmp_path(path, sizeof(path), "mesh_binary_lone_cr.ply");
    write_ply_file(path, lone_cr, &body);
    char expect[2048];
    snprintf(expect, sizeof(expect), "cannot load mesh '%s': %s:4:17: a carriage return not "
             "followed by a line feed in the header of a binary PLY", path, path);
    expect_error(path, NULL, expect, NULL);
}

Test(mesh, transform_makes_vertex_infinite)
{
    Xform xform = xform_scale(v3(INFINITY, 1.0f, 1.0f));
    expect_error("tests/data/meshes/quad_tri.ply", &xform,
                 "mesh 'tests/data/meshes/quad_tri.ply': vertex (0, 0, 0) is not finite after "
                 "the transform",
                 NULL);
}

Test(mesh, transform_out_of_range)
{
    Xform xform = xform_scale(v3(1e20f, 1e20f, 1e20f));
    expect_error("tests/data/meshes/quad_tri.ply", &xform,
                 "mesh 'tests/data/meshes/quad_tri.ply': vertex (1, 0, 0) is out of range after "
                 "the transform",
                 "|coordinate| <= 1e+12");
}

Test(mesh, assimp_prints_nothing, .init = cr_redirect_stdout)
{
    cr_redirect_stderr();
    char nan_path[512];
    tmp_file(nan_path, sizeof(nan_path), "mesh_quiet_nan.obj", "v 0 0 0\nv 1 nan 0\nf 1 2 1\n");
    char mtl_path[512];
    tmp_file(mtl_path, sizeof(mtl_path), "mesh_quiet_mtl.obj",
             "mtllib missing.mtl\nusemtl nothing\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    const char *paths[] = {"tests/data/meshes/quad_tri.ply", "tests/data/meshes/quad_tri.obj",
                           nan_path, mtl_path, "build/tests/tmp/mesh_quiet_missing.obj",
                           "tests/data/meshes"};
    for (size_t i = 0; i < ARRAY_LEN(paths); i++) {
        Arena arena;
        arena_init(&arena);
        Diag diag;
        Mesh mesh;
        Xform identity = xform_identity();
        load(paths[i], &identity, &arena, &mesh, &diag);
        arena_free(&arena);
    }
    fflush(stdout);
    fflush(stderr);
    cr_assert_stdout_eq_str("");
    cr_assert_stderr_eq_str("");
}
