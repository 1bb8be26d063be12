// Images in memory: linear RGBA float, row 0 at the top. File formats: EXR (OpenEXR's C API, OpenEXRCore),
// Radiance .hdr (stb_image), PNG previews (stb_image_write). No Vulkan here. See docs/images.md.
#pragma once
#include <stdbool.h>
#include <stdint.h>

#include "core/log.h"

// Larger images are refused before anything is allocated (16384 is also lavapipe's maxImageDimension2D).
#define IMAGE_MAX_DIM 16384u
#define IMAGE_MAX_PIXELS (1u << 28)

typedef struct image {
    uint32_t width, height;
    float *px; // width*height*4 floats (RGBA), row-major, row 0 = top
} image;

// Checks the size (0, > IMAGE_MAX_DIM or > IMAGE_MAX_PIXELS -> BN_EINPUT naming `what`), then allocates zeros.
bn_result image_alloc(image *img, uint32_t width, uint32_t height, const char *what);
void image_free(image *img);
static inline float *image_at(const image *img, uint32_t x, uint32_t y) { return img->px + 4 * ((uint64_t)y * img->width + x); }

// The EXR `envmap` attribute (OpenEXR's own direction conventions, ImfEnvmap.h; envmap.h and cubemap.h
// convert them to ours). Files without the attribute (and .hdr files) report IMAGE_ENVMAP_NONE.
typedef enum image_envmap_kind { IMAGE_ENVMAP_NONE, IMAGE_ENVMAP_LATLONG, IMAGE_ENVMAP_CUBE } image_envmap_kind;

typedef struct image_load_info {
    uint32_t nonfinite_replaced; // NaN/Inf samples replaced by 0 (a warning with the count is printed)
    bool had_alpha;              // the file had an A channel (otherwise A = 1)
    int channels;                // channels found (1 = Y/luminance, 3, 4)
    image_envmap_kind envmap;    // EXR `envmap` attribute of the part that was read
} image_load_info;

// Loads EXR (by magic number) or Radiance .hdr. EXR: scanline or tiled (level 0 of mip/rip-maps), any
// compression OpenEXR supports, half/float/uint channels; R,G,B,A / Y mapped by name (for layered files the
// layer named `layer`, NULL = the un-prefixed channels, or the first layer when there are none; a part whose
// name is `layer` also matches); a missing R, G or B channel reads as 0 (a warning says so), a missing A as
// 1; a file with only Y is grey (R = G = B = Y). The output covers the display window: the data window is
// placed in it at its offset and texels outside the data window are 0 (RGBA). NaN/Inf samples are replaced
// by 0 and counted. Logs one line and returns BN_EINPUT for malformed, truncated or absurdly large files
// (sizes are checked before anything is allocated). `info` may be NULL.
bn_result image_load(const char *path, const char *layer, image *out, image_load_info *info);

// One EXR layer: `name` "" = the main R,G,B,A channels, otherwise channels "<name>.R" etc.
// `channels` 1 (Y), 3 (RGB) or 4 (RGBA); `data` holds width*height*channels floats interleaved, row 0 at top.
typedef struct exr_layer {
    const char *name;
    int channels;
    const float *data;
} exr_layer;

typedef enum image_pixel { IMAGE_PIXEL_HALF, IMAGE_PIXEL_FLOAT } image_pixel; // sample type of written EXRs

// Writes a scanline EXR (ZIP compressed) through a temporary file renamed into place; refuses to replace an
// existing file unless `overwrite`. Half output rounds to nearest even (image_float_to_half).
bn_result exr_write_layers(const char *path, uint32_t width, uint32_t height, const exr_layer *layers, int layer_count,
                           image_pixel pixel, bool overwrite);
bn_result exr_write(const char *path, const image *img, image_pixel pixel, bool overwrite);

// PNG preview: pixel * 2^exposure_ev, then the tone curve, then the sRGB transfer function, 8 bits, RGB
// (alpha is ignored). Tone curve: the ACES filmic fit of Narkowicz (2015),
//   f(x) = x(2.51x+0.03)/(x(2.43x+0.59)+0.14), applied to max(x, 0) per channel, clamped to [0,1];
// sRGB OETF (IEC 61966-2-1): 12.92 y for y <= 0.0031308, else 1.055 y^(1/2.4) - 0.055; code = round(255 v).
// Non-finite pixels are written magenta (255, 0, 255) so they cannot hide. Written to a temporary file and
// renamed into place; an existing file is only replaced when `overwrite`.
bn_result png_write_preview(const char *path, const image *img, float exposure_ev, bool overwrite);
void tonemap_pixel(const float rgb[3], float exposure_ev, uint8_t out[3]);

// IEEE 754 binary16 conversions. float -> half rounds to nearest, ties to even; overflow gives +-Inf, NaN stays
// NaN (quiet, top payload bits kept). half -> float is exact for every bit pattern.
uint16_t image_float_to_half(float f);
float image_half_to_float(uint16_t h);
