// Environment decomposition: compact bright sources out as directional lights (env_decompose.h has the derivation).
#include "image/env_decompose.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "image/envmap.h"

const env_decompose_params env_decompose_default = {
    .k_median = 100, .max_solid_angle_sr = 0.05, .min_share = 0.02, .grow = 1, .max_lights = 4};

static double luma(const float *px) { return 0.2126 * px[0] + 0.7152 * px[1] + 0.0722 * px[2]; }

typedef struct texel_y {
    float y;
    uint32_t row;
} texel_y;

static int cmp_texel_y(const void *a, const void *b)
{
    float x = ((const texel_y *)a)->y, y = ((const texel_y *)b)->y;
    return (x > y) - (x < y);
}

// The solid-angle-weighted median luminance: the Y below which half of the sphere lies.
static bn_result weighted_median(const image *map, const double *row_sr, double *out)
{
    size_t n = (size_t)map->width * map->height;
    texel_y *t = bn_try_alloc(n, sizeof *t, "environment decomposition");
    if (!t) return BN_EFAIL;
    for (size_t i = 0; i < n; i++) t[i] = (texel_y){(float)luma(map->px + 4 * i), (uint32_t)(i / map->width)};
    qsort(t, n, sizeof *t, cmp_texel_y);
    double half = 2 * M_PI, acc = 0;
    *out = t[n - 1].y;
    for (size_t i = 0; i < n; i++) {
        acc += row_sr[t[i].row];
        if (acc >= half) {
            *out = t[i].y;
            break;
        }
    }
    free(t);
    return BN_OK;
}

// The 8 neighbours of texel (x, y) on the sphere: columns wrap, rows 0 and H-1 meet themselves across the pole.
static int neighbours(uint32_t w, uint32_t h, uint32_t i, uint32_t out[8])
{
    int64_t x = i % w, y = i / w, n = 0;
    for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
            if (!dx && !dy) continue;
            int64_t yy = y + dy, xx = x + dx;
            if (yy < 0 || yy >= (int64_t)h) yy = y, xx += w / 2;
            xx = ((xx % w) + w) % w;
            out[n++] = (uint32_t)(yy * w + xx);
        }
    return (int)n;
}

static void column_table(uint32_t w, double *col);
static void irradiance(const image *map, const double *col, const double n[3], double out[3]);

typedef struct component {
    uint32_t seed;
    double sr, flux_y;
} component;

typedef struct work {
    const image *map;
    const double *row_sr;
    int32_t *label;   // 0: below T or not reached yet; c + 1: component c
    int16_t *owner;   // -1 or the source index
    int16_t *ring;    // -1 or the source whose ring it is in
    uint32_t *stack;
    double *col;      // column_table
    component *comp;
    int ncomp, capcomp;
} work;

// Labels the component of texels above T that contains seed (label id), summing its solid angle and flux.
static void flood(work *wk, uint32_t seed, int32_t id, double threshold, component *c)
{
    uint32_t w = wk->map->width, h = wk->map->height, nb[8], top = 0;
    *c = (component){.seed = seed};
    wk->label[seed] = id;
    wk->stack[top++] = seed;
    while (top) {
        uint32_t t = wk->stack[--top];
        double sr = wk->row_sr[t / w];
        c->sr += sr;
        c->flux_y += luma(wk->map->px + 4 * (size_t)t) * sr;
        int n = neighbours(w, h, t, nb);
        for (int k = 0; k < n; k++)
            if (!wk->label[nb[k]] && luma(wk->map->px + 4 * (size_t)nb[k]) > threshold) {
                wk->label[nb[k]] = id;
                wk->stack[top++] = nb[k];
            }
    }
}

static bn_result find_components(work *wk, double threshold)
{
    size_t n = (size_t)wk->map->width * wk->map->height;
    for (size_t i = 0; i < n; i++) {
        if (wk->label[i] || !(luma(wk->map->px + 4 * i) > threshold)) continue;
        if (wk->ncomp == wk->capcomp) {
            int cap = wk->capcomp ? 2 * wk->capcomp : 64;
            component *c = realloc(wk->comp, (size_t)cap * sizeof *c);
            if (!c) {
                log_error("environment decomposition: out of memory");
                return BN_EFAIL;
            }
            wk->comp = c, wk->capcomp = cap;
        }
        flood(wk, (uint32_t)i, wk->ncomp + 1, threshold, &wk->comp[wk->ncomp]);
        wk->ncomp++;
    }
    return BN_OK;
}

