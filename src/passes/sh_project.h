// GPU spherical-harmonic projection of environment maps (compute shaders sh_project_*.comp; docs/sh.md "GPU
// projection"): any order 1 .. SH_MAX_ORDER, RGB, one pass over the map with the exact solid angle of every texel
// (lat-long rows: sh_latlong_solid_angle_sr; cube texels: the atan2 corner formula), one partial sum per
// workgroup, then a second dispatch that adds the partials in a fixed order. No atomics: the same input gives
// bit-identical coefficients run to run. The convention is sh.h's (real SH, no Condon-Shortley phase, index
// l(l+1)+m, world direction); the result is radiance coefficients, as sh_project_latlong_d computes them.
//
// Precision: on devices with shaderFloat64 (lavapipe has it) the projection works in double from the texels on
// (directions, basis, sums), and agrees with the CPU double reference to rounding (docs/sh.md has the measured
// figures); elsewhere, or when asked, it runs the same shaders in float (Kahan-compensated reduction).
//
// Lat-long maps are projected by row moments (sh_project_latlong.glsl): in a frame whose polar axis is the map's
// +Y, every basis function on a row is a per-row constant times cos or sin of n phi, so a texel costs 2L-1
// multiply-adds per channel instead of L^2, and the coefficients are rotated back to the world frame at the end.
// Cube maps (6 layers) are projected texel by texel with the recurrence of sh.h.
#pragma once
#include "gpu/gpu.h"
#include "image/cubemap.h"
#include "sh/sh.h"

#define SH_GPU_SCOPES(X)                                                                                  \
    X(SH_GPU_PROJECT, "sh.project")                                                                       \
    X(SH_GPU_REDUCE, "sh.reduce")
#define X_ENUM(id, name) id,
enum { SH_GPU_SCOPES(X_ENUM) SH_GPU_SCOPE_COUNT };
#undef X_ENUM
extern const char *const sh_gpu_scope_names[SH_GPU_SCOPE_COUNT];

typedef enum sh_gpu_precision {
    SH_GPU_AUTO,   // double where the device has shaderFloat64, else float
    SH_GPU_DOUBLE, // refused (BN_EINPUT, one line) on devices without shaderFloat64
    SH_GPU_FLOAT,
} sh_gpu_precision;

typedef enum sh_gpu_source {
    SH_GPU_LATLONG, // a W x H lat-long map (image/envmap.h convention), e.g. gpu_environment.latlong
    SH_GPU_CUBE,    // an N x N x 6-layer cube map, layer = cube_face (image/cubemap.h), e.g. from cube_convert
} sh_gpu_source;

// The pipelines (made on first use per order and source), constant tables, sampler and timer.
typedef struct sh_gpu_projector {
    bool use_double;
    gpu_pipeline project[2][SH_MAX_ORDER + 1]; // [source][order]
    gpu_pipeline reduce[SH_MAX_ORDER + 1];
    gpu_buffer consts;                         // recurrence constants + band rotation (shared.h SH_GPU_CONST_*)
    VkSampler nearest;
    gpu_timer timer;                           // SH_GPU_SCOPES
} sh_gpu_projector;

bn_result sh_gpu_projector_create(gpu_context *ctx, sh_gpu_precision precision, sh_gpu_projector *out);
void sh_gpu_projector_destroy(gpu_context *ctx, sh_gpu_projector *p);

// The buffers for projecting images of one source kind, size and order (geometry tables, partials, result).
typedef struct sh_gpu_projection {
    sh_gpu_source source;
    int order;
    uint32_t width, height;        // lat-long W x H; cube N x N
    uint32_t rows_per_invocation;  // lat-long
    uint32_t group_count, groups_x; // partial sums; workgroups along x (the cube dispatch is groups_x x 3: one row of workgroups per axis)
    uint32_t row_offset;           // lat-long: where the row table starts in `geometry`
    uint32_t real_size;            // bytes per value in the buffers: 8 (double path) or 4 (float path)
    gpu_buffer geometry, partials, result;
} sh_gpu_projection;

