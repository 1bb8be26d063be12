// DWAA/DWAB pixel data. OpenEXRCore 3.1.5 (Debian 12) has no DWA decoder in C ("DWA/B decompression not yet
// implemented in C"), while OpenEXR's C++ library in the same Debian package (libopenexr-dev) has one and exports a
// C interface to it (ImfCRgbaFile.h, the RGBA interface), which bn_image links. The RGBA interface delivers
// R, G, B, A as halves (DWA's lossy channels are halves anyway) from the un-prefixed channels of the first part,
// filling a missing colour channel with 0 and a missing A with 1, as the OpenEXRCore path does.
#include <ImfCRgbaFile.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "image/image.h"
#include "image/image_internal.h"

static const struct {
    __typeof__(&ImfOpenInputFile) open;
    __typeof__(&ImfCloseInputFile) close;
    __typeof__(&ImfInputHeader) header;
    __typeof__(&ImfHeaderDataWindow) data_window;
    __typeof__(&ImfInputChannels) channels;
    __typeof__(&ImfInputSetFrameBuffer) set_frame_buffer;
    __typeof__(&ImfInputReadPixels) read_pixels;
    __typeof__(&ImfErrorMessage) error_message;
} g_imf = {ImfOpenInputFile, ImfCloseInputFile, ImfInputHeader, ImfHeaderDataWindow,
           ImfInputChannels, ImfInputSetFrameBuffer, ImfInputReadPixels, ImfErrorMessage};

bn_result exr_rgba_read(const char *path, int disp_min_x, int disp_min_y, image *out, uint32_t *nonfinite,
                        int *channel_mask)
{
    ImfInputFile *in = g_imf.open(path);
    if (!in) {
        log_error("%s: cannot read the DWA-compressed file: %s", path, g_imf.error_message());
        return BN_EINPUT;
    }
    int x0, y0, x1, y1;
    g_imf.data_window(g_imf.header(in), &x0, &y0, &x1, &y1);
    int64_t w = (int64_t)x1 - x0 + 1, h = (int64_t)y1 - y0 + 1;
    if (w < 1 || h < 1 || w > IMAGE_MAX_DIM || h > IMAGE_MAX_DIM || w * h > (int64_t)IMAGE_MAX_PIXELS) {
        log_error("%s: data window %lldx%lld out of range", path, (long long)w, (long long)h);
        g_imf.close(in);
        return BN_EINPUT;
    }
    ImfRgba *buf = bn_try_alloc((size_t)w * (size_t)h, sizeof *buf, path);
    if (!buf) {
        g_imf.close(in);
        return BN_EFAIL;
    }
    *channel_mask = g_imf.channels(in);
    // The frame buffer's base is the address of pixel (0, 0), which may lie outside the allocation; compute it
    // as an integer so that no out-of-bounds pointer arithmetic happens here (the library only touches the
    // data window).
    uintptr_t base = (uintptr_t)buf - ((uintptr_t)(intptr_t)x0 + (uintptr_t)(intptr_t)y0 * (uintptr_t)w) * sizeof *buf;
    bool ok = g_imf.set_frame_buffer(in, (ImfRgba *)base, 1, (size_t)w) && g_imf.read_pixels(in, y0, y1);
    if (!ok) {
        log_error("%s: cannot decode the DWA-compressed pixel data: %s", path, g_imf.error_message());
        g_imf.close(in);
        free(buf);
        return BN_EINPUT;
    }
    g_imf.close(in);
    for (int64_t j = 0; j < h; j++) {
        int64_t y = y0 + j - disp_min_y;
        if (y < 0 || y >= out->height) continue;
        for (int64_t i = 0; i < w; i++) {
            int64_t x = x0 + i - disp_min_x;
            if (x < 0 || x >= out->width) continue;
            const ImfRgba *p = &buf[j * w + i];
            float v[4] = {image_half_to_float(p->r), image_half_to_float(p->g), image_half_to_float(p->b),
                          image_half_to_float(p->a)};
            float *o = image_at(out, (uint32_t)x, (uint32_t)y);
            for (int c = 0; c < 4; c++) {
                if (!isfinite(v[c])) v[c] = 0, (*nonfinite)++;
                o[c] = v[c];
            }
        }
    }
    free(buf);
    return BN_OK;
}
