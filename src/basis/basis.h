// One interface for the spherical bases of PRT: the CPU double-precision layer (issue 10; issue 11 adds bases).
// A basis turns a function on the sphere, given by its values at the texel centres of a cube of 6 x R x R texels
// (image/cubemap.h: faces +X, -X, +Y, -Y, +Z, -Z, texel (x, y) of face f at ((f R + y) R + x)), into a vector of
// coefficients, and back; selects K of them; takes the dot product of lighting and transport coefficients;
// rotates them where the basis can. PRT code calls these functions, never a basis by name. Implemented:
//   BASIS_HAAR  the 2D non-standard Haar wavelets on each cube face (haar.c, haar.h; Ng, Ramamoorthi & Hanrahan
//               2003, "All-Frequency Shadows Using Non-linear Wavelet Lighting Approximation"), 6 R^2 coefficients,
//               orthonormal for the plain sum over texels; does not rotate.
//   BASIS_SH    real spherical harmonics of src/sh (sh.h conventions), order L: L^2 coefficients, orthonormal for
//               the integral over the sphere, evaluated here by the cube-texel quadrature; rotates exactly.
//   BASIS_ZH    zonal harmonics (zh.c; Sloan, Luna & Snyder 2005): N lobes, each an axis and L per-band weights,
//               fitted to the function's order-L SH projection; rotates exactly (the axes turn). Not orthonormal:
//               the dot product goes through the lobes' SH expansion (their Gram matrix in closed form).
//   BASIS_SG    spherical Gaussians (sg.c): K lobes at Fibonacci-sphere centres, one sharpness from K, amplitudes
//               by least squares or non-negative least squares; the dot product through the closed-form Gram
//               matrix; rotation = rotate the centres and refit (not exact).
//   BASIS_PC    piecewise constant (pc.c): the texels of a coarse cube of 6 n^2 texels (n = 1: the ambient cube),
//               coefficients the solid-angle-weighted means; the dot product through the diagonal Gram matrix of
//               the coarse texels' solid angles; does not rotate (a rotated texel is no texel of the cube).
// docs/bases.md has the three new bases' derivations and the study.
// docs/wavelets.md has the derivations and the numbers.
//
// Fields and coefficient vectors are double arrays with `channels` interleaved values per texel or coefficient
// (1 for a transport row, 3 for RGB lighting): field[t * channels + ch], coeffs[i * channels + ch].
//
// Roles. The dot product of the two projections approximates the integral over the sphere,
//     basis_dot(project(L, BASIS_LIGHT), project(T, BASIS_TRANSPORT))  ~  int L(w) T(w) dw
//                                                            = sum_texels L_t T_t Omega_t   (cube quadrature),
// and the roles say where the texel solid angle Omega_t goes: SH puts it on both sides (its coefficients are
// integrals, c_k = sum_t Omega_t f_t Y_k(w_t)); Haar puts it on the transport side only (its basis is orthonormal
// for the plain texel sum, so the lighting's coefficients are the transform of the radiance itself and the
// Omega-weighted transport carries the measure; for Haar the identity is exact, see haar.h). ZH, SG and PC ignore the
// role: both sides hold the coefficients of the function itself, and basis_dot applies the Gram matrix.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "core/log.h"
#include "image/cubemap.h"
#include "image/image.h"

#define BASIS_MAX_CHANNELS 3
#define BASIS_ZH_MAX_LOBES 64u
#define BASIS_SG_MAX_LOBES 512u

typedef enum basis_kind { BASIS_SH, BASIS_HAAR, BASIS_ZH, BASIS_SG, BASIS_PC } basis_kind;
// How BASIS_SG fits its amplitudes: plain least squares (rings, may go negative) or non-negative least squares.
typedef enum basis_fit { BASIS_FIT_NNLS, BASIS_FIT_LS } basis_fit;
typedef enum basis_role { BASIS_LIGHT, BASIS_TRANSPORT } basis_role;

