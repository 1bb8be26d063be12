// The Haar transform of the transport rows on the GPU (issue 10; docs/wavelets.md "The transport's transform on the
// GPU"): every face of every vertex of a batch of Omega-weighted transport fields (6 R^2 floats per vertex, the Haar
// bake's output, shaders/prt_haar_bake.comp) goes through the 2D non-standard Haar decomposition of basis/haar.h (one
// row step and one column step per level, the 1/sqrt2 normalisation of the lighting's transform, so the dot product
// of a transformed row with the lighting's coefficients is the texel-space integral), in float, in place of the
// bake's former CPU transform (shaders/prt_haar_transform.comp). C twin: haar_face_forward (src/basis/haar.c), in
// double; tests/test_prt_haar_transform.c holds them to a derived float rounding bound.
#pragma once
#include "gpu/gpu.h"

typedef struct prt_haar_transform_pass {
    gpu_pipeline pipe;
    gpu_buffer coeffs, avg[2]; // the batch's coefficients (6 R^2 floats per vertex) and the averages between dispatches
    uint32_t cube_size, max_vertices, tile;
} prt_haar_transform_pass;

// A pass for batches of up to max_vertices vertices at cube size R (haar_size_valid; max_vertices <= 65535, the
// workgroup count in y every device has). tile: T of the first dispatch, a power of two in 2 .. PRT_HAAR_TRANSFORM_MAX_TILE
// (shared.h); 0 = PRT_HAAR_TRANSFORM_MAX_TILE. BN_EINPUT with one line for a bad R, tile or count.
bn_result prt_haar_transform_pass_create(gpu_context *ctx, uint32_t cube_size, uint32_t max_vertices, uint32_t tile,
                                         prt_haar_transform_pass *out);
void prt_haar_transform_pass_destroy(gpu_context *ctx, prt_haar_transform_pass *p);
// Records the transform of vertices [0, count) of field (count x 6 R^2 floats, written by compute shaders before this)
// into p->coeffs, each dispatch ordered after the previous; ends with p->coeffs visible to copies and the host.
void prt_haar_transform_record(const gpu_context *ctx, VkCommandBuffer cmd, prt_haar_transform_pass *p, const gpu_buffer *field,
                               uint32_t count);
// Host arrays through the pass (tests, bench): uploads count x 6 R^2 floats of field, transforms them and reads the
// coefficients back into coeffs; *submit_ms (may be NULL): wall time of the transform's submit.
bn_result prt_haar_transform_run(gpu_context *ctx, prt_haar_transform_pass *p, const float *field, uint32_t count, float *coeffs,
                                 double *submit_ms);
