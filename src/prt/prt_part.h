// Sharded bakes (docs/scale.md): the part file a shard writes (`bounce bake SCENE --shard i/n`) and the merge that
// joins parts into the transport cache of prt.h (`bounce bake --merge`), bit-identical to a one-machine bake.
//
// A shard bakes a fixed range of the bake mesh's vertices (prt_shard_range: by index, the mesh being deterministic).
// Transports without bounces take one round; with B bounces each gather pass needs the previous pass of every vertex,
// so they take B + 1 rounds: round b's shards bake pass b from the merged round b - 1 (a "round file": a part
// covering every vertex, 0 of 1), and the merge of the last round gives the cache.
//
// Part file, little-endian, sections 8-byte aligned: a 256-byte header (magic, version, part index and count, the
// vertex range, the pass, every setting and their key, scene hash, a hash of the bake mesh, counts, section sizes,
// bake time and device (informative), CRC-32 of the data and of the header), then the bake mesh in the cache's
// layout (part 0 only), then the range's transport as f32 ([vertex][k][channel]; then the glossy matrices, in the
// last pass of a glossy bake). The cache's encoding (f16 with --compact) is applied by the merge, value by value
// as the one-machine bake applies it.
#pragma once
#include "prt/prt.h"

#define PRT_PART_VERSION 1u
#define PRT_PART_HEADER_BYTES 256u

// A part as read: settings, scene hash, channels, bake_s and device in data; data.mesh complete on part 0, else only
// its counts; data.diffuse / data.glossy hold the range's end - first vertices (glossy NULL unless it carries them).
typedef struct prt_part {
    uint32_t index, count;   // part index of count
    uint32_t first, end;     // vertex range
    int pass;                // the bake pass its transport is the result of (0 .. bounces)
    uint64_t mesh_hash;
    prt_data data;
} prt_part;

// Vertices [first, end) of part index of count for a mesh of vertex_count vertices: floor(V i / n) .. floor(V (i+1) / n).
void prt_shard_range(uint32_t vertex_count, uint32_t index, uint32_t count, uint32_t *first, uint32_t *end);
// FNV-1a over every array and surface record of the mesh as the cache stores it.
uint64_t prt_mesh_hash(const prt_mesh *m);
// Whether the informative bake time is left out of what bounce writes (SOURCE_DATE_EPOCH is set, as for
// reproducible builds): caches and parts then come out the same byte for byte from run to run on the same device.
bool prt_reproducible(void);

// Writes vertices [first, end) of d's transport (d->diffuse/glossy indexed by vertex over the whole mesh) as part
// index of count of pass `pass`; glossy when d->glossy and pass == bounces.
bn_result prt_part_write(const char *path, const prt_data *d, uint32_t index, uint32_t count, uint32_t first, uint32_t end, int pass,
                         bool overwrite);
// Reads and checks a part (magic, version, sizes, checksums, settings key, range, mesh hash and indices on part 0).
// PRT_CACHE_OK, or MISSING / CORRUPT with a reason in why; nothing is logged.
prt_cache_status prt_part_read(const char *path, prt_part *out, char *why, size_t why_cap);
void prt_part_free(prt_part *p);
// Whether the bytes start like a part file (so that a reader of caches can say what it was given).
bool prt_part_magic(const uint8_t *bytes, size_t size);

// Joins n parts of one bake and round into `out_path`: the cache (the last pass) or the round file (an earlier one).
// Refuses, with one error line and BN_EINPUT, damaged parts, parts of different bakes, rounds or counts, duplicated and
// missing ones. *summary (may be NULL) gets the merged bake's counts; its arrays are freed here.
typedef struct prt_merge_result {
    uint32_t parts, vertex_count, count;
    int pass, bounces;
    bool cache;              // wrote the cache (else a round file)
    double parts_bake_s;     // the parts' bake times, summed
} prt_merge_result;
bn_result prt_part_merge(const char *const *paths, int n, const char *out_path, bool overwrite, prt_merge_result *summary);
