// A scene on the GPU: world-space vertex streams, indices, materials, textures and the lights, ready for the
// raster passes (G-buffer, shadow maps, RSM) and for compute passes that read geometry as storage buffers.
#pragma once
#include "gpu/gpu.h"
#include "scene/scene.h"
#include "shared.h"

typedef struct gpu_scene {
    const scene *src;
    gpu_buffer positions, normals, texcoords, colors; // vertex streams 0-3 (also storage buffers)
    gpu_buffer tangents, texcoords1; // streams 4-5 (scene.tangents, or any frame around the normal; TEXCOORD_1 or 0)
    gpu_buffer indices;
    gpu_buffer materials;         // gpu_material[]
    gpu_buffer lights;            // gpu_light[] (at least one entry so the binding is always valid)
    uint32_t light_count;
    gpu_image *textures;          // RGBA8, one per scene texture: sRGB, UNORM where only normal maps use it
    VkSampler *samplers;          // one per scene texture (its wrap and filter)
    gpu_image white;              // bound where a material has no texture
    VkSampler default_sampler;
} gpu_scene;

bn_result gpu_scene_create(gpu_context *ctx, const scene *s, gpu_scene *out);
void gpu_scene_destroy(gpu_context *ctx, gpu_scene *g);
// Re-reads the scene's lights (the viewer moves them) into the lights buffer, recorded as a buffer update.
void gpu_scene_update_lights(const gpu_context *ctx, VkCommandBuffer cmd, gpu_scene *g, const int *first_shadow_view);
// gpu_light of a scene light: glTF's cone falloff as scale/offset, colour * intensity.
gpu_light gpu_light_from_scene(const scene_light *l, int first_shadow_view, int shadow_view_count);
// Binds the vertex streams and the index buffer.
void gpu_scene_bind_geometry(VkCommandBuffer cmd, const gpu_scene *g);
// Vertex input of the streams, for gpu_graphics_desc.attrs: position, normal, TEXCOORD_0, colour (the first
// four, what most passes read), tangent, TEXCOORD_1 (the G-buffer's).
#define GPU_SCENE_STREAMS 6
extern const gpu_vertex_attr gpu_scene_vertex_attrs[GPU_SCENE_STREAMS];
