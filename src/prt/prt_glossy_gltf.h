// PRT glossy transport for the glTF 2.0 metallic-roughness BRDF (issue 13): the transport matrix of an arbitrary
// (here: GGX, height-correlated Smith, Schlick Fresnel, the metal/dielectric mix of shaders/brdf_gltf.h) BRDF per
// vertex, spatially varying from the material and its textures sampled at the vertices. Plain C, double sums.
// docs/prt.md "Glossy transport for the glTF BRDF" has the measured numbers.
//
// Derivation. The outgoing radiance of a point with normal n, lit by the distant environment L_env(w) = sum_i l_i
// Y_i(w) (world-frame SH, sh.h) through the shadowed incident field (V the visibility: Sloan, Kautz & Snyder 2002,
// "Precomputed Radiance Transfer for Real-Time Rendering in Dynamic, Low-Frequency Lighting Environments", section 5,
// "transferred radiance"), is
//     L_o(o) = int_H V(w) L_env(w) f(w, o) max(0, n.w) dw = sum_i l_i F_i(o),   F_i(o) = int_H V Y_i f cos dw.
// Projecting the view dependence onto the SH of the outgoing direction (Kautz, Sloan & Snyder 2002, "Fast, Arbitrary
// BRDF Shading for Low-Frequency Lighting Using Spherical Harmonics", EGWR: the BRDF as an SH matrix in the local
// frame, applied to the incident field's coefficients; here the incident field is not truncated, the integral over
// w is taken by Monte Carlo as for the other transports) gives
//     L_o(o) ~ sum_j c_j Y_j(o),   c_j = sum_i M_ji l_i,   M_ji = int_H V(w) Y_i(w) max(0, n.w) G_j(w) dw,
//     G_j(w) = int_H f(w, o) Y_j(o) do
// (G(w): the SH coefficients of the BRDF slice for incident w, the reflected field's lobe). This is the form of the
// Phong glossy transport (prt.h), whose lobe projection Funk-Hecke gives in closed form (phi_l Y_j(r)); the glTF BRDF
// has none, so G is tabulated:
//   * Isotropy: in the local frame (z = n, x = t, y = b) f depends on theta_w, theta_o and phi_o - phi_w only. So
//     G^loc(w) is the z-rotation by phi_w of G0(mu) = G^loc at (sqrt(1 - mu^2), 0, mu), mu = n.w, and G0 has no
//     m < 0 part (f is even in phi_o then): G_{l,m} = cos(m phi_w) G0_{l,m}, G_{l,-m} = sin(m phi_w) G0_{l,m}
//     (m > 0; sh.h's real SH: m > 0 ~ cos m phi, m < 0 ~ sin |m| phi).
//   * Linearity: brdf_gltf.h's f is bilinear in (base, metallic) per channel, f = (1-m)[f(0,0) + b (f(1,0) - f(0,0))]
//     + m[f(0,1) + b (f(1,1) - f(0,1))] with f(b, m) the BRDF of base b, metallic m: four tables (bg_eval at the
//     corners: the shared BRDF code, not a copy) per roughness serve every base colour and metallic value.
//   * The table: PRT_GLTF_MU nodes mu_k = (k + 1/2) / PRT_GLTF_MU (linear interpolation between them, constant
//     beyond the end nodes), each G0 by the midpoint rule over the outgoing hemisphere (theta_o in [0, pi/2],
//     phi_o in [0, pi], doubled by the symmetry), n x n points with n = clamp(24 / alpha, 64, 256), alpha =
//     roughness^2: about 24 points per lobe width in each angle down to alpha = 0.094 (roughness 0.31); rougher
//     lobes are resolved better, smoother ones worse (the cap).
//   * Roughness: tables on the grid r_k = k / PRT_GLTF_ROUGH_STEPS, linearly interpolated between the two around a
//     vertex's roughness (prt_gltf_lobe_mix); only the grid tables some vertex needs are made.
// The outgoing fit. f(w, .) is zero below the horizon, and at grazing view angles Fresnel makes it largest just
// above it: the plain SH projection of that jump rings (Gibbs) into the views that matter. Measured under the
// white furnace (test_prt_gltf): 30 % off the directional albedo for the black (specular-only) dielectric at
// roughness 1, 16 % for a white metal at 0.6, at n.o >= 0.44. Only o above the horizon is ever evaluated, so the
// outgoing coefficients may be any function there that is close to f on the upper hemisphere: the bake takes the
// least-squares fit on the upper hemisphere weighted by mu_o^P (P = PRT_GLTF_FIT_POWER = 4: the views near the
// normal count most; of P = 0, 1, 2, 3, 4, 6 it gave the smallest furnace error, 4.6 % and 0.4 %), regularised below
// the horizon towards f's mirror image f_mirror(o) = f(o_x, o_y, -o_z) with the weight PRT_GLTF_BELOW (bounded values
// at silhouette vertices, whose o dips below the horizon). With s_q = (-1)^(l+m) (the parity of Y_q under z -> -z)
// and H_pq = int_H mu^P Y_p Y_q, the normal equations are
//     sum_q (1 + eps s_p s_q) H_pq g_q = (1 + eps s_p) b_p,   b_p = int_H mu^P f Y_p,
// eps = 1 gives the projection of the even extension, eps -> 0 the hemisphere least squares. Linear in f, so it is
// applied to the tables (per node and corner) and commutes with everything after it.
// The estimator: the bake's stratified cosine-weighted directions (prt_direction, the same S rays per vertex as the
// other transports), M_ji ~ (pi/S) sum_s V(w_s) Y_i(w_s) G_j(w_s), accumulated in double in the local frame for
// the outgoing index and rotated to the world frame once per vertex (sh_rotation_apply, world = (t b n) local).
// Channels: 3 (the base colour at the vertex is in the matrix); the diffuse vector of the prt_data is zero: the
// whole BRDF (its diffuse lobe included, which carries the Fresnel weight 1 - F) is in M. The render evaluates
// L_o = sum_j c_j Y_j(o) (+ emission): prt_render_settings.gltf.
//
// Anisotropy (KHR_materials_anisotropy; prt_glossy_gltf_aniso.c). An anisotropic f is not isotropic about n, so
// G^loc(w) is no longer the z-rotation of one function of mu; it still is once the material is turned with w:
// with phi_a the azimuth of w from the anisotropy direction a and F the tangent frame whose x axis is w's azimuth,
// G^loc(w) = Rot_z(phi_w) G'(mu, phi_a), G'(mu, phi_a) = the SH of f(w', .) in F, w' = (sqrt(1 - mu^2), 0, mu), the
// material's direction at angle -phi_a in F (bg_material aniso_cos = cos phi_a, aniso_sin = -sin phi_a). G' has
// m < 0 parts now, and the z-rotation by phi of a pair (c, s) = (G'_{l,m}, G'_{l,-m}) is (c cos m phi - s sin m phi,
// c sin m phi + s cos m phi) (for s = 0 the isotropic rule above). f's GGX terms depend on the squares of the
// anisotropy frame's coordinates, so G' has period pi in phi_a: PRT_GLTF_PHI nodes phi_k = k pi / PRT_GLTF_PHI,
// linear interpolation, periodic. At strength 0 G' does not depend on phi_a and is the isotropic G0 (the tables at
// strength 0 are copied from the isotropic ones). The outgoing quadrature takes phi_o over [0, 2 pi) (n x 2n points,
// no symmetry left to halve it), and the fit's weighted Gram matrix over all L^2 functions (block-diagonal in m).
// Strength: tables on the grid strength^2 = k / PRT_GLTF_ANISO_STEPS (alpha_t = mix(alpha, 1, strength^2) is linear in
// it), linear between the two around a vertex's strength (bilinear with the roughness grid); a weight of 0 needs one
// table. Direction per vertex: the anisotropy texel (factor, rotation: material_gltf.h's mg_material, the path
// tracer's code) in the frame (T, B = w n x T) of the vertex's tangent (prt_mesh.tangents, Gram-Schmidt against the
// vertex normal; any frame where the mesh has none), stored as its angle psi from the bake frame's t towards b
// (prt_gltf_frame), so that the sums are taken in the bake frame as for isotropic vertices and prt_gltf_vertex_finish
// rotates them to the world frame unchanged: the matrices are world-frame, the renderer evaluates Y_j(o) of the world
// exit direction o for every vertex, and the tangent frame enters the bake only (phi_a = phi_w - psi). Vertices of
// strength 0 (every vertex of a material without the extension) take the isotropic path unchanged, bit for bit.
//
// Material at a vertex: base = prt_mesh.albedo_exponent's rgb (base colour factor x base colour texture x vertex
// colour), metallic and roughness = the factors x the metallic-roughness texture's B and G (linear, bilinear, at
// the vertex's texcoord through the slot's KHR_texture_transform; the bake mesh keeps TEXCOORD_0 only).
#pragma once
#include "prt/prt.h"

