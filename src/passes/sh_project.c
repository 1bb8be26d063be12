#include "passes/sh_project.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "image/envmap.h"

#include "shaders_gen.h"
#include "shared.h"

#define X_NAME(id, name) name,
const char *const sh_gpu_scope_names[SH_GPU_SCOPE_COUNT] = {SH_GPU_SCOPES(X_NAME)};
#undef X_NAME

// The frame of the lat-long shader (sh_project_latlong.glsl): d' = Q d = (-z, -x, y), so world coefficients are
// c_l = D_l(Q^T) c'_l with Q^T d' = (-y', z', -x').
static const double k_frame_to_world[3][3] = {{0, -1, 0}, {0, 0, 1}, {-1, 0, 0}};

// Rows per invocation: at most 512 invocations (64 workgroups, enough for the CPU threads of lavapipe and for any
// GPU's first wave) so the partial sums stay small.
static uint32_t latlong_rows_per_invocation(uint32_t height) { return (height + 511) / 512; }

static void fill_consts(bool dbl, void *dst)
{
    const sh_recurrence_table *t = sh_table();
    sh_rotation rot;
    sh_rotation_init(&rot, SH_MAX_ORDER, k_frame_to_world);
    double v[SH_GPU_CONST_COUNT] = {0};
    for (int l = 0; l < SH_MAX_ORDER; l++)
        for (int m = 0; m < SH_MAX_ORDER; m++) {
            v[SH_GPU_CONST_A + 10 * l + m] = dbl ? t->a[l][m] : t->a_f[l][m];
            v[SH_GPU_CONST_B + 10 * l + m] = dbl ? t->b[l][m] : t->b_f[l][m];
        }
    for (int m = 0; m < SH_MAX_ORDER; m++) v[SH_GPU_CONST_NMM + m] = dbl ? t->nmm[m] : t->nmm_f[m];
    memcpy(v + SH_GPU_CONST_ROT, rot.m, sizeof rot.m);
    _Static_assert(SH_GPU_CONST_ROT + sizeof rot.m / sizeof(double) == SH_GPU_CONST_COUNT, "constant layout");
    for (uint32_t i = 0; i < SH_GPU_CONST_COUNT; i++) {
        if (dbl) ((double *)dst)[i] = v[i];
        else ((float *)dst)[i] = (float)v[i]; // the float tables are the double values rounded once
    }
}

bn_result sh_gpu_projector_create(gpu_context *ctx, sh_gpu_precision precision, sh_gpu_projector *p)
{
    memset(p, 0, sizeof *p);
    if (precision == SH_GPU_DOUBLE && !ctx->shader_float64) {
        log_error("SH projection: the device %s has no shaderFloat64 (use the float path)", ctx->props.deviceName);
        return BN_EINPUT;
    }
    p->use_double = precision == SH_GPU_DOUBLE || (precision == SH_GPU_AUTO && ctx->shader_float64);
    size_t real = p->use_double ? sizeof(double) : sizeof(float);
    double staging[SH_GPU_CONST_COUNT];
    fill_consts(p->use_double, staging);
    bn_result r;
    if ((r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "sh.consts", .size = SH_GPU_CONST_COUNT * real,
                                                       .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .memory = GPU_MEMORY_UPLOAD,
                                                       .data = staging}, &p->consts)) ||
        (r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "sh.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &p->nearest)) ||
        (r = gpu_timer_create(ctx, &(gpu_timer_desc){.name = "sh.timer", .scope_names = sh_gpu_scope_names,
                                                     .scope_count = SH_GPU_SCOPE_COUNT}, &p->timer))) {
        sh_gpu_projector_destroy(ctx, p);
        return r;
    }
    return BN_OK;
}

