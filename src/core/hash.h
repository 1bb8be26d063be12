// Content hashes (FNV-1a 64, for cache keys) and CRC-32 (zlib's, for file checksums).
#pragma once
#include <stddef.h>
#include <stdint.h>

#define HASH64_INIT 0xcbf29ce484222325ull
uint64_t hash64(uint64_t h, const void *data, size_t size);
static inline uint64_t hash64_u64(uint64_t h, uint64_t v) { return hash64(h, &v, sizeof v); }
uint32_t crc32_bytes(uint32_t crc, const void *data, size_t size); // start with crc = 0
