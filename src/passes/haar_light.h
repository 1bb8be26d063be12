// Lighting in Haar wavelets on the GPU (issue 10; docs/wavelets.md "GPU lighting pass"): an environment map ->
// a cube of 6 x R x R texels (the existing GPU conversion, cube_convert.h) -> the non-standard 2D Haar transform of
// every face (shaders/haar_transform.comp) -> the K terms a selection rule keeps (haar_score, haar_hist, haar_pick,
// haar_compact .comp), all in float. The C twin is the double layer of src/basis: basis_project(BASIS_LIGHT) on
// the same cube texels (same layout, same steps in the same order) and basis_select (same scores, same tie order).
//
// Transform: tiles of T x T texels (T <= HAAR_GPU_MAX_TILE) carried through log2 T levels in shared memory, one
// dispatch per factor T of R (R = 128, T = 32: two dispatches; T = 2 is the ping-pong of one level per dispatch
// through storage buffers). Selection: each coefficient's key is (its score's float bits, ~its coarse-to-fine
// rank), the always-kept six face averages on top; eight 8-bit radix passes (histogram, then a one-invocation pick)
// find the K-th largest key exactly, and everything at or above it is kept: the K best scores, ties to the coarser
// term, as basis_select does. No float atomics anywhere: the outputs are the same run to run.
//
// Outputs (what the relighting pass, prt_haar_render.h, reads), both device-local storage buffers of the haar_lighting:
//   light  vec4 per coefficient index i = (f R + y) R + x (the Mallat layout of basis/haar.h): rgb = the
//          coefficient where kept, 0 elsewhere; w = 0.
//   kept   the compact list: a haar_kept header (count = K), then K haar_term (index, RGB value), by index
//          ascending (what a relighting pass that walks the kept terms reads).
#pragma once
#include "basis/basis.h"
#include "gpu/gpu.h"
#include "passes/cube_convert.h"

#define HAAR_GPU_SCOPES(X)                                                                                \
    X(HAAR_GPU_RESAMPLE, "haar.resample")                                                                 \
    X(HAAR_GPU_TRANSFORM, "haar.transform")                                                               \
    X(HAAR_GPU_SELECT, "haar.select")
#define X_ENUM(id, name) id,
enum { HAAR_GPU_SCOPES(X_ENUM) HAAR_GPU_SCOPE_COUNT };
#undef X_ENUM
extern const char *const haar_gpu_scope_names[HAAR_GPU_SCOPE_COUNT];

#define HAAR_GPU_DEFAULT_TILE 32u // the fastest transform on lavapipe (bench suite haar, docs/wavelets.md)

// The pipelines, the lat-long -> cube converter, a sampler and the timer (HAAR_GPU_SCOPES) of timer_slots frames in
// flight (0 = 1; the viewer has GPU_FRAMES_IN_FLIGHT).
typedef struct haar_light_pass {
    gpu_pipeline transform, score, hist, pick, compact;
    cube_converter convert;
    VkSampler nearest;
    gpu_timer timer;
} haar_light_pass;

bn_result haar_light_pass_create(gpu_context *ctx, uint32_t timer_slots, haar_light_pass *out);
void haar_light_pass_destroy(gpu_context *ctx, haar_light_pass *p);

typedef struct haar_lighting_desc {
    const char *name;     // debug name of the buffers; also names the setting in error messages ("--cube-size")
    uint32_t cube_size;   // R: a power of two in HAAR_MIN_SIZE..HAAR_MAX_SIZE (else one error line, BN_EINPUT)
    uint32_t tile;        // T of the transform: a power of two 2..HAAR_GPU_MAX_TILE; 0 = HAAR_GPU_DEFAULT_TILE
    bool box_resample;    // resample with the texel mean only (CUBE_KERNEL_BOX, as before 2026-12-24); default (false):
                          // the tent 2 texels wide, whose frame-to-frame change under a turning sun is lower at
                          // no cost in error (docs/wavelets.md "Stability when the map turns")
    float hysteresis;     // h >= 0: a selection multiplies the scores of the terms the previous one kept by 1 + h
                          // (temporal coherence, after Overbeck et al. 2006; C twin basis_select_coherent); 0 = off
} haar_lighting_desc;