// Makes the pipelines of `order` if needed and the buffers. Sizes: lat-long 1 .. IMAGE_MAX_DIM per side (any
// aspect), cube 1 .. IMAGE_MAX_DIM / 6.
bn_result sh_gpu_projection_create(gpu_context *ctx, sh_gpu_projector *p, sh_gpu_source source, int order, uint32_t width,
                                   uint32_t height, sh_gpu_projection *out);
void sh_gpu_projection_destroy(gpu_context *ctx, sh_gpu_projection *j);
// Records the projection of `img` (RGBA32F in SHADER_READ_ONLY layout, as gpu_image_upload and
// gpu_image_to_sampled leave it; of the projection's size and source kind) and the reduction, timed with the
// projector's scopes (call gpu_timer_frame_begin on p->timer first). The result is ready for
// sh_gpu_projection_read once the command buffer has completed.
void sh_gpu_projection_record(const gpu_context *ctx, VkCommandBuffer cmd, sh_gpu_projector *p, sh_gpu_projection *j,
                              const gpu_image *img);
// Reads the coefficients back. A non-finite coefficient means the map had non-finite texels: one error line
// naming `what`, BN_EINPUT.
bn_result sh_gpu_projection_read(gpu_context *ctx, const sh_gpu_projection *j, const char *what, sh_coeffs *out);

typedef struct sh_gpu_timing {
    double wall_ms;              // submit to fence
    double project_ms, reduce_ms; // timestamps (NaN without timestamp support)
} sh_gpu_timing;
// One call: buffers, record, submit, wait, read back. `timing` may be NULL.
bn_result sh_gpu_project(gpu_context *ctx, sh_gpu_projector *p, sh_gpu_source source, const gpu_image *img, int order,
                         const char *what, sh_coeffs *out, sh_gpu_timing *timing);

// Uploads a lat-long image as a sampled RGBA32F texture (storage usage too, so cube_convert can read it),
// or a cube map as a 6-layer RGBA32F 2D-array image (sampled + storage); both are left SHADER_READ_ONLY.
bn_result sh_gpu_upload_latlong(gpu_context *ctx, const image *img, const char *name, gpu_image *out);
bn_result sh_gpu_upload_cube(gpu_context *ctx, const cubemap *cube, const char *name, gpu_image *out);

// An environment map in the form it came in: cube sources (a folder of faces, an EXR with envmap = cube, a 4:3 or
// 3:4 cross) stay cube maps, so they are projected texel by texel without being resampled; everything else is
// what envmap_open gives (generated specs at `width`, lat-long files as stored, OpenEXR lat-longs converted).
// Errors as envmap_open (one line, BN_EINPUT).
typedef struct sh_gpu_map {
    sh_gpu_source source;
    image latlong;  // SH_GPU_LATLONG
    cubemap cube;   // SH_GPU_CUBE
} sh_gpu_map;
bn_result sh_gpu_map_open(const char *spec, uint32_t width, sh_gpu_map *out);
void sh_gpu_map_free(sh_gpu_map *m);
// Uploads the map (sh_gpu_upload_latlong or sh_gpu_upload_cube).
bn_result sh_gpu_map_upload(gpu_context *ctx, const sh_gpu_map *m, const char *name, gpu_image *out);
// The CPU double reference of the map's projection: sh_project_latlong_d, or sh_project_image_d over the six
// faces with cubemap_texel_dir_d and cubemap_texel_solid_angle_sr.
bn_result sh_gpu_map_project_d(int order, const sh_gpu_map *m, const char *what, sh_coeffs *out);

// The lat-long algorithm of the shaders (row moments in the +Y-polar frame, rotated back), in plain C double:
// the CPU twin the tests hold against sh_project_latlong_d, which it must equal to rounding.
bn_result sh_gpu_latlong_model_d(int order, const image *img, const char *what, sh_coeffs *out);
// The cube algorithm of the shaders (the basis once per octet of texels related by sign flips of the direction,
// against the octet's 8 signed sums), in plain C double: the CPU twin the tests hold against the texel-by-texel
// reference (sh_gpu_map_project_d of the cube), which it must equal to rounding.
bn_result sh_gpu_cube_model_d(int order, const cubemap *c, const char *what, sh_coeffs *out);
