// Spherical harmonics: the CPU double-precision reference (basis, projection, irradiance, rotation, windows,
// ringing figures, reconstruction) and a float path that a compute shader can mirror. No Vulkan here.
//
// Convention (DEVELOPERS.md; Ramamoorthi & Hanrahan 2001, "An Efficient Representation for Irradiance
// Environment Maps", and their prefilter.c): real SH with NO Condon-Shortley phase, evaluated on the world
// direction (x, y, z) with +Z as the polar axis (z = cos theta, phi = atan2(y, x)), stored at index
// l(l+1)+m. Band 1 is Y_1,-1 = +0.488603 y, Y_1,0 = +0.488603 z, Y_1,1 = +0.488603 x.
// Sign trap: google/spherical-harmonics, Filament and Sloan's "Stupid SH Tricks" appendix include the
// (-1)^m phase, so their odd-m functions have the opposite sign; convert with c_lm *= (-1)^m.
// "Order L" means L bands (l = 0 .. L-1) and L^2 coefficients; 1 <= L <= SH_MAX_ORDER.
// Directions passed to the basis must be unit vectors (the basis is evaluated as polynomials in x, y, z).
// See docs/sh.md for the formulas, the summation order of every sum, and measured numbers.
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/log.h"
#include "image/image.h"

#define SH_MAX_ORDER 10
#define SH_MAX_COEFFS (SH_MAX_ORDER * SH_MAX_ORDER)
#define SH_CONVENTION "real SH, no Condon-Shortley phase, index l(l+1)+m, world direction (x,y,z), Y1,-1=+0.488603y"

static inline int sh_index(int l, int m) { return l * (l + 1) + m; }
static inline int sh_count(int order) { return order * order; }

// RGB coefficients of one function on the sphere, c[sh_index(l, m)][channel].
typedef struct sh_coeffs {
    int order;
    double c[SH_MAX_COEFFS][3];
} sh_coeffs;

void sh_coeffs_zero(sh_coeffs *c, int order);
// acc += c (orders must match): e.g. the six faces of a cube map projected one by one, added in face order.
void sh_coeffs_add(sh_coeffs *acc, const sh_coeffs *c);
// Sum over the bands in [0, order) of the squared coefficients of band l: band_energy[l * 3 + channel].
// Invariant under rotation (each band matrix is orthogonal).
void sh_band_energy(const sh_coeffs *c, double band_energy[SH_MAX_ORDER * 3]);

// ---- basis -------------------------------------------------------------------------------------------------
// Y_lm = N_l^|m| * C_m (m > 0), N_l^|m| * S_|m| (m < 0), N_l^0 (m = 0), where
//   C_m + i S_m = (x + i y)^m = sin^m(theta) e^{i m phi}   (C_m = x C_{m-1} - y S_{m-1}, S_m = x S_{m-1} + y C_{m-1})
//   N_l^m = sqrt(2 - delta_m0) K_lm P_l^m(z) / sin^m(theta), K_lm = sqrt((2l+1)/(4pi) (l-m)!/(l+m)!),
// and N obeys the normalised associated-Legendre recurrence (no factorials, stable to high l):
//   N_0^0 = 1/(2 sqrt(pi)),  N_1^1 = sqrt(3/(4pi)),  N_m^m = sqrt((2m+1)/(2m)) N_{m-1}^{m-1} (m >= 2),
//   N_l^m = a_lm (z N_{l-1}^m - b_lm N_{l-2}^m)  (l > m, with N_{m-1}^m = 0),
//   a_lm = sqrt((4l^2 - 1)/(l^2 - m^2)),  b_lm = sqrt(((l-1)^2 - m^2)/(4(l-1)^2 - 1)).
// The tables below hold these constants in double and rounded to float for shaders (upload sh_table()->*_f, or
// generate them with the same formulas in double and round once: never compute them with float sqrt).
typedef struct sh_recurrence_table {
    double a[SH_MAX_ORDER][SH_MAX_ORDER], b[SH_MAX_ORDER][SH_MAX_ORDER]; // [l][m], m < l
    double nmm[SH_MAX_ORDER];                                          // N_m^m seeds
    float a_f[SH_MAX_ORDER][SH_MAX_ORDER], b_f[SH_MAX_ORDER][SH_MAX_ORDER];
    float nmm_f[SH_MAX_ORDER];
} sh_recurrence_table;
const sh_recurrence_table *sh_table(void);

