// Fuzz target: the image readers (image_load) on one file; built twice, as fuzz_exr (FUZZ_SUFFIX ".exr":
// OpenEXRCore, and OpenEXR's RGBA interface for DWAA/DWAB) and fuzz_hdr (".hdr": Radiance RGBE through stb_image
// after the reader's own stream checks). image_load picks the reader by the magic number, so each target reaches
// both; the corpora differ. Besides the sanitizers, an image that loads must be within the size limits and hold
// only finite pixels (NaN and Inf are replaced by 0, image.h).
#include <math.h>

#include "fuzz.h"
#include "image/image.h"

#ifndef FUZZ_SUFFIX
#define FUZZ_SUFFIX ".exr"
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_quiet_log();
    const char *path = fuzz_write_input(data, size, FUZZ_SUFFIX);
    if (!path) return 0;
    image img = {0};
    image_load_info info;
    if (image_load(path, NULL, &img, &info) != BN_OK) return 0;
    if (!img.width || !img.height || img.width > IMAGE_MAX_DIM || img.height > IMAGE_MAX_DIM ||
        (uint64_t)img.width * img.height > IMAGE_MAX_PIXELS) {
        fprintf(stderr, "fuzz_image: loaded a %u x %u image\n", img.width, img.height);
        abort();
    }
    for (uint64_t i = 0; i < 4ull * img.width * img.height; i++)
        if (!isfinite(img.px[i])) {
            fprintf(stderr, "fuzz_image: non-finite sample %llu\n", (unsigned long long)i);
            abort();
        }
    image_free(&img);
    return 0;
}
