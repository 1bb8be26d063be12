// Image I/O: half conversions, EXR round trips (every finite half bit-exact, floats exact, layers), refusal of
// truncated, corrupted and absurd files with exactly one error line, data/display windows, .hdr through
// stb_image, the PNG tone curve against its closed form, and every shared EXR/.hdr file.
#include <dirent.h>
#include <math.h>
#include <stb_image.h>
#include <stb_image_write.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "core/util.h"
#include "image/image.h"
#include <openexr.h>

static char g_tmp[4096];

static const char *tmp_path(const char *name)
{
    static char buf[4][4200];
    static int slot;
    char *p = buf[slot++ % 4];
    snprintf(p, 4200, "%s/%s", g_tmp, name);
    return p;
}

#define TEST_RNG_SEED 0x9e3779b97f4a7c15ull
#include "test_rng.h"
static uint32_t rnd(void) { return (uint32_t)(rng_next() >> 16); }

static float bits_to_float(uint32_t u)
{
    float f;
    memcpy(&f, &u, 4);
    return f;
}
static uint32_t float_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, 4);
    return u;
}

// Loads `path` and reports the result and how many error lines the load printed.
static bn_result load_counting(const char *path, const char *layer, image *img, image_load_info *info, int *errors)
{
    int before = log_error_count();
    bn_result r = image_load(path, layer, img, info);
    *errors = log_error_count() - before;
    return r;
}

// ---- half conversions -------------------------------------------------------------------------------------------

static void test_half(void)
{
    int bad = 0;
    for (uint32_t h = 0; h < 65536; h++) {
        float f = image_half_to_float((uint16_t)h);
        bool nan = ((h >> 10) & 31) == 31 && (h & 0x3ff);
        if (nan) bad += !isnan(f) || !(image_float_to_half(f) & 0x3ff) || ((image_float_to_half(f) >> 10) & 31) != 31;
        else bad += image_float_to_half(f) != h;
        // Independent value check: (-1)^s 2^(e-15) (1 + m/1024), subnormals 2^-14 (m/1024).
        uint32_t e = (h >> 10) & 31, m = h & 0x3ff;
        if (e < 31) {
            double v = e ? ldexp(1.0 + m / 1024.0, (int)e - 15) : ldexp(m / 1024.0, -14);
            if (h & 0x8000) v = -v;
            bad += (double)f != v || (v == 0 && !!signbit(f) != !!(h & 0x8000));
        }
    }
    CHECK(bad == 0, "%d half patterns do not survive half -> float -> half or have the wrong value", bad);
    // Rounding: nearest, ties to even, overflow, underflow.
    CHECK(image_float_to_half(65504.0f) == 0x7bff);
    CHECK(image_float_to_half(65519.99f) == 0x7bff);
    CHECK(image_float_to_half(65520.0f) == 0x7c00);
    CHECK(image_float_to_half(-1e10f) == 0xfc00);
    CHECK(image_float_to_half(ldexpf(1, -24)) == 0x0001);
    CHECK(image_float_to_half(ldexpf(1, -25)) == 0x0000);     // tie between 0 and 2^-24: even
    CHECK(image_float_to_half(ldexpf(3, -25)) == 0x0002);     // tie between 1 and 2 (x 2^-24): even
    CHECK(image_float_to_half(1.0f + ldexpf(1, -11)) == 0x3c00); // tie: even mantissa 0
    CHECK(image_float_to_half(1.0f + ldexpf(3, -11)) == 0x3c02); // tie: even mantissa 2
    CHECK(image_float_to_half(ldexpf(1023, -24) + ldexpf(1, -25)) == 0x0400); // rounds up into the normals
    // Random floats in the half range: the result is a nearest half (checked against both neighbours).
    int wrong = 0;
    for (int i = 0; i < 200000; i++) {
        float f = ldexpf((float)rnd() / 4294967296.0f * 2 - 1, (int)(rnd() % 42) - 26);
        uint16_t h = image_float_to_half(f);
        double err = fabs((double)image_half_to_float(h) - f);
        for (int dlt = -1; dlt <= 1; dlt += 2) {
            uint16_t n = (uint16_t)(h + dlt);
            if ((n & 0x7fff) >= 0x7c00 || ((n ^ h) & 0x8000)) continue;
            double e2 = fabs((double)image_half_to_float(n) - f);
            if (e2 < err || (e2 == err && (h & 1))) wrong++;
        }
    }
    CHECK(wrong == 0, "%d random floats not rounded to the nearest (even) half", wrong);
}

