// EXR read and write through OpenEXR's C API (OpenEXRCore 3.1).
//
// Reading: every chunk of level (0, 0) is read and decoded by OpenEXR's default routines into planar scratch
// buffers in the file's own sample type, then converted here (half -> float bit-exact, uint -> float) into the
// RGBA output, which covers the display window. Errors: OpenEXR reports through a per-context callback that
// by default prints to stderr; ours only remembers the first message, and the one line we log names the file
// and includes it.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "image/image.h"
#include "image/image_internal.h"
#include <openexr.h>

// Largest tile we accept (a safety check against corrupt headers; OpenEXR files use 32..256 in practice).
#define EXR_MAX_TILE 4096

static _Thread_local char t_exr_msg[512];

static void exr_capture_error(exr_const_context_t ctxt, exr_result_t code, const char *msg)
{
    (void)ctxt;
    if (!t_exr_msg[0]) snprintf(t_exr_msg, sizeof t_exr_msg, "%s", msg ? msg : exr_get_default_error_message(code));
}

static const char *exr_msg(exr_result_t rv)
{
    return t_exr_msg[0] ? t_exr_msg : exr_get_default_error_message(rv);
}

static exr_context_initializer_t exr_initializer(void)
{
    // The global defaults combine with the per-context values (the smaller wins, openexr_base.h).
    exr_set_default_maximum_image_size((int)IMAGE_MAX_DIM, (int)IMAGE_MAX_DIM);
    exr_set_default_maximum_tile_size(EXR_MAX_TILE, EXR_MAX_TILE);
    exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
    init.error_handler_fn = exr_capture_error;
    init.max_image_width = init.max_image_height = (int)IMAGE_MAX_DIM;
    init.max_tile_width = init.max_tile_height = EXR_MAX_TILE;
    return init;
}

// ---- reading -------------------------------------------------------------------------------------------------

enum { CH_R, CH_G, CH_B, CH_A, CH_Y, CH_COUNT };
static const char *const k_base_names[CH_COUNT] = {"R", "G", "B", "A", "Y"};

typedef struct exr_selection {
    const exr_attr_chlist_entry_t *ch[CH_COUNT]; // NULL = absent
    int found;                                    // how many of R, G, B, Y are present (A does not count)
} exr_selection;

// Does channel `name` belong to layer `prefix` ("" = no prefix)? Then *base is the part after the last '.'.
static bool channel_in_layer(const char *name, const char *prefix, const char **base)
{
    const char *dot = strrchr(name, '.');
    size_t plen = dot ? (size_t)(dot - name) : 0, llen = strlen(prefix);
    if (!dot && llen) return false;
    if (dot && (plen != llen || strncmp(name, prefix, llen) != 0)) return false;
    *base = dot ? dot + 1 : name;
    return true;
}

static void select_channels(const exr_attr_chlist_t *cl, const char *prefix, exr_selection *sel)
{
    memset(sel, 0, sizeof *sel);
    for (int i = 0; i < cl->num_channels; i++) {
        const char *base;
        if (!channel_in_layer(cl->entries[i].name.str, prefix, &base)) continue;
        for (int k = 0; k < CH_COUNT; k++)
            if (strcmp(base, k_base_names[k]) == 0) sel->ch[k] = &cl->entries[i];
    }
    for (int k = 0; k < CH_COUNT; k++)
        if (sel->ch[k] && k != CH_A) sel->found++;
}

static bool layer_has(const exr_attr_chlist_t *cl, const char *prefix, const char *base_name)
{
    for (int i = 0; i < cl->num_channels; i++) {
        const char *base;
        if (channel_in_layer(cl->entries[i].name.str, prefix, &base) && strcmp(base, base_name) == 0) return true;
    }
    return false;
}

