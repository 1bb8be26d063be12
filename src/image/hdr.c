// Radiance .hdr (RGBE) through stb_image (Debian's libstb: the implementation is in libstb.so, so no
// STB_IMAGE_IMPLEMENTATION here). stb_image trusts the pixel stream: past the end of a truncated file it reads
// zeros, and a zero run-length count makes its HDR decoder loop forever. So the stream is walked here first
// (Ward, "Real Pixels", Graphics Gems II, 1991, and the Radiance file format notes): every scanline must be
// present in full, and every run-length count must make progress; only then does stb_image decode it.
#include <stb_image.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/image.h"
#include "image/image_internal.h"

// Checks the pixel stream of a W x H file whose header ends at `pos`. Returns NULL or what is wrong.
static const char *hdr_check_stream(const uint8_t *d, size_t size, size_t pos, uint32_t w, uint32_t h)
{
    // The resolution line ("-Y H +X W") follows the blank line that ends the header.
    while (pos < size && d[pos] != '\n') pos++;
    if (pos >= size) return "truncated header";
    pos++;
    for (uint32_t y = 0; y < h; y++) {
        bool rle = w >= 8 && w < 32768 && pos + 4 <= size && d[pos] == 2 && d[pos + 1] == 2 && !(d[pos + 2] & 0x80);
        if (!rle) {
            // Flat pixels. stb_image switches to flat decoding for the whole image when a scanline is not run-length
            // encoded, so a flat scanline after run-length ones would be decoded wrongly: refuse it.
            if (y > 0) return "a flat scanline after run-length encoded ones (unsupported)";
            return size - pos >= (uint64_t)4 * w * h ? NULL : "truncated pixel data";
        }
        if (((uint32_t)d[pos + 2] << 8 | d[pos + 3]) != w) return "corrupt scanline header (wrong width)";
        pos += 4;
        for (int k = 0; k < 4; k++) {
            uint32_t left = w;
            while (left > 0) {
                if (pos >= size) return "truncated pixel data";
                uint32_t c = d[pos++];
                if (c > 128) { // a run of c - 128 copies of the next byte
                    c -= 128;
                    if (c > left) return "corrupt run-length data";
                    if (pos >= size) return "truncated pixel data";
                    pos++;
                } else { // c literal bytes
                    if (c == 0 || c > left) return "corrupt run-length data";
                    if (size - pos < c) return "truncated pixel data";
                    pos += c;
                }
                left -= c;
            }
        }
    }
    return NULL;
}

bn_result image_load_hdr(const char *path, image *out, image_load_info *info)
{
    uint8_t *data;
    size_t size;
    bn_result res = file_read_all(path, (size_t)IMAGE_MAX_PIXELS * 4 + (1u << 20), &data, &size);
    if (res) return res;
    int w = 0, h = 0, comp = 0;
    stbi_set_flip_vertically_on_load_thread(0);
    if (size > (size_t)0x7fffffff || !stbi_is_hdr_from_memory(data, (int)size) ||
        !stbi_info_from_memory(data, (int)size, &w, &h, &comp)) {
        log_error("%s: not a readable Radiance .hdr file: %s", path,
                  size > (size_t)0x7fffffff ? "too large" : stbi_failure_reason());
        free(data);
        return BN_EINPUT;
    }
    if (w < 1 || h < 1 || (uint32_t)w > IMAGE_MAX_DIM || (uint32_t)h > IMAGE_MAX_DIM ||
        (uint64_t)w * (uint64_t)h > IMAGE_MAX_PIXELS) {
        log_error("%s: image size %dx%d is out of range (1..%u per side, at most %u pixels)", path, w, h, IMAGE_MAX_DIM,
                  IMAGE_MAX_PIXELS);
        free(data);
        return BN_EINPUT;
    }
    const uint8_t *end_of_header = NULL;
    for (size_t i = 0; i + 1 < size && !end_of_header; i++)
        if (data[i] == '\n' && data[i + 1] == '\n') end_of_header = data + i + 2;
    const char *problem = end_of_header ? hdr_check_stream(data, size, (size_t)(end_of_header - data), (uint32_t)w,
                                                           (uint32_t)h)
                                        : "no end of header";
    if (problem) {
        log_error("%s: %s", path, problem);
        free(data);
        return BN_EINPUT;
    }
    int n = 0;
    float *px = stbi_loadf_from_memory(data, (int)size, &w, &h, &n, 4);
    free(data);
    if (!px) {
        log_error("%s: cannot decode the Radiance .hdr file: %s", path, stbi_failure_reason());
        return BN_EINPUT;
    }
    if ((res = image_alloc(out, (uint32_t)w, (uint32_t)h, path))) {
        stbi_image_free(px);
        return res;
    }
    memcpy(out->px, px, (size_t)w * (size_t)h * 4 * sizeof(float));
    stbi_image_free(px);
    info->channels = 3;
    info->had_alpha = false;
    info->envmap = IMAGE_ENVMAP_NONE;
    info->nonfinite_replaced = image_replace_nonfinite(out);
    if (info->nonfinite_replaced)
        log_warn("%s: %u NaN/Inf samples replaced by 0", path, info->nonfinite_replaced);
    return BN_OK;
}