// ---- EXR round trips --------------------------------------------------------------------------------------------

static void test_exr_roundtrip(void)
{
    // Every half bit pattern, once per channel (R: h, G: h ^ 0x8000, B: reversed order, A: h + 12345).
    image img;
    CHECK(image_alloc(&img, 256, 256, "all halves") == BN_OK);
    int nonfinite = 0;
    for (uint32_t i = 0; i < 65536; i++) {
        uint16_t pat[4] = {(uint16_t)i, (uint16_t)(i ^ 0x8000), (uint16_t)(65535 - i), (uint16_t)(i + 12345)};
        for (int c = 0; c < 4; c++) {
            img.px[4 * i + c] = image_half_to_float(pat[c]);
            nonfinite += ((pat[c] >> 10) & 31) == 31;
        }
    }
    const char *p = tmp_path("allhalves.exr");
    unlink(p);
    CHECK(exr_write(p, &img, IMAGE_PIXEL_HALF, false) == BN_OK);
    image back;
    image_load_info info;
    int errs, warns = log_warn_count();
    CHECK(load_counting(p, NULL, &back, &info, &errs) == BN_OK && errs == 0);
    CHECK(back.width == 256 && back.height == 256 && info.channels == 4 && info.had_alpha);
    CHECK(info.nonfinite_replaced == (uint32_t)nonfinite, "%u vs %d", info.nonfinite_replaced, nonfinite);
    CHECK(log_warn_count() - warns == 1, "one warning with the NaN/Inf count");
    int mismatches = 0;
    for (size_t k = 0; back.px && k < 65536 * 4; k++) {
        float a = img.px[k], b = back.px[k];
        if (isfinite(a)) mismatches += float_bits(a) != float_bits(b);
        else mismatches += float_bits(b) != 0;
    }
    CHECK(mismatches == 0, "%d of 262144 half samples not bit-exact (non-finite must read as +0)", mismatches);
    image_free(&back);

    // Floats: random finite bit patterns (denormals, +-0, the extremes), bit-exact.
    for (size_t k = 0; k < (size_t)256 * 256 * 4; k++) {
        uint32_t u;
        do u = rnd() ^ (rnd() << 16);
        while (((u >> 23) & 0xff) == 0xff);
        img.px[k] = bits_to_float(u);
    }
    img.px[0] = 0.0f, img.px[1] = -0.0f, img.px[2] = 3.4028235e38f, img.px[3] = 1e-45f;
    p = tmp_path("floats.exr");
    unlink(p);
    CHECK(exr_write(p, &img, IMAGE_PIXEL_FLOAT, false) == BN_OK);
    CHECK(load_counting(p, NULL, &back, &info, &errs) == BN_OK && errs == 0);
    mismatches = 0;
    for (size_t k = 0; back.px && k < (size_t)256 * 256 * 4; k++) mismatches += float_bits(img.px[k]) != float_bits(back.px[k]);
    CHECK(mismatches == 0, "%d float samples changed", mismatches);
    image_free(&back);

    // Existing files are not replaced unless asked; no temporary file is left behind.
    errs = log_error_count();
    CHECK(exr_write(p, &img, IMAGE_PIXEL_FLOAT, false) == BN_EINPUT && log_error_count() - errs == 1);
    CHECK(exr_write(p, &img, IMAGE_PIXEL_HALF, true) == BN_OK);
    CHECK(exr_write(tmp_path("no/such/folder.exr"), &img, IMAGE_PIXEL_HALF, true) == BN_EINPUT);
    DIR *dir = opendir(g_tmp);
    int temps = 0;
    for (struct dirent *e; dir && (e = readdir(dir));) temps += strstr(e->d_name, ".tmp.") != NULL;
    if (dir) closedir(dir);
    CHECK(temps == 0, "%d temporary files left in %s", temps, g_tmp);
    image_free(&img);

    // Several layers in one file: "" (RGBA), "diffuse" (RGB), "depth" (Y), read back by name.
    enum { W = 37, H = 23 };
    static float rgba[W * H * 4], rgb[W * H * 3], y1[W * H];
    for (int i = 0; i < W * H; i++) {
        for (int c = 0; c < 4; c++) rgba[4 * i + c] = (float)(i * 4 + c);
        for (int c = 0; c < 3; c++) rgb[3 * i + c] = -(float)(i * 3 + c) * 0.25f;
        y1[i] = (float)i * 0.5f + 1000;
    }
    exr_layer layers[3] = {{"", 4, rgba}, {"diffuse", 3, rgb}, {"depth", 1, y1}};
    p = tmp_path("layers.exr");
    unlink(p);
    CHECK(exr_write_layers(p, W, H, layers, 3, IMAGE_PIXEL_FLOAT, false) == BN_OK);
    int bad = 0;
    CHECK(load_counting(p, NULL, &back, &info, &errs) == BN_OK && info.channels == 4);
    for (int i = 0; back.px && i < W * H; i++)
        for (int c = 0; c < 4; c++) bad += back.px[4 * i + c] != rgba[4 * i + c];
    image_free(&back);
    CHECK(load_counting(p, "diffuse", &back, &info, &errs) == BN_OK && info.channels == 3 && !info.had_alpha);
    for (int i = 0; back.px && i < W * H; i++) {
        for (int c = 0; c < 3; c++) bad += back.px[4 * i + c] != rgb[3 * i + c];
        bad += back.px[4 * i + 3] != 1.0f;
    }
    image_free(&back);
    CHECK(load_counting(p, "depth", &back, &info, &errs) == BN_OK && info.channels == 1);
    for (int i = 0; back.px && i < W * H; i++)
        for (int c = 0; c < 3; c++) bad += back.px[4 * i + c] != y1[i];
    image_free(&back);
    CHECK(bad == 0, "%d layer samples wrong", bad);
    CHECK(load_counting(p, "specular", &back, &info, &errs) == BN_EINPUT && errs == 1, "missing layer: one line");
    exr_layer dup[2] = {{"a", 3, rgb}, {"a", 1, y1}};
    CHECK(exr_write_layers(tmp_path("dup.exr"), W, H, dup, 2, IMAGE_PIXEL_HALF, true) == BN_EINPUT);
}