// The layers of a part, for the error message when a layer is not found.
static void list_layers(const exr_attr_chlist_t *cl, char *out, size_t cap)
{
    out[0] = 0;
    size_t used = 0;
    for (int i = 0; i < cl->num_channels; i++) {
        const char *name = cl->entries[i].name.str, *dot = strrchr(name, '.');
        int plen = dot ? (int)(dot - name) : 0;
        bool seen = false;
        for (int j = 0; j < i && !seen; j++) {
            const char *n2 = cl->entries[j].name.str, *d2 = strrchr(n2, '.');
            int l2 = d2 ? (int)(d2 - n2) : 0;
            seen = l2 == plen && strncmp(name, n2, (size_t)plen) == 0;
        }
        if (seen) continue;
        int n = snprintf(out + used, cap - used, "%s'%.*s'", used ? ", " : "", plen, name);
        if (n < 0 || (size_t)n >= cap - used) break;
        used += (size_t)n;
    }
}

static float sample_to_float(const uint8_t *p, uint16_t type)
{
    if (type == EXR_PIXEL_HALF) {
        uint16_t h;
        memcpy(&h, p, 2);
        return image_half_to_float(h);
    }
    if (type == EXR_PIXEL_FLOAT) {
        float f;
        memcpy(&f, p, 4);
        return f;
    }
    uint32_t u;
    memcpy(&u, p, 4);
    return (float)u;
}

static int type_bytes(exr_pixel_type_t t) { return t == EXR_PIXEL_HALF ? 2 : 4; }

typedef struct exr_reader {
    const char *path;
    exr_context_t ctx;
    int part;
    exr_selection sel;
    exr_attr_box2i_t dw, disp;
    exr_decode_pipeline_t dec;
    bool dec_init;
    uint8_t *scratch;       // CH_COUNT planes of max_chunk_pixels * 4 bytes
    uint64_t max_chunk_pixels;
    image *out;
    uint32_t nonfinite;
} exr_reader;

static bn_result exr_fail(exr_reader *r, exr_result_t rv, const char *what)
{
    log_error("%s: %s: %s", r->path, what, exr_msg(rv));
    return BN_EINPUT;
}

// Decodes one chunk whose top-left pixel is (x0, y0) in file pixel coordinates and stores it in the output.
static bn_result exr_read_chunk_into(exr_reader *r, const exr_chunk_info_t *ci, int64_t x0, int64_t y0)
{
    uint64_t pixels = (uint64_t)(ci->width > 0 ? ci->width : 0) * (uint64_t)(ci->height > 0 ? ci->height : 0);
    if (ci->width <= 0 || ci->height <= 0 || pixels > r->max_chunk_pixels) {
        log_error("%s: corrupt chunk %d (size %dx%d)", r->path, ci->idx, ci->width, ci->height);
        return BN_EINPUT;
    }
    exr_result_t rv = r->dec_init ? exr_decoding_update(r->ctx, r->part, ci, &r->dec)
                                  : exr_decoding_initialize(r->ctx, r->part, ci, &r->dec);
    if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot decode chunk");
    uint8_t *plane[CH_COUNT] = {0};
    for (int c = 0; c < r->dec.channel_count; c++) {
        exr_coding_channel_info_t *ch = &r->dec.channels[c];
        ch->decode_to_ptr = NULL;
        for (int k = 0; k < CH_COUNT; k++) {
            if (!r->sel.ch[k] || strcmp(ch->channel_name, r->sel.ch[k]->name.str) != 0) continue;
            if (ch->width != ci->width || ch->height != ci->height) {
                log_error("%s: corrupt chunk %d (channel %s is %dx%d in a %dx%d chunk)", r->path, ci->idx,
                          ch->channel_name, ch->width, ch->height, ci->width, ci->height);
                return BN_EINPUT;
            }
            plane[k] = r->scratch + (size_t)k * r->max_chunk_pixels * 4;
            ch->decode_to_ptr = plane[k];
            ch->user_bytes_per_element = ch->bytes_per_element;
            ch->user_data_type = ch->data_type;
            ch->user_pixel_stride = ch->bytes_per_element;
            ch->user_line_stride = ch->bytes_per_element * ch->width;
        }
    }
    if (!r->dec_init) {
        rv = exr_decoding_choose_default_routines(r->ctx, r->part, &r->dec);
        if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot decode chunk");
        r->dec_init = true;
    }
    rv = exr_decoding_run(r->ctx, r->part, &r->dec);
    if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot decode pixel data");

    uint16_t type[CH_COUNT] = {0};
    int bytes[CH_COUNT] = {0};
    for (int k = 0; k < CH_COUNT; k++)
        if (r->sel.ch[k]) type[k] = (uint16_t)r->sel.ch[k]->pixel_type, bytes[k] = type_bytes(r->sel.ch[k]->pixel_type);
    bool grey = !r->sel.ch[CH_R] && !r->sel.ch[CH_G] && !r->sel.ch[CH_B];
    for (int j = 0; j < ci->height; j++) {
        int64_t y = y0 + j - r->disp.min.y;
        if (y < 0 || y >= r->out->height) continue;
        for (int i = 0; i < ci->width; i++) {
            int64_t x = x0 + i - r->disp.min.x;
            if (x < 0 || x >= r->out->width) continue;
            size_t s = (size_t)j * (size_t)ci->width + (size_t)i;
            float v[CH_COUNT] = {0, 0, 0, 1, 0};
            for (int k = 0; k < CH_COUNT; k++) {
                if (!plane[k]) continue;
                float f = sample_to_float(plane[k] + s * (size_t)bytes[k], type[k]);
                if (!isfinite(f)) {
                    f = 0.0f;
                    r->nonfinite++;
                }
                v[k] = f;
            }
            float *o = image_at(r->out, (uint32_t)x, (uint32_t)y);
            if (grey) o[0] = o[1] = o[2] = v[CH_Y];
            else o[0] = v[CH_R], o[1] = v[CH_G], o[2] = v[CH_B];
            o[3] = v[CH_A];
        }
    }
    return BN_OK;
}

