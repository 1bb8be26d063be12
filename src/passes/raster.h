// The foundation renderer ("--method raster"): shadow maps, G-buffer, deferred direct lighting (Lambert,
// punctual lights in glTF units, PCF shadows), emission, and the environment as background. Output: a linear
// HDR RGBA32F image. Its passes are timed scopes (listed once, below).
#pragma once
#include "passes/camera.h"
#include "passes/environment.h"
#include "passes/gbuffer.h"
#include "passes/ibl.h"
#include "passes/shadow.h"

#define RASTER_SCOPES(X)                                                                                  \
    X(RASTER_SHADOW, "raster.shadow")                                                                     \
    X(RASTER_GBUFFER, "raster.gbuffer")                                                                   \
    X(RASTER_LIGHTING, "raster.lighting")
#define X_ENUM(id, name) id,
enum { RASTER_SCOPES(X_ENUM) RASTER_SCOPE_COUNT };
#undef X_ENUM
extern const char *const raster_scope_names[RASTER_SCOPE_COUNT];

typedef struct raster_settings {
    uint32_t width, height;
    uint32_t shadow_size;   // texels per side of each shadow layer (default 1024)
    int pcf_radius;         // PCF box radius in texels (default 1: 3x3)
    float normal_offset;    // receiver normal offset, in shadow texels (default 1.5)
    bool no_shadows;
    bool no_direct;         // emission and background only
    bool no_ambient;        // leave out the environment's unshadowed SH irradiance
    bool gltf;              // the glTF BRDF and split-sum environment light (docs/raster.md): raster_prepare_ibl first
    gpu_ibl_desc ibl;       // the prefilter's sizes (zero = defaults)
    uint32_t timer_slots;   // frames in flight (viewer 2, offscreen 1)
} raster_settings;

typedef struct raster_renderer {
    raster_settings settings;
    gbuffer gb;
    shadow_maps shadows;
    gpu_pipeline lighting;
    gpu_image hdr;           // RGBA32F result (storage + sampled + transfer)
    gpu_buffer frame_ubo;    // gpu_frame
    VkSampler nearest;
    gpu_timer timer;
    gpu_ibl ibl;             // settings.gltf: the prefiltered environment and the DFG table of ibl_generation
    uint64_t ibl_generation; // the gpu_environment generation it was made from (0 = none)
    gpu_image ibl_standin[2]; // 1 x 1 black array layer and DFG texel, bound when there is no ibl
    bool shadows_dirty;      // lights moved: shadow views and maps need updating
} raster_renderer;

bn_result raster_create(gpu_context *ctx, const gpu_scene *g, const raster_settings *s, raster_renderer *out);
void raster_destroy(gpu_context *ctx, raster_renderer *r);
bn_result raster_resize(gpu_context *ctx, raster_renderer *r, uint32_t width, uint32_t height);
// The default of settings.gltf for a scene (render --method raster without --brdf, the viewer): what a glTF viewer
// shows, the glTF BRDF, as soon as one material is not the Lambertian special case (metallic 0, roughness 1, no
// metallic-roughness texture), as the built-in scenes are.
bool raster_scene_wants_gltf(const scene *s);
// settings.gltf: prefilters env (when its generation changed since the last call) and makes the DFG table; one
// submission of its own, so call it before recording (render_raster.c), with the GPU idle. env is normally the one
// raster_record gets; with --sun auto the remainder map without the sources that became lights.
bn_result raster_prepare_ibl(gpu_context *ctx, raster_renderer *r, const gpu_environment *env);
// Fills the gpu_frame of a camera (also used by passes that share the G-buffer).
void raster_frame_uniforms(const render_camera *cam, const gpu_environment *env, uint32_t light_count, uint32_t flags,
                           const raster_settings *s, gpu_frame *out);
// Records one frame; the result is r->hdr in SHADER_READ_ONLY layout. Call gpu_timer_frame_begin first.
void raster_record(gpu_context *ctx, VkCommandBuffer cmd, raster_renderer *r, gpu_scene *g, const gpu_environment *env,
                   const render_camera *cam);
