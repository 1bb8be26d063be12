#include "support/rsm_eval.h"

#include "core/util.h"
#include "image/envmap.h"
#include "image/image.h"
#include "scene/build.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *const rsm_region_names[RSM_REGION_COUNT] = {"floor", "ceiling", "walls", "boxes", "other", "all"};

static bool has(const char *name, const char *word)
{
    char low[SCENE_NAME_MAX];
    size_t i = 0;
    for (; name[i] && i + 1 < sizeof low; i++) low[i] = (char)tolower((unsigned char)name[i]);
    low[i] = 0;
    return strstr(low, word) != NULL;
}

static int region_of_name(const char *n)
{
    if (has(n, "floor")) return RSM_REGION_FLOOR;
    if (has(n, "ceiling")) return RSM_REGION_CEILING;
    if (has(n, "wall") || has(n, "back") || has(n, "left") || has(n, "right")) return RSM_REGION_WALLS;
    if (has(n, "box") || has(n, "test_img")) return RSM_REGION_BOXES;
    return -1;
}

rsm_region rsm_region_of_surface(const scene *s, int surface)
{
    if (surface < 0 || surface >= (int)s->surface_count) return RSM_REGION_OTHER;
    int r = region_of_name(s->materials[s->surfaces[surface].material].name);
    if (r < 0) r = region_of_name(s->surfaces[surface].name);
    return r < 0 ? RSM_REGION_OTHER : (rsm_region)r;
}

void rsm_frame_free(rsm_frame *f)
{
    free(f->final);
    free(f->indirect);
    free(f->direct);
    free(f->position);
    free(f->normal);
    free(f->albedo);
    memset(f, 0, sizeof *f);
}

bn_result rsm_frame_render(gpu_context *ctx, rsm_renderer *r, gpu_scene *g, const gpu_environment *env,
                           const render_camera *cam, rsm_frame *out)
{
    memset(out, 0, sizeof *out);
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "rsm.frame");
    rsm_frame_begin(ctx, r, cmd);
    rsm_record(ctx, cmd, r, g, env, cam);
    bn_result res = gpu_cmd_submit_wait(ctx, cmd, &out->wall_ms);
    if (res) return res;
    rsm_collect(ctx, r);
    out->width = r->settings.width, out->height = r->settings.height;
    out->recomputed_fraction = r->recomputed_fraction;
    size_t n = (size_t)out->width * out->height * 4;
    float **dst[6] = {&out->final, &out->indirect, &out->direct, &out->position, &out->normal, &out->albedo};
    gpu_image *src[6] = {&r->hdr, &r->indirect, &r->direct.hdr, &r->direct.gb.position, &r->direct.gb.normal, &r->direct.gb.albedo};
    for (int i = 0; i < 6; i++) {
        *dst[i] = bn_try_alloc(n, sizeof(float), "rsm frame");
        if (!*dst[i]) {
            rsm_frame_free(out);
            return BN_EFAIL;
        }
        // The G-buffer's normal and albedo are half floats: convert after reading.
        uint32_t bytes = gpu_format_size(src[i]->format);
        if (bytes == 16) {
            res = gpu_image_readback(ctx, src[i], 0, *dst[i], n * sizeof(float));
        } else {
            uint16_t *h = bn_try_alloc(n, sizeof *h, "rsm frame");
            res = h ? gpu_image_readback(ctx, src[i], 0, h, n * sizeof *h) : BN_EFAIL;
            if (!res)
                for (size_t k = 0; k < n; k++) (*dst[i])[k] = image_half_to_float(h[k]);
            free(h);
        }
        if (res) {
            rsm_frame_free(out);
            return res;
        }
    }
    // Without store_indirect the indirect image is not written: recover it as final - direct (exact to the
    // rounding of the sum, ~1e-7 of the direct light).
    if (!r->settings.store_indirect)
        for (size_t k = 0; k < n; k++) out->indirect[k] = (k & 3) == 3 ? 0.0f : out->final[k] - out->direct[k];
    return BN_OK;
}