// Picks the part and channel prefix for `layer` (see image.h). Logs and returns BN_EINPUT when there is none.
static bn_result exr_choose_layer(exr_reader *r, const char *layer, char *prefix, size_t cap)
{
    int parts = 0;
    exr_result_t rv = exr_get_count(r->ctx, &parts);
    if (rv != EXR_ERR_SUCCESS || parts < 1) return exr_fail(r, rv, "no image parts");
    const exr_attr_chlist_t *cl;
    if (layer && *layer) {
        for (int p = 0; p < parts; p++) { // a part named like the layer, with un-prefixed channels
            const char *name = NULL;
            if (exr_get_name(r->ctx, p, &name) != EXR_ERR_SUCCESS || !name || strcmp(name, layer) != 0) continue;
            if (exr_get_channels(r->ctx, p, &cl) != EXR_ERR_SUCCESS) continue;
            select_channels(cl, "", &r->sel);
            if (r->sel.found) {
                r->part = p;
                prefix[0] = 0;
                return BN_OK;
            }
        }
        for (int p = 0; p < parts; p++) { // channels "<layer>.R" etc.
            if (exr_get_channels(r->ctx, p, &cl) != EXR_ERR_SUCCESS) continue;
            select_channels(cl, layer, &r->sel);
            if (r->sel.found) {
                r->part = p;
                snprintf(prefix, cap, "%s", layer);
                return BN_OK;
            }
        }
        char list[512] = "";
        if (exr_get_channels(r->ctx, 0, &cl) == EXR_ERR_SUCCESS) list_layers(cl, list, sizeof list);
        t_exr_msg[0] = 0;
        log_error("%s: no layer '%s' with R, G, B or Y channels (layers in part 0: %s)", r->path, layer, list);
        return BN_EINPUT;
    }
    rv = exr_get_channels(r->ctx, 0, &cl);
    if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot read the channel list");
    r->part = 0;
    prefix[0] = 0;
    select_channels(cl, "", &r->sel);
    if (r->sel.found) return BN_OK;
    for (int i = 0; i < cl->num_channels; i++) { // the first layer (channels are sorted by name)
        const char *name = cl->entries[i].name.str, *dot = strrchr(name, '.');
        if (!dot) continue;
        snprintf(prefix, cap, "%.*s", (int)(dot - name), name);
        select_channels(cl, prefix, &r->sel);
        if (r->sel.found) {
            log_verbose("%s: no un-prefixed R, G, B or Y channels; reading layer '%s'", r->path, prefix);
            return BN_OK;
        }
    }
    log_error("%s: no R, G, B or Y channels", r->path);
    return BN_EINPUT;
}

