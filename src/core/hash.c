#include "core/hash.h"

#include <zlib.h>

uint64_t hash64(uint64_t h, const void *data, size_t size)
{
    const uint8_t *p = data;
    for (size_t i = 0; i < size; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

uint32_t crc32_bytes(uint32_t crc, const void *data, size_t size)
{
    const uint8_t *p = data;
    while (size) {
        uInt n = size > (1u << 30) ? (1u << 30) : (uInt)size;
        crc = (uint32_t)crc32(crc, p, n);
        p += n;
        size -= n;
    }
    return crc;
}