// The buffers of one cube size, and the CPU Haar basis of that size whose tables they hold.
typedef struct haar_lighting {
    basis basis;                 // linear_order (ranks), support_sr, always_kept: the C twin's tables
    uint32_t cube_size, coeff_count, tile;
    uint32_t compact_groups;     // workgroups of HAAR_GPU_COMPACT_ITEMS coefficients
    uint32_t kernel;             // the resample's CUBE_KERNEL_BOX or CUBE_KERNEL_TENT (haar_lighting_desc.box_resample)
    float hysteresis;            // haar_lighting_desc.hysteresis (may be changed between selections)
    bool have_prev;              // a selection ran: light.w flags its kept terms, which the hysteresis reads
    bool have_weights;
    gpu_image cube;              // R x R x 6 RGBA32F: where haar_light_record_resample puts the map
    gpu_buffer coeffs;           // vec4 per coefficient: the whole transform
    gpu_buffer avg[2];           // averages between transform dispatches (ping-pong)
    gpu_buffer rank, support, weights; // tables: uint, float, float per coefficient
    gpu_buffer keys, hist, state, groups;
    gpu_buffer light, kept;      // the outputs (see the top of this file)
} haar_lighting;

bn_result haar_lighting_create(gpu_context *ctx, const haar_lighting_desc *desc, haar_lighting *out);
void haar_lighting_destroy(gpu_context *ctx, haar_lighting *l);
// The transport summary of BASIS_SELECT_TRANSPORT (coeff_count values, e.g. the mean |T_i| over vertices from
// basis_row_add_abs), stored in float. A negative or non-finite weight: one error line naming `what`, BN_EINPUT.
bn_result haar_lighting_set_weights(gpu_context *ctx, haar_lighting *l, const double *weights, const char *what);

// Recording (the caller submits; call gpu_timer_frame_begin on p->timer first for the timings). The scopes are
// HAAR_GPU_RESAMPLE, HAAR_GPU_TRANSFORM and HAAR_GPU_SELECT.
// The lat-long map (RGBA32F, SHADER_READ_ONLY) into l->cube with cube_convert's filter (cube_convert_samples).
void haar_light_record_resample(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                const gpu_image *latlong);
// The same with the environment's rotation (wavelets do not rotate: the rotated map is resampled into the cube,
// cube_convert_record_rotated); NULL = identity.
void haar_light_record_resample_rotated(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                        const gpu_image *latlong, const double rotation[3][3]);
// The transform of `cube` (R x R x 6 RGBA32F in SHADER_READ_ONLY: l->cube after the resampling, or a cube map
// uploaded with sh_gpu_upload_cube) into l->coeffs.
void haar_light_record_transform(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                 const gpu_image *cube);
// The selection of k terms of l->coeffs by `rule` into l->light and l->kept. k outside [always_kept, coeff_count],
// or BASIS_SELECT_TRANSPORT without weights: one error line naming `what`, BN_EINPUT, nothing recorded.
bn_result haar_light_record_select(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                   basis_select_rule rule, uint32_t k, const char *what);

// Read-backs (after the submission completed), in double for comparison with the C twin: coeffs and light as
// 3 x coeff_count interleaved RGB (basis.h's layout); the compact list as up to coeff_count indices in `kept` and,
// when kept_values is not NULL, 3 values per kept term (*count = K). A non-finite
// coefficient means the map had non-finite texels: one error line naming `what`, BN_EINPUT.
bn_result haar_light_read_coeffs(gpu_context *ctx, const haar_lighting *l, const char *what, double *coeffs);
bn_result haar_light_read_selection(gpu_context *ctx, const haar_lighting *l, double *light, uint32_t *kept,
                                    double *kept_values, uint32_t *count);

typedef struct haar_light_timing {
    double wall_ms;                               // submit to fence
    double resample_ms, transform_ms, select_ms;  // timestamps (NaN without timestamp support or not run)
} haar_light_timing;
// One call: resample `latlong` (when not NULL; else transform `cube`), transform, select, submit and wait.
bn_result haar_light_run(gpu_context *ctx, haar_light_pass *p, haar_lighting *l, const gpu_image *latlong,
                         const gpu_image *cube, basis_select_rule rule, uint32_t k, const char *what,
                         haar_light_timing *timing);