static int64_t box_w(exr_attr_box2i_t b) { return (int64_t)b.max.x - b.min.x + 1; }
static int64_t box_h(exr_attr_box2i_t b) { return (int64_t)b.max.y - b.min.y + 1; }

// The selected channels can be read: not luminance/chroma, not subsampled, a known sample type.
static bn_result exr_check_channels(const exr_reader *r, const exr_attr_chlist_t *cl, const char *prefix)
{
    if (!r->sel.ch[CH_R] && !r->sel.ch[CH_G] && !r->sel.ch[CH_B] &&
        (layer_has(cl, prefix, "RY") || layer_has(cl, prefix, "BY"))) {
        log_error("%s: luminance/chroma images (Y, RY, BY channels) are not supported", r->path);
        return BN_EINPUT;
    }
    for (int k = 0; k < CH_COUNT; k++) {
        const exr_attr_chlist_entry_t *e = r->sel.ch[k];
        if (!e) continue;
        if (e->x_sampling != 1 || e->y_sampling != 1) {
            log_error("%s: channel %s is subsampled (%d x %d), which is not supported", r->path, e->name.str,
                      e->x_sampling, e->y_sampling);
            return BN_EINPUT;
        }
        if (e->pixel_type != EXR_PIXEL_HALF && e->pixel_type != EXR_PIXEL_FLOAT && e->pixel_type != EXR_PIXEL_UINT) {
            log_error("%s: channel %s has an unknown sample type %d", r->path, e->name.str, (int)e->pixel_type);
            return BN_EINPUT;
        }
    }
    return BN_OK;
}

// The data and display windows (within the size limits) and the envmap attribute.
static bn_result exr_read_windows(exr_reader *r, image_load_info *info)
{
    exr_result_t rv;
    if ((rv = exr_get_data_window(r->ctx, r->part, &r->dw)) != EXR_ERR_SUCCESS ||
        (rv = exr_get_display_window(r->ctx, r->part, &r->disp)) != EXR_ERR_SUCCESS)
        return exr_fail(r, rv, "cannot read the data/display window");
    int64_t dispw = box_w(r->disp), disph = box_h(r->disp), dataw = box_w(r->dw), datah = box_h(r->dw);
    if (dispw < 1 || disph < 1 || dispw > IMAGE_MAX_DIM || disph > IMAGE_MAX_DIM ||
        dispw * disph > (int64_t)IMAGE_MAX_PIXELS || dataw < 1 || datah < 1 || dataw > IMAGE_MAX_DIM ||
        datah > IMAGE_MAX_DIM || dataw * datah > (int64_t)IMAGE_MAX_PIXELS) {
        log_error("%s: image size out of range: display window %lldx%lld, data window %lldx%lld (limit %u per side, "
                  "%u pixels)",
                  r->path, (long long)dispw, (long long)disph, (long long)dataw, (long long)datah, IMAGE_MAX_DIM,
                  IMAGE_MAX_PIXELS);
        return BN_EINPUT;
    }
    exr_envmap_t em;
    if (exr_attr_get_envmap(r->ctx, r->part, "envmap", &em) == EXR_ERR_SUCCESS)
        info->envmap = em == EXR_ENVMAP_CUBE ? IMAGE_ENVMAP_CUBE : em == EXR_ENVMAP_LATLONG ? IMAGE_ENVMAP_LATLONG
                                                                                          : IMAGE_ENVMAP_NONE;
    t_exr_msg[0] = 0; // an absent optional attribute may have reported an error
    return BN_OK;
}