// All L^2 basis values at `dir` by the recurrence above (any order): the reference every projection uses.
void sh_eval_d(int order, const double dir[3], double *y);
// Float mirror of sh_eval_d for shaders: the same operations in the same order on the float tables.
void sh_eval_f(int order, const float dir[3], float *y);
// Closed-form polynomials (formulas.md 3.1) for order <= 5 (l <= 4), constants from their exact expressions.
void sh_eval_closed_d(int order, const double dir[3], double *y);
// Textbook spherical-coordinate evaluation (theta = acos z, phi = atan2(y, x), P_l^m by the un-normalised
// recurrence with (1 - z^2)^(m/2), factorial K_lm): slow, independent check of the two above.
double sh_eval_slow_d(int l, int m, const double dir[3]);
// Associated Legendre P_l^m(x) WITHOUT the Condon-Shortley phase (P_1^1 = +sqrt(1 - x^2)); Legendre P_l(x).
double sh_legendre_d(int l, int m, double x);
double sh_legendre_poly_d(int l, double x);

// Value of the expansion at a unit direction (sum in index order, per channel).
void sh_eval_sum_d(const sh_coeffs *c, const double dir[3], double rgb[3]);

// ---- projection (double reference) ------------------------------------------------------------------------
// A texel of any parameterisation: unit direction of its centre, solid angle (sr), radiance.
typedef struct sh_texel {
    double dir[3];
    double solid_angle_sr;
    double rgb[3];
} sh_texel;
// A stream of texels: fills out[0 .. count) with texels first .. first+count-1 (count <= SH_STREAM_BATCH).
typedef void (*sh_texel_source_fn)(void *user, uint64_t first, uint32_t count, sh_texel *out);
#define SH_STREAM_BATCH 256u

// c_lm = sum_i Omega_i f_i Y_lm(w_i). Summation order: texels in stream order in batches of SH_STREAM_BATCH;
// each batch is summed into a zeroed double partial, partials are added to the total in order. Deterministic.
// Fails (one error line naming `what`) on a non-finite texel value, direction or solid angle.
bn_result sh_project_stream_d(int order, uint64_t texel_count, sh_texel_source_fn source, void *user, const char *what,
                              sh_coeffs *out);
bn_result sh_project_texels_d(int order, const sh_texel *texels, size_t count, const char *what, sh_coeffs *out);

// An image of radiance in any parameterisation (cube faces, crosses, lat-long): the direction of each texel
// centre from a callback, the solid angle from an array (width*height, row-major) or, when the array is NULL,
// from a callback.
typedef struct sh_image_mapping {
    void (*dir)(void *user, uint32_t x, uint32_t y, double dir[3]);
    double (*solid_angle_sr)(void *user, uint32_t x, uint32_t y);
    const double *solid_angles_sr;
    void *user;
} sh_image_mapping;
// Texels in row-major order (row 0 first), batches as sh_project_stream_d; RGB of the RGBA image.
bn_result sh_project_image_d(int order, const image *img, const sh_image_mapping *map, const char *what, sh_coeffs *out);

// Lat-long maps (image/envmap.h): texel (i, j) centre direction envmap_dir_d((i + 0.5)/W, (j + 0.5)/H) and the
// EXACT solid angle of the texel's patch of sphere,
//   Omega_j = (2pi/W) (cos theta_j - cos theta_{j+1}),  theta_j = pi j / H,
// which sums to 4pi up to rounding (the midpoint weight (2pi/W)(pi/H) sin theta_centre sums to
// 4pi / sinc(pi/(2H)), 6.3e-6 too much at H = 256). Omega_exact = Omega_midpoint * sinc(pi/(2H)) on every row.
double sh_latlong_solid_angle_sr(uint32_t width, uint32_t height, uint32_t row);
void sh_latlong_mapping(const image *img, sh_image_mapping *map); // map->user = (void *)img
bn_result sh_project_latlong_d(int order, const image *img, const char *what, sh_coeffs *out);

