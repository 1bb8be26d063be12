#include "passes/haar_light.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "basis/haar.h"

#include "shaders_gen.h"
#include "shared.h"

#define X_NAME(id, name) name,
const char *const haar_gpu_scope_names[HAAR_GPU_SCOPE_COUNT] = {HAAR_GPU_SCOPES(X_NAME)};
#undef X_NAME

_Static_assert(HAAR_RULE_LINEAR == BASIS_SELECT_LINEAR && HAAR_RULE_MAGNITUDE == BASIS_SELECT_MAGNITUDE &&
                   HAAR_RULE_AREA == BASIS_SELECT_AREA && HAAR_RULE_TRANSPORT == BASIS_SELECT_TRANSPORT,
               "the shader's rule numbers are basis_select_rule's");
_Static_assert(HAAR_GPU_MAX_TILE * HAAR_GPU_MAX_TILE >= HAAR_GPU_TILE_TEXELS, "a group's texels fit its shared memory");
_Static_assert(HAAR_GPU_TILE_TEXELS / 4 <= HAAR_GPU_LOCAL, "one invocation per tile (T >= 2) writes the tiles' averages");

static bn_result make_pipeline(gpu_context *ctx, const char *name, shader_id id, const gpu_binding *b, uint32_t count,
                               gpu_pipeline *out)
{
    const shader_blob *cs = &shader_blobs[id];
    return gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = name, .shader = {cs->name, cs->code, cs->size}, .bindings = b,
                                                                .binding_count = count, .push_size = sizeof(haar_params)}, out);
}

#define SB VK_DESCRIPTOR_TYPE_STORAGE_BUFFER

bn_result haar_light_pass_create(gpu_context *ctx, uint32_t timer_slots, haar_light_pass *p)
{
    memset(p, 0, sizeof *p);
    const gpu_binding bt[] = {{HAAR_BIND_CUBE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}, {HAAR_BIND_COEFFS, SB},
                              {HAAR_BIND_AVG_IN, SB}, {HAAR_BIND_AVG_OUT, SB}};
    const gpu_binding bs[] = {{HAAR_BIND_COEFFS, SB}, {HAAR_BIND_RANK, SB}, {HAAR_BIND_SUPPORT, SB}, {HAAR_BIND_WEIGHTS, SB},
                              {HAAR_BIND_KEYS, SB}, {HAAR_BIND_LIGHT, SB}};
    const gpu_binding bh[] = {{HAAR_BIND_KEYS, SB}, {HAAR_BIND_HIST, SB}, {HAAR_BIND_STATE, SB}};
    const gpu_binding bp[] = {{HAAR_BIND_HIST, SB}, {HAAR_BIND_STATE, SB}};
    const gpu_binding bc[] = {{HAAR_BIND_COEFFS, SB}, {HAAR_BIND_KEYS, SB}, {HAAR_BIND_STATE, SB}, {HAAR_BIND_GROUPS, SB},
                              {HAAR_BIND_LIGHT, SB}, {HAAR_BIND_KEPT, SB}};
    bn_result r;
    if ((r = make_pipeline(ctx, "haar.transform", SHADER_haar_transform_comp, bt, 4, &p->transform)) ||
        (r = make_pipeline(ctx, "haar.score", SHADER_haar_score_comp, bs, 6, &p->score)) ||
        (r = make_pipeline(ctx, "haar.hist", SHADER_haar_hist_comp, bh, 3, &p->hist)) ||
        (r = make_pipeline(ctx, "haar.pick", SHADER_haar_pick_comp, bp, 2, &p->pick)) ||
        (r = make_pipeline(ctx, "haar.compact", SHADER_haar_compact_comp, bc, 6, &p->compact)) ||
        (r = cube_convert_create(ctx, &p->convert)) ||
        (r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "haar.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE},
                                &p->nearest)) ||
        (r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "haar.timer", .scope_names = haar_gpu_scope_names,
                                                     .scope_count = HAAR_GPU_SCOPE_COUNT, .slots = timer_slots}, &p->timer)))
        haar_light_pass_destroy(ctx, p);
    return r;
}

void haar_light_pass_destroy(gpu_context *ctx, haar_light_pass *p)
{
    gpu_pipeline_destroy(ctx, &p->transform);
    gpu_pipeline_destroy(ctx, &p->score);
    gpu_pipeline_destroy(ctx, &p->hist);
    gpu_pipeline_destroy(ctx, &p->pick);
    gpu_pipeline_destroy(ctx, &p->compact);
    cube_convert_destroy(ctx, &p->convert);
    gpu_sampler_destroy(ctx, p->nearest);
    gpu_timer_destroy(ctx, &p->timer);
    memset(p, 0, sizeof *p);
}

