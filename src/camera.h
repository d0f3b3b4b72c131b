/* camera: pinhole perspective camera and primary-ray generation.
 *
 * Contract: a value type built from the scene's camera block and the output resolution (which
 * the command line may override). `angle` is the horizontal field of view (POV-Ray's meaning);
 * pixel (0, 0) is the top-left pixel; image x grows to the right of the view direction, y down.
 * Coordinates are right-handed, so with y up and the camera looking along +z, image right is -x.
 * Pure functions; thread-safe.
 */
#ifndef SRC_CAMERA_H
#define SRC_CAMERA_H

#include "common.h"
#include "vecmath.h"

struct SceneCamera;

typedef struct Camera {
    Vec3 origin;
    Vec3 forward, right, up;     /* unit vectors */
    float tan_half_x;            /* tan(horizontal fov / 2) */
    float tan_half_y;            /* tan_half_x * height / width */
    int width, height;
} Camera;

/* Build from the scene block at the given resolution (width, height >= 1). The scene loader has
 * already rejected degenerate set-ups (location == look_at, sky parallel to the view). */
Camera cam_create(const struct SceneCamera *scene_camera, int width, int height);

/* Unit direction through image point (px, py) in pixel units (pixel (i, j) covers
 * [i, i + 1) x [j, j + 1)). */
Vec3 cam_direction(const Camera *camera, float px, float py);

/* The inverse of cam_direction: the pixel (*x, *y) whose square the unit direction `dir` (from
 * the camera outward) passes through, and *cos_view, its cosine to the view direction. False
 * when it points behind the camera or outside the image. */
bool cam_pixel_of(const Camera *camera, Vec3 dir, int *x, int *y, float *cos_view);

/* A pixel's area on the image plane at distance 1 along the view, the plane cam_direction
 * spans: an image-plane area A there is the solid angle A cos^3 theta at view angle theta. */
float cam_pixel_area(const Camera *camera);

#endif
