// The interreflected Haar bake on the GPU (issue 10; docs/wavelets.md "Interreflection"): the two heavy steps of
// prt_haar_bounce_bake_with (prt/prt_haar.h) as compute passes, each the twin of the C step it replaces.
//  - Rays (shaders/prt_haar_hits.comp): one closest-hit ray per vertex and cube texel through the GPU BVH traversal
//    (shaders/rt_bvh.glsl, the twin of the C traversal), in batches of at most PRT_HAAR_BATCH_BYTES of hit records,
//    read back and folded into the gather matrix G on the CPU by the C twin's own code (in double).
//  - Bounces (shaders/prt_haar_gather.comp): g_{b+1} = g_0 + G g_b over texel chunks (bounces do not mix texels):
//    per chunk g_0 and the first field go up, B passes ping-pong two fields on the device (each pass in
//    PRT_HAAR_GATHER_SLICES submits over slices of the vertices: the progress's steps), the last comes back.
//  - The rows' Haar transform (passes/prt_haar_transform.h), as for the shadowed GPU bake: the result's fields times
//    Omega_t (rounded to float on the CPU) go up in batches of PRT_HAAR_BATCH_BYTES, their coefficients come back;
//    threshold and quantization stay on the CPU in double.
#pragma once
#include "gpu/gpu.h"
#include "prt/prt_haar.h"

#define PRT_HAAR_GATHER_BYTES (96ull << 20) // one field of a texel chunk at most (within lavapipe's 128 MiB binding)
#define PRT_HAAR_GATHER_SLICES 16u          // submits per bounce and chunk: slices of the vertices, for the progress

typedef struct prt_haar_bounce_gpu_stats {
    double trace_gpu_s, gather_gpu_s; // the waited submits of the ray and the bounce dispatches (wall)
    double transform_gpu_s;           // the waited submits of the rows' transform (wall)
    uint32_t trace_batch, chunk_texels, chunks;
} prt_haar_bounce_gpu_stats;

typedef struct prt_haar_bounce_gpu_desc {
    prt_haar_bounce_report report; // the progress lines of the rays and of the bounces (per batch, per texel chunk)
    uint32_t batch_vertices;       // 0: as many as PRT_HAAR_BATCH_BYTES allows; tests force small batches
    uint32_t chunk_texels;         // 0: as many as PRT_HAAR_GATHER_BYTES allows; tests force small chunks
} prt_haar_bounce_gpu_desc;

// prt_haar_bounce_bake_with(d, s, GPU hooks): d->mesh built, d's rows out. Needs shaderFloat64 (the watertight ray
// test); desc and gpu_stats may be NULL. The rows do not depend on the batches or chunks (vertices and texels are
// independent in both steps).
bn_result prt_haar_bounce_gpu_bake(gpu_context *ctx, prt_haar_data *d, const prt_haar_settings *s, const prt_haar_bounce_gpu_desc *desc,
                                   prt_haar_bounce_stats *stats, prt_haar_bounce_gpu_stats *gpu_stats);
