// Clustered principal component analysis of PRT transport (Sloan, Hall, Hart & Snyder 2003, "Clustered Principal
// Components for Precomputed Radiance Transfer", SIGGRAPH), CPU, double accumulation. docs/prt.md "CPCA".
//
// Each vertex's transport is one vector x_p of dimension D (the diffuse vector T, L^2 x channels floats; for glossy
// the diffuse vector followed by the L^2 rows of the matrix M: (1 + L^2) x L^2 x channels). The vertices are split
// into C clusters; cluster c keeps its mean m_c and n' orthonormal vectors b_c1 .. b_cn' (the principal directions
// of its members), a vertex its cluster c(p) and n' weights w_pj = b_cj . (x_p - m_c):
//     x_p ~ m_c + sum_j w_pj b_cj
// n' = 0 is pure vector quantization (every vertex its cluster's mean); n' = D reconstructs x_p exactly (an
// orthonormal basis of R^D), whatever the clusters.
//
// Building it:
//   1. LBG (Linde, Buzo & Gray 1980): one cluster (the mean of all), then repeatedly split the clusters of largest
//      distortion, c -> c +- eps sigma_c (sigma_c the per-dimension standard deviation of its members, eps = 0.01),
//      each time followed by Lloyd iterations (nearest centroid, ties to the lower index; new centroids) until no
//      assignment changes; an empty cluster takes the point farthest from its centroid. Deterministic: no random
//      seeding.
//   2. Per cluster PCA: the covariance in double, its n' leading eigenvectors by orthogonal (subspace) iteration
//      with modified Gram-Schmidt (applied twice); a direction the data does not span is filled with a unit vector
//      orthogonalized against the others, so the basis is always orthonormal.
//   3. Iterative CPCA (the paper's section 3): each vertex moves to the cluster that reconstructs it with the least
//      squared error, |x - m_c|^2 - sum_j (b_cj . (x - m_c))^2, and the PCA is redone; `refine` rounds, stopping
//      when no vertex moves. Neither step can raise the total squared error.
//
// Rendering from it (shaders/prt_cpca_*.comp, twin prt_cpca_project / prt_cpca_shade): with the lighting l (L^2
// rgb coefficients) each of the R = 1 (diffuse) or 1 + L^2 (glossy) rows of a vector y is reduced to an rgb value
// y_r . l; per frame every cluster's mean and basis vectors are so projected (C (1 + n') R rgb values), then
// per vertex out_r = P_c0r + sum_j w_pj P_cjr. Diffuse: out_0 = D = sum_k l_k T_k; glossy: out_0 = D and out_{1+j}
// = c_j = sum_i M_ji l_i, the transferred coefficients (prt.h).
#pragma once
#include <stddef.h>
#include <stdint.h>

#include "core/log.h"
#include "prt/prt.h"

#define PRT_CPCA_DEFAULT_CLUSTERS 64u
#define PRT_CPCA_DEFAULT_VECTORS 4u
#define PRT_CPCA_DEFAULT_REFINE 4u
#define PRT_CPCA_MAX_VECTORS 64u // n' at most (the shading pass's per-vertex loop)

// How a transport vector is laid out: rows x terms x channels floats, dimension D = rows * terms * channels.
typedef struct prt_cpca_layout {
    uint32_t rows;     // 1: diffuse; 1 + L^2: glossy (the diffuse vector, then M's rows j)
    uint32_t terms;    // L^2: the lighting coefficients each row is dotted with
    uint32_t channels; // 1 or 3
} prt_cpca_layout;
static inline uint32_t prt_cpca_dim(const prt_cpca_layout *l) { return l->rows * l->terms * l->channels; }

typedef struct prt_cpca {
    uint32_t count, dim, clusters, vectors;
    float *mean;        // [clusters][dim]
    float *basis;       // [clusters][vectors][dim], orthonormal within a cluster
    uint32_t *cluster;  // [count]
    float *weights;     // [count][vectors]
    double sq_error;    // sum over vertices of |x - reconstruction|^2 (double, of the float form)
    double sq_norm;     // sum over vertices of |x|^2
    uint32_t lloyd_rounds, refine_rounds; // made (informative)
} prt_cpca;

typedef struct prt_cpca_desc {
    uint32_t clusters;  // C: 1 .. count
    uint32_t vectors;   // n': 0 .. min(dim, PRT_CPCA_MAX_VECTORS)
    uint32_t refine;    // rounds of iterative CPCA (0: LBG clusters, then PCA once)
    const char *what;   // names the data in error lines
} prt_cpca_desc;