void sh_gpu_projector_destroy(gpu_context *ctx, sh_gpu_projector *p)
{
    for (int s = 0; s < 2; s++)
        for (int o = 0; o <= SH_MAX_ORDER; o++) gpu_pipeline_destroy(ctx, &p->project[s][o]);
    for (int o = 0; o <= SH_MAX_ORDER; o++) gpu_pipeline_destroy(ctx, &p->reduce[o]);
    gpu_buffer_destroy(ctx, &p->consts);
    gpu_sampler_destroy(ctx, p->nearest);
    gpu_timer_destroy(ctx, &p->timer);
    memset(p, 0, sizeof *p);
}

static bn_result make_pipelines(gpu_context *ctx, sh_gpu_projector *p, sh_gpu_source source, int order)
{
    const uint32_t spec[1] = {(uint32_t)order};
    bn_result r = BN_OK;
    if (!p->project[source][order].pipeline) {
        static const shader_id ids[2][2] = {{SHADER_sh_project_latlong_f_comp, SHADER_sh_project_latlong_comp},
                                            {SHADER_sh_project_cube_f_comp, SHADER_sh_project_cube_comp}};
        const shader_blob *cs = &shader_blobs[ids[source][p->use_double]];
        const gpu_binding b[] = {{SH_GPU_BIND_SOURCE, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER},
                                 {SH_GPU_BIND_GEOMETRY, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                 {SH_GPU_BIND_CONSTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                 {SH_GPU_BIND_PARTIALS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
        r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = source == SH_GPU_LATLONG ? "sh.project_latlong" : "sh.project_cube",
                                                                 .shader = {cs->name, cs->code, cs->size}, .bindings = b, .binding_count = 4,
                                                                 .push_size = sizeof(sh_gpu_params), .spec = spec, .spec_count = 1},
                                        &p->project[source][order]);
    }
    if (!r && !p->reduce[order].pipeline) {
        const shader_blob *cs = &shader_blobs[p->use_double ? SHADER_sh_project_reduce_comp : SHADER_sh_project_reduce_f_comp];
        const gpu_binding b[] = {{SH_GPU_BIND_CONSTS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                 {SH_GPU_BIND_PARTIALS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER},
                                 {SH_GPU_BIND_RESULT, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
        r = gpu_compute_pipeline_create(ctx, &(gpu_compute_desc){.name = "sh.reduce", .shader = {cs->name, cs->code, cs->size},
                                                                 .bindings = b, .binding_count = 3, .push_size = sizeof(sh_gpu_params),
                                                                 .spec = spec, .spec_count = 1},
                                        &p->reduce[order]);
    }
    return r;
}

// Lat-long tables (shared.h SH_GPU_BIND_GEOMETRY), in double, rounded once for the float path: the column step of
// phi' (cos, sin of -2pi/W); per column i, cos and sin of n phi'_i, phi'_i = -2pi((i + 1/2)/W - 1/2), n = 1 .. 9
// (the double shader reads n = 1 and recurs, the float shader reads all); then per row j, (cos th_j, sin th_j,
// Omega_j, 0), th_j = pi (j + 1/2)/H, Omega_j the exact solid angle of the row's texels.
static uint32_t latlong_row_offset(uint32_t w) { return SH_GPU_GEO_COLUMNS + SH_GPU_COLUMN_STRIDE * w + 2 * (w & 1); }

static void latlong_geometry(uint32_t w, uint32_t h, double *g)
{
    g[0] = cos(2.0 * M_PI / w), g[1] = -sin(2.0 * M_PI / w), g[2] = g[3] = 0;
    for (uint32_t i = 0; i < w; i++) {
        double phi = -2.0 * M_PI * ((i + 0.5) / w - 0.5);
        for (int n = 1; n < SH_MAX_ORDER; n++) {
            g[SH_GPU_GEO_COLUMNS + SH_GPU_COLUMN_STRIDE * i + 2 * (n - 1)] = cos(n * phi);
            g[SH_GPU_GEO_COLUMNS + SH_GPU_COLUMN_STRIDE * i + 2 * (n - 1) + 1] = sin(n * phi);
        }
    }
    double *rows = g + latlong_row_offset(w);
    for (uint32_t j = 0; j < h; j++) {
        double th = M_PI * (j + 0.5) / h;
        rows[4 * j] = cos(th), rows[4 * j + 1] = sin(th), rows[4 * j + 2] = sh_latlong_solid_angle_sr(w, h, j), rows[4 * j + 3] = 0;
    }
}

// Cube table: the exact solid angle of texel (x, y) for x, y < (N + 1)/2; the face is symmetric under x -> N-1-x
// and y -> N-1-y (the atan2 corner term is odd in each face coordinate), which gives the other three quadrants.
static void cube_geometry(uint32_t n, double *g)
{
    uint32_t q = (n + 1) / 2;
    for (uint32_t y = 0; y < q; y++)
        for (uint32_t x = 0; x < q; x++) g[(size_t)y * q + x] = cubemap_texel_solid_angle_sr(n, x, y);
}

bn_result sh_gpu_projection_create(gpu_context *ctx, sh_gpu_projector *p, sh_gpu_source source, int order, uint32_t width,
                                   uint32_t height, sh_gpu_projection *j)
{
    memset(j, 0, sizeof *j);
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    if (width < 1 || height < 1 || width > IMAGE_MAX_DIM || height > IMAGE_MAX_DIM ||
        (source == SH_GPU_CUBE && (width != height || width > IMAGE_MAX_DIM / 6))) {
        log_error("SH projection: unsupported %s size %ux%u", source == SH_GPU_CUBE ? "cube face" : "lat-long map", width, height);
        return BN_EINPUT;
    }
    bn_result r = make_pipelines(ctx, p, source, order);
    if (r) return r;
    *j = (sh_gpu_projection){.source = source, .order = order, .width = width, .height = height};
    size_t geo_count;
    if (source == SH_GPU_LATLONG) {
        j->rows_per_invocation = latlong_rows_per_invocation(height);
        uint32_t invocations = (height + j->rows_per_invocation - 1) / j->rows_per_invocation;
        j->groups_x = j->group_count = gpu_groups(invocations, SH_GPU_LANES);
        j->row_offset = latlong_row_offset(width);
        geo_count = (size_t)j->row_offset + 4 * (size_t)height;
    } else {
        // One invocation per quadrant row of the positive face of each axis (an octet of texels per quadrant texel:
        // sh_project_cube.glsl).
        j->groups_x = gpu_groups((width + 1) / 2, SH_GPU_LANES);
        j->group_count = 3 * j->groups_x;
        geo_count = (size_t)((width + 1) / 2) * ((width + 1) / 2);
    }
    const size_t real = p->use_double ? sizeof(double) : sizeof(float), n3 = (size_t)sh_count(order) * 3;
    j->real_size = (uint32_t)real;
    double *geo = bn_try_alloc(geo_count, sizeof(double), "SH projection tables");
    float *geo_f = p->use_double ? NULL : bn_try_alloc(geo_count, sizeof(float), "SH projection tables");
    if (!geo || (!p->use_double && !geo_f)) {
        free(geo);
        return BN_EFAIL;
    }
    if (source == SH_GPU_LATLONG) latlong_geometry(width, height, geo);
    else cube_geometry(width, geo);
    for (size_t i = 0; geo_f && i < geo_count; i++) geo_f[i] = (float)geo[i];
    if ((r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "sh.geometry", .size = geo_count * real,
                                                       .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .memory = GPU_MEMORY_UPLOAD,
                                                       .data = geo_f ? (const void *)geo_f : geo}, &j->geometry)) ||
        (r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "sh.partials", .size = j->group_count * n3 * real,
                                                       .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &j->partials)) ||
        (r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "sh.result", .size = n3 * real,
                                                       .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .memory = GPU_MEMORY_READBACK}, &j->result)))
        sh_gpu_projection_destroy(ctx, j);
    free(geo);
    free(geo_f);
    return r;
}

