// Shadow maps for every punctual light: one depth layer per directional or spot light, six (cube faces) per
// point light, all in one D32 2D-array image sampled with depth comparison (PCF in lighting.comp).
#pragma once
#include "passes/gpu_scene.h"

#define SHADOW_MAX_VIEWS 96
#define SHADOW_MAX_LIGHTS 64

typedef struct shadow_maps {
    uint32_t size;                       // texels per side
    uint32_t view_count;
    gpu_shadow_view views[SHADOW_MAX_VIEWS];
    int first_view[SHADOW_MAX_LIGHTS];   // per light, -1 = unshadowed
    gpu_image depth;                     // D32 array, view_count layers (at least 1)
    gpu_buffer views_buffer;             // gpu_shadow_view[]
    gpu_pipeline pipeline;
    VkSampler compare_sampler;
    float depth_bias_constant, depth_bias_slope;
} shadow_maps;

bn_result shadow_maps_create(gpu_context *ctx, const scene *s, uint32_t size, shadow_maps *out);
void shadow_maps_destroy(gpu_context *ctx, shadow_maps *sm);
// Recomputes the light views from the scene (after a light moved); recorded into cmd as a buffer update.
void shadow_maps_update(const gpu_context *ctx, VkCommandBuffer cmd, shadow_maps *sm, const scene *s);
// Renders every layer and leaves the image ready for sampling.
void shadow_maps_record(const gpu_context *ctx, VkCommandBuffer cmd, shadow_maps *sm, const gpu_scene *g);
// The view-projection of one light's shadow layer (for tests and the RSM pass).
void shadow_light_views(const scene *s, const scene_light *l, uint32_t size, gpu_shadow_view *views, uint32_t *count);
// The six cube-face views of a point light (+X, -X, +Y, -Y, +Z, -Z), each 90 degrees plus margin_texels texels on
// every side: the shadow maps take 1 (PCF taps), the RSM 0 (the faces then tile the sphere of directions once).
void shadow_cube_views(const scene *s, const scene_light *l, uint32_t size, float margin_texels, gpu_shadow_view views[6]);