bn_result rsm_layer_read(gpu_context *ctx, rsm_renderer *r, uint32_t layer, rsm_layer_cpu *out)
{
    memset(out, 0, sizeof *out);
    uint32_t S = r->settings.rsm_size;
    size_t n = (size_t)S * S * 4;
    float *pos = bn_try_alloc(n, sizeof(float), "rsm layer");
    uint32_t *nf = bn_try_alloc(n, sizeof(uint32_t), "rsm layer");
    bn_result res = pos && nf ? BN_OK : BN_EFAIL;
    if (!res) res = gpu_image_readback(ctx, &r->position, layer, pos, n * sizeof(float));
    if (!res) res = gpu_image_readback(ctx, &r->normal_flux, layer, nf, n * sizeof(uint32_t));
    if (res) {
        free(pos);
        free(nf);
        return res;
    }
    *out = (rsm_layer_cpu){.size = S, .position = pos, .normal_flux = nf, .light = r->lights[layer]};
    return BN_OK;
}

void rsm_layer_free(rsm_layer_cpu *m)
{
    free((void *)m->position);
    free((void *)m->normal_flux);
    memset(m, 0, sizeof *m);
}

void rsm_compare(const scene *s, const rsm_receivers *rcv, const double *E_ref, const rsm_frame *f, double K,
                 const uint8_t *mask, rsm_error *out)
{
    memset(out, 0, sizeof *out);
    double sum_abs[RSM_REGION_COUNT] = {0}, sum_ref[RSM_REGION_COUNT] = {0}, sum_gpu[RSM_REGION_COUNT] = {0},
           sum_sq[RSM_REGION_COUNT] = {0};
    size_t n = (size_t)f->width * f->height;
    out->nonfinite = rsm_frame_nonfinite(f);
    uint8_t *used = calloc(n, 1);
    if (!used) return;
    for (size_t i = 0; i < n; i++) {
        int surf = rcv->surface[i];
        if (surf < 0 || (mask && !mask[i])) continue;
        const float *p = f->position + 4 * i;
        if (p[3] == 0 || f->albedo[4 * i + 3] == 0) continue;
        const double *q = rcv->position + 3 * i;
        double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
        double cx = q[0] - rcv->camera[0], cy = q[1] - rcv->camera[1], cz = q[2] - rcv->camera[2];
        if (dx * dx + dy * dy + dz * dz > 1e-6 * (cx * cx + cy * cy + cz * cz)) continue;
        // At an edge both surfaces have the same position: the normals must agree too.
        const float *gn = f->normal + 4 * i;
        const double *rn = rcv->normal + 3 * i;
        if (gn[0] * rn[0] + gn[1] * rn[1] + gn[2] * rn[2] < 0.9 * sqrt(gn[0] * gn[0] + gn[1] * gn[1] + gn[2] * gn[2])) continue;
        const scene_material *m = &s->materials[s->surfaces[surf].material];
        int reg = rsm_region_of_surface(s, surf);
        used[i] = 1;
        for (int c = 0; c < 3; c++) {
            double ref = K * m->base_color[c] / M_PI * E_ref[3 * i + c], gpu = f->indirect[4 * i + c];
            for (int k = 0; k < 2; k++) {
                int R = k ? RSM_REGION_ALL : reg;
                sum_abs[R] += fabs(gpu - ref), sum_ref[R] += ref, sum_gpu[R] += gpu, sum_sq[R] += (gpu - ref) * (gpu - ref);
            }
        }
        out->pixels[reg]++;
        out->pixels[RSM_REGION_ALL]++;
    }
    for (int R = 0; R < RSM_REGION_COUNT; R++) {
        double m = out->pixels[R] ? sum_ref[R] / (3.0 * out->pixels[R]) : 0;
        out->ref_mean[R] = m;
        out->gpu_mean[R] = out->pixels[R] ? sum_gpu[R] / (3.0 * out->pixels[R]) : 0;
        out->rel_l1[R] = sum_ref[R] > 0 ? sum_abs[R] / sum_ref[R] : (out->pixels[R] ? sum_abs[R] : 0);
        out->rel_rms[R] = m > 0 ? sqrt(sum_sq[R] / (3.0 * out->pixels[R])) / m : 0;
    }
    for (size_t i = 0; i < n; i++) {
        if (!used[i]) continue;
        const scene_material *m = &s->materials[s->surfaces[rcv->surface[i]].material];
        int reg = rsm_region_of_surface(s, rcv->surface[i]);
        for (int c = 0; c < 3; c++) {
            double ref = K * m->base_color[c] / M_PI * E_ref[3 * i + c], gpu = f->indirect[4 * i + c];
            for (int k = 0; k < 2; k++) {
                int R = k ? RSM_REGION_ALL : reg;
                if (ref > 0.05 * out->ref_mean[R]) out->max_ratio[R] = fmax(out->max_ratio[R], gpu / ref);
            }
        }
    }
    free(used);
}

