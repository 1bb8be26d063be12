// The cache of the issue-11 bases' transport (docs/bases.md "The cache of ZH, SG and PC"): the PC and SG rows
// converted from the Haar bake's dense transport, and the ZH lobes fitted to the SH transport, one file each, next
// to the SH and Haar caches (prt_cache_default_path's folder) and written through the same file module (prt_file.h:
// 8-byte sections, header and data CRC-32, a temporary file renamed into place). Neither stores the mesh: the dense
// rows belong to prt_mesh_build's mesh of the scene (rebuilt on load), the ZH lobes to the SH transport they were
// fitted to (loaded from its own cache); the key holds the mesh's hash, and for ZH a hash of the transport fitted,
// so rows never meet another mesh or another bake.
//
// File: header (256 bytes below), then the rows: vertex_count x row_values values, f32 (PC, SG: the K rows r_k of
// prt_dense.h) or f64 (ZH: the N (3 + L) x channels coefficients of zh_fit_sh, kept in double so that a cached
// expansion equals a fresh one to the bit).
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "basis/basis.h"
#include "prt/prt.h"

#define PRT_BASIS_CACHE_VERSION 1u
#define PRT_BASIS_CACHE_HEADER_BYTES 256u

// Everything that changes the stored rows. A read compares every field with the wanted key; the first that differs
// makes the file stale, named in the reason.
typedef struct prt_basis_cache_key {
    basis_kind kind;          // BASIS_ZH, BASIS_SG or BASIS_PC
    uint32_t terms;           // ZH: lobes N; SG: lobes K; PC: texels K = 6 n^2
    int32_t order;            // ZH: SH order L of the fit (0 otherwise)
    uint32_t channels;        // ZH: channels of the SH transport (1, or 3 interreflected); dense: 1
    uint32_t cube_size;       // dense: R of the Haar bake's cube (0 for ZH)
    double sharpness;         // SG: lambda of the lobes (sg_sharpness(K)); 0 otherwise
    prt_transport transport;
    uint64_t scene_hash;      // scene content hash
    uint64_t source_key;      // ZH: prt_settings_key of the SH bake (rays, seed, bounces, subdivision, ...) hashed
                              // with ZH_FIT_VERSION (a new search makes other lobes: the old file misses);
                              // dense: prt_basis_cache_haar_key of the Haar bake's settings (R, max edge, budget)
    uint64_t mesh_hash;       // prt_mesh_hash of the bake mesh
    uint64_t input_hash;      // ZH: hash of the fitted SH transport (vertex-major floats); dense: 0
    uint32_t vertex_count;
} prt_basis_cache_key;

// Values per vertex the key implies: ZH N (3 + L) channels, dense K.
uint32_t prt_basis_cache_row_values(const prt_basis_cache_key *k);
// The dense bases' source key: a hash of transport, R, the max edge (-1 = auto) and the vertex budget.
uint64_t prt_basis_cache_haar_key(prt_transport transport, uint32_t cube_size, float max_edge_m, uint32_t max_vertices);
// A hash of the SH transport of d (its diffuse floats at its order and channels): the ZH key's input_hash.
uint64_t prt_basis_cache_transport_hash(const prt_data *d);

// Writes the rows (f32 for PC and SG, f64 for ZH; vertex_count x prt_basis_cache_row_values) with two informative
// numbers: seconds to make them and (ZH) the fit's relative error. overwrite as out_file. One error line on failure.
bn_result prt_basis_cache_write(const char *path, const prt_basis_cache_key *k, const void *rows, double make_s, double fit_error,
                                bool overwrite);
// Reads and checks a file against `want`: PRT_CACHE_OK with *rows (caller frees; the layout above) and the informative
// numbers (either may be NULL); MISSING; CORRUPT (not such a file, truncated, version, checksums, sizes, a non-finite
// value); STALE (a good file for another key). why: a one-line reason.
prt_cache_status prt_basis_cache_read(const char *path, const prt_basis_cache_key *want, void **rows, double *make_s, double *fit_error,
                                      char *why, size_t cap);
// <prt_cache_default_path's folder>/<scene hash>-<basis>-<transport>-<hash of the key without the mesh and input
// hashes>.prtb (those two are checked inside: a rebake of the source replaces the file); false without a folder.
bool prt_basis_cache_default_path(const scene *s, const prt_basis_cache_key *k, char *out, size_t cap);

// ZH through the cache: the key of N lobes fitted to d's SH transport (order, channels, settings, mesh and a hash
// of the transport itself), the lobes read from the default file when it matches, else fitted (prt_zh_fit_lobes) and
// stored (refit: fit and replace the file even when it matches); then d's transport becomes their expansion. The
// messages are the SH cache's (prt_load_or_bake): a hit with --verbose, a miss, stale or corrupt file in one line.
typedef struct prt_zh_fit_info {
    double rel_error, seconds; // the fit's (from the file when cached)
    bool cached;
} prt_zh_fit_info;
void prt_zh_cache_key(const scene *sc, const prt_data *d, uint32_t lobes, prt_basis_cache_key *k);
bn_result prt_zh_load_or_fit(const scene *sc, prt_data *d, uint32_t lobes, bool refit, prt_zh_fit_info *info);