// Rules for keeping K coefficients of a lighting vector (Ng 2003, section 5). With |c_i| the Euclidean norm of
// coefficient i over the channels, the score is
//   BASIS_SELECT_LINEAR     none: the first K in the basis's coarse-to-fine order (SH: index order; Haar: level by
//                           level, all faces' scaling coefficients first): the linear approximation baseline
//   BASIS_SELECT_MAGNITUDE  |c_i|                  (the best K-term approximation in L2 for an orthonormal basis)
//   BASIS_SELECT_AREA       |c_i| * support_sr(i)  (the solid angle of the basis function's support: favours
//                           coarse terms, whose reach over the transport is wider)
//   BASIS_SELECT_TRANSPORT  |c_i| * w_i            (w: a transport summary, e.g. the mean |T_i| over vertices)
// The basis's always-kept terms (Haar: the six face scaling coefficients) are kept first and count in K; ties in
// score go to the earlier term in coarse-to-fine order, so the selection is deterministic.
typedef enum basis_select_rule {
    BASIS_SELECT_LINEAR,
    BASIS_SELECT_MAGNITUDE,
    BASIS_SELECT_AREA,
    BASIS_SELECT_TRANSPORT,
} basis_select_rule;

typedef struct basis_desc {
    basis_kind kind;
    uint32_t cube_size; // R: texels per face side of the fields (Haar: a power of two, 8..128; SH: 1..512)
    int sh_order;       // SH and ZH: 1..SH_MAX_ORDER
    uint32_t terms;     // ZH: lobes N (1..BASIS_ZH_MAX_LOBES); SG: lobes K (1..BASIS_SG_MAX_LOBES); PC: n, R % n == 0
    basis_fit fit;      // SG only
    const char *what;   // names the setting in error messages ("--cube-size", a cache file, ...)
} basis_desc;

typedef struct basis basis;
typedef struct basis_ops {
    const char *name;
    // Fill b->coeff_count, b->support_sr, b->linear_order, b->always_kept after validating b->desc.
    bn_result (*init)(basis *b);
    void (*project)(const basis *b, basis_role role, const double *field, int channels, double *coeffs);
    void (*reconstruct)(const basis *b, basis_role role, const double *coeffs, int channels, double *field);
    // NULL: the basis cannot rotate (basis_rotate says so).
    void (*rotate)(const basis *b, const double R[3][3], const double *in, int channels, double *out);
    bool orthonormal; // dot = plain sum of products (else `dot`, the Gram product)
    // May be NULL. Called by basis_init after texel_sr is filled (SG: its Gram matrices).
    bn_result (*prepare)(basis *b);
    // The function at one unit direction (NULL: basis_eval reconstructs the field and takes the texel there).
    void (*eval)(const basis *b, const double *coeffs, int channels, const double dir[3], double *out);
    // The Gram product of non-orthonormal bases (basis_dot).
    void (*dot)(const basis *b, const double *light, int channels, const double *transport, int transport_channels,
                double *out);
    void (*finish)(basis *b); // frees impl; may be NULL
    // May be NULL (SH, Haar, ZH). The lobe moments m_i = sum_t Omega_t f_t B_i(w_t) of a field (channels
    // interleaved, coeff_count x channels), the coefficients from them (the projection = from_moments(moments)),
    // and the lobes as the GPU pass reads them (basis_lobe_table).
    void (*moments)(const basis *b, const double *field, int channels, double *moments);
    void (*from_moments)(const basis *b, const double *moments, int channels, double *coeffs);
    void (*lobe_table)(const basis *b, float *lobes);
    bool selectable;          // basis_select applies (ZH and SG: the term count is the lobe count of the desc)
} basis_ops;

struct basis {
    const basis_ops *ops;
    basis_desc desc;
    uint32_t cube_size;    // R
    uint32_t texel_count;  // 6 R^2
    uint32_t coeff_count;  // Haar: 6 R^2; SH: L^2
    double *texel_sr;      // exact solid angle of texel (x, y), R^2 values (the same on every face), sums to 4pi/6
    double *support_sr;    // per coefficient: solid angle of its basis function's support
    uint32_t *linear_order;// coefficient indices, coarse to fine
    uint32_t always_kept;  // the first always_kept entries of linear_order are always selected
    double gram_condition; // SG: condition number of the closed-form Gram matrix; 1 for the orthonormal bases
    void *impl;            // the basis's own tables (ZH, SG, PC)
};

