// Lighting in the SG and PC bases on the GPU (issue 11; docs/bases.md "GPU projection"): an environment map -> a
// cube of the basis's 6 x R x R texels (the GPU conversion of cube_convert.h, box filter) -> the lobe moments
// m_i = sum_t Omega_t L_t B_i(w_t) (shaders/basis_moments.comp, float, one partial per chunk of texels and lobe,
// added on the CPU in double in a fixed order) -> the coefficients from the moments on the CPU (basis_from_moments:
// SG's least-squares or NNLS solve against the quadrature Gram matrix, PC's division by the coarse solid angles).
// The C twin is basis_moments (src/basis, double) on the same cube's texels; tests/test_basis_gpu.c compares them.
// ZH lighting is SH lighting (its lobes relight the SH projection, sh_project.h); SH and Haar have their own passes.
#pragma once
#include "basis/basis.h"
#include "gpu/gpu.h"
#include "image/cubemap.h"
#include "passes/cube_convert.h"

typedef struct basis_light_pass {
    gpu_pipeline moments;
    cube_converter convert;
    VkSampler nearest;
} basis_light_pass;

bn_result basis_light_pass_create(gpu_context *ctx, basis_light_pass *out);
void basis_light_pass_destroy(gpu_context *ctx, basis_light_pass *p);

// What one projection returns besides the coefficients (each optional): the moments (coeff_count x 3, doubles the
// caller allocates), the cube the GPU made (allocated here: the twin's input), the GPU wall time of the conversion
// and the moments (ms).
typedef struct basis_light_out {
    double *moments;
    cubemap *cube;
    double wall_ms;
} basis_light_out;

// `latlong` (RGBA32F, SHADER_READ_ONLY, e.g. gpu_environment.latlong) projected onto b (basis_has_moments; else
// one error line naming `what`, BN_EINPUT): coeffs (coeff_count x 3) = the basis's coefficients times `scale`.
// A non-finite moment (a map with Inf or NaN texels) is one error line naming `what`, BN_EINPUT.
bn_result basis_light_project(gpu_context *ctx, basis_light_pass *p, const basis *b, const gpu_image *latlong, double scale,
                              const char *what, double *coeffs, basis_light_out *out);
// The same of the map turned by the environment's rotation (environment.h; NULL = identity): the cube holds
// L'(w) = L(rotation^T w) (cube_convert_record_rotated), so the coefficients are those of the rotated map.
bn_result basis_light_project_rotated(gpu_context *ctx, basis_light_pass *p, const basis *b, const gpu_image *latlong,
                                      const double rotation[3][3], double scale, const char *what, double *coeffs, basis_light_out *out);
