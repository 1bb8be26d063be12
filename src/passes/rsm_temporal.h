// Temporal accumulation of the RSM indirect light (docs/rsm.md, "Temporal accumulation"; shaders/rsm_temporal.comp):
// every frame the gather's pattern turns to the next point of a low-discrepancy sequence (rsm_temporal_seed), and
// the frame's indirect radiance joins the history reprojected from the previous frame by the pixels' world positions
// (camera G-buffer) and the previous view-projection. History is kept only where the surface agrees (plane distance
// and normal: disocclusions start afresh) and dropped everywhere when a light moves (rsm_temporal_reset). The blend
// is a running mean capped at N frames: the plain mean of the frames since a reset up to N, then an exponential
// moving average with alpha = 1/N (an effective (2N - 1) frames of variance reduction at steady state).
// The pass owns its history (two rsm_temporal_texel buffers, ping-pong) and its outputs: out (direct + accumulated
// indirect) and indirect (accumulated, w = frames in it), RGBA32F, left SHADER_READ_ONLY. The renderer it follows must
// store its indirect layer (rsm_settings.store_indirect). The viewer's rsm mode and `bounce render --temporal F` use it.
#pragma once
#include "passes/rsm.h"

#define RSM_TEMPORAL_DEFAULT_FRAMES 32u   // N: docs/rsm.md gives the error after 1, 4, 16 frames
#define RSM_TEMPORAL_MAX_FRAMES 1024u
#define RSM_TEMPORAL_DEFAULT_PLANE 1.0f   // plane tolerance in pixel footprints at the receiver
#define RSM_TEMPORAL_DEFAULT_COS 0.9f     // normals within acos(0.9) = 25.8 degrees (as the upsampling's)
// m0 of the filter's relaxation (docs/rsm-temporal.md, "The filter relaxes with the history"): a sample with n frames
// of history gets U + m0 / (m0 + n) (A U - U) of its filter A. m0 = (v_U - v_A) / b_A^2, the variance the filter
// removes over the bias it adds (per frame, relative): 7.1 (cornell) and 7.7 (cornell-open) from the 2026-12-25
// measurements at 640x360 (docs/rsm-temporal.md).
#define RSM_TEMPORAL_DEFAULT_M0 8.0f

typedef struct rsm_temporal_desc {
    const char *name;
    uint32_t width, height;
    uint32_t max_frames;      // N (0 = RSM_TEMPORAL_DEFAULT_FRAMES), 1..RSM_TEMPORAL_MAX_FRAMES; 1 = no accumulation
    float plane, normal_cos;  // 0 = the defaults
    float filter_m0;          // the filter's relaxation: 0 = RSM_TEMPORAL_DEFAULT_M0, < 0 = off (the full filter every frame)
    bool fixed_grid;          // keep the low-resolution grid fixed (before 2026-12-25's jitter); default: frame k jitters it
                              // by rsm_lowres_offset(F, k) (docs/rsm-temporal.md, "The jittered grid")
} rsm_temporal_desc;

typedef struct rsm_temporal {
    rsm_temporal_desc desc;            // resolved
    gpu_pipeline pipeline;
    VkSampler nearest;
    gpu_buffer history[2];             // rsm_temporal_texel per pixel; history[cur] holds the last frame's
    uint32_t cur;
    gpu_image out, indirect;
    mat4 prev_view_proj;
    bool reset;                        // the next frame keeps no history
    uint32_t frame;                    // frames recorded since creation (the seed's index)
    float base_rotation, base_jitter;  // the renderer's own offsets, taken at the first frame
} rsm_temporal;

bn_result rsm_temporal_create(gpu_context *ctx, const rsm_temporal_desc *desc, rsm_temporal *out);
void rsm_temporal_destroy(gpu_context *ctx, rsm_temporal *t);
// New size: new buffers and images, history dropped.
bn_result rsm_temporal_resize(gpu_context *ctx, rsm_temporal *t, uint32_t width, uint32_t height);
// The next frame keeps no history (a light moved, the method's settings changed).
static inline void rsm_temporal_reset(rsm_temporal *t) { t->reset = true; }
// A reset that also starts the seed sequence again at frame 0 (r's own offsets back): the frames after it are those
// of a fresh run, e.g. the viewer's after a key equal `render --temporal F`'s (docs/rsm-temporal.md).
static inline void rsm_temporal_restart(rsm_temporal *t, rsm_renderer *r)
{
    if (t->frame) r->settings.rotation_turns = t->base_rotation, r->settings.jitter_turns = t->base_jitter;
    r->settings.lowres_jitter = 0;
    t->frame = 0;
    t->reset = true;
}
// The pattern offsets of frame k (turns): the R2 sequence (Roberts 2018, the plastic number's powers 1/g, 1/g^2 with
// g^3 = g + 1) added to the base offsets, so frame 0 is the renderer's own pattern and any run of frames spreads its
// rotations evenly over the turn.
void rsm_temporal_seed(uint32_t k, float base_rotation, float base_jitter, float *rotation, float *jitter);
// Before the gather of a frame: sets r's rotation_turns and jitter_turns to this frame's seed, its lowres_jitter to the
// frame's index (0 with fixed_grid: the low-resolution grid's offset, rsm_lowres_offset), and r's filter_history
// to this pass's (none after a reset, with the relaxation off or at another size: the full filter).
void rsm_temporal_frame_begin(rsm_temporal *t, rsm_renderer *r);
// After rsm_record_gather: t->out and t->indirect for this frame (timed as RSM_TEMPORAL in r's timer); the camera
// becomes the history's.
void rsm_temporal_record(gpu_context *ctx, VkCommandBuffer cmd, rsm_temporal *t, rsm_renderer *r, const render_camera *cam);
// The push constants of the next frame for camera cam (what rsm_temporal_record pushes).
rsm_temporal_push rsm_temporal_params(const rsm_temporal *t, const render_camera *cam);
// The C twin of rsm_temporal.comp for pixel (x, y), float, the shader's operations in its order: hist (the previous
// frame's history, width x height), the frame's indirect radiance, G-buffer position and normal (4 floats per pixel,
// row 0 at the top) -> *out (the pixel's new history texel; its indirect.rgb is the accumulated radiance).
void rsm_temporal_cpu(const rsm_temporal_push *p, const rsm_temporal_texel *hist, const float *indirect, const float *gb_position,
                      const float *gb_normal, uint32_t x, uint32_t y, rsm_temporal_texel *out);
// The history at x (normal n; 3 floats each) as rsm_history.glsl's rsm_history_fetch, float, its operations in its order: the
// prev_view_proj m (column-major) projection into the w x h history hist, its bilinear taps kept within tol (world)
// of x's plane and cos_min of its normal -> out (rgb colour, w frames; all 0 where nothing is kept).
void rsm_history_cpu(const float *m, int w, int h, const rsm_temporal_texel *hist, const float *x, const float *n, float tol,
                     float cos_min, float *out);