#define PRT_GLTF_MU 64         // table nodes in mu = n.w
#define PRT_GLTF_MAX_NK 25     // L^2 at PRT_MAX_GLOSSY_ORDER
#define PRT_GLTF_ROUGH_STEPS 32 // roughness grid: tables at k / 32

// G0 for the four (base, metallic) corners of one roughness: g[corner][k][q], corner = 2 base + metallic, k the mu
// node, q = sh_index(l, m) (only m >= 0 entries non-zero).
typedef struct prt_gltf_lobe {
    float roughness;
    int order;
    double g[4][PRT_GLTF_MU][PRT_GLTF_MAX_NK];
} prt_gltf_lobe;

// fit false: G0 is the plain SH projection of the BRDF slice (zero below the horizon); true: the fit the bake uses
// ("The outgoing fit" above), minimising int_H mu_o^P (g - f)^2 + PRT_GLTF_BELOW int_below |mu_o|^P (g - f_mirror)^2.
#define PRT_GLTF_BELOW 0.1
#ifndef PRT_GLTF_FIT_POWER
#define PRT_GLTF_FIT_POWER 4.0
#endif
void prt_gltf_lobe_build(float roughness, int order, bool fit, prt_gltf_lobe *out);
// out = (1 - w) a + w b (the table between two grid roughnesses); out may be a.
void prt_gltf_lobe_mix(const prt_gltf_lobe *a, const prt_gltf_lobe *b, double w, prt_gltf_lobe *out);
// The table the bake uses for a roughness: the grid tables around it, mixed (tests).
void prt_gltf_lobe_for(float roughness, int order, bool fit, prt_gltf_lobe *out);