static int cmp_flux_desc(const void *a, const void *b)
{
    double x = ((const component *)a)->flux_y, y = ((const component *)b)->flux_y;
    return (x < y) - (x > y);
}

// The region of source s: its component's texels (label id), then `grow` rings of unowned texels. Returns the
// texel count; the texels are wk->stack[0 .. count).
static uint32_t gather_region(work *wk, uint32_t seed, int32_t id, int16_t s, int grow)
{
    uint32_t w = wk->map->width, h = wk->map->height, nb[8], count = 0;
    wk->owner[seed] = s;
    wk->stack[count++] = seed;
    for (uint32_t i = 0; i < count; i++) {
        int n = neighbours(w, h, wk->stack[i], nb);
        for (int k = 0; k < n; k++)
            if (wk->label[nb[k]] == id && wk->owner[nb[k]] < 0) wk->owner[nb[k]] = s, wk->stack[count++] = nb[k];
    }
    for (int g = 0, from = 0; g < grow; g++) {
        uint32_t end = count;
        for (uint32_t i = (uint32_t)from; i < end; i++) {
            int n = neighbours(w, h, wk->stack[i], nb);
            for (int k = 0; k < n; k++)
                if (wk->owner[nb[k]] < 0) wk->owner[nb[k]] = s, wk->stack[count++] = nb[k];
        }
        from = (int)end;
    }
    return count;
}

// Fill, direction, illuminance and bounds of source s over its region texels[0 .. count).
static bool measure_source(work *wk, const uint32_t *texels, uint32_t count, int16_t s, double flux_y, env_light_source *L)
{
    const image *map = wk->map;
    uint32_t w = map->width, h = map->height, nb[8];
    double ring_sr = 0, fill[3] = {0, 0, 0};
    memset(L, 0, sizeof *L);
    for (uint32_t i = 0; i < count; i++) {
        int n = neighbours(w, h, texels[i], nb);
        for (int k = 0; k < n; k++) {
            if (wk->owner[nb[k]] >= 0 || wk->ring[nb[k]] == s) continue;
            wk->ring[nb[k]] = s;
            double sr = wk->row_sr[nb[k] / w];
            const float *px = map->px + 4 * (size_t)nb[k];
            for (int c = 0; c < 3; c++) fill[c] += px[c] * sr;
            ring_sr += sr;
        }
    }
    for (int c = 0; c < 3; c++) L->fill[c] = ring_sr > 0 ? fill[c] / ring_sr : 0;
    double m[3][3] = {{0}}, my[3] = {0, 0, 0}, sum_w[3] = {0, 0, 0}, sum_wy = 0, peak = 0;
    for (uint32_t i = 0; i < count; i++) {
        uint32_t t = texels[i];
        double sr = wk->row_sr[t / w], dir[3], wt[3];
        envmap_dir_d(((t % w) + 0.5) / w, ((t / w) + 0.5) / h, dir);
        const float *px = map->px + 4 * (size_t)t;
        for (int c = 0; c < 3; c++) wt[c] = (px[c] - L->fill[c]) * sr, sum_w[c] += wt[c];
        double wy = 0.2126 * wt[0] + 0.7152 * wt[1] + 0.0722 * wt[2];
        sum_wy += wy;
        peak = fmax(peak, wy / sr);
        for (int a = 0; a < 3; a++) {
            my[a] += wy * dir[a];
            for (int c = 0; c < 3; c++) m[c][a] += wt[c] * dir[a];
        }
        L->region_sr += sr;
    }
    double len = sqrt(my[0] * my[0] + my[1] * my[1] + my[2] * my[2]);
    if (!(len > 0) || !(peak > 0)) return false;
    for (int a = 0; a < 3; a++) L->dir[a] = my[a] / len;
    L->illuminance_y = len;
    double cos_r = 1;
    for (int c = 0; c < 3; c++) {
        L->illuminance[c] = m[c][0] * L->dir[0] + m[c][1] * L->dir[1] + m[c][2] * L->dir[2];
        double p2 = 0;
        for (int a = 0; a < 3; a++) p2 += (m[c][a] - L->illuminance[c] * L->dir[a]) * (m[c][a] - L->illuminance[c] * L->dir[a]);
        L->error_linear[c] = sqrt(p2);
        L->error_bound[c] = fabs(sum_w[c] - L->illuminance[c]);
    }
    for (uint32_t i = 0; i < count; i++) {
        uint32_t t = texels[i];
        double sr = wk->row_sr[t / w], dir[3];
        envmap_dir_d(((t % w) + 0.5) / w, ((t / w) + 0.5) / h, dir);
        double dd = sqrt((dir[0] - L->dir[0]) * (dir[0] - L->dir[0]) + (dir[1] - L->dir[1]) * (dir[1] - L->dir[1]) +
                         (dir[2] - L->dir[2]) * (dir[2] - L->dir[2]));
        cos_r = fmin(cos_r, dir[0] * L->dir[0] + dir[1] * L->dir[1] + dir[2] * L->dir[2]);
        const float *px = map->px + 4 * (size_t)t;
        for (int c = 0; c < 3; c++) L->error_bound[c] += fabs((px[c] - L->fill[c]) * sr) * dd;
    }
    L->radius_deg = acos(fmax(-1.0, fmin(1.0, cos_r))) * 180 / M_PI;
    L->source_sr = sum_wy / peak;
    L->flux_share = flux_y > 0 ? sum_wy / flux_y : 0;
    double e_map[3];
    irradiance(map, wk->col, L->dir, e_map);
    double e_map_y = 0.2126 * e_map[0] + 0.7152 * e_map[1] + 0.0722 * e_map[2];
    L->share = e_map_y > 0 ? L->illuminance_y / e_map_y : 0;
    L->texels = count;
    return true;
}

