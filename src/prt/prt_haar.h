// Diffuse transport in Haar wavelets (issue 10; Ng, Ramamoorthi & Hanrahan 2003; docs/wavelets.md): what a Haar bake
// produces and a Haar relighting pass reads.
//
// Per vertex v with normal n, the transport function T_v(w) = V(w) max(0, n.w) (shadowed; unshadowed without V;
// interreflected adds the gathered bounces, RGB) is sampled at the centre w_t of every texel t of a cube of 6 x R x R
// texels, multiplied by the texel's exact solid angle Omega_t (the transport side carries the measure, basis.h's
// BASIS_TRANSPORT role), and Haar-transformed (basis_project). Then, with the lighting's coefficients l (the
// transform of the radiance itself, BASIS_LIGHT role), the exitant radiance's transport part is the dot product
//     sum_i l_i T_v,i  =  sum_t L(w_t) T_v(w_t) Omega_t          (Parseval: exact for the orthonormal Haar basis)
// which is the cube quadrature of int L(w) V(w) max(0, n.w) dw. The diffuse reflectance (albedo / pi) is applied by
// the renderer, as for SH transport (prt.h).
//
// Each row is stored sparse: the smallest coefficients dropped while the dropped energy stays within energy_drop of
// the row's energy (basis_row_sparsify, the energy summed over channels for RGB rows), then optionally quantized to
// 8 or 16 bits with one scale per row and channel (basis_row_quantize's rule). The entries of vertex v are
// [row_start[v], row_start[v + 1]), ascending in coefficient index.
#pragma once
#include <stdint.h>

#include "prt/prt.h"

typedef struct prt_haar_settings {
    prt_transport transport;  // PRT_UNSHADOWED, PRT_SHADOWED or PRT_INTERREFLECTED
    int bounces;              // interreflected: 1 .. PRT_MAX_BOUNCES; else 0
    uint32_t cube_size;       // R: a power of two, HAAR_MIN_SIZE .. HAAR_MAX_SIZE (basis/haar.h)
    double energy_drop;       // per-row threshold, in [0, 1); 0 keeps every non-zero coefficient
    int bits;                 // 0 (f32 values), 8 or 16
    float max_edge_m;         // subdivision as prt_settings
    uint32_t max_vertices;
} prt_haar_settings;

typedef struct prt_haar_data {
    prt_haar_settings settings;
    uint64_t scene_hash;
    prt_mesh mesh;
    uint32_t channels;        // 1, or 3 for interreflected
    uint32_t coeff_count;     // 6 R^2
    uint64_t entry_count;     // row_start[vertex_count]
    uint64_t *row_start;      // vertex_count + 1 offsets
    uint32_t *index;          // entry_count coefficient indices, ascending within a row
    float *value;             // entry_count * channels: the coefficient (bits 0) or its dequantized code (bits > 0)
    int16_t *code;            // bits > 0: entry_count * channels codes (value = code * scale / q_max); else NULL
    float *scale;             // bits > 0: vertex_count * channels row scales; else NULL
    double bake_s;            // wall time of the bake (informative)
} prt_haar_data;