// A file with display window (0,0)-(9,7) and data window (-2,3)-(4,12), written with OpenEXRCore directly:
// the loader must place the overlap at its offset and leave zeros elsewhere.
static void test_exr_windows(void)
{
    const char *p = tmp_path("windows.exr");
    unlink(p);
    exr_context_t ctx;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    int part;
    exr_attr_box2i_t disp = {.min = {.x = 0, .y = 0}, .max = {.x = 9, .y = 7}};
    exr_attr_box2i_t dw = {.min = {.x = -2, .y = 3}, .max = {.x = 4, .y = 12}};
    exr_attr_v2f_t swc = {.x = 0, .y = 0};
    bool ok = exr_start_write(&ctx, p, EXR_WRITE_FILE_DIRECTLY, &init) == 0 &&
              exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part) == 0 &&
              exr_initialize_required_attr(ctx, part, &disp, &dw, 1, &swc, 1, EXR_LINEORDER_INCREASING_Y,
                                           EXR_COMPRESSION_NONE) == 0 &&
              exr_add_channel(ctx, part, "G", EXR_PIXEL_FLOAT, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1) == 0 &&
              exr_add_channel(ctx, part, "R", EXR_PIXEL_FLOAT, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1) == 0 &&
              exr_add_channel(ctx, part, "B", EXR_PIXEL_FLOAT, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1) == 0 &&
              exr_write_header(ctx) == 0;
    // Value of file pixel (x, y): R = x, G = y, B = 1.
    float row[3][7];
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    for (int y = 3; ok && y <= 12; y++) {
        exr_chunk_info_t ci;
        ok = exr_write_scanline_chunk_info(ctx, part, y, &ci) == 0 &&
             (y == 3 ? exr_encoding_initialize(ctx, part, &ci, &enc) : exr_encoding_update(ctx, part, &ci, &enc)) == 0;
        for (int x = 0; x < 7; x++) row[0][x] = (float)(x - 2), row[1][x] = (float)y, row[2][x] = 1;
        for (int c = 0; ok && c < enc.channel_count; c++) {
            int k = enc.channels[c].channel_name[0] == 'R' ? 0 : enc.channels[c].channel_name[0] == 'G' ? 1 : 2;
            enc.channels[c].encode_from_ptr = (const uint8_t *)row[k];
            enc.channels[c].user_pixel_stride = 4;
            enc.channels[c].user_line_stride = 28;
            enc.channels[c].user_bytes_per_element = 4;
            enc.channels[c].user_data_type = EXR_PIXEL_FLOAT;
        }
        if (ok && y == 3) ok = exr_encoding_choose_default_routines(ctx, part, &enc) == 0;
        if (ok) ok = exr_encoding_run(ctx, part, &enc) == 0;
    }
    exr_encoding_destroy(ctx, &enc);
    ok = exr_finish(&ctx) == 0 && ok;
    CHECK(ok, "could not write the windowed test file");
    image img;
    image_load_info info;
    int errs;
    CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && errs == 0);
    CHECK(img.width == 10 && img.height == 8);
    int bad = 0;
    for (uint32_t y = 0; img.px && y < img.height; y++) {
        for (uint32_t x = 0; x < img.width; x++) {
            const float *o = image_at(&img, x, y);
            bool in = x <= 4 && y >= 3; // overlap of (-2,3)-(4,12) with (0,0)-(9,7)
            if (in) bad += o[0] != (float)x || o[1] != (float)y || o[2] != 1 || o[3] != 1;
            else bad += o[0] != 0 || o[1] != 0 || o[2] != 0 || o[3] != 0;
        }
    }
    CHECK(bad == 0, "%d texels misplaced", bad);
    image_free(&img);
}