static bool params_ok(const env_decompose_params *p)
{
    return p->k_median > 1 && isfinite(p->k_median) && p->max_solid_angle_sr > 0 && p->max_solid_angle_sr <= 4 * M_PI &&
           p->min_share >= 0 && p->min_share <= 1 && p->grow >= 0 && p->grow <= 8 && p->max_lights >= 1 &&
           p->max_lights <= ENV_DECOMPOSE_MAX_LIGHTS;
}

bn_result env_decompose(const image *map, const env_decompose_params *p, env_decomposition *out, image *remainder)
{
    if (!p) p = &env_decompose_default;
    memset(out, 0, sizeof *out);
    if (remainder) memset(remainder, 0, sizeof *remainder);
    if (!params_ok(p)) {
        log_error("environment decomposition: bad parameters (k > 1, solid angle in (0, 4 pi], share in [0, 1], grow 0..8, "
                  "1..%d lights)", ENV_DECOMPOSE_MAX_LIGHTS);
        return BN_EINPUT;
    }
    if (map->width < 4 || map->height < 2) {
        log_error("environment decomposition: a %ux%u map is too small (at least 4x2)", map->width, map->height);
        return BN_EINPUT;
    }
    const uint32_t w = map->width, h = map->height;
    const size_t n = (size_t)w * h;
    work wk = {.map = map};
    double *row_sr = bn_try_alloc(h, sizeof *row_sr, "environment decomposition");
    wk.label = bn_try_alloc(n, sizeof *wk.label, "environment decomposition");
    wk.owner = bn_try_alloc(n, sizeof *wk.owner, "environment decomposition");
    wk.ring = bn_try_alloc(n, sizeof *wk.ring, "environment decomposition");
    wk.stack = bn_try_alloc(n, sizeof *wk.stack, "environment decomposition");
    wk.col = bn_try_alloc(2 * (size_t)w, sizeof *wk.col, "environment decomposition");
    bn_result r = row_sr && wk.label && wk.owner && wk.ring && wk.stack && wk.col ? BN_OK : BN_EFAIL;
    if (r) goto done;
    column_table(w, wk.col);
    wk.row_sr = row_sr;
    for (uint32_t y = 0; y < h; y++) row_sr[y] = envmap_texel_solid_angle_sr(w, h, y);
    memset(wk.label, 0, n * sizeof *wk.label);
    memset(wk.owner, 0xff, n * sizeof *wk.owner);
    memset(wk.ring, 0xff, n * sizeof *wk.ring);
    for (size_t i = 0; i < n; i++) out->flux_y += luma(map->px + 4 * i) * row_sr[i / w];
    if ((r = weighted_median(map, row_sr, &out->median_y))) goto done;
    // A map that is black over half the sphere or more (median 0: a lone spot light) is measured against its mean.
    out->threshold_y = p->k_median * (out->median_y > 0 ? out->median_y : out->flux_y / (4 * M_PI));
    if (remainder) {
        if ((r = image_alloc(remainder, w, h, "environment remainder"))) goto done;
        memcpy(remainder->px, map->px, n * 4 * sizeof *map->px);
    }
    if (!(out->flux_y > 0)) goto done;
    if ((r = find_components(&wk, out->threshold_y))) goto done;
    out->candidates = wk.ncomp;
    component kept[ENV_DECOMPOSE_MAX_LIGHTS];
    int nkept = 0;
    if (wk.ncomp) qsort(wk.comp, (size_t)wk.ncomp, sizeof *wk.comp, cmp_flux_desc); // labels stay with the seeds
    for (int c = 0; c < wk.ncomp && nkept < p->max_lights; c++)
        if (wk.comp[c].sr <= p->max_solid_angle_sr) kept[nkept++] = wk.comp[c];
    // Regions first (every source's region, grown), then the rings, so that no ring takes another source's texels.
    uint32_t *texels[ENV_DECOMPOSE_MAX_LIGHTS] = {0}, count[ENV_DECOMPOSE_MAX_LIGHTS] = {0};
    for (int s = 0; s < nkept && !r; s++) {
        count[s] = gather_region(&wk, kept[s].seed, wk.label[kept[s].seed], (int16_t)s, 0);
        if (!(texels[s] = bn_try_alloc(count[s] + 1, sizeof **texels, "environment decomposition"))) r = BN_EFAIL;
        else memcpy(texels[s], wk.stack, count[s] * sizeof **texels);
    }
    for (int s = 0; s < nkept && !r; s++) { // the growth, one source after another in order of power
        for (uint32_t i = 0; i < count[s]; i++) wk.owner[texels[s][i]] = -1;
        uint32_t c = gather_region(&wk, kept[s].seed, wk.label[kept[s].seed], (int16_t)s, p->grow);
        uint32_t *t = realloc(texels[s], (c + 1) * sizeof *t);
        if (!t) {
            log_error("environment decomposition: out of memory");
            r = BN_EFAIL;
            break;
        }
        memcpy(t, wk.stack, c * sizeof *t);
        texels[s] = t, count[s] = c;
    }
    for (int s = 0; s < nkept && !r; s++) {
        env_light_source *L = &out->light[out->count];
        if (!measure_source(&wk, texels[s], count[s], (int16_t)s, out->flux_y, L) || L->share < p->min_share) continue;
        out->count++;
        if (remainder)
            for (uint32_t i = 0; i < count[s]; i++)
                for (int c = 0; c < 3; c++) remainder->px[4 * (size_t)texels[s][i] + c] = (float)L->fill[c];
    }
    for (int s = 0; s < nkept; s++) free(texels[s]);
done:
    free(row_sr);
    free(wk.label);
    free(wk.owner);
    free(wk.ring);
    free(wk.stack);
    free(wk.col);
    free(wk.comp);
    if (r && remainder) image_free(remainder);
    return r;
}

