// Shared between the image module's files only (not a public header).
#pragma once
#include "image/image.h"

bn_result image_load_exr(const char *path, const char *layer, image *out, image_load_info *info);
bn_result image_load_hdr(const char *path, image *out, image_load_info *info);

// DWAA/DWAB pixel data through OpenEXR's C++ library (exr_rgba.c): fills the display-window image `out`
// (allocated, zeros) from the data window, counting and zeroing NaN/Inf; *channel_mask gets IMF_WRITE_* bits.
bn_result exr_rgba_read(const char *path, int disp_min_x, int disp_min_y, image *out, uint32_t *nonfinite,
                        int *channel_mask);

// Replaces NaN/Inf samples in the image by 0 and returns how many there were.
uint32_t image_replace_nonfinite(image *img);