static bool write_bytes(const char *path, const uint8_t *data, size_t n)
{
    FILE *f = fopen(path, "wb");
    if (!f) return false;
    bool ok = fwrite(data, 1, n, f) == n;
    return fclose(f) == 0 && ok;
}

// Truncations and corruptions of a written ZIP file; absurd header sizes.
static void test_exr_bad_files(void)
{
    image img;
    CHECK(image_alloc(&img, 64, 48, "bad") == BN_OK);
    for (size_t k = 0; k < (size_t)64 * 48 * 4; k++) img.px[k] = (float)(rnd() % 1000) / 37.0f;
    const char *good = tmp_path("good.exr"), *bad = tmp_path("bad.exr");
    unlink(good);
    CHECK(exr_write(good, &img, IMAGE_PIXEL_HALF, false) == BN_OK);
    image_free(&img);
    uint8_t *data;
    size_t size;
    CHECK(file_read_all(good, 1 << 24, &data, &size) == BN_OK);
    if (!data) return;

    // Where the chunks' compressed data lies (from OpenEXR itself, on the intact file).
    uint64_t payload_lo = size, payload_hi = 0;
    exr_context_t ctx;
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    if (exr_start_read(&ctx, good, &init) == 0) {
        for (int y = 0; y < 48; y += 16) {
            exr_chunk_info_t ci;
            if (exr_read_scanline_chunk_info(ctx, 0, y, &ci) != 0) continue;
            if (ci.data_offset < payload_lo) payload_lo = ci.data_offset;
            if (ci.data_offset + ci.packed_size > payload_hi) payload_hi = ci.data_offset + ci.packed_size;
        }
        exr_finish(&ctx);
    }
    CHECK(payload_lo < payload_hi && payload_hi <= size);

    int fails = 0, tested = 0;
    image out;
    int errs;
    for (size_t len = 0; len < size; len += len < 64 ? 1 : 7) {
        write_bytes(bad, data, len);
        bn_result r = load_counting(bad, NULL, &out, NULL, &errs);
        tested++;
        if (r != BN_EINPUT || errs != 1 || out.px) fails++;
        image_free(&out);
    }
    CHECK(fails == 0, "%d of %d truncations not refused with exactly one error line", fails, tested);

    uint8_t *copy = bn_xmalloc(size);
    int wrong = 0, payload_hits = 0, ok_loads = 0;
    tested = 0;
    for (int trial = 0; trial < 400; trial++) {
        memcpy(copy, data, size);
        size_t at = rnd() % size;
        if (trial % 2) at = payload_lo + rnd() % (payload_hi - payload_lo); // half of them inside pixel data
        copy[at] ^= (uint8_t)(1 + rnd() % 255);
        write_bytes(bad, copy, size);
        bn_result r = load_counting(bad, NULL, &out, NULL, &errs);
        tested++;
        bool in_payload = at >= payload_lo && at < payload_hi;
        payload_hits += in_payload;
        if (r == BN_OK) ok_loads++;
        if (!((r == BN_OK && errs == 0) || (r == BN_EINPUT && errs == 1))) wrong++;
        else if (in_payload && r != BN_EINPUT) wrong++; // zlib's Adler-32 catches any change of the deflate stream
        image_free(&out);
    }
    CHECK(wrong == 0, "%d of %d corruptions: not (OK, 0 errors) / (EINPUT, 1 error), or a damaged payload read", wrong,
          tested);
    printf("corruption: %d trials, %d in pixel data, %d loaded (header bytes that do not matter)\n", tested,
           payload_hits, ok_loads);

    // Absurd sizes: patch the dataWindow and displayWindow boxes of the header.
    const char *attrs[2] = {"dataWindow", "displayWindow"};
    int32_t huge[3][4] = {{0, 0, 99999, 99999}, {0, 0, 16384, 0}, {-2000000000, 0, 2000000000, 10}};
    for (int h = 0; h < 3; h++) {
        memcpy(copy, data, size);
        for (int a = 0; a < 2; a++) {
            for (size_t i = 0; i + 40 < size; i++) {
                size_t n = strlen(attrs[a]);
                if (memcmp(copy + i, attrs[a], n + 1) == 0 && memcmp(copy + i + n + 1, "box2i", 6) == 0) {
                    memcpy(copy + i + n + 1 + 6 + 4, huge[h], 16);
                    break;
                }
            }
        }
        write_bytes(bad, copy, size);
        CHECK(load_counting(bad, NULL, &out, NULL, &errs) == BN_EINPUT && errs == 1 && !out.px, "absurd size %d", h);
        image_free(&out);
    }
    free(copy);
    free(data);

    // Not an image at all, empty, missing, a folder.
    write_bytes(bad, (const uint8_t *)"hello", 5);
    CHECK(load_counting(bad, NULL, &out, NULL, &errs) == BN_EINPUT && errs == 1);
    write_bytes(bad, (const uint8_t *)"", 0);
    CHECK(load_counting(bad, NULL, &out, NULL, &errs) == BN_EINPUT && errs == 1);
    CHECK(load_counting(tmp_path("missing.exr"), NULL, &out, NULL, &errs) == BN_EINPUT && errs == 1);
    CHECK(load_counting(g_tmp, NULL, &out, NULL, &errs) == BN_EINPUT && errs == 1);
    unlink(bad);
}