// envmap_dir_d's texel-centre directions, (sin theta sin phi, cos theta, -sin theta cos phi), from a column table
// of (sin phi, cos phi) and one (sin theta, cos theta) per row.
static void column_table(uint32_t w, double *col)
{
    for (uint32_t x = 0; x < w; x++) {
        double phi = 2.0 * M_PI * ((x + 0.5) / w - 0.5);
        col[2 * x] = sin(phi), col[2 * x + 1] = cos(phi);
    }
}

static void irradiance(const image *map, const double *col, const double n[3], double out[3])
{
    const uint32_t w = map->width, h = map->height;
    out[0] = out[1] = out[2] = 0;
    for (uint32_t y = 0; y < h; y++) {
        double row[3] = {0, 0, 0}, sr = envmap_texel_solid_angle_sr(w, h, y), theta = M_PI * ((y + 0.5) / h);
        double st = sin(theta), ct = cos(theta), a = n[0] * st, b = n[1] * ct, c = -n[2] * st;
        const float *px = map->px + 4 * (size_t)y * w;
        for (uint32_t x = 0; x < w; x++) {
            double cs = a * col[2 * x] + b + c * col[2 * x + 1];
            if (cs <= 0) continue;
            for (int k = 0; k < 3; k++) row[k] += px[4 * x + k] * cs;
        }
        for (int k = 0; k < 3; k++) out[k] += row[k] * sr;
    }
}

bn_result env_irradiance_d(const image *map, const double n[3], double out[3])
{
    double *col = bn_try_alloc(2 * (size_t)map->width, sizeof *col, "environment irradiance");
    if (!col) return BN_EFAIL;
    column_table(map->width, col);
    irradiance(map, col, n, out);
    free(col);
    return BN_OK;
}