// Float projection baseline (the benchmark's "straightforward 2-thread C projection"): per texel the float
// direction (sin theta sin phi, cos theta, -sin theta cos phi) from float row/column tables, sh_eval_f's recurrence
// on 8 texels at once (GCC vector extensions, no intrinsics) fused with the accumulation into per-lane float sums
// over one row; each row's lane sums are added in double and scaled by the row's solid angle, rows in order,
// then the threads' totals in thread order. Rows are split into thread_count contiguous blocks (1..64); the
// result is deterministic for a given thread_count. Fails on non-finite texels (one error line naming `what`).
bn_result sh_project_latlong_f(int order, const image *img, int thread_count, const char *what, sh_coeffs *out);

// Exact quadrature for band-limited functions: Gauss-Legendre in z = cos theta (n nodes, exact for
// polynomials of degree <= 2n-1) times n_phi equally spaced phi (exact for trigonometric degree < n_phi).
// The product of two SH of order L is integrated exactly with n >= L, n_phi >= 2L - 1.
void sh_gauss_legendre_d(int n, double *nodes, double *weights); // on [-1, 1]
typedef struct sh_quadrature {
    uint32_t count;
    double (*dir)[3];
    double *weight_sr; // sums to 4pi
} sh_quadrature;
bn_result sh_quadrature_create(int n_theta, int n_phi, sh_quadrature *q);
void sh_quadrature_destroy(sh_quadrature *q);

// ---- irradiance (Ramamoorthi & Hanrahan 2001, eq. 8-9; formulas.md 3.3) -----------------------------------
// A_l = 2pi int_0^1 z P_l(z) dz: A_0 = pi, A_1 = 2pi/3, A_l = 0 for odd l > 1,
// A_l = 2pi (-1)^(l/2-1) / ((l+2)(l-1)) * l! / (2^l ((l/2)!)^2) for even l >= 2 (A_2 = pi/4, A_4 = -pi/24).
double sh_cosine_lobe_A(int l);
// E_lm = A_l L_lm: irradiance coefficients (E(n) = sum E_lm Y_lm(n)); in == out allowed.
void sh_irradiance(const sh_coeffs *radiance, sh_coeffs *irradiance);

// ---- rotation (Ivanic & Ruedenberg 1996, J. Phys. Chem. 100:6342, with the 1998 erratum and the further fix of
// V for m < 0 that google/spherical-harmonics documents) ----------------------------------------------------
// For a rotation matrix R acting on directions (row-major, column vectors: w' = R w), the band matrices D_l with
// Y_l(R w) = D_l Y_l(w). sh_rotation_apply gives the coefficients of the ROTATED function g(w) = f(R^-1 w):
// a light seen in direction d before is seen in direction R d after.
typedef struct sh_rotation {
    int order;
    double m[1330]; // band l at offset l(4l^2-1)/3, (2l+1)^2 values row-major, row/column index m + l
} sh_rotation;
void sh_rotation_init(sh_rotation *r, int order, const double R[3][3]);
const double *sh_rotation_band(const sh_rotation *r, int l);
void sh_rotation_apply(const sh_rotation *r, const sh_coeffs *in, sh_coeffs *out); // in == out allowed
// Euler angles in degrees, applied to the environment: R = Ry(yaw) * Rx(pitch) * Rz(roll), i.e. roll about
// world +Z first, then pitch about world +X, then yaw about world +Y (equivalently: yaw, then pitch about the
// yawed X axis, then roll about the twice-rotated Z axis). Each rotation is right-handed (counter-clockwise seen
// from the positive axis): yaw +90 moves what was at +X to -Z, i.e. the lat-long image shifts left by W/4.
void sh_rotation_matrix_euler_deg(double yaw_deg, double pitch_deg, double roll_deg, double R[3][3]);