static bn_result storage(gpu_context *ctx, const char *base, const char *part, VkDeviceSize size, gpu_buffer *out)
{
    char name[160];
    snprintf(name, sizeof name, "%s.%s", base, part);
    return gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = name, .size = size, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, out);
}

bn_result haar_lighting_create(gpu_context *ctx, const haar_lighting_desc *desc, haar_lighting *l)
{
    memset(l, 0, sizeof *l);
    BN_CHECK(desc->name);
    l->kernel = desc->box_resample ? CUBE_KERNEL_BOX : CUBE_KERNEL_TENT;
    l->hysteresis = desc->hysteresis;
    BN_CHECK(l->hysteresis >= 0 && isfinite(l->hysteresis));
    bn_result r = basis_init(&l->basis, &(basis_desc){.kind = BASIS_HAAR, .cube_size = desc->cube_size, .what = desc->name});
    if (r) return r; // one error line from the basis (R not a power of two in 8..128)
    const uint32_t tile = desc->tile ? desc->tile : HAAR_GPU_DEFAULT_TILE;
    if (tile < 2 || tile > HAAR_GPU_MAX_TILE || (tile & (tile - 1))) {
        log_error("%s: transform tile %u must be a power of two in 2..%u", desc->name, tile, HAAR_GPU_MAX_TILE);
        basis_finish(&l->basis);
        return BN_EINPUT;
    }
    const uint32_t n = l->basis.coeff_count, R = desc->cube_size;
    l->cube_size = R, l->coeff_count = n, l->tile = tile;
    l->compact_groups = gpu_groups(n, HAAR_GPU_COMPACT_ITEMS);
    uint32_t *rank = bn_try_alloc(n, sizeof *rank, desc->name);
    float *support = bn_try_alloc(n, sizeof *support, desc->name);
    if (!rank || !support) {
        r = BN_EFAIL;
        goto out;
    }
    for (uint32_t p = 0; p < n; p++) rank[l->basis.linear_order[p]] = p;
    for (uint32_t i = 0; i < n; i++) support[i] = (float)l->basis.support_sr[i];
    const VkDeviceSize v4 = 16, half = 6ull * (R / 2) * (R / 2);
    char cube_name[160];
    snprintf(cube_name, sizeof cube_name, "%s.cube", desc->name);
    if ((r = cube_convert_image_create(ctx, R, cube_name, &l->cube)) || (r = storage(ctx, desc->name, "coeffs", n * v4, &l->coeffs)) ||
        (r = storage(ctx, desc->name, "avg0", half * v4, &l->avg[0])) || (r = storage(ctx, desc->name, "avg1", half * v4, &l->avg[1])) ||
        (r = storage(ctx, desc->name, "rank", n * 4ull, &l->rank)) || (r = gpu_buffer_upload(ctx, &l->rank, 0, rank, n * 4ull)) ||
        (r = storage(ctx, desc->name, "support", n * 4ull, &l->support)) ||
        (r = gpu_buffer_upload(ctx, &l->support, 0, support, n * 4ull)) ||
        (r = storage(ctx, desc->name, "weights", n * 4ull, &l->weights)) ||
        (r = storage(ctx, desc->name, "keys", n * 8ull, &l->keys)) ||
        (r = storage(ctx, desc->name, "hist", HAAR_GPU_PASSES * 256 * 4ull, &l->hist)) ||
        (r = storage(ctx, desc->name, "state", sizeof(haar_select_state), &l->state)) ||
        (r = storage(ctx, desc->name, "groups", 2ull * l->compact_groups * 4, &l->groups)) ||
        (r = storage(ctx, desc->name, "light", n * v4, &l->light)) ||
        (r = storage(ctx, desc->name, "kept", sizeof(haar_kept) + n * sizeof(haar_term), &l->kept)))
        goto out;
    // The weights stay 0 until set (the transport rule refuses to run before), but are defined for the validation.
    float *zero = bn_try_alloc(n, sizeof *zero, desc->name);
    if (!zero) r = BN_EFAIL;
    else memset(zero, 0, n * sizeof *zero), r = gpu_buffer_upload(ctx, &l->weights, 0, zero, n * 4ull);
    free(zero);
out:
    free(rank);
    free(support);
    if (r) haar_lighting_destroy(ctx, l);
    return r;
}