// ---- .hdr ---------------------------------------------------------------------------------------------------------

static void test_hdr(void)
{
    enum { W = 64, H = 40 };
    static float rgb[W * H * 3];
    for (int i = 0; i < W * H * 3; i++) rgb[i] = (float)(1 + rnd() % 10000) / 100.0f;
    const char *p = tmp_path("test.hdr"), *bad = tmp_path("bad.hdr");
    CHECK(stbi_write_hdr(p, W, H, 3, rgb) != 0);
    image img;
    image_load_info info;
    int errs;
    CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && errs == 0 && img.width == W && img.height == H);
    double worst = 0;
    for (int i = 0; img.px && i < W * H; i++) {
        float mx = fmaxf(rgb[3 * i], fmaxf(rgb[3 * i + 1], rgb[3 * i + 2]));
        for (int c = 0; c < 3; c++) worst = fmax(worst, fabs(img.px[4 * i + c] - rgb[3 * i + c]) / mx);
        worst += img.px[4 * i + 3] != 1.0f; // A = 1
    }
    // RGBE: a shared 8-bit exponent 2^e above the largest component, 8-bit mantissas truncated by the writer:
    // error below 2^e / 256 <= 2/256 of the largest component.
    CHECK(worst < 1.0 / 128, "RGBE round trip error %.3g of the pixel maximum", worst);
    image_free(&img);
    uint8_t *data;
    size_t size;
    CHECK(file_read_all(p, 1 << 24, &data, &size) == BN_OK);
    int fails = 0, tested = 0;
    for (size_t len = 0; data && len < size; len += len < 80 ? 1 : 13) {
        write_bytes(bad, data, len);
        bn_result r = load_counting(bad, NULL, &img, NULL, &errs);
        fails += r != BN_EINPUT || errs != 1 || img.px;
        image_free(&img);
        tested++;
    }
    CHECK(fails == 0, "%d of %d .hdr truncations not refused with one error line", fails, tested);
    free(data);
    const char *absurd = "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 100000 +X 100000\n";
    write_bytes(bad, (const uint8_t *)absurd, strlen(absurd));
    CHECK(load_counting(bad, NULL, &img, NULL, &errs) == BN_EINPUT && errs == 1, "absurd .hdr size refused");
    CHECK(load_counting(p, "layer", &img, NULL, &errs) == BN_EINPUT && errs == 1, ".hdr has no layers");
    unlink(bad);
}