// Per vertex: base rgb, metallic, roughness (5 floats), from the scene's materials and textures (see the header).
bn_result prt_gltf_vertex_materials(const scene *s, const prt_mesh *m, float *out);

// The cache key of the BRDF (prt_settings.brdf_key, never 0): a hash of the table parameters (PRT_GLTF_MU, the
// roughness grid, the fit's power and weight, the outgoing quadrature sizes), of the roughness-1 table itself at this
// order (so a change to brdf_gltf.h's bg_eval or to the fit changes it), of the order (the fit at order L is not the
// truncation of a higher order's: the weighted Gram matrix couples the bands) and of the vertex materials `mat`
// (5 floats per vertex, prt_gltf_vertex_materials). The scene hash, rays, seed and mesh settings are the other
// fields of the key (prt_settings_key).
// an (PRT_GLTF_ANISO_FLOATS per vertex, or NULL) enters the key only where some vertex is anisotropic, with the
// anisotropy tables' parameters: a scene without anisotropy keeps the key it had before anisotropy was baked.
uint64_t prt_gltf_brdf_key(int order, const float *mat, const float *an, uint32_t vertex_count);
bn_result prt_gltf_brdf_key_of(const scene *s, const prt_mesh *m, int order, uint64_t *key); // materials, then the key

// One vertex's matrix, world frame, [j][i][channel] doubles (L^4 x 3), from its material mat (5 floats) and the table
// of its roughness. bvh over m (prim = triangle) for the shadow rays.
void prt_gltf_bake_vertex(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, const float mat[5], const prt_gltf_lobe *lobe,
                          uint32_t vertex, double *out);

// The grid cell of a roughness: tables k and k + 1, weight w of k + 1.
int prt_gltf_rough_cell(float roughness, double *w);
// The grid tables the vertices' roughnesses need (mat: 5 floats per vertex; lobes[0 .. PRT_GLTF_ROUGH_STEPS], NULL
// where no vertex needs one), built on `threads` threads (0 = all); *count = how many; free with prt_gltf_tables_free.
bn_result prt_gltf_tables(const float *mat, uint32_t vertex_count, int order, uint32_t threads, prt_gltf_lobe **lobes, int *count);
void prt_gltf_tables_free(prt_gltf_lobe **lobes);
// The bake's frame about a unit normal n (t, b: t from the axis x, or y when |n_x| > 0.9; b = n x t; the GPU bake's too).
void prt_gltf_frame(const double n[3], double t[3], double b[3]);
// From the local-frame sums of a vertex, ap[q][i] = sum_s V Y_i(w_s) G^P_q(w_s) and aq (the base colour's part,
// G^Q: prt_gltf_bake_vertex's P and Q tables), L^2 x L^2 each: its world-frame matrix out [j][i][channel] =
// (pi / rays) R (ap + base_c aq) (R the rotation of the frame to the world). The CPU and the GPU bake end here.
void prt_gltf_vertex_finish(const double n[3], const float mat[5], uint32_t rays, int order, const double *ap, const double *aq,
                            double *out);
