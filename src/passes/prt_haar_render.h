// PRT relighting in Haar wavelets on the GPU (issue 10; Ng, Ramamoorthi & Hanrahan 2003; docs/wavelets.md
// "Relighting"). Per frame:
//   1. the environment map, rotated by the environment's rotation, resampled into a cube of 6 x R x R texels
//      (wavelets do not rotate: a rotation is a new cube, then a new transform),
//   2. its Haar transform and the K terms a rule keeps (haar_light.h: the dense vector l, zero outside the kept),
//   3. per vertex v, the sparse product of its transport row (prt_haar.h) with l (walking the row or the kept terms),
//          D_v = (scale / pi) sum_{e in row v} value_e l[index_e]     (rgb; value_e per channel when RGB rows)
//      which is the cube quadrature of (1/pi) int L V max(0, n.w) dw restricted to the kept lighting terms, the
//      radiance per unit albedo that the SH renderer's draws read (prt_haar_shade.comp),
//   4. the SH renderer's draws (prt_render.h, prt_record_shaded_by): the same mesh, per-vertex (Gouraud) shading,
//      albedo, textures, emission and background as --method prt with SH transport.
// CPU twin: basis_select on the same cube's basis_project(BASIS_LIGHT), then basis_row_dot per vertex
// (tests/test_prt_haar_render.c). Per-pixel shading is not implemented for Haar (vertex shading only).
//
// GPU layout of the rows: row_start as uint (vertex_count + 1 entries; a bake with 2^32 entries or more is refused),
// index as uint and value as float per entry (channels values), exactly prt_haar_data's arrays; quantized rows are
// uploaded dequantized (the codes are a storage format of the cache, not yet of the GPU).
#pragma once
#include "passes/haar_light.h"
#include "passes/prt_render.h"
#include "prt/prt_haar.h"

// How the per-vertex product walks its terms (prt_haar_shade.comp): every entry of the row against the dense
// lighting vector (n reads per vertex, n the row's length), or the K kept terms, each found in the row by binary
// search (about K (1 + log2 n) reads). Both add the same terms in the same order. AUTO takes the kept terms when
// K (1 + ceil(log2 n)) < n for the mean row length n (bench suite prt_haar measures both).
typedef enum prt_haar_walk { PRT_HAAR_WALK_AUTO, PRT_HAAR_WALK_ROWS, PRT_HAAR_WALK_KEPT } prt_haar_walk;

typedef struct prt_haar_render_settings {
    prt_render_settings base;  // shading must be PRT_SHADING_VERTEX (else one error line, BN_EINPUT); order ignored
    uint32_t terms;            // K: always_kept (6) .. 6 R^2; 0 = prt_haar_default_terms(R)
    basis_select_rule rule;
    prt_haar_walk walk;
} prt_haar_render_settings;

// What the lighting buffers (steps 1-2) were made from: the map's content (gpu_environment.generation), its
// rotation, K, the rule and R. The scale is not part of it: it multiplies in step 3 (scale / pi), and the selection
// rules rank by ratios that a common positive factor does not change.
typedef struct prt_haar_light_key {
    uint64_t generation;
    double rotation[3][3];
    uint32_t terms, cube_size;
    basis_select_rule rule;
} prt_haar_light_key;

typedef struct prt_haar_renderer {
    prt_renderer base;          // mesh, targets, draws, the prt.shade / prt.draw timer
    haar_light_pass light_pass; // pipelines and the haar.resample / transform / select timer
    haar_lighting lighting;     // the cube, transform and selection buffers of R = the data's cube size
    gpu_buffer row_start, index, value;
    gpu_pipeline shade;
    uint32_t channels, terms;
    uint64_t entry_count;
    double mean_row;            // entries per vertex
    basis_select_rule rule;
    prt_haar_walk walk;         // as set (AUTO resolved per frame by prt_haar_walk_for)
    prt_haar_light_key key;     // of the lighting buffers' content, when key_valid
    bool key_valid;
    uint64_t lighting_runs;     // frames that recorded steps 1-2 (the rest reused the buffers)
} prt_haar_renderer;

// The walk a frame with r's K uses (ROWS or KEPT).
prt_haar_walk prt_haar_walk_for(const prt_haar_renderer *r);

// K = 1 % of the 6 R^2 coefficients, rounded (at least the six face averages).
uint32_t prt_haar_default_terms(uint32_t cube_size);
// The transport summary of BASIS_SELECT_TRANSPORT: weights[i] = mean over vertices of |T_v,i| (the channels'
// values summed for RGB rows), through basis_row_add_abs. weights: coeff_count values.
void prt_haar_transport_summary(const prt_haar_data *d, double *weights);

// Uploads the mesh and rows of d (which may be freed afterwards), makes the lighting buffers of its cube size and
// the transport summary (for the transport rule). Bad K or shading: one error line, BN_EINPUT.
bn_result prt_haar_renderer_create(gpu_context *ctx, const prt_haar_data *d, const prt_haar_render_settings *s,
                                   prt_haar_renderer *out);
void prt_haar_renderer_destroy(gpu_context *ctx, prt_haar_renderer *r);
// K and the rule for the next frames (checked as at creation).
bn_result prt_haar_renderer_select(prt_haar_renderer *r, basis_select_rule rule, uint32_t terms, const char *what);

// Records one frame (steps 1-4 above); the result is r->base.hdr in SHADER_READ_ONLY layout. Call
// gpu_timer_frame_begin on r->light_pass.timer and r->base.timer first. `cube` NULL: the lighting is env's lat-long
// map, rotated and scaled; otherwise that cube image (R x R x 6 RGBA32F, SHADER_READ_ONLY, in world frame, times
// env->scale) is transformed instead of a resampling (tests: a cube with one bright texel).
// Frame reuse: with cube NULL, when the key of this frame (env's generation and rotation, K, the rule, R) equals
// the key of the buffers, steps 1-2 are not recorded (no haar.* timer scope is written: gpu_timer_ms keeps the
// times of the last frame that wrote them, so read lighting_runs to tell) and the buffers of the earlier frame are
// read as they are; otherwise they are recorded, lighting_runs counts the frame and the key is stored. A frame
// with a `cube` always records them and leaves no key (its content is not known). The buffers must not be written
// between frames by anything else (prt_haar_renderer_invalidate if they are).
// A rotating map changes the key every frame, so it pays steps 1-2 every frame.
void prt_haar_renderer_invalidate(prt_haar_renderer *r); // the next frame records steps 1-2
void prt_haar_record(gpu_context *ctx, VkCommandBuffer cmd, prt_haar_renderer *r, const gpu_scene *g, const gpu_environment *env,
                     const render_camera *cam, const gpu_image *cube);
