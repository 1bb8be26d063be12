// The camera every method renders through, so images of different methods subtract pixel by pixel.
// Pixel (x, y), row 0 at the top, is sampled at its centre: ndc = ((x + 0.5) / W * 2 - 1, (y + 0.5) / H * 2 - 1),
// with Vulkan's clip space (y down). A primary ray is the line through inv_view_proj * (ndc, 0) and (ndc, 0.5).
#pragma once
#include <stdint.h>

#include "core/log.h"
#include "core/vmath.h"
#include "scene/scene.h"

typedef struct render_camera {
    mat4 view, proj, view_proj, inv_view_proj;
    vec3 position, forward;
    uint32_t width, height;
    bool ortho;
    float yfov, znear, zfar;
} render_camera;

// index -1: the scene's first camera, or a default view fitted to the bounds when it has none.
// An index out of range is BN_EINPUT (logged). Aspect comes from the image unless the camera fixes one.
bn_result camera_from_scene(const scene *s, int index, uint32_t width, uint32_t height, render_camera *out);
void camera_look_at(render_camera *c, vec3 eye, vec3 target, float yfov, uint32_t width, uint32_t height,
                    float znear, float zfar);
void camera_update(render_camera *c); // recomputes view_proj and its inverse from view and proj
// World-space primary ray through the centre of pixel (x, y): origin and unit direction.
void camera_pixel_ray(const render_camera *c, float px, float py, vec3 *org, vec3 *dir);