uint32_t rsm_frame_nonfinite(const rsm_frame *f)
{
    uint32_t bad = 0;
    size_t n = (size_t)f->width * f->height * 4;
    for (size_t i = 0; i < n; i++) bad += !isfinite(f->final[i]) + !isfinite(f->indirect[i]);
    return bad;
}

double rsm_flicker(const rsm_frame *a, const rsm_frame *b)
{
    double sq = 0, sum = 0;
    size_t cnt = 0, n = (size_t)a->width * a->height;
    for (size_t i = 0; i < n; i++) {
        if (a->position[4 * i + 3] == 0 || b->position[4 * i + 3] == 0 || a->albedo[4 * i + 3] == 0) continue;
        for (int c = 0; c < 3; c++) {
            double d = a->indirect[4 * i + c] - b->indirect[4 * i + c];
            sq += d * d, sum += a->indirect[4 * i + c], cnt++;
        }
    }
    return cnt && sum > 0 ? sqrt(sq / cnt) / (sum / cnt) : 0;
}

double rsm_indirect_rel_rms(const rsm_frame *f, const rsm_frame *converged)
{
    return rsm_flicker(converged, f);
}

bn_result rsm_scene_shared_cornell(const char *path, scene *out)
{
    bn_result r = scene_load(path, &(scene_load_opts){0}, out);
    if (r) return r;
    float cx = 0.5f * (out->bounds_min[0] + out->bounds_max[0]), cz = 0.5f * (out->bounds_min[2] + out->bounds_max[2]);
    float top = out->bounds_max[1];
    scene_light *l = realloc(out->lights, (out->light_count + 1) * sizeof *l);
    if (!l) {
        log_error("%s: out of memory", path);
        scene_free(out);
        return BN_EFAIL;
    }
    out->lights = l;
    out->lights[out->light_count++] = scene_light_spot("spot", v3(cx, top - 0.04f, cz), v3(0, -1, 0), 20.0f, (float)(30 * M_PI / 180),
                                                       (float)(55 * M_PI / 180), v3(1, 1, 1));
    scene_camera *c = realloc(out->cameras, (out->camera_count + 1) * sizeof *c);
    if (!c) {
        log_error("%s: out of memory", path);
        scene_free(out);
        return BN_EFAIL;
    }
    out->cameras = c;
    float cy = 0.5f * (out->bounds_min[1] + out->bounds_max[1]);
    // A new first camera: the built-in box's view (3.6 m from the centre of a 2 m box, 40 degrees).
    memmove(out->cameras + 1, out->cameras, out->camera_count * sizeof *c);
    out->cameras[0] = scene_camera_look_at("front", v3(cx, cy, cz + 3.6f), v3(cx, cy, cz), v3(0, 1, 0), (float)(40 * M_PI / 180), 0.05f, 50.0f);
    out->camera_count++;
    scene_update_derived(out);
    return BN_OK;
}