// Every chunk of level 0 into the image (tiles row by row, or scanline blocks).
static bn_result exr_read_chunks(exr_reader *r, exr_storage_t storage, uint32_t tile_w, uint32_t tile_h, int32_t lines)
{
    exr_result_t rv;
    bn_result res;
    int64_t dataw = box_w(r->dw), datah = box_h(r->dw);
    exr_chunk_info_t ci;
    if (storage == EXR_STORAGE_TILED) {
        int64_t ntx = (dataw + tile_w - 1) / tile_w, nty = (datah + tile_h - 1) / tile_h;
        for (int64_t ty = 0; ty < nty; ty++) {
            for (int64_t tx = 0; tx < ntx; tx++) {
                rv = exr_read_tile_chunk_info(r->ctx, r->part, (int)tx, (int)ty, 0, 0, &ci);
                if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot read tile");
                res = exr_read_chunk_into(r, &ci, r->dw.min.x + tx * tile_w, r->dw.min.y + ty * tile_h);
                if (res) return res;
            }
        }
    } else {
        for (int64_t y = r->dw.min.y; y <= r->dw.max.y; y += lines) {
            rv = exr_read_scanline_chunk_info(r->ctx, r->part, (int)y, &ci);
            if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot read scanlines");
            res = exr_read_chunk_into(r, &ci, r->dw.min.x, ci.start_y);
            if (res) return res;
        }
    }
    return BN_OK;
}

static bn_result exr_read_all(exr_reader *r, const char *layer, image_load_info *info)
{
    exr_context_initializer_t init = exr_initializer();
    exr_result_t rv = exr_start_read(&r->ctx, r->path, &init);
    if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "not a readable EXR file");

    char prefix[256];
    bn_result res = exr_choose_layer(r, layer, prefix, sizeof prefix);
    if (res) return res;
    const exr_attr_chlist_t *cl;
    rv = exr_get_channels(r->ctx, r->part, &cl);
    if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot read the channel list");
    exr_storage_t storage;
    rv = exr_get_storage(r->ctx, r->part, &storage);
    if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot read the part type");
    if (storage != EXR_STORAGE_SCANLINE && storage != EXR_STORAGE_TILED) {
        log_error("%s: deep images are not supported", r->path);
        return BN_EINPUT;
    }
    if ((res = exr_check_channels(r, cl, prefix))) return res;
    if ((res = exr_read_windows(r, info))) return res;
    int64_t dispw = box_w(r->disp), disph = box_h(r->disp), dataw = box_w(r->dw);

    // Chunk geometry (level 0), and the scratch size from it, before the big allocations.
    uint32_t tile_w = 0, tile_h = 0;
    int32_t lines = 0;
    if (storage == EXR_STORAGE_TILED) {
        exr_tile_level_mode_t lm;
        exr_tile_round_mode_t rm;
        rv = exr_get_tile_descriptor(r->ctx, r->part, &tile_w, &tile_h, &lm, &rm);
        if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, "cannot read the tile description");
        if (tile_w < 1 || tile_h < 1 || tile_w > EXR_MAX_TILE || tile_h > EXR_MAX_TILE) {
            log_error("%s: tile size %ux%u out of range", r->path, tile_w, tile_h);
            return BN_EINPUT;
        }
        r->max_chunk_pixels = (uint64_t)tile_w * tile_h;
    } else {
        rv = exr_get_scanlines_per_chunk(r->ctx, r->part, &lines);
        if (rv != EXR_ERR_SUCCESS || lines < 1 || lines > 1024) return exr_fail(r, rv, "bad scanline chunk size");
        r->max_chunk_pixels = (uint64_t)lines * (uint64_t)dataw;
    }
    const exr_attr_chlist_entry_t *cA = r->sel.ch[CH_A];
    info->had_alpha = cA != NULL;
    info->channels = (r->sel.ch[CH_R] || r->sel.ch[CH_G] || r->sel.ch[CH_B]) ? (cA ? 4 : 3) : (cA ? 2 : 1);
    if (info->channels == 2) info->channels = 1; // Y + A: grey with alpha (had_alpha says so)
    if (info->channels >= 3 && (!r->sel.ch[CH_R] || !r->sel.ch[CH_G] || !r->sel.ch[CH_B]))
        log_warn("%s: no%s%s%s channel%s%s, read as 0", r->path, r->sel.ch[CH_R] ? "" : " R",
                 r->sel.ch[CH_G] ? "" : " G", r->sel.ch[CH_B] ? "" : " B", *prefix ? " in layer " : "", prefix);
    if (r->dw.max.x < r->disp.min.x || r->dw.min.x > r->disp.max.x || r->dw.max.y < r->disp.min.y ||
        r->dw.min.y > r->disp.max.y)
        log_warn("%s: the data window (%d,%d)-(%d,%d) lies outside the display window (%d,%d)-(%d,%d): the image "
                 "is empty",
                 r->path, r->dw.min.x, r->dw.min.y, r->dw.max.x, r->dw.max.y, r->disp.min.x, r->disp.min.y,
                 r->disp.max.x, r->disp.max.y);

    // The first chunk's entry is read (OpenEXRCore checks the whole chunk table against the file size) before the
    // image is allocated: a 300-byte file whose header claims 16384 x 16384 pixels is refused without allocating
    // 4 GiB (found by tests/fuzz/fuzz_exr; regression file tests/fuzz/regress/exr/huge-no-chunks.exr).
    exr_chunk_info_t first;
    rv = storage == EXR_STORAGE_TILED ? exr_read_tile_chunk_info(r->ctx, r->part, 0, 0, 0, 0, &first)
                                      : exr_read_scanline_chunk_info(r->ctx, r->part, r->dw.min.y, &first);
    if (rv != EXR_ERR_SUCCESS) return exr_fail(r, rv, storage == EXR_STORAGE_TILED ? "cannot read tile" : "cannot read scanlines");
    exr_compression_t comp;
    if ((rv = exr_get_compression(r->ctx, r->part, &comp)) != EXR_ERR_SUCCESS)
        return exr_fail(r, rv, "cannot read the compression");
    if (comp == EXR_COMPRESSION_DWAA || comp == EXR_COMPRESSION_DWAB) {
        // OpenEXRCore 3.1 cannot decode DWA: exr_rgba.c reads it through OpenEXR's C++ library, which sees only
        // the un-prefixed channels of the first part.
        if (r->part != 0 || *prefix) {
            log_error("%s: DWA-compressed, and only its main (un-prefixed) RGBA layer can be read", r->path);
            return BN_EINPUT;
        }
        exr_finish(&r->ctx);
        r->ctx = NULL;
        if ((res = image_alloc(r->out, (uint32_t)dispw, (uint32_t)disph, r->path))) return res;
        int mask = 0;
        res = exr_rgba_read(r->path, r->disp.min.x, r->disp.min.y, r->out, &r->nonfinite, &mask);
        return res;
    }
    if ((res = image_alloc(r->out, (uint32_t)dispw, (uint32_t)disph, r->path))) return res;
    r->scratch = bn_try_alloc((size_t)r->max_chunk_pixels * 4, CH_COUNT, r->path);
    if (!r->scratch) return BN_EFAIL;

    return exr_read_chunks(r, storage, tile_w, tile_h, lines);
}