void sh_gpu_projection_destroy(gpu_context *ctx, sh_gpu_projection *j)
{
    gpu_buffer_destroy(ctx, &j->geometry);
    gpu_buffer_destroy(ctx, &j->partials);
    gpu_buffer_destroy(ctx, &j->result);
    memset(j, 0, sizeof *j);
}

void sh_gpu_projection_record(const gpu_context *ctx, VkCommandBuffer cmd, sh_gpu_projector *p, sh_gpu_projection *j,
                              const gpu_image *img)
{
    BN_CHECK(img->width == j->width && img->height == j->height && (j->source == SH_GPU_LATLONG || img->layers == 6));
    sh_gpu_params params = {.width = j->width, .height = j->height, .rows_per_invocation = j->rows_per_invocation,
                            .row_offset = j->row_offset, .group_count = j->group_count,
                            .rotate = j->source == SH_GPU_LATLONG, .quadrant = (j->width + 1) / 2};
    // The partials and the result may still be read by an earlier projection recorded in the same command buffer.
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_WRITE_BIT);
    gpu_timer_begin(ctx, &p->timer, cmd, SH_GPU_PROJECT);
    const gpu_pipeline *pp = &p->project[j->source][j->order];
    gpu_descriptor d[] = {{.binding = SH_GPU_BIND_SOURCE, .image = img, .sampler = p->nearest},
                          {.binding = SH_GPU_BIND_GEOMETRY, .buffer = &j->geometry},
                          {.binding = SH_GPU_BIND_CONSTS, .buffer = &p->consts},
                          {.binding = SH_GPU_BIND_PARTIALS, .buffer = &j->partials}};
    gpu_bind(ctx, cmd, pp, d, 4);
    gpu_push_constants(cmd, pp, &params, sizeof params);
    vkCmdDispatch(cmd, j->groups_x, j->source == SH_GPU_CUBE ? 3 : 1, 1);
    gpu_timer_end(ctx, &p->timer, cmd, SH_GPU_PROJECT);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_WRITE_BIT,
                       VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_READ_BIT);
    gpu_timer_begin(ctx, &p->timer, cmd, SH_GPU_REDUCE);
    const gpu_pipeline *rp = &p->reduce[j->order];
    gpu_descriptor e[] = {{.binding = SH_GPU_BIND_CONSTS, .buffer = &p->consts},
                          {.binding = SH_GPU_BIND_PARTIALS, .buffer = &j->partials},
                          {.binding = SH_GPU_BIND_RESULT, .buffer = &j->result}};
    gpu_bind(ctx, cmd, rp, e, 3);
    gpu_push_constants(cmd, rp, &params, sizeof params);
    vkCmdDispatch(cmd, 1, 1, 1);
    gpu_timer_end(ctx, &p->timer, cmd, SH_GPU_REDUCE);
    gpu_memory_barrier(cmd, VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_WRITE_BIT, VK_PIPELINE_STAGE_2_HOST_BIT,
                       VK_ACCESS_2_HOST_READ_BIT);
}

