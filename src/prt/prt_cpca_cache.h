// The cache of the CPCA-compressed transport (prt_cpca.h; docs/prt-cpca.md "The CPCA cache"): the clusters' means
// and bases, every vertex's cluster and weights, and the build's error, one file per compression, next to the SH,
// Haar and basis caches (prt_cache_default_path's folder) and written through the same file module (prt_file.h:
// 8-byte sections, header and data CRC-32, a temporary file renamed into place, read through prt_file_read_all).
// No mesh is stored: the compression belongs to the SH transport it was made from (loaded from its own cache), and
// the key holds the bake's settings key, the mesh's hash and a hash of the transport vectors compressed, so a
// compression never meets another bake.
//
// The build is deterministic (LBG splits, no random seeding), so its settings are C, n' and the rounds of iterative
// CPCA, plus PRT_CPCA_ALGORITHM, the version of the builder itself (prt_cpca.c's constants and steps): a change
// there that changes the result bumps it, and every older file is stale.
//
// File: header (256 bytes below), then f32 means [C][D], f32 bases [C][n'][D], u32 clusters [V], f32 weights
// [V][n'], each section padded to 8 bytes.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "prt/prt.h"
#include "prt/prt_cpca.h"

#define PRT_CPCA_CACHE_VERSION 1u
#define PRT_CPCA_CACHE_HEADER_BYTES 256u
// The builder's version (prt_cpca.c: LBG_EPS, the Lloyd and PCA round limits and tolerance, the tie rules).
#define PRT_CPCA_ALGORITHM 1u
// Header offsets the tests patch (prt_cpca_cache.c asserts them).
#define PRT_CPCA_CACHE_OFFSET_ALGORITHM 16u
#define PRT_CPCA_CACHE_OFFSET_HEADER_CRC 164u

// Everything that changes the compressed form. A read compares every field with the wanted key; the first that
// differs makes the file stale, named in the reason.
typedef struct prt_cpca_cache_key {
    uint32_t clusters, vectors, refine; // C, n', rounds of iterative CPCA (prt_cpca_desc)
    prt_cpca_layout layout;             // rows, terms, channels of the transport vectors (D = their product)
    int32_t order;                      // SH order of the vectors (the render's, <= the bake's)
    prt_transport transport;
    uint64_t scene_hash;                // scene content hash
    uint64_t source_key;                // prt_settings_key of the SH bake (rays, seed, bounces, subdivision, BRDF, ...)
    uint64_t mesh_hash;                 // prt_mesh_hash of the bake mesh
    uint64_t input_hash;                // prt_cpca_cache_input_hash of the vectors compressed
    uint32_t vertex_count;
} prt_cpca_cache_key;

// A hash of count x dim floats (the transport vectors prt_cpca_vectors makes): the key's input_hash.
uint64_t prt_cpca_cache_input_hash(const float *x, uint32_t count, uint32_t dim);

// Writes c (made under key k; c's counts must be k's) with the seconds it took (informative). overwrite as
// out_file. One error line on failure.
bn_result prt_cpca_cache_write(const char *path, const prt_cpca_cache_key *k, const prt_cpca *c, double make_s, bool overwrite);
// Reads and checks a file against `want`: PRT_CACHE_OK with *out (free with prt_cpca_free) and the seconds (may be
// NULL); MISSING; CORRUPT (not such a file, truncated, trailing bytes, version, checksums, sizes, a cluster index out
// of range, a non-finite value); STALE (a good file for another key). why: a one-line reason.
prt_cache_status prt_cpca_cache_read(const char *path, const prt_cpca_cache_key *want, prt_cpca *out, double *make_s, char *why,
                                     size_t cap);
// <prt_cache_default_path's folder>/<scene hash>-cpca-<transport>-<hash of the key without the mesh and input
// hashes>.prtc (those two are checked inside: a rebake of the source replaces the file); false without a folder.
bool prt_cpca_cache_default_path(const scene *s, const prt_cpca_cache_key *k, char *out, size_t cap);

// The compression through the cache: the transport of d at `order` as CPCA vectors (prt_cpca_vectors, layout into
// *lay), their key (desc's C, n' and rounds, d's settings and mesh, a hash of the vectors), the compression read
// from the default file when it matches, else built (prt_cpca_build) and stored (rebuild: build and replace the
// file even when it matches). The messages are the SH cache's (prt_load_or_bake): a hit with --verbose, a miss,
// stale or corrupt file in one line. desc's counts are used as given (the caller caps the defaults).
typedef struct prt_cpca_info {
    double seconds; // to build it (from the file when cached)
    bool cached;
} prt_cpca_info;
bn_result prt_cpca_load_or_build(const scene *sc, const prt_data *d, int order, const prt_cpca_desc *desc, bool rebuild, prt_cpca *out,
                                 prt_cpca_layout *lay, prt_cpca_info *info);