// ---- PNG preview --------------------------------------------------------------------------------------------------

static uint8_t closed_form(double x, double ev)
{
    x *= pow(2.0, ev);
    if (x < 0) x = 0;
    double y = x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14);
    y = y < 0 ? 0 : y > 1 ? 1 : y;
    double v = y <= 0.0031308 ? 12.92 * y : 1.055 * pow(y, 1 / 2.4) - 0.055;
    double code = floor(255 * v + 0.5);
    return (uint8_t)(code < 0 ? 0 : code > 255 ? 255 : code);
}

static void test_png(void)
{
    int off1 = 0, off2 = 0, n = 0;
    for (int i = 0; i < 100000; i++) {
        float rgb[3] = {ldexpf((float)rnd() / 4294967296.0f, (int)(rnd() % 24) - 16), (float)rnd() / 4294967296.0f * 4,
                        -(float)(rnd() % 100) / 50.0f};
        float ev = (float)((int)(rnd() % 9) - 4) * 0.5f;
        uint8_t out[3];
        tonemap_pixel(rgb, ev, out);
        for (int c = 0; c < 3; c++) {
            int d = abs((int)out[c] - (int)closed_form(rgb[c], ev));
            off1 += d == 1, off2 += d > 1, n++;
        }
    }
    // float vs double can only disagree at a rounding boundary of the 8-bit code.
    CHECK(off2 == 0 && off1 < n / 1000, "tone curve: %d codes off by 1, %d by more, of %d", off1, off2, n);
    uint8_t o[3];
    tonemap_pixel((float[3]){0, 0, 0}, 0, o);
    CHECK(o[0] == 0 && o[1] == 0 && o[2] == 0);
    tonemap_pixel((float[3]){1e30f, 1e30f, 1e30f}, 0, o);
    CHECK(o[0] == 255 && o[1] == 255 && o[2] == 255);
    tonemap_pixel((float[3]){NAN, 0.5f, 0.5f}, 0, o);
    CHECK(o[0] == 255 && o[1] == 0 && o[2] == 255, "NaN -> magenta");
    tonemap_pixel((float[3]){0.5f, INFINITY, 0.5f}, 0, o);
    CHECK(o[0] == 255 && o[1] == 0 && o[2] == 255, "Inf -> magenta");
    tonemap_pixel((float[3]){-5, -0.01f, -1e30f}, 0, o);
    CHECK(o[0] == 0 && o[1] == 0 && o[2] == 0, "negative -> black");
    // f(0.18) at EV 0: ACES fit 0.086724 / 0.324932 = 0.26690, sRGB 0.55348, 255 x = 141.1 -> 141.
    tonemap_pixel((float[3]){0.18f, 0.18f, 0.18f}, 0, o);
    CHECK(o[0] == closed_form(0.18, 0) && o[0] == 141, "0.18 -> %d", o[0]);

    image img;
    CHECK(image_alloc(&img, 33, 17, "png") == BN_OK);
    for (size_t k = 0; k < (size_t)33 * 17 * 4; k++) img.px[k] = (float)(k % 97) / 20.0f;
    img.px[4 * 5 + 1] = NAN;
    const char *p = tmp_path("preview.png");
    unlink(p);
    CHECK(png_write_preview(p, &img, 0.5f, false) == BN_OK);
    int errs = log_error_count();
    CHECK(png_write_preview(p, &img, 0.5f, false) == BN_EINPUT && log_error_count() - errs == 1, "no overwrite");
    int w, h, comp;
    uint8_t *px = stbi_load(p, &w, &h, &comp, 3);
    CHECK(px && w == 33 && h == 17);
    int bad = 0;
    for (int i = 0; px && i < 33 * 17; i++) {
        uint8_t want[3];
        tonemap_pixel(img.px + 4 * i, 0.5f, want);
        bad += memcmp(px + 3 * i, want, 3) != 0;
    }
    CHECK(bad == 0, "%d PNG pixels differ from tonemap_pixel", bad);
    CHECK(px && px[15] == 255 && px[16] == 0 && px[17] == 255, "NaN pixel is magenta");
    stbi_image_free(px);
    image_free(&img);
}