// Validates the description (one error line naming desc->what and the problem, BN_EINPUT) and allocates.
bn_result basis_init(basis *b, const basis_desc *desc);
void basis_finish(basis *b);
const char *basis_kind_name(basis_kind kind);
// "sh" / "haar" / "zh" / "sg" / "pc"; false on anything else (no logging).
bool basis_kind_parse(const char *s, basis_kind *out);
// Bytes a coefficient vector of `channels` takes stored as floats: SH L^2 x 4 x ch; Haar 6 R^2 x 4 x ch (dense);
// ZH N x (8 + 4 L ch) (an axis as two angles, shared by the channels); SG K x 4 x ch (centres and sharpness follow
// from K); PC 6 n^2 x 4 x ch.
uint64_t basis_bytes(const basis *b, int channels);
const char *basis_select_name(basis_select_rule rule);
// "linear" / "magnitude" / "area" / "transport"; false on anything else (no logging).
bool basis_select_parse(const char *s, basis_select_rule *out);

// ---- fields -------------------------------------------------------------------------------------------------
// RGB of a cube map whose face size is the basis's R (else one error line, BN_EINPUT); field holds 3 x 6R^2.
bn_result basis_field_from_cubemap(const basis *b, const cubemap *c, const char *what, double *field);
// A lat-long map resampled to the basis's cube (cubemap_from_latlong: solid-angle-weighted supersampling), RGB.
bn_result basis_field_from_latlong(const basis *b, const image *ll, const char *what, double *field);
// Unit direction through the centre of cube texel t (t = (f R + y) R + x) and its exact solid angle.
void basis_texel_dir(const basis *b, uint32_t t, double dir[3]);
double basis_texel_sr(const basis *b, uint32_t t);

// ---- the operations -----------------------------------------------------------------------------------------
// field (channels x 6R^2) -> coeffs (channels x coeff_count). channels 1..BASIS_MAX_CHANNELS.
void basis_project(const basis *b, basis_role role, const double *field, int channels, double *coeffs);
// coeffs -> the function's values at the texel centres (Haar: exact inverse of basis_project for either role;
// SH: the expansion evaluated at each texel centre).
void basis_reconstruct(const basis *b, basis_role role, const double *coeffs, int channels, double *field);
// The function the coefficients describe at unit direction dir (out: channels values).
void basis_eval(const basis *b, const double *coeffs, int channels, const double dir[3], double *out);
// Keeps k coefficients of `coeffs` by `rule` and zeroes the others in place; kept[0 .. k) receives the kept
// indices in ascending order (may be NULL). `weights` (coeff_count values, >= 0) only for BASIS_SELECT_TRANSPORT.
// k outside [max(always_kept, 1), coeff_count], a missing weight vector or a negative or non-finite weight, or a
// basis without selection (ZH, SG): one error line naming `what`, BN_EINPUT, coeffs untouched.
bn_result basis_select(const basis *b, basis_select_rule rule, uint32_t k, const double *weights, double *coeffs,
                       int channels, uint32_t *kept, const char *what);
// The same with temporal coherence (hysteresis, after Overbeck, Ben-Artzi, Ramamoorthi & Grinspun 2006): the
// score of every coefficient i with prev[i] != 0 (coeff_count flags: the previous frame's kept set; NULL = none)
// is multiplied by 1 + hysteresis (>= 0) before the K largest are taken, so a kept term is replaced only when a
// new one beats it by that factor. The C twin of the Haar lighting pass's hysteresis (passes/haar_light.h).
bn_result basis_select_coherent(const basis *b, basis_select_rule rule, uint32_t k, const double *weights, double *coeffs,
                                int channels, const unsigned char *prev, double hysteresis, uint32_t *kept, const char *what);
// out[ch] = sum_i light[i, ch] * transport[i, transport_channels == 1 ? 0 : ch], summed in index order, for the
// orthonormal bases; for ZH, SG and PC the Gram product sum_ij light_i G_ij transport_j (see each basis).
void basis_dot(const basis *b, const double *light, int channels, const double *transport, int transport_channels,
               double *out);
// The coefficients of g(w) = f(R^-1 w) (sh.h's rotation convention). A basis without rotation (Haar: the
// rotated wavelets are not wavelets of the same cube) logs one error line naming `what` and returns BN_EINPUT:
// rotate the map instead and project it again.
bn_result basis_rotate(const basis *b, const double R[3][3], const double *in, int channels, double *out,
                       const char *what);

