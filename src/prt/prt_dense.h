// PRT transport in the non-orthonormal bases of issue 11 (docs/bases.md "PRT in ZH, SG and PC"), as a post-process of
// the two existing bakes, so that no basis has a bake of its own:
//
//   PC and SG (dense rows). The Haar bake's dense per-texel transport of vertex v, before the Haar transform,
//   w_t = V(w_t) max(0, n.w_t) Omega_t on the 6 R^2 texels of its cube (prt_haar_cpu_field times Omega_t, or the
//   GPU bake's readback), is turned into the row
//       r_k = (1/pi) sum_t w_t phi_k(w_t)        (the quadrature of (1/pi) int T(w) phi_k(w) dw),
//   phi_k the basis function k (PC: the indicator of coarse texel k, so r_k is a block sum; SG: the lobe G_k). The
//   lighting's coefficients l (basis_project of the radiance on the same cube) then relight by a plain dot product,
//       sum_k l_k r_k = (1/pi) sum_t (sum_k l_k phi_k(w_t)) w_t,
//   exactly the quadrature of (1/pi) int L~(w) T(w) dw, L~ the basis's reconstruction of the light: the rows are the
//   transport's dual coefficients, and the Gram matrix is already in them. PC at n = R reconstructs the lighting
//   exactly, so it gives the unapproximated relit value (1/pi) sum_t L_t w_t. The 1/pi is the diffuse BRDF's, as in
//   the SH transport (prt.h), so the renderer multiplies by the albedo only.
//
//   ZH. The SH bake's transport vector of order L per vertex is fitted with N lobes (zh_fit_sh) and expanded back
//   to SH once at load (zh_to_sh): the renderer relights the expansion by the SH path at order L. ZH then stores
//   N (8 + 4 L) bytes per vertex (basis_bytes), and its frame cost is the SH frame cost at order L, not a ZH
//   evaluation: the expansion is a decoding step of the stored data, done once.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "basis/approx.h"
#include "prt/prt.h"

// The renderer's lighting block holds 100 coefficients (shared.h prt_render_params.light).
#define PRT_DENSE_MAX_TERMS 100u // = PRT_RENDER_MAX_TERMS (passes/prt_render.h)

typedef struct prt_dense_data {
    basis_approx_spec spec;  // kind BASIS_PC or BASIS_SG and K
    uint32_t cube_size;      // R of the Haar bake's cube
    prt_mesh mesh;
    uint32_t coeff_count;    // K
    float *rows;             // vertex_count x K: r_k above
    double bake_s;           // the Haar bake's dense transport (GPU or CPU)
    double convert_s;        // the post-process: rows from the dense transport (CPU, double)
} prt_dense_data;

// The basis of spec on a cube of R; BASIS_PC or BASIS_SG, K <= PRT_DENSE_MAX_TERMS (else one error line naming
// `what`, BN_EINPUT).
bn_result prt_dense_basis(const basis_approx_spec *spec, uint32_t cube_size, const char *what, basis *out);
// phi: texel_count x K values phi_k(w_t) (phi[t K + k]) by reconstructing each unit coefficient vector.
bn_result prt_dense_phi(const basis *b, double **phi);
// The row r (K doubles) of one vertex's Omega-weighted dense transport w (texel_count doubles).
void prt_dense_row(const basis *b, const double *phi, const double *w, double *row);
// The lighting's coefficients (K x 3) of an RGB radiance field on the basis's cube, times `scale`.
void prt_dense_light(const basis *b, const double *field, double scale, double *light);
// The relit value per channel of one row: sum_k light[k] row[k], in double (the C twin of the shading pass).
void prt_dense_relight(uint32_t k, const double *light, const float *row, double out[3]);
void prt_dense_data_free(prt_dense_data *d);
// A deep copy of m (every array), BN_EFAIL when memory runs out.
bn_result prt_mesh_copy(const prt_mesh *m, prt_mesh *out);
// Bytes of one vertex's row stored as floats (K x 4).
static inline uint64_t prt_dense_bytes_per_vertex(const prt_dense_data *d) { return 4ull * d->coeff_count; }
// Rows from the Omega-weighted dense transport: begin allocates d->rows for d->mesh; add converts vertex v.
typedef struct prt_dense_builder {
    basis b;
    double *phi, *row;
    prt_dense_data *d;
} prt_dense_builder;
bn_result prt_dense_builder_begin(prt_dense_builder *bl, prt_dense_data *d, const char *what);
void prt_dense_builder_add(prt_dense_builder *bl, uint32_t v, const double *w);
void prt_dense_builder_finish(prt_dense_builder *bl);
// The CPU twin of the dense bake: prt_haar_cpu_field (shadowed or unshadowed) times Omega_t per vertex, then rows.
// d->mesh built and d->spec, d->cube_size set.
bn_result prt_dense_cpu_bake(prt_dense_data *d, prt_transport transport);

// ZH: fits every vertex's SH transport vector of d (order L, channels) with `lobes` lobes and replaces it by the
// lobes' SH expansion. rel_error (may be NULL): sqrt(sum residual / sum |T|^2) over all vertices; seconds: the fit.
// The same in two steps (what the cache stores between them, prt/prt_basis_cache.h): the lobes of every vertex,
// vertex-major, prt_zh_values_per_vertex doubles each (caller frees), then their expansion into d's transport.
bn_result prt_zh_fit_transport(prt_data *d, uint32_t lobes, double *rel_error, double *seconds);
bn_result prt_zh_fit_lobes(const prt_data *d, uint32_t lobes, double **coeffs, double *rel_error, double *seconds);
bn_result prt_zh_apply_lobes(prt_data *d, uint32_t lobes, const double *coeffs);
static inline size_t prt_zh_values_per_vertex(int order, uint32_t lobes, uint32_t channels)
{
    return (size_t)lobes * (3u + (size_t)order) * channels;
}
// Bytes of N lobes of order L per vertex and channel count (basis_bytes' ZH rule).
static inline uint64_t prt_zh_bytes_per_vertex(int order, uint32_t lobes, uint32_t channels)
{
    return (uint64_t)lobes * (8u + 4u * (uint64_t)order * channels);
}
