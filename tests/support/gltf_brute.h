// Brute-force twins for the glTF glossy PRT tests (test_prt_gltf, test_prt_gltf_aniso): the order-L transport matrix
// of one material at one normal by a double midpoint integral, and a lone unoccluded triangle to bake it on.
#pragma once
#include "brdf_gltf.h"
#include "prt/prt.h"
#include "rt/bvh.h"

// M_ji = int_H dw int_H do Y_i(w) (n.w) f(w, o) Y_j(o) on an nt x 4nt midpoint grid in (theta, phi) per hemisphere,
// in the frame (a, n x a, n) (bg_eval's x axis is a: with anisotropy, aniso_cos 1 puts its direction there):
// m is [j][i][channel], L^2 x L^2 x 3 doubles. a must be a unit vector perpendicular to n.
void gltf_brute_matrix(int order, const double n[3], const double a[3], bg_material mat, int nt, double *m);

// One small triangle through the origin perpendicular to n, all normals n (nothing occludes the hemisphere), its
// albedo albedo[3] (NULL: zero), and its BVH.
void gltf_one_triangle(const double n[3], const float *albedo, prt_mesh *m, rt_bvh *bvh);