// ---- lobe moments (the GPU lighting pass of SG and PC, passes/basis_light.h, and its C twin) ------------------
// SG and PC project in two steps: the moments m_i = sum_t Omega_t f_t B_i(w_t) over the cube texels (B_i the lobe
// exp(lambda (mu_i . w - 1)) or the coarse texel's indicator: the heavy part, K x 6R^2 terms, what the GPU pass
// computes), then the coefficients from the K moments (SG: the least-squares or NNLS solve against the quadrature
// Gram matrix; PC: m_i / Omega_i). basis_project(f) = basis_from_moments(basis_moments(f)) exactly.
bool basis_has_moments(const basis *b);
// moments: coeff_count x channels. Only where basis_has_moments (BN_CHECK).
void basis_moments(const basis *b, const double *field, int channels, double *moments);
void basis_from_moments(const basis *b, const double *moments, int channels, double *coeffs);
// 4 floats per lobe for the GPU pass: SG (mu_i, lambda); PC (0, 0, 0, 0): the shader finds the coarse texel
// from the fine one (R and n in its parameters).
void basis_lobe_table(const basis *b, float *lobes);

// ---- sparse rows (orthonormal bases) ---------------------------------------------------------------------------
// A transport row stored sparse (basis_sparse.c): entries sorted by coefficient index; value[] the kept
// coefficients in double; when bits > 0 also code[] with value ~ code * scale / q_max, q_max = 2^(bits-1) - 1.
//
// Thresholding (basis_row_sparsify) drops the smallest coefficients (by |c|, ties: the higher index first) for as
// long as the dropped energy stays within energy_drop * E, E = sum c_i^2. So the dropped part d of row T has
// ||d||_2 <= sqrt(energy_drop) ||T||_2 and, by Cauchy-Schwarz, changes any dot product by at most
// ||L||_2 sqrt(energy_drop) ||T||_2.
//
// Quantization (basis_row_quantize): scale s = max |value| over the kept entries, rounded up to a float (so that
// |value| / s <= 1 and no code clips), codes q_i = round(value_i q_max / s) in [-q_max, q_max]. The error of each
// dequantized value is at most s / (2 q_max) (half a code step), hence
//   |dot(L, value) - dot(L, dequantized)| <= (s / (2 q_max)) sum_kept |L_i|   (per channel),
// and the row's L2 error is at most sqrt(count) s / (2 q_max). 8 bits: q_max = 127; 16 bits: q_max = 32767.
typedef struct basis_sparse_row {
    uint32_t count;
    uint32_t *index;
    double *value;
    int bits;      // 0 (not quantized), 8 or 16
    float scale;   // s (bits > 0)
    int16_t *code; // bits > 0
} basis_sparse_row;

// A dense one-channel row (coeff_count values) -> sparse. energy_drop in [0, 1); 0 keeps every non-zero entry.
bn_result basis_row_sparsify(const double *row, uint32_t coeff_count, double energy_drop, const char *what,
                             basis_sparse_row *out);
bn_result basis_row_quantize(basis_sparse_row *row, int bits, const char *what);
void basis_row_finish(basis_sparse_row *row);
static inline int basis_row_qmax(int bits) { return (1 << (bits - 1)) - 1; }
// Bytes the row takes stored as 32-bit indices plus codes (or float values when not quantized) plus the scale.
uint64_t basis_row_bytes(const basis_sparse_row *row);
// out[ch] = sum over entries of v_e * light[index_e, ch], v_e the dequantized code when bits > 0, else value_e;
// in entry order, in double. The relighting product of one vertex against a dense lighting vector (zero outside
// the selected terms).
void basis_row_dot(const basis_sparse_row *row, const double *light, int channels, double *out);
// The transport summary of BASIS_SELECT_TRANSPORT: sum[index_e] += |v_e| (v_e as in basis_row_dot) for every
// entry; over all vertices, divided by their count, it is the mean |T_i| the rule weighs lighting terms by.
void basis_row_add_abs(const basis_sparse_row *row, double *sum);
// The error bound above for this row and lighting: (s / (2 q_max)) sum_entries |light[index_e, ch]|, per channel.
void basis_row_quant_bound(const basis_sparse_row *row, const double *light, int channels, double *out);

// The implementations (one file each). PRT code reaches them through basis_init only.
extern const basis_ops basis_haar_ops;
extern const basis_ops basis_sh_ops;
extern const basis_ops basis_zh_ops;
extern const basis_ops basis_sg_ops;
extern const basis_ops basis_pc_ops;