void haar_lighting_destroy(gpu_context *ctx, haar_lighting *l)
{
    gpu_image_destroy(ctx, &l->cube);
    gpu_buffer *bufs[] = {&l->coeffs, &l->avg[0], &l->avg[1], &l->rank, &l->support, &l->weights, &l->keys,
                          &l->hist, &l->state, &l->groups, &l->light, &l->kept};
    for (size_t i = 0; i < sizeof bufs / sizeof *bufs; i++) gpu_buffer_destroy(ctx, bufs[i]);
    basis_finish(&l->basis);
    memset(l, 0, sizeof *l);
}

bn_result haar_lighting_set_weights(gpu_context *ctx, haar_lighting *l, const double *w, const char *what)
{
    for (uint32_t i = 0; i < l->coeff_count; i++) {
        if (!(w[i] >= 0) || !isfinite(w[i]) || !isfinite((float)w[i])) {
            log_error("%s: transport weight %u is %g (must be finite and >= 0)", what, i, w[i]);
            return BN_EINPUT;
        }
    }
    float *f = bn_try_alloc(l->coeff_count, sizeof *f, what);
    if (!f) return BN_EFAIL;
    for (uint32_t i = 0; i < l->coeff_count; i++) f[i] = (float)w[i];
    bn_result r = gpu_buffer_upload(ctx, &l->weights, 0, f, l->coeff_count * 4ull);
    free(f);
    l->have_weights = r == BN_OK;
    return r;
}

// Every haar dispatch reads and writes storage buffers that the one before wrote (or, across frames, read).
static void compute_barrier(VkCommandBuffer cmd)
{
    const VkAccessFlags2 rw = VK_ACCESS_2_SHADER_READ_BIT | VK_ACCESS_2_SHADER_WRITE_BIT;
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, rw, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, rw);
}

void haar_light_record_resample(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                const gpu_image *latlong)
{
    haar_light_record_resample_rotated(ctx, cmd, p, l, latlong, NULL);
}

void haar_light_record_resample_rotated(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                        const gpu_image *latlong, const double rotation[3][3])
{
    gpu_timer_begin(ctx, &p->timer, cmd, HAAR_GPU_RESAMPLE);
    cube_convert_record_kernel(ctx, cmd, &p->convert, latlong, &l->cube, 0, rotation, l->kernel);
    gpu_timer_end(ctx, &p->timer, cmd, HAAR_GPU_RESAMPLE);
}

void haar_light_record_transform(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                 const gpu_image *cube)
{
    const uint32_t R = l->cube_size;
    BN_CHECK(cube->width == R && cube->height == R && cube->layers == 6);
    compute_barrier(cmd);
    gpu_timer_begin(ctx, &p->timer, cmd, HAAR_GPU_TRANSFORM);
    // Dispatch d starts from an n x n grid per face (the texels, then the tiles' averages) and leaves (n/T)^2.
    int in = 1; // avg[in] is read, avg[in ^ 1] written
    for (uint32_t n = R, first = 1; n > 1; first = 0) {
        const uint32_t t = n < l->tile ? n : l->tile, per = HAAR_GPU_TILE_TEXELS / (t * t);
        haar_params params = {.size = R, .n = n, .tile = t, .from_image = first, .tiles = 6 * (n / t) * (n / t),
                              .tiles_per_group = per ? per : 1, .count = l->coeff_count};
        gpu_descriptor d[] = {{.binding = HAAR_BIND_CUBE, .image = cube, .sampler = p->nearest},
                              {.binding = HAAR_BIND_COEFFS, .buffer = &l->coeffs},
                              {.binding = HAAR_BIND_AVG_IN, .buffer = &l->avg[in]},
                              {.binding = HAAR_BIND_AVG_OUT, .buffer = &l->avg[in ^ 1]}};
        gpu_bind(ctx, cmd, &p->transform, d, 4);
        gpu_push_constants(cmd, &p->transform, &params, sizeof params);
        vkCmdDispatch(cmd, gpu_groups(params.tiles, params.tiles_per_group), 1, 1);
        compute_barrier(cmd);
        in ^= 1;
        n /= t;
    }
    gpu_timer_end(ctx, &p->timer, cmd, HAAR_GPU_TRANSFORM);
}

