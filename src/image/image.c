#include "image/image.h"

#include <stdlib.h>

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
