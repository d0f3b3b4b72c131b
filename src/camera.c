#include "camera.h"

#include <math.h>

#include "scene.h"

Camera cam_create(const SceneCamera *scene_camera, int width, int height)
{
    Camera c;
    c.origin = scene_camera->location;
    c.forward = v3_normalize(v3_sub(scene_camera->look_at, scene_camera->location));
    c.right = v3_normalize(v3_cross(c.forward, scene_camera->sky));
    c.up = v3_cross(c.right, c.forward);
    c.tan_half_x = tanf(0.5f * scene_camera->angle_deg * (PI_F / 180.0f));
    c.tan_half_y = c.tan_half_x * (float)height / (float)width;
    c.width = width;
    c.height = height;
    return c;
}

bool cam_pixel_of(const Camera *camera, Vec3 dir, int *x, int *y, float *cos_view)
{
    float cos_c = v3_dot(dir, camera->forward);
    if (!(cos_c > 0.0f)) {
        return false;
    }
    float sx = v3_dot(dir, camera->right) / (cos_c * camera->tan_half_x);
    float sy = v3_dot(dir, camera->up) / (cos_c * camera->tan_half_y);
    float px = 0.5f * (sx + 1.0f) * (float)camera->width;
    float py = 0.5f * (1.0f - sy) * (float)camera->height;
    if (!(px >= 0.0f && px < (float)camera->width && py >= 0.0f && py < (float)camera->height)) {
        return false;
    }
    *x = (int)px;
    *y = (int)py;
    *cos_view = cos_c;
    return *x < camera->width && *y < camera->height;   /* rounding at the far edge */
}

float cam_pixel_area(const Camera *camera)
{
    return (2.0f * camera->tan_half_x / (float)camera->width) *
           (2.0f * camera->tan_half_y / (float)camera->height);
}

Vec3 cam_direction(const Camera *camera, float px, float py)
{
    float sx = (2.0f * px / (float)camera->width - 1.0f) * camera->tan_half_x;
    float sy = (1.0f - 2.0f * py / (float)camera->height) * camera->tan_half_y;
    Vec3 d = v3_add(camera->forward, v3_add(v3_scale(camera->right, sx), v3_scale(camera->up, sy)));
    return v3_normalize(d);
}