bn_result rsm_testbed_init(rsm_testbed *t, gpu_context *ctx, scene *s, uint32_t w, uint32_t h, uint32_t stride, double cell_m)
{
    memset(t, 0, sizeof *t);
    t->s = s;
    t->stride = stride ? stride : 1;
    t->cell_m = cell_m;
    bn_result r;
    if ((r = rt_bvh_init_scene(&t->bvh, s, NULL))) return r;
    if (s->environment[0] && (r = envmap_open(s->environment, 256, &t->env_img))) goto fail;
    if ((r = camera_from_scene(s, -1, w, h, &t->cam)) || (r = gpu_scene_create(ctx, s, &t->gs)) ||
        (r = gpu_environment_create(ctx, t->env_img.px ? &t->env_img : NULL, 1.0f, &t->env)) ||
        (r = rsm_receivers_from_camera(s, &t->bvh, &t->cam, &t->rcv)))
        goto fail;
    // One receiver per stride x stride cell, at a hashed position inside it: a fixed grid would coincide with
    // the low-resolution samples (pixels F i + F/2) for some F and hide the interpolation's error.
    for (uint32_t y = 0; y < h; y++)
        for (uint32_t x = 0; x < w; x++) {
            uint32_t cx = x / t->stride, cy = y / t->stride, hsh = (cx * 73856093u) ^ (cy * 19349663u);
            hsh ^= hsh >> 13, hsh *= 0x5bd1e995u, hsh ^= hsh >> 15;
            if (x % t->stride != hsh % t->stride || y % t->stride != (hsh >> 8) % t->stride) t->rcv.surface[(size_t)y * w + x] = -1;
        }
    t->E_ref = bn_try_alloc(3 * (size_t)w * h, sizeof(double), "reference image");
    if (!t->E_ref) {
        r = BN_EFAIL;
        goto fail;
    }
    if ((r = rsm_testbed_update_reference(t))) goto fail;
    return BN_OK;
fail:
    rsm_testbed_finish(t, ctx);
    return r;
}

bn_result rsm_testbed_update_reference(rsm_testbed *t)
{
    double t0 = time_now_s();
    rsm_reference ref;
    bn_result r = rsm_reference_init(&ref, &(rsm_reference_desc){.scene = t->s, .bvh = &t->bvh, .cell_m = t->cell_m, .visibility = t->visibility});
    if (r) return r;
    r = rsm_reference_image(&ref, &t->rcv, t->E_ref);
    rsm_reference_finish(&ref);
    t->ref_s = time_now_s() - t0;
    return r;
}

void rsm_testbed_finish(rsm_testbed *t, gpu_context *ctx)
{
    if (t->gs.src) gpu_scene_destroy(ctx, &t->gs);
    gpu_environment_destroy(ctx, &t->env);
    image_free(&t->env_img);
    rsm_receivers_free(&t->rcv);
    free(t->E_ref);
    rt_bvh_finish(&t->bvh);
    memset(t, 0, sizeof *t);
}

void rsm_scene_grazing(scene *out, float elevation_deg)
{
    scene_builder b;
    scene_builder_init(&b, "rsm-grazing");
    scene_material m = scene_material_diffuse("white", 0.7f, 0.7f, 0.7f);
    int w = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "floor", w, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 1, 1);
    scene_builder_add_quad(&b, "wall", w, v3(-2, 0, -2), v3(4, 0, 0), v3(0, 2, 0), 1, 1);
    float e = elevation_deg * (float)(M_PI / 180);
    scene_light sun = scene_light_directional("sun", v3(0, -sinf(e), -cosf(e)), 10.0f, v3(1, 1, 1));
    scene_builder_add_light(&b, &sun);
    scene_camera c = scene_camera_look_at("front", v3(0, 1.6f, 3.5f), v3(0, 0.5f, -1.5f), v3(0, 1, 0), (float)(50 * M_PI / 180), 0.05f, 50);
    scene_builder_add_camera(&b, &c);
    scene_builder_finish(&b, out);
}

