// Image-based lighting for the raster renderer's glTF material (docs/raster.md): the split-sum approximation
// (Karis 2013, "Real Shading in Unreal Engine 4") of the environment term of the glTF 2.0 BRDF (shaders/brdf_gltf.h),
// in double precision. The GPU prefilter (passes/ibl.h, shaders/ibl_prefilter.comp) has ibl_prefilter_d as its twin;
// the DFG table is computed here, on the CPU, at start-up (32^2 nodes, a few milliseconds).
//
// The split sum: for the specular lobe f_s = F D V,
//   integral L(l) f_s(l, v) (n.l) dl  ~  [sum_k L(l_k) (n.l_k) / sum_k (n.l_k)] x [integral f_s(l, v) (n.l) dl]
// with l_k drawn from the GGX lobe around the mirror direction under the assumption n = v = r (so the first factor
// depends on r and roughness only: the prefiltered environment); the second, with Schlick's F = F0 + (1 - F0)(1 - c)^5,
// is F0 A + B, where
//   A(mu, roughness) = integral (1 - (1 - v.h)^5) D V (n.l) dl,   B = integral (1 - v.h)^5 D V (n.l) dl,  mu = n.v.
// The diffuse lobe of the glTF mix, (1 - F(0.04, v.h)) base / pi, weighted the same way, is (1 - 0.04) C(mu) base E / pi
// with E the irradiance (SH, Ramamoorthi & Hanrahan) and
//   C(mu) = integral (1 - (1 - v.h)^5) (n.l) / pi dl       (independent of roughness: h is the half vector of l, v).
// A + B <= 1 (the single-scattering GGX loses energy at high roughness: no multiple scattering, as the path tracer).
#pragma once
#include <stdint.h>

#include "image/image.h"

#define IBL_ALPHA_MIN 1e-3 // brdf_gltf.h's BG_ALPHA_MIN: alpha = max(roughness^2, this)

// The k-th of n points of the Hammersley set: ((k + 0.5) / n, radical inverse of k in base 2).
void ibl_hammersley(uint32_t k, uint32_t n, double out[2]);
// A GGX half vector about +z (isotropic, alpha) from u in [0, 1)^2, density D(h) (n.h) (the classic inverse CDF
// cos^2 theta = (1 - u1) / (1 + (alpha^2 - 1) u1), phi = 2 pi u2).
void ibl_ggx_sample_h(double alpha, const double u[2], double h[3]);
// The DFG table: out[4 (j size + i)] = (A, B, C, 0) at mu = i / (size - 1) (node 0 at half a node, 0.5 / (size - 1):
// at mu -> 0 the estimator's variance grows without bound, and shading clamps n.v anyway), roughness = j / (size - 1),
// each by `samples` Hammersley points (A, B: GGX-distributed h; C: cosine-distributed l).
//
// Not energy-conserving for dielectrics at grazing angles, as the glTF mix itself (the path tracer's too): its
// diffuse weight 1 - F(0.04, v.h) is evaluated at the half vector of each l, not at the specular lobe's reflectance,
// so (1 - 0.04) C + 0.04 A + B reaches ~1.9 at mu -> 0, roughness 0 (tests/test_ibl.c prints it).
void ibl_dfg_table(uint32_t size, uint32_t samples, float *out);
// One node of it, in double.
void ibl_dfg_d(double mu, double roughness, uint32_t samples, double out[3]);
// The prefiltered environment (the C twin of ibl_prefilter.comp): out (width x height RGBA, lat-long texel centres)
// = sum_k L(l_k) (n.l_k) / sum_k (n.l_k) over the Hammersley GGX samples with n = v = the texel's direction, L read by
// latlong_sample_d (bilinear, pole-reflected) from env. Rows [row0, row1) only (tests check a band).
void ibl_prefilter_d(const image *env, uint32_t width, uint32_t height, double roughness, uint32_t samples, uint32_t row0,
                     uint32_t row1, float *out);
