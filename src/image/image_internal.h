// Shared between the image module's files only (not a public header).
#pragma once
#include "image/image.h"

bn_result image_load_exr(const char *path, const char *layer, image *out, image_load_info *info);
bn_result image_load_hdr(const char *path, image *out, image_load_info *info);

// Replaces NaN/Inf samples in the image by 0 and returns how many there were.
uint32_t image_replace_nonfinite(image *img);