bn_result image_load_exr(const char *path, const char *layer, image *out, image_load_info *info)
{
    exr_reader r = {.path = path, .out = out, .dec = EXR_DECODE_PIPELINE_INITIALIZER};
    t_exr_msg[0] = 0;
    bn_result res = exr_read_all(&r, layer, info);
    if (r.ctx && (r.dec_init || r.dec.channels)) exr_decoding_destroy(r.ctx, &r.dec);
    if (r.ctx) exr_finish(&r.ctx);
    free(r.scratch);
    t_exr_msg[0] = 0;
    if (res) {
        image_free(out);
        return res;
    }
    info->nonfinite_replaced = r.nonfinite;
    if (r.nonfinite) log_warn("%s: %u NaN/Inf samples replaced by 0", path, r.nonfinite);
    return BN_OK;
}

// ---- writing -------------------------------------------------------------------------------------------------

typedef struct exr_out_channel {
    char name[300];
    const exr_layer *layer;
    int component; // index into the layer's interleaved samples
} exr_out_channel;

static bn_result exr_write_fail(const char *path, exr_result_t rv, const char *what)
{
    log_error("%s: %s: %s", path, what, exr_msg(rv));
    return BN_EFAIL;
}

static bn_result exr_write_body(const char *path, const char *tmp_path, uint32_t width, uint32_t height,
                                const exr_out_channel *chans, int nchan, image_pixel pixel)
{
    exr_context_initializer_t init = exr_initializer();
    exr_context_t ctx = NULL;
    exr_encode_pipeline_t enc = EXR_ENCODE_PIPELINE_INITIALIZER;
    bool enc_init = false;
    void *scratch = NULL;
    bn_result res = BN_OK;
    exr_result_t rv = exr_start_write(&ctx, tmp_path, EXR_WRITE_FILE_DIRECTLY, &init);
    if (rv != EXR_ERR_SUCCESS) return exr_write_fail(path, rv, "cannot create the file");
    int part = 0;
    exr_pixel_type_t ptype = pixel == IMAGE_PIXEL_HALF ? EXR_PIXEL_HALF : EXR_PIXEL_FLOAT;
    size_t bytes = pixel == IMAGE_PIXEL_HALF ? 2 : 4;
    bool longnames = false;
    for (int c = 0; c < nchan; c++) longnames |= strlen(chans[c].name) > 31;
    if ((rv = exr_add_part(ctx, NULL, EXR_STORAGE_SCANLINE, &part)) != EXR_ERR_SUCCESS ||
        (rv = exr_initialize_required_attr_simple(ctx, part, (int32_t)width, (int32_t)height,
                                                  EXR_COMPRESSION_ZIP)) != EXR_ERR_SUCCESS ||
        (longnames && (rv = exr_set_longname_support(ctx, 1)) != EXR_ERR_SUCCESS)) {
        res = exr_write_fail(path, rv, "cannot set up the header");
        goto done;
    }
    for (int c = 0; c < nchan; c++) {
        rv = exr_add_channel(ctx, part, chans[c].name, ptype, EXR_PERCEPTUALLY_LOGARITHMIC, 1, 1);
        if (rv != EXR_ERR_SUCCESS) {
            res = exr_write_fail(path, rv, "cannot add a channel");
            goto done;
        }
    }
    if ((rv = exr_write_header(ctx)) != EXR_ERR_SUCCESS) {
        res = exr_write_fail(path, rv, "cannot write the header");
        goto done;
    }
    int32_t lines = 0;
    if ((rv = exr_get_scanlines_per_chunk(ctx, part, &lines)) != EXR_ERR_SUCCESS || lines < 1) {
        res = exr_write_fail(path, rv, "cannot query the chunk size");
        goto done;
    }
    size_t plane = (size_t)lines * width * bytes;
    scratch = bn_try_alloc(plane, (size_t)nchan, path);
    if (!scratch) {
        res = BN_EFAIL;
        goto done;
    }
    for (uint32_t y0 = 0; y0 < height; y0 += (uint32_t)lines) {
        exr_chunk_info_t ci;
        if ((rv = exr_write_scanline_chunk_info(ctx, part, (int)y0, &ci)) != EXR_ERR_SUCCESS) {
            res = exr_write_fail(path, rv, "cannot start a chunk");
            goto done;
        }
        rv = enc_init ? exr_encoding_update(ctx, part, &ci, &enc) : exr_encoding_initialize(ctx, part, &ci, &enc);
        if (rv != EXR_ERR_SUCCESS) {
            res = exr_write_fail(path, rv, "cannot encode a chunk");
            goto done;
        }
        for (int e = 0; e < enc.channel_count; e++) {
            exr_coding_channel_info_t *ch = &enc.channels[e];
            int c = 0;
            while (c < nchan && strcmp(chans[c].name, ch->channel_name) != 0) c++;
            BN_CHECK(c < nchan);
            uint8_t *dst = (uint8_t *)scratch + (size_t)c * plane;
            const exr_layer *L = chans[c].layer;
            for (int j = 0; j < ci.height; j++) {
                const float *src = L->data + ((size_t)(y0 + (uint32_t)j) * width) * (size_t)L->channels;
                for (uint32_t i = 0; i < width; i++) {
                    float f = src[(size_t)i * (size_t)L->channels + (size_t)chans[c].component];
                    size_t at = ((size_t)j * width + i) * bytes;
                    if (bytes == 2) {
                        uint16_t h = image_float_to_half(f);
                        memcpy(dst + at, &h, 2);
                    } else {
                        memcpy(dst + at, &f, 4);
                    }
                }
            }
            ch->encode_from_ptr = dst;
            ch->user_pixel_stride = (int32_t)bytes;
            ch->user_line_stride = (int32_t)(bytes * width);
            ch->user_bytes_per_element = (int16_t)bytes;
            ch->user_data_type = (uint16_t)ptype;
        }
        if (!enc_init) {
            if ((rv = exr_encoding_choose_default_routines(ctx, part, &enc)) != EXR_ERR_SUCCESS) {
                res = exr_write_fail(path, rv, "cannot encode a chunk");
                goto done;
            }
            enc_init = true;
        }
        if ((rv = exr_encoding_run(ctx, part, &enc)) != EXR_ERR_SUCCESS) {
            res = exr_write_fail(path, rv, "cannot write pixel data");
            goto done;
        }
    }
done:
    if (enc_init || enc.channels) exr_encoding_destroy(ctx, &enc);
    rv = exr_finish(&ctx);
    if (rv != EXR_ERR_SUCCESS && res == BN_OK) res = exr_write_fail(path, rv, "cannot finish the file");
    free(scratch);
    return res;
}