// The estimator's ray loop, the isotropic and the anisotropic vertex's: for each unoccluded bake direction w of the
// vertex with mu = n.w > 0, lobe(arg, mu, cos phi, sin phi, gp, gq) gives the lobe's L^2 coefficients at w (phi
// its azimuth in prt_gltf_frame's (t, b)), summed into ap[q][i] += gp[q] Y_i(w), aq likewise (L^2 x L^2 each, zeroed
// here); n, t, b: the frame it used.
typedef void (*prt_gltf_lobe_fn)(const void *arg, double mu, double cphi, double sphi, double *gp, double *gq);
void prt_gltf_vertex_sums(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, uint32_t vertex, prt_gltf_lobe_fn lobe,
                          const void *arg, double n[3], double *ap, double *aq);
// ---- anisotropy (prt_glossy_gltf_aniso.c; the derivation is the header's "Anisotropy") ----
#define PRT_GLTF_PHI 8          // table nodes in phi_a (period pi)
#define PRT_GLTF_ANISO_STEPS 8  // strength grid: tables at strength^2 = k / PRT_GLTF_ANISO_STEPS
#define PRT_GLTF_ANISO_FLOATS 2 // per vertex: strength, psi (radians, the direction from prt_gltf_frame's t towards b)
// G'[corner][mu node][phi node][q] for one roughness and strength, corners as prt_gltf_lobe's.
typedef struct prt_gltf_alobe {
    float roughness, strength;
    int order;
    double g[4][PRT_GLTF_MU][PRT_GLTF_PHI][PRT_GLTF_MAX_NK];
} prt_gltf_alobe;
void prt_gltf_alobe_build(float roughness, float strength, int order, bool fit, prt_gltf_alobe *out);
void prt_gltf_alobe_from_iso(const prt_gltf_lobe *iso, prt_gltf_alobe *out); // strength 0: G0 at every phi node
// The strength grid cell: tables k and k + 1 (k itself when the weight w of k + 1 is 0).
int prt_gltf_aniso_cell(float strength, double *w);
// Per vertex: strength (0 = isotropic) and psi (PRT_GLTF_ANISO_FLOATS), from the materials, textures and tangents.
bn_result prt_gltf_vertex_aniso(const scene *s, const prt_mesh *m, float *out);
// One anisotropic vertex's matrix as prt_gltf_bake_vertex's: an = its (strength, psi); tab[4] the grid tables around
// its roughness and strength ((k_r, k_s), (k_r + 1, k_s), (k_r, k_s + 1), (k_r + 1, k_s + 1)) with weights tw[4]
// (a table of weight 0 is not read and may be NULL).
void prt_gltf_bake_vertex_aniso(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, const float mat[5], const float an[2],
                                const prt_gltf_alobe *const tab[4], const double tw[4], uint32_t vertex, double *out);
// The four tables' grid indices (roughness k_r .. k_r + 1 times strength k_s .. k_s + 1: index k_r *
// (PRT_GLTF_ANISO_STEPS + 1) + k_s) and weights of a vertex's roughness and strength (the C and the GPU bake's).
void prt_gltf_aniso_tables_of(float roughness, float strength, int idx[4], double tw[4]);
#define PRT_GLTF_ATABLES ((PRT_GLTF_ROUGH_STEPS + 1) * (PRT_GLTF_ANISO_STEPS + 1))
// The anisotropic grid tables the vertices need (an: PRT_GLTF_ANISO_FLOATS per vertex; only vertices of strength > 0),
// atab[0 .. PRT_GLTF_ATABLES), NULL where none needs one; the strength-0 ones from lobes (the isotropic tables, which
// must hold the roughnesses those need: prt_gltf_tables builds them). *count = how many were built (strength > 0).
bn_result prt_gltf_atables(const float *mat, const float *an, uint32_t vertex_count, int order, uint32_t threads, prt_gltf_lobe **lobes,
                           prt_gltf_alobe **atab, int *count);
void prt_gltf_atables_free(prt_gltf_alobe **atab);
// Whether any vertex is anisotropic (strength > 0).
bool prt_gltf_any_aniso(const float *an, uint32_t vertex_count);

// Shadowed glossy, order 1 .. PRT_MAX_GLOSSY_ORDER; else one error line and false.
bool prt_gltf_settings_ok(const prt_settings *s);
#define PRT_GLTF_CPU_DEVICE "CPU: prt_glossy_gltf.c (double)"

// The whole bake: s->transport glossy, bounces 0 (shadowed), order 1 .. PRT_MAX_GLOSSY_ORDER; the mesh is taken over
// by out (moved from *m, which is zeroed). out: channels 3, diffuse zero, glossy the matrices, settings.brdf_key set
// (prt_gltf_brdf_key; s->brdf_key is not read). threads 0 = all.
bn_result prt_gltf_bake(const scene *sc, prt_mesh *m, const prt_settings *s, uint32_t threads, prt_data *out);
