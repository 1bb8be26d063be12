#include "image/image.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/image_internal.h"

bn_result image_alloc(image *img, uint32_t width, uint32_t height, const char *what)
{
    img->width = img->height = 0;
    img->px = NULL;
    if (width == 0 || height == 0 || width > IMAGE_MAX_DIM || height > IMAGE_MAX_DIM ||
        (uint64_t)width * height > IMAGE_MAX_PIXELS) {
        log_error("%s: image size %ux%u is out of range (1..%u per side, at most %u pixels)", what, width, height,
                  IMAGE_MAX_DIM, IMAGE_MAX_PIXELS);
        return BN_EINPUT;
    }
    img->px = bn_try_alloc((size_t)width * height * 4, sizeof(float), what);
    if (!img->px) return BN_EFAIL;
    img->width = width;
    img->height = height;
    return BN_OK;
}

void image_free(image *img)
{
    free(img->px);
    img->px = NULL;
    img->width = img->height = 0;
}

uint32_t image_replace_nonfinite(image *img)
{
    uint32_t count = 0;
    size_t n = (size_t)img->width * img->height * 4;
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(img->px[i])) {
            img->px[i] = 0.0f;
            count++;
        }
    }
    return count;
}

bn_result image_load(const char *path, const char *layer, image *out, image_load_info *info)
{
    image_load_info local;
    if (!info) info = &local;
    memset(info, 0, sizeof *info);
    out->width = out->height = 0;
    out->px = NULL;
    FILE *f;
    bn_result r = file_open_read(path, &f);
    if (r) return r;
    unsigned char magic[16] = {0};
    size_t n = fread(magic, 1, sizeof magic, f);
    fclose(f);
    // EXR magic number 20000630 little-endian (OpenEXR file layout, "Magic Number").
    if (n >= 4 && magic[0] == 0x76 && magic[1] == 0x2f && magic[2] == 0x31 && magic[3] == 0x01)
        return image_load_exr(path, layer, out, info);
    // Radiance: "#?RADIANCE" (Ward's writer) or "#?RGBE" (others, stb_image accepts both).
    if (n >= 6 && (memcmp(magic, "#?RADIANCE", n >= 10 ? 10 : n) == 0 || memcmp(magic, "#?RGBE", 6) == 0)) {
        if (layer && *layer) {
            log_error("%s: a Radiance .hdr file has no layers (asked for layer '%s')", path, layer);
            return BN_EINPUT;
        }
        return image_load_hdr(path, out, info);
    }
    log_error("%s: not an EXR or Radiance .hdr file (unrecognised magic number)", path);
    return BN_EINPUT;
}

// Bit-level conversions, IEEE 754-2008 binary16: 1 sign, 5 exponent (bias 15), 10 mantissa bits.
uint16_t image_float_to_half(float f)
{
    uint32_t x;
    memcpy(&x, &f, sizeof x);
    uint16_t sign = (uint16_t)((x >> 16) & 0x8000u);
    uint32_t ax = x & 0x7fffffffu;
    if (ax > 0x7f800000u) { // NaN: keep the top payload bits, force the quiet bit so it cannot become Inf
        return (uint16_t)(sign | 0x7c00u | 0x0200u | ((ax >> 13) & 0x3ffu));
    }
    if (ax >= 0x477ff000u) return (uint16_t)(sign | 0x7c00u); // >= 65520 rounds to Inf (and Inf itself)
    if (ax >= 0x38800000u) {                                  // >= 2^-14: a normal half
        // Rebias the exponent (127 - 15 = 112 = 0x38000000 >> 23), then round the 13 dropped mantissa bits to
        // nearest even; a carry out of the mantissa correctly bumps the exponent.
        uint32_t r = ax - 0x38000000u;
        r += 0x0fffu + ((r >> 13) & 1u);
        return (uint16_t)(sign | (r >> 13));
    }
    // Subnormal half (or zero): value = m * 2^-24 with m in [0, 1024]. |f| * 2^24 is exact in float (a power-of-two
    // scaling that stays normal), and nearbyintf rounds to nearest even in the default rounding mode; m = 1024
    // is the smallest normal's bit pattern, which is what the carry should give.
    float af;
    memcpy(&af, &ax, sizeof af);
    uint32_t m = (uint32_t)nearbyintf(af * 16777216.0f);
    return (uint16_t)(sign | m);
}

float image_half_to_float(uint16_t h)
{
    uint32_t sign = (uint32_t)(h & 0x8000u) << 16;
    uint32_t e = (h >> 10) & 0x1fu, m = h & 0x3ffu, x;
    if (e == 0) {
        float v = ldexpf((float)m, -24); // subnormal or zero, exact
        return sign ? -v : v;
    }
    if (e == 31) x = sign | 0x7f800000u | (m << 13); // Inf / NaN (payload kept)
    else x = sign | ((e + 112u) << 23) | (m << 13);
    float f;
    memcpy(&f, &x, sizeof f);
    return f;
}