static void dispatch(const gpu_context *ctx, VkCommandBuffer cmd, const gpu_pipeline *pl, const gpu_descriptor *d,
                     uint32_t count, const haar_params *params, uint32_t groups)
{
    gpu_bind(ctx, cmd, pl, d, count);
    gpu_push_constants(cmd, pl, params, sizeof *params);
    vkCmdDispatch(cmd, groups, 1, 1);
    compute_barrier(cmd);
}

static bn_result check_select(const haar_lighting *l, basis_select_rule rule, uint32_t k, const char *what)
{
    const uint32_t n = l->coeff_count, lo = l->basis.always_kept;
    if ((unsigned)rule > BASIS_SELECT_TRANSPORT) {
        log_error("%s: unknown selection rule %d", what, (int)rule);
        return BN_EINPUT;
    }
    if (k < lo || k > n) {
        log_error("%s: %u terms is out of range for the haar basis at cube size %u (%u..%u)", what, k, l->cube_size, lo, n);
        return BN_EINPUT;
    }
    if (rule == BASIS_SELECT_TRANSPORT && !l->have_weights) {
        log_error("%s: transport-weighted selection needs the transport summary", what);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result haar_light_record_select(const gpu_context *ctx, VkCommandBuffer cmd, haar_light_pass *p, haar_lighting *l,
                                   basis_select_rule rule, uint32_t k, const char *what)
{
    bn_result r = check_select(l, rule, k, what);
    if (r) return r;
    const uint32_t n = l->coeff_count, lo = l->basis.always_kept;
    gpu_timer_begin(ctx, &p->timer, cmd, HAAR_GPU_SELECT);
    // The search starts from an empty prefix with K to take; the histograms from zero. The buffers may still be
    // in use by an earlier selection recorded in this command buffer.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT | VK_ACCESS_2_SHADER_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT);
    const haar_select_state init = {0, 0, k, k};
    vkCmdUpdateBuffer(cmd, l->state.buffer, 0, sizeof init, &init);
    vkCmdFillBuffer(cmd, l->hist.buffer, 0, VK_WHOLE_SIZE, 0);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_ALL_TRANSFER_BIT, VK_ACCESS_2_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT | VK_ACCESS_2_SHADER_WRITE_BIT);
    // The hysteresis reads the previous selection's flags (light.w), so only once there was one.
    haar_params params = {.size = l->cube_size, .count = n, .rule = (uint32_t)rule, .always_kept = lo, .groups = l->compact_groups,
                          .hysteresis = l->have_prev ? l->hysteresis : 0.0f};
    const gpu_descriptor ds[] = {{.binding = HAAR_BIND_COEFFS, .buffer = &l->coeffs}, {.binding = HAAR_BIND_RANK, .buffer = &l->rank},
                                 {.binding = HAAR_BIND_SUPPORT, .buffer = &l->support}, {.binding = HAAR_BIND_WEIGHTS, .buffer = &l->weights},
                                 {.binding = HAAR_BIND_KEYS, .buffer = &l->keys}, {.binding = HAAR_BIND_LIGHT, .buffer = &l->light}};
    dispatch(ctx, cmd, &p->score, ds, 6, &params, gpu_groups(n, HAAR_GPU_LOCAL));
    const gpu_descriptor dh[] = {{.binding = HAAR_BIND_KEYS, .buffer = &l->keys}, {.binding = HAAR_BIND_HIST, .buffer = &l->hist},
                                 {.binding = HAAR_BIND_STATE, .buffer = &l->state}};
    for (uint32_t pass = 0; pass < HAAR_GPU_PASSES; pass++) {
        params.pass = pass;
        dispatch(ctx, cmd, &p->hist, dh, 3, &params, gpu_groups(n, HAAR_GPU_HIST_ITEMS));
        dispatch(ctx, cmd, &p->pick, dh + 1, 2, &params, 1);
    }
    const gpu_descriptor dc[] = {{.binding = HAAR_BIND_COEFFS, .buffer = &l->coeffs}, {.binding = HAAR_BIND_KEYS, .buffer = &l->keys},
                                 {.binding = HAAR_BIND_STATE, .buffer = &l->state}, {.binding = HAAR_BIND_GROUPS, .buffer = &l->groups},
                                 {.binding = HAAR_BIND_LIGHT, .buffer = &l->light}, {.binding = HAAR_BIND_KEPT, .buffer = &l->kept}};
    const uint32_t modes[3] = {HAAR_COMPACT_LIGHT, HAAR_COMPACT_SCAN, HAAR_COMPACT_WRITE};
    for (int m = 0; m < 3; m++) {
        params.pass = modes[m];
        dispatch(ctx, cmd, &p->compact, dc, 6, &params, modes[m] == HAAR_COMPACT_SCAN ? 1 : l->compact_groups);
    }
    gpu_timer_end(ctx, &p->timer, cmd, HAAR_GPU_SELECT);
    l->have_prev = true;
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT |
                       VK_PIPELINE_STAGE_2_COPY_BIT, VK_ACCESS_2_HOST_READ_BIT | VK_ACCESS_2_TRANSFER_READ_BIT);
    return BN_OK;
}