// ---- shared files -------------------------------------------------------------------------------------------------

static void test_shared_files(void)
{
    const char *exr_dir = test_shared_or_skip("exr"), *env_dir = test_shared_or_skip("env");
    const char *dirs[2] = {exr_dir, env_dir};
    int loaded = 0;
    for (int d = 0; d < 2; d++) {
        if (!dirs[d]) continue;
        DIR *dir = opendir(dirs[d]);
        for (struct dirent *e; dir && (e = readdir(dir));) {
            if (!path_has_extension(e->d_name, ".exr") && !path_has_extension(e->d_name, ".hdr")) continue;
            char path[8192];
            snprintf(path, sizeof path, "%s/%s", dirs[d], e->d_name);
            image img;
            image_load_info info;
            int errs;
            double t0 = time_now_s();
            bn_result r = load_counting(path, NULL, &img, &info, &errs);
            double ms = 1e3 * (time_now_s() - t0);
            CHECK(r == BN_OK && errs == 0, "%s does not load", e->d_name);
            if (r) continue;
            loaded++;
            int nonfinite = 0;
            for (size_t k = 0; k < (size_t)img.width * img.height * 4; k++) nonfinite += !isfinite(img.px[k]);
            CHECK(nonfinite == 0, "%s: %d non-finite samples left", e->d_name, nonfinite);
            printf("  %-32s %5ux%-5u ch %d envmap %d nonfinite %-6u %7.1f ms\n", e->d_name, img.width, img.height,
                   info.channels, (int)info.envmap, info.nonfinite_replaced, ms);
            image_free(&img);
        }
        if (dir) closedir(dir);
    }
    CHECK(loaded > 0);

    image img;
    image_load_info info;
    int errs, warns;
    const char *p;
    if ((p = test_shared("exr/GoldenGate.exr"))) { // tiled, PIZ
        CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && img.width == 1262 && img.height == 860);
        image_free(&img);
    }
    if ((p = test_shared("exr/t09.exr"))) { // data window (0,0)-(399,299) entirely left of display (400,0)-(599,299)
        warns = log_warn_count();
        CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && img.width == 200 && img.height == 300);
        int nonzero = 0;
        for (size_t k = 0; img.px && k < (size_t)200 * 300 * 4; k++) nonzero += img.px[k] != 0;
        CHECK(nonzero == 0 && log_warn_count() - warns == 1, "t09: empty display window, one warning");
        image_free(&img);
    }
    if ((p = test_shared("exr/BrightRingsNanInf.exr"))) {
        warns = log_warn_count();
        CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && info.nonfinite_replaced > 0);
        CHECK(log_warn_count() - warns == 1, "one warning with the count");
        image_free(&img);
    }
    if ((p = test_shared("exr/AllHalfValues.exr"))) {
        // Every finite half value must appear (as a float that converts back to it); the 2048 NaN/Inf patterns
        // per channel are replaced by 0.
        CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && info.nonfinite_replaced == 3 * 2048,
              "%u non-finite", info.nonfinite_replaced);
        static uint8_t seen[65536];
        memset(seen, 0, sizeof seen);
        for (size_t k = 0; img.px && k < (size_t)img.width * img.height * 4; k++)
            if (k % 4 != 3) seen[image_float_to_half(img.px[k])] = 1;
        int missing = 0;
        for (uint32_t h = 0; h < 65536; h++) missing += ((h >> 10) & 31) != 31 && !seen[h];
        CHECK(missing == 0, "%d finite half values missing from AllHalfValues", missing);
        image_free(&img);
    }
    if ((p = test_shared("exr/WideFloatRange.exr"))) { // a single G channel
        CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK);
        int nonzero_rb = 0;
        for (size_t k = 0; img.px && k < (size_t)img.width * img.height; k++)
            nonzero_rb += img.px[4 * k] != 0 || img.px[4 * k + 2] != 0;
        CHECK(nonzero_rb == 0, "missing R, B read as 0");
        image_free(&img);
    }
    if ((p = test_shared("env/blender_city.exr"))) { // DWAB floats, a small sun of ~34000 (data/README.md)
        CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && img.width == 1024 && img.height == 512);
        float peak = 0;
        for (size_t k = 0; img.px && k < (size_t)1024 * 512; k++) peak = fmaxf(peak, img.px[4 * k + 1]);
        CHECK(peak > 30000 && peak < 40000, "blender_city peak %g", peak);
        image_free(&img);
    }
    if ((p = test_shared("env/polyhaven_sky_512.exr"))) { // DWAB through OpenEXR's C++ decoder: damaged copies
        uint8_t *data, *copy;
        size_t size;
        CHECK(file_read_all(p, 1 << 24, &data, &size) == BN_OK);
        const char *bad = tmp_path("bad_dwa.exr");
        int wrong = 0, n = 0;
        for (size_t len = 0; data && len < size; len += 1 + size / 23, n++) {
            write_bytes(bad, data, len);
            bn_result r = load_counting(bad, NULL, &img, NULL, &errs);
            wrong += r != BN_EINPUT || errs != 1;
            image_free(&img);
        }
        copy = data ? bn_xmalloc(size) : NULL;
        for (int trial = 0; copy && trial < 40; trial++, n++) {
            memcpy(copy, data, size);
            copy[rnd() % size] ^= (uint8_t)(1 + rnd() % 255);
            write_bytes(bad, copy, size);
            bn_result r = load_counting(bad, NULL, &img, NULL, &errs);
            wrong += !((r == BN_OK && errs == 0) || (r == BN_EINPUT && errs == 1));
            image_free(&img);
        }
        CHECK(wrong == 0, "%d of %d damaged DWAB files not handled with one line", wrong, n);
        free(copy);
        free(data);
        unlink(bad);
    }
    if ((p = test_shared("env/OrientationCube.exr"))) {
        CHECK(load_counting(p, NULL, &img, &info, &errs) == BN_OK && img.width == 512 && img.height == 3072 &&
              info.envmap == IMAGE_ENVMAP_CUBE);
        image_free(&img);
    }
}

// With the argument "shared" (the ctest entry test_image_shared): the shared files only, skipped when absent.
int main(int argc, char **argv)
{
    snprintf(g_tmp, sizeof g_tmp, "%s/test_image", BOUNCE_TEST_TMP);
    mkdir(BOUNCE_TEST_TMP, 0755);
    mkdir(g_tmp, 0755);
    if (test_shared_part(argc, argv)) {
        test_shared_files();
        return check_report();
    }
    test_half();
    test_exr_roundtrip();
    test_exr_windows();
    test_exr_bad_files();
    test_hdr();
    test_png();
    return check_report();
}