// Compresses `count` vectors of dimension `dim` (x: [count][dim]). One error line and BN_EINPUT for a bad C or n',
// BN_EFAIL when memory runs out.
bn_result prt_cpca_build(const float *x, uint32_t count, uint32_t dim, const prt_cpca_desc *desc, prt_cpca *out);
void prt_cpca_free(prt_cpca *c);
// The reconstruction of vertex p (dim floats, accumulated in double).
void prt_cpca_reconstruct(const prt_cpca *c, uint32_t p, float *out);
// sqrt(sq_error / sq_norm): the relative L2 error of the whole transport (0 when it is all zero).
double prt_cpca_rel_error(const prt_cpca *c);
// Bytes of the compressed form as the GPU holds it: per vertex a 4-byte cluster index and n' float weights, per
// cluster (1 + n') D floats. Per vertex with the clusters' share: total / count.
double prt_cpca_bytes(const prt_cpca *c);

// The paper's storage (Sloan, Hall, Hart & Snyder 2003, section 5: a 16-bit cluster index and 16-bit weights, 2 + 2 n'
// bytes per vertex). Weight j of cluster c is stored as q = round(w / s_cj) in int16, with s_cj = m_cj / 32767 (float)
// and m_cj the largest |w_pj| among c's members (s_cj = 1 where they are all 0), and read back as float(q) * s_cj in
// float (the shader's product, one IEEE rounding): |w - w^| <= s_cj / 2 + the rounding of w^. The index needs C <= 65536.
#define PRT_CPCA_Q16_MAX_CLUSTERS 65536u
typedef struct prt_cpca_q16 {
    uint32_t count, clusters, vectors;
    uint16_t *packed; // [count][1 + n'] (one more uint16 when the total is odd): the cluster index, then the int16 weights
    float *scale;     // [clusters][n']: s_cj
} prt_cpca_q16;
// Quantizes c into q (free with prt_cpca_q16_free) and puts the dequantized weights in place of c's, so that
// prt_cpca_shade / prt_cpca_reconstruct are the C twin of the 16-bit form; c's sq_error and sq_norm are measured
// again against x (count x dim: the vectors c was built from). BN_EINPUT with one line when C > 65536, BN_EFAIL when
// memory runs out (c unchanged in both cases).
bn_result prt_cpca_quantize(prt_cpca *c, const float *x, prt_cpca_q16 *q);
void prt_cpca_q16_free(prt_cpca_q16 *q);
// Bytes of the 16-bit form as the GPU holds it, per vertex: 2 + 2 n', plus the clusters' C ((1 + n') D + n') floats
// (means, basis vectors, scales) shared out over the vertices.
double prt_cpca_q16_bytes(const prt_cpca *c);
// Whether spec ends in ":q16" (the 16-bit form: "cpca:q16", "cpca:C,N:q16"); spec without it into base (cap bytes).
bool prt_cpca_spec_q16(const char *spec, char *base, size_t cap);

// Parses "cpca", "cpca:C,N" (C clusters, N vectors; 0 = the default for either, "cpca:C" keeps the default N).
// False on anything else (no logging). *clusters_given / *vectors_given say which were named.
bool prt_cpca_parse(const char *s, uint32_t *clusters, uint32_t *vectors, bool *clusters_given, bool *vectors_given);

// The transport of d at `order` (<= d's order) as CPCA vectors ([vertex][dim], caller frees; NULL and one line when
// memory runs out) and their layout (diffuse, or glossy: the diffuse vector then the matrix rows).
float *prt_cpca_vectors(const prt_data *d, int order, prt_cpca_layout *lay);
// The per-frame projection (C twin of shaders/prt_cpca_project.comp, double): proj[((c (1 + n') + j) R + r) 3 + ch]
// = row r of vector j (0 = the mean, 1 + i = basis vector i) of cluster c dotted with the lighting l[k][ch]
// (k < lay->terms). proj holds clusters (1 + n') R 3 doubles.
void prt_cpca_project(const prt_cpca *c, const prt_cpca_layout *lay, const double (*light)[3], double *proj);
// Vertex p's rows from the projection (C twin of shaders/prt_cpca_shade.comp): out[r 3 + ch], R rows.
void prt_cpca_shade(const prt_cpca *c, const prt_cpca_layout *lay, const double *proj, uint32_t p, double *out);