bn_result sh_gpu_projection_read(gpu_context *ctx, const sh_gpu_projection *j, const char *what, sh_coeffs *out)
{
    const int n = sh_count(j->order);
    double vd[SH_MAX_COEFFS * 3];
    float vf[SH_MAX_COEFFS * 3];
    const bool dbl = j->real_size == sizeof(double);
    bn_result r = gpu_buffer_readback(ctx, &j->result, 0, dbl ? (void *)vd : vf, (VkDeviceSize)n * 3 * j->real_size);
    if (r) return r;
    sh_coeffs_zero(out, j->order);
    for (int k = 0; k < n; k++)
        for (int ch = 0; ch < 3; ch++) {
            double x = dbl ? vd[k * 3 + ch] : vf[k * 3 + ch];
            if (!isfinite(x)) {
                log_error("%s: the map has non-finite texels (the projection is not finite)", what);
                sh_coeffs_zero(out, j->order);
                return BN_EINPUT;
            }
            out->c[k][ch] = x;
        }
    return BN_OK;
}

bn_result sh_gpu_project(gpu_context *ctx, sh_gpu_projector *p, sh_gpu_source source, const gpu_image *img, int order,
                         const char *what, sh_coeffs *out, sh_gpu_timing *timing)
{
    sh_gpu_projection j;
    bn_result r = sh_gpu_projection_create(ctx, p, source, order, img->width, img->height, &j);
    if (r) return r;
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "sh.project");
    gpu_timer_frame_begin(ctx, &p->timer, cmd);
    sh_gpu_projection_record(ctx, cmd, p, &j, img);
    double wall_ms = 0;
    r = gpu_cmd_submit_wait(ctx, cmd, &wall_ms);
    if (!r) {
        gpu_timer_collect(ctx, &p->timer);
        r = sh_gpu_projection_read(ctx, &j, what, out);
    }
    if (timing)
        *timing = (sh_gpu_timing){.wall_ms = wall_ms, .project_ms = gpu_timer_ms(&p->timer, SH_GPU_PROJECT),
                                  .reduce_ms = gpu_timer_ms(&p->timer, SH_GPU_REDUCE)};
    sh_gpu_projection_destroy(ctx, &j);
    return r;
}