void rsm_scene_thin(scene *out)
{
    scene_builder b;
    scene_builder_init(&b, "rsm-thin");
    scene_material m = scene_material_diffuse("white", 0.7f, 0.7f, 0.7f);
    scene_material p = scene_material_diffuse("panel", 0.7f, 0.7f, 0.7f);
    p.double_sided = true;
    int w = scene_builder_add_material(&b, &m), pm = scene_builder_add_material(&b, &p);
    scene_builder_add_quad(&b, "floor", w, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 1, 1);
    scene_builder_add_quad(&b, "thin_wall", pm, v3(0, 0, -0.6f), v3(0, 0, 1.2f), v3(0, 1, 0), 1, 1); // normal +X
    scene_light spot = scene_light_spot("spot", v3(-1.2f, 1.4f, 0.2f), v3_norm(v3(1.2f, -1.0f, -0.2f)), 20.0f, (float)(25 * M_PI / 180),
                                        (float)(50 * M_PI / 180), v3(1, 1, 1));
    scene_builder_add_light(&b, &spot);
    scene_camera c = scene_camera_look_at("side", v3(2.6f, 1.3f, 1.2f), v3(0, 0.4f, 0), v3(0, 1, 0), (float)(50 * M_PI / 180), 0.05f, 50);
    scene_builder_add_camera(&b, &c);
    scene_builder_finish(&b, out);
}

// Distance from p to triangle (a, b, c): Ericson, "Real-Time Collision Detection", 5.1.5 (closest point by
// Voronoi regions).
static double point_triangle_distance(const double p[3], const double a[3], const double b[3], const double c[3])
{
    double ab[3], ac[3], ap[3], q[3];
    for (int k = 0; k < 3; k++) ab[k] = b[k] - a[k], ac[k] = c[k] - a[k], ap[k] = p[k] - a[k];
#define DOT(u, v) ((u)[0] * (v)[0] + (u)[1] * (v)[1] + (u)[2] * (v)[2])
    double d1 = DOT(ab, ap), d2 = DOT(ac, ap);
    if (d1 <= 0 && d2 <= 0) {
        memcpy(q, a, sizeof q);
    } else {
        double bp[3], cp[3];
        for (int k = 0; k < 3; k++) bp[k] = p[k] - b[k], cp[k] = p[k] - c[k];
        double d3 = DOT(ab, bp), d4 = DOT(ac, bp), d5 = DOT(ab, cp), d6 = DOT(ac, cp);
        double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
        if (d3 >= 0 && d4 <= d3) memcpy(q, b, sizeof q);
        else if (d6 >= 0 && d5 <= d6) memcpy(q, c, sizeof q);
        else if (vc <= 0 && d1 >= 0 && d3 <= 0) for (int k = 0; k < 3; k++) q[k] = a[k] + ab[k] * d1 / (d1 - d3);
        else if (vb <= 0 && d2 >= 0 && d6 <= 0) for (int k = 0; k < 3; k++) q[k] = a[k] + ac[k] * d2 / (d2 - d6);
        else if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
            double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            for (int k = 0; k < 3; k++) q[k] = b[k] + (c[k] - b[k]) * w;
        } else {
            double den = 1.0 / (va + vb + vc), v = vb * den, w = vc * den;
            for (int k = 0; k < 3; k++) q[k] = a[k] + ab[k] * v + ac[k] * w;
        }
    }
#undef DOT
    double d[3] = {p[0] - q[0], p[1] - q[1], p[2] - q[2]};
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

uint8_t *rsm_contact_mask(const scene *s, const rsm_receivers *rcv, double dist)
{
    size_t n = (size_t)rcv->width * rcv->height;
    uint8_t *mask = calloc(n, 1);
    if (!mask) return NULL;
    for (size_t i = 0; i < n; i++) {
        if (rcv->surface[i] < 0) continue;
        for (uint32_t t = 0; t < s->index_count / 3 && !mask[i]; t++) {
            if (rsm_surface_of_prim(s, t) == rcv->surface[i]) continue;
            double v[3][3];
            for (int k = 0; k < 3; k++)
                for (int c = 0; c < 3; c++) v[k][c] = s->positions[3 * s->indices[3 * t + k] + c];
            if (point_triangle_distance(rcv->position + 3 * i, v[0], v[1], v[2]) < dist) mask[i] = 1;
        }
    }
    return mask;
}
