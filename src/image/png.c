// PNG previews: exposure, the Narkowicz ACES fit, sRGB encoding, 8 bits (formulas in image.h and
// docs/images.md), written with stb_image_write (implementation in Debian's libstb.so) to a temporary file
// that is renamed into place.
#include <errno.h>
#include <math.h>
#include <stb_image_write.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/image.h"

// Narkowicz 2015, "ACES Filmic Tone Mapping Curve": a rational fit to the ACES RRT+ODT (sRGB, 1000 nits), input
// pre-exposed. Defined here for x >= 0 (negative radiance is clamped first: for x < -0.04 the rational function
// would climb back towards 1).
static float aces_narkowicz(float x)
{
    x = fminf(fmaxf(x, 0.0f), 1e4f); // f(x) >= 1 from x = 7.24 on; the bound keeps x^2 finite
    float y = (x * (2.51f * x + 0.03f)) / (x * (2.43f * x + 0.59f) + 0.14f);
    return fminf(fmaxf(y, 0.0f), 1.0f);
}

// IEC 61966-2-1 sRGB opto-electronic transfer function.
static float srgb_oetf(float y)
{
    return y <= 0.0031308f ? 12.92f * y : 1.055f * powf(y, 1.0f / 2.4f) - 0.055f;
}

void tonemap_pixel(const float rgb[3], float exposure_ev, uint8_t out[3])
{
    float scale = exp2f(exposure_ev);
    if (!isfinite(rgb[0]) || !isfinite(rgb[1]) || !isfinite(rgb[2]) || !isfinite(scale)) {
        out[0] = 255, out[1] = 0, out[2] = 255;
        return;
    }
    for (int c = 0; c < 3; c++) {
        float v = srgb_oetf(aces_narkowicz(rgb[c] * scale));
        long code = lrintf(255.0f * v);
        out[c] = (uint8_t)(code < 0 ? 0 : code > 255 ? 255 : code);
    }
}

static void png_write_cb(void *user, void *data, int size)
{
    FILE *f = user;
    if (size > 0) fwrite(data, 1, (size_t)size, f);
}

bn_result png_write_preview(const char *path, const image *img, float exposure_ev, bool overwrite)
{
    if (!img->px || img->width == 0 || img->height == 0 || img->width > IMAGE_MAX_DIM || img->height > IMAGE_MAX_DIM) {
        log_error("%s: no image to write (%ux%u)", path, img->width, img->height);
        return BN_EINPUT;
    }
    if (!isfinite(exposure_ev)) {
        log_error("%s: exposure %g is not finite", path, exposure_ev);
        return BN_EINPUT;
    }
    uint8_t *rgb8 = bn_try_alloc((size_t)img->width * img->height, 3, path);
    if (!rgb8) return BN_EFAIL;
    for (uint32_t y = 0; y < img->height; y++)
        for (uint32_t x = 0; x < img->width; x++)
            tonemap_pixel(image_at(img, x, y), exposure_ev, rgb8 + 3 * ((size_t)y * img->width + x));
    out_file o;
    bn_result res = out_file_begin(&o, path, overwrite);
    if (res) {
        free(rgb8);
        return res;
    }
    FILE *f = fopen(o.tmp_path, "wb");
    bool ok = f && stbi_write_png_to_func(png_write_cb, f, (int)img->width, (int)img->height, 3, rgb8,
                                          (int)img->width * 3) != 0;
    if (f) {
        ok = ok && !ferror(f);
        ok = (fclose(f) == 0) && ok;
    }
    free(rgb8);
    if (!ok) {
        log_error("%s: cannot write the PNG: %s", path, errno ? strerror(errno) : "encoder failed");
        out_file_abort(&o);
        return BN_EFAIL;
    }
    return out_file_commit(&o);
}