bn_result sh_gpu_upload_latlong(gpu_context *ctx, const image *img, const char *name, gpu_image *out)
{
    return gpu_image_create(ctx, &(gpu_image_desc){.name = name, .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = img->width,
                                                   .height = img->height, .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT,
                                                   .data = img->px}, out);
}

bn_result sh_gpu_upload_cube(gpu_context *ctx, const cubemap *cube, const char *name, gpu_image *out)
{
    // The faces are stacked in cube_face order: the six layers one after the other.
    return gpu_image_create(ctx, &(gpu_image_desc){.name = name, .format = VK_FORMAT_R32G32B32A32_SFLOAT, .width = cube->size,
                                                   .height = cube->size, .layers = 6, .array = true,
                                                   .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_STORAGE_BIT, .data = cube->faces.px}, out);
}

// ---- maps in their own form ---------------------------------------------------------------------------------------
// The decisions of envmap_open (image/envmap.c), stopping before cube sources are resampled to lat-long.
bn_result sh_gpu_map_open(const char *spec, uint32_t width, sh_gpu_map *m)
{
    memset(m, 0, sizeof *m);
    m->source = SH_GPU_LATLONG;
    struct stat st;
    if (!spec || !*spec || envmap_spec_is_generated(spec)) return envmap_open(spec, width, &m->latlong);
    if (stat(spec, &st) == 0 && S_ISDIR(st.st_mode)) {
        m->source = SH_GPU_CUBE;
        return cubemap_load_faces(spec, &m->cube);
    }
    image img;
    image_load_info info;
    bn_result r = image_load(spec, NULL, &img, &info);
    if (r) return r;
    bool cross = (img.width / 4 == img.height / 3 && img.width % 4 == 0 && img.height % 3 == 0) ||
                 (img.width / 3 == img.height / 4 && img.width % 3 == 0 && img.height % 4 == 0);
    if (info.envmap == IMAGE_ENVMAP_CUBE || (info.envmap == IMAGE_ENVMAP_NONE && img.width != 2 * img.height && cross)) {
        m->source = SH_GPU_CUBE;
        r = info.envmap == IMAGE_ENVMAP_CUBE ? cubemap_from_openexr(&img, spec, &m->cube) : cubemap_from_cross(&img, spec, &m->cube);
        image_free(&img);
        return r;
    }
    if (info.envmap == IMAGE_ENVMAP_NONE && img.width == 2 * img.height) {
        m->latlong = img;
        return BN_OK;
    }
    return envmap_from_image(&img, &info, spec, width, &m->latlong); // OpenEXR lat-long conversion, or the refusal
}

void sh_gpu_map_free(sh_gpu_map *m)
{
    image_free(&m->latlong);
    cubemap_free(&m->cube);
    memset(m, 0, sizeof *m);
}

bn_result sh_gpu_map_upload(gpu_context *ctx, const sh_gpu_map *m, const char *name, gpu_image *out)
{
    return m->source == SH_GPU_CUBE ? sh_gpu_upload_cube(ctx, &m->cube, name, out) : sh_gpu_upload_latlong(ctx, &m->latlong, name, out);
}