// vec4 per coefficient -> 3 doubles; false at the first non-finite value.
static bool unpack(const float *v4, uint32_t n, double *out)
{
    for (uint32_t i = 0; i < n; i++)
        for (int ch = 0; ch < 3; ch++) {
            if (!isfinite(v4[4 * i + ch])) return false;
            out[3 * (size_t)i + ch] = v4[4 * i + ch];
        }
    return true;
}

bn_result haar_light_read_coeffs(gpu_context *ctx, const haar_lighting *l, const char *what, double *coeffs)
{
    float *v = bn_try_alloc(l->coeff_count, 16, what);
    if (!v) return BN_EFAIL;
    bn_result r = gpu_buffer_readback(ctx, &l->coeffs, 0, v, l->coeff_count * 16ull);
    if (!r && !unpack(v, l->coeff_count, coeffs)) {
        log_error("%s: the map has non-finite texels (its Haar transform is not finite)", what);
        r = BN_EINPUT;
    }
    free(v);
    return r;
}

bn_result haar_light_read_selection(gpu_context *ctx, const haar_lighting *l, double *light, uint32_t *kept,
                                    double *kept_values, uint32_t *count)
{
    const uint32_t n = l->coeff_count;
    float *v = bn_try_alloc(n, 16, "haar selection");
    haar_term *t = bn_try_alloc(n + 1, sizeof *t, "haar selection"); // the header is one term's size
    bn_result r = v && t ? BN_OK : BN_EFAIL;
    _Static_assert(sizeof(haar_kept) == sizeof(haar_term), "header and terms share the list's stride");
    if (!r) r = gpu_buffer_readback(ctx, &l->light, 0, v, n * 16ull);
    if (!r) r = gpu_buffer_readback(ctx, &l->kept, 0, t, (n + 1) * sizeof *t);
    const uint32_t k = r ? 0 : ((const haar_kept *)t)->count;
    if (!r && (!unpack(v, n, light) || k > n)) {
        log_error("haar selection: the lighting vector is not finite (non-finite texels in the map)");
        r = BN_EINPUT;
    }
    if (!r) {
        *count = k;
        for (uint32_t q = 0; q < k; q++) {
            kept[q] = t[1 + q].index;
            if (kept_values)
                kept_values[3 * q] = t[1 + q].r, kept_values[3 * q + 1] = t[1 + q].g, kept_values[3 * q + 2] = t[1 + q].b;
        }
    }
    free(v);
    free(t);
    return r;
}

bn_result haar_light_run(gpu_context *ctx, haar_light_pass *p, haar_lighting *l, const gpu_image *latlong, const gpu_image *cube,
                         basis_select_rule rule, uint32_t k, const char *what, haar_light_timing *timing)
{
    bn_result r = check_select(l, rule, k, what);
    if (r) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "haar.light");
    gpu_timer_frame_begin(ctx, &p->timer, cmd);
    if (latlong) {
        haar_light_record_resample(ctx, cmd, p, l, latlong);
        cube = &l->cube;
    }
    haar_light_record_transform(ctx, cmd, p, l, cube);
    BN_CHECK(haar_light_record_select(ctx, cmd, p, l, rule, k, what) == BN_OK); // checked above
    double wall_ms = 0;
    r = gpu_cmd_submit_wait(ctx, cmd, &wall_ms);
    if (!r) gpu_timer_collect(ctx, &p->timer);
    if (timing)
        *timing = (haar_light_timing){.wall_ms = wall_ms, .resample_ms = latlong ? gpu_timer_ms(&p->timer, HAAR_GPU_RESAMPLE) : NAN,
                                      .transform_ms = gpu_timer_ms(&p->timer, HAAR_GPU_TRANSFORM),
                                      .select_ms = gpu_timer_ms(&p->timer, HAAR_GPU_SELECT)};
    return r;
}
