// Haar transport rows built on the CPU for the relighting tests (no bake): the unshadowed transport of every
// vertex of a prt_mesh, T_v(w_t) = max(0, n_v . w_t) at every texel centre, Haar-transformed with the solid angle
// on the transport side (basis_project, BASIS_TRANSPORT) and stored sparse (basis_row_sparsify) in the layout of
// src/prt/prt_haar.h, one channel, f32 values.
#pragma once
#include "basis/basis.h"
#include "prt/prt_haar.h"

// Builds the bake mesh of `s` (prt_mesh_build, no subdivision) and its rows at cube size R, dropping up to
// energy_drop of each row's energy. Returns BN_OK or the mesh's or basis's error.
bn_result haar_rows_unshadowed(const scene *s, uint32_t cube_size, double energy_drop, prt_haar_data *out);
void haar_rows_free(prt_haar_data *d);
// Row v of d as a basis_sparse_row over `scratch` (at least the row's entry count doubles), channel 0, so that
// basis_row_dot gives the CPU twin of the relighting product; the arrays are d's and scratch's (nothing to free).
void haar_rows_view(const prt_haar_data *d, uint32_t v, double *scratch, basis_sparse_row *row);