static void cube_texel_dir(void *user, uint32_t x, uint32_t y, double dir[3])
{
    const cubemap *c = user;
    cubemap_texel_dir_d(c->size, (int)(y / c->size), x, y % c->size, dir);
}

static double cube_texel_solid_angle(void *user, uint32_t x, uint32_t y)
{
    const cubemap *c = user;
    return cubemap_texel_solid_angle_sr(c->size, x, y % c->size);
}

bn_result sh_gpu_map_project_d(int order, const sh_gpu_map *m, const char *what, sh_coeffs *out)
{
    if (m->source == SH_GPU_LATLONG) return sh_project_latlong_d(order, &m->latlong, what, out);
    sh_image_mapping map = {.dir = cube_texel_dir, .solid_angle_sr = cube_texel_solid_angle, .user = (void *)&m->cube};
    return sh_project_image_d(order, &m->cube.faces, &map, what, out);
}

// BN_EINPUT (one line naming what, out zeroed) when a projected coefficient is not finite, else BN_OK.
static bn_result finite_or_input_error(int order, const char *what, sh_coeffs *out)
{
    for (int k = 0; k < sh_count(order); k++)
        for (int ch = 0; ch < 3; ch++)
            if (!isfinite(out->c[k][ch])) {
                log_error("%s: the map has non-finite texels (the projection is not finite)", what);
                sh_coeffs_zero(out, order);
                return BN_EINPUT;
            }
    return BN_OK;
}

// ---- CPU twin of sh_project_latlong.glsl --------------------------------------------------------------------------
// The same operations in the same order as the double shader (column angles rotated and re-read every 64 columns,
// Chebyshev recurrence for n phi', row moments, the recurrence for N_l^n, rotation back), summed row by row.
bn_result sh_gpu_latlong_model_d(int order, const image *img, const char *what, sh_coeffs *out)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    const uint32_t w = img->width, h = img->height;
    double *geo = bn_try_alloc((size_t)latlong_row_offset(w) + 4 * (size_t)h, sizeof(double), what);
    if (!geo) return BN_EFAIL;
    latlong_geometry(w, h, geo);
    const double *rows = geo + latlong_row_offset(w), cd = geo[0], sd = geo[1];
    const sh_recurrence_table *t = sh_table();
    sh_coeffs frame; // c' in the frame d' = Q d
    sh_coeffs_zero(&frame, order);
    for (uint32_t j = 0; j < h; j++) {
        double mc[SH_MAX_ORDER][3] = {{0}}, ms[SH_MAX_ORDER][3] = {{0}}, c1 = 1, s1 = 0;
        for (uint32_t i = 0; i < w; i++) {
            const float *px = image_at(img, i, j);
            for (int ch = 0; ch < 3; ch++) mc[0][ch] += px[ch];
            if (order < 2) continue;
            if ((i & 63) == 0) c1 = geo[SH_GPU_GEO_COLUMNS + SH_GPU_COLUMN_STRIDE * i], s1 = geo[SH_GPU_GEO_COLUMNS + SH_GPU_COLUMN_STRIDE * i + 1];
            double cq = 1, sq = 0, cp = c1, sp = s1, c2 = cp + cp;
            for (int n = 1; n < order; n++) {
                if (n > 1) {
                    double cn = c2 * cp - cq, sn = c2 * sp - sq;
                    cq = cp, cp = cn, sq = sp, sp = sn;
                }
                for (int ch = 0; ch < 3; ch++) mc[n][ch] += px[ch] * cp, ms[n][ch] += px[ch] * sp;
            }
            double cn = c1 * cd - s1 * sd;
            s1 = s1 * cd + c1 * sd;
            c1 = cn;
        }
        const double ct = rows[4 * j], st = rows[4 * j + 1];
        double sn = rows[4 * j + 2]; // Omega sin^n th
        for (int n = 0; n < order; n++) {
            if (n > 0) sn *= st;
            double p2 = 0, p1 = t->nmm[n];
            for (int l = n; l < order; l++) {
                if (l > n) {
                    double p = t->a[l][n] * (ct * p1 - t->b[l][n] * p2);
                    p2 = p1;
                    p1 = p;
                }
                for (int ch = 0; ch < 3; ch++) {
                    frame.c[sh_index(l, n)][ch] += p1 * (sn * mc[n][ch]);
                    if (n > 0) frame.c[sh_index(l, -n)][ch] += p1 * (sn * ms[n][ch]);
                }
            }
        }
    }
    free(geo);
    sh_rotation rot;
    sh_rotation_init(&rot, order, k_frame_to_world);
    sh_rotation_apply(&rot, &frame, out);
    return finite_or_input_error(order, what, out);
}