bn_result exr_write_layers(const char *path, uint32_t width, uint32_t height, const exr_layer *layers, int layer_count,
                           image_pixel pixel, bool overwrite)
{
    if (width < 1 || height < 1 || width > IMAGE_MAX_DIM || height > IMAGE_MAX_DIM ||
        (uint64_t)width * height > IMAGE_MAX_PIXELS) {
        log_error("%s: image size %ux%u out of range", path, width, height);
        return BN_EINPUT;
    }
    if (layer_count < 1 || layer_count > 64) {
        log_error("%s: %d layers (1..64 supported)", path, layer_count);
        return BN_EINPUT;
    }
    exr_out_channel *chans = bn_xcalloc((size_t)layer_count * 4, sizeof *chans);
    int nchan = 0;
    bn_result res = BN_OK;
    for (int l = 0; l < layer_count && !res; l++) {
        const exr_layer *L = &layers[l];
        const char *name = L->name ? L->name : "";
        if ((L->channels != 1 && L->channels != 3 && L->channels != 4) || !L->data) {
            log_error("%s: layer '%s' has %d channels (1, 3 or 4 supported)%s", path, name, L->channels,
                      L->data ? "" : " and no data");
            res = BN_EINPUT;
            break;
        }
        if (strlen(name) > 250 || (*name && (name[0] == '.' || name[strlen(name) - 1] == '.'))) {
            log_error("%s: bad layer name '%s'", path, name);
            res = BN_EINPUT;
            break;
        }
        for (int m = 0; m < l; m++) {
            if (strcmp(layers[m].name ? layers[m].name : "", name) == 0) {
                log_error("%s: layer '%s' given twice", path, name);
                res = BN_EINPUT;
            }
        }
        for (int c = 0; c < L->channels && !res; c++) {
            const char base[2] = {L->channels == 1 ? 'Y' : "RGBA"[c], 0};
            exr_out_channel *o = &chans[nchan++];
            snprintf(o->name, sizeof o->name, "%s%s%s", name, *name ? "." : "", base);
            o->layer = L;
            o->component = c;
        }
    }
    if (!res) {
        out_file o;
        res = out_file_begin(&o, path, overwrite);
        if (!res) {
            t_exr_msg[0] = 0;
            res = exr_write_body(path, o.tmp_path, width, height, chans, nchan, pixel);
            t_exr_msg[0] = 0;
            if (res) out_file_abort(&o);
            else res = out_file_commit(&o);
        }
    }
    free(chans);
    return res;
}

bn_result exr_write(const char *path, const image *img, image_pixel pixel, bool overwrite)
{
    exr_layer layer = {.name = "", .channels = 4, .data = img->px};
    return exr_write_layers(path, img->width, img->height, &layer, 1, pixel, overwrite);
}