// ---- windows against ringing ------------------------------------------------------------------------------
typedef enum sh_window_kind {
    SH_WINDOW_NONE,
    SH_WINDOW_HANN,    // sigma_l = (1 + cos(pi l / w)) / 2 for l < w, 0 beyond; param w (bands) > 0
    SH_WINDOW_LANCZOS, // sigma_l = sinc(l / w) = sin(pi l / w) / (pi l / w) for l < w, 0 beyond; param w > 0
    SH_WINDOW_SLOAN,   // sigma_l = 1 / (1 + lambda l^2 (l+1)^2) (pbrt-v2 SHReduceRinging); param lambda >= 0
} sh_window_kind;
#define SH_SLOAN_DEFAULT_LAMBDA 0.005
typedef struct sh_window {
    sh_window_kind kind;
    double param; // w for hann/lanczos (0 = the order L), lambda for sloan
} sh_window;
const char *sh_window_name(sh_window_kind kind);
// "none", "hann[:w]", "lanczos[:w]", "sloan[:lambda]"; false on anything else (no logging).
bool sh_window_parse(const char *s, sh_window *out);
void sh_window_weights(const sh_window *w, int order, double sigma[SH_MAX_ORDER]);
void sh_window_apply(const sh_window *w, sh_coeffs *c); // in place

// Global minimum of each channel of the expansion over the sphere. Method: evaluate on a Fibonacci sphere of
// SH_MIN_SAMPLES points (mean spacing 0.055 rad, against the ~0.33 rad half-wavelength of band 9); take the
// SH_MIN_STARTS lowest samples that are at least pi/(2L) apart; refine each by damped Newton steps in the tangent
// plane (central-difference gradient and Hessian, gradient fallback, backtracking); keep the lowest. Limits
// (docs/sh.md): nothing proves the global minimum is found; for L <= 10 a basin spans about 6 sample spacings,
// so the remaining risk is a deeper minimum whose samples all rank behind those of 8 other basins.
#define SH_MIN_SAMPLES 4096
#define SH_MIN_STARTS 8
void sh_find_min(const sh_coeffs *c, double min_value[3], double min_dir[3][3]);

// The weakest window of a family for which the reconstruction is non-negative everywhere (each channel):
// sloan: the smallest lambda >= 0; hann/lanczos: the largest cutoff w >= 1 (weaker = larger w; w = 1 keeps only
// L00). Bisection on the parameter (36 steps) using sh_find_min; `irradiance` tests E = sum A_l sigma_l L_lm Y_lm
// instead of the radiance. Returns false (and the strongest window tried) when even that stays negative, e.g. when
// L00 itself is negative. A window that needs no change (the unwindowed expansion is non-negative) is returned
// as the family's "no-op" value: lambda = 0, or w = +inf.
typedef struct sh_auto_window_info {
    double min_value;    // the minimum over channels of the windowed reconstruction at the chosen parameter
    int iterations;      // sh_find_min calls
} sh_auto_window_info;
bool sh_window_auto(const sh_coeffs *radiance, sh_window_kind family, bool irradiance, sh_window *chosen,
                    sh_auto_window_info *info);

// ---- ringing figures and reconstruction ---------------------------------------------------------------------
// Ringing figures of an expansion f^ against the map f it came from, per channel, over the map's texels with their
// solid angles Omega_i:
//   min_value, min_dir     global minimum of f^ over the sphere (sh_find_min)
//   negative_fraction      sum Omega max(-f^, 0) / sum Omega |f^|   (share of the reconstruction's L1 mass that is
//                          negative; 0 when f^ >= 0 at every texel)
//   l2_error               sqrt(sum Omega (f^ - f)^2) / sqrt(sum Omega f^2)  (relative L2 error against the map)
typedef struct sh_ringing {
    double min_value[3];
    double min_dir[3][3];
    double negative_fraction[3];
    double l2_error[3];
} sh_ringing;
bn_result sh_ringing_stream(const sh_coeffs *c, uint64_t texel_count, sh_texel_source_fn source, void *user,
                            const char *what, sh_ringing *out);
bn_result sh_ringing_latlong(const sh_coeffs *c, const image *map, const char *what, sh_ringing *out);

// Fills an already allocated lat-long image (any size) with the expansion at each texel centre: radiance, or
// irradiance E(n) = sum A_l L_lm Y_lm(n) when `irradiance`. Alpha = 1.
void sh_reconstruct_latlong(const sh_coeffs *c, bool irradiance, image *out);