// ---- CPU twin of sh_project_cube.glsl -----------------------------------------------------------------------------
// The octet algorithm in plain C double: per quadrant texel (x, y) of the positive face of each axis, the 8 texels
// whose directions are s * d (the opposite face and the mirrors x -> N-1-x, y -> N-1-y), their signed sums
// P_b = sum_u (-1)^popcount(u & b) f_u over the sign patterns u (bit 0 x, 1 y, 2 z negated), and the basis of d once:
// c_lm += Y_lm(d) Omega P_b(l, m), b the parity of Y_lm in x, y, z. A middle row or column weighs half (it is its
// own mirror).
static unsigned cube_parity(int l, int m)
{
    const int a = abs(m);
    return (unsigned)(m >= 0 ? (a & 1) : ((a + 1) & 1)) | (m < 0 ? 2u : 0u) | (unsigned)(((l - a) & 1) << 2);
}

bn_result sh_gpu_cube_model_d(int order, const cubemap *c, const char *what, sh_coeffs *out)
{
    BN_CHECK(order >= 1 && order <= SH_MAX_ORDER);
    static const unsigned g[3][3] = {{5, 4, 2}, {6, 1, 4}, {5, 1, 2}}; // per axis: gf, gx, gy (sh_project_cube.glsl)
    const uint32_t n = c->size, q = (n + 1) / 2;
    sh_coeffs_zero(out, order);
    for (int axis = 0; axis < 3; axis++)
        for (uint32_t y = 0; y < q; y++)
            for (uint32_t x = 0; x < q; x++) {
                double f[8][3], d[3], yb[SH_MAX_COEFFS];
                for (unsigned k = 0; k < 8; k++) { // k = fi + 2 mx + 4 my
                    const unsigned u = (k & 1 ? g[axis][0] : 0) ^ (k & 2 ? g[axis][1] : 0) ^ (k & 4 ? g[axis][2] : 0);
                    const uint32_t tx = k & 2 ? n - 1 - x : x, ty = k & 4 ? n - 1 - y : y;
                    const float *px = image_at(&c->faces, tx, (uint32_t)(2 * axis + (k & 1)) * n + ty);
                    for (int ch = 0; ch < 3; ch++) f[u][ch] = px[ch];
                }
                for (unsigned h = 1; h < 8; h += h)
                    for (unsigned u = 0; u < 8; u++)
                        if (!(u & h))
                            for (int ch = 0; ch < 3; ch++) {
                                const double e = f[u][ch], o = f[u | h][ch];
                                f[u][ch] = e + o, f[u | h][ch] = e - o;
                            }
                const double om = cubemap_texel_solid_angle_sr(n, x, y) * (x == n - 1 - x ? 0.5 : 1) * (y == n - 1 - y ? 0.5 : 1);
                cubemap_texel_dir_d(n, 2 * axis, x, y, d);
                sh_eval_d(order, d, yb);
                for (int l = 0; l < order; l++)
                    for (int m = -l; m <= l; m++) {
                        const unsigned b = cube_parity(l, m);
                        for (int ch = 0; ch < 3; ch++) out->c[sh_index(l, m)][ch] += yb[sh_index(l, m)] * (om * f[b][ch]);
                    }
            }
    return finite_or_input_error(order, what, out);
}
