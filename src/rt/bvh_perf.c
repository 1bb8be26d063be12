// CPU ray-casting throughput (rays per second), for the benchmark harness and docs/rt.md.
#include "rt/ray.h"

#include "rt/bvh.h"

#include <stdlib.h>
#include <string.h>

#include "core/util.h"

static inline uint64_t splitmix64(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static inline float rnd01(uint64_t *s) { return (float)(splitmix64(s) >> 40) * (1.0f / 16777216.0f); } // [0, 1)

static void ray_set(rt_ray *r, vec3 o, vec3 d, float tmin, float tmax)
{
    r->org_tmin = (gvec4){o.x, o.y, o.z, tmin};
    r->dir_tmax = (gvec4){d.x, d.y, d.z, tmax};
}

// Pinhole camera outside the bounds, 45 degree field of view, one ray per pixel in 8x8 tiles.
static void coherent_rays(const rt_bvh *bvh, rt_ray *rays, uint32_t count)
{
    vec3 lo = v3_load(bvh->bounds_min), hi = v3_load(bvh->bounds_max);
    vec3 c = v3_scale(v3_add(lo, hi), 0.5f);
    float radius = 0.5f * v3_len(v3_sub(hi, lo));
    vec3 fwd = v3_norm(v3(-0.3f, -0.4f, -1.0f));
    vec3 eye = v3_madd(c, fwd, -2.6f * radius); // the bounding sphere fills the ~45 degree view
    vec3 right = v3_norm(v3_cross(fwd, v3(0, 1, 0))), up = v3_cross(right, fwd);
    uint32_t side = 8;
    while ((uint64_t)side * side < count) side += 8;
    float tan_half = tanf(0.5f * 45.0f * (float)M_PI / 180.0f);
    uint32_t i = 0;
    for (uint32_t ty = 0; ty < side && i < count; ty += 8)
        for (uint32_t tx = 0; tx < side && i < count; tx += 8)
            for (uint32_t y = ty; y < ty + 8 && i < count; y++)
                for (uint32_t x = tx; x < tx + 8 && i < count; x++) {
                    float sx = (2.0f * (x + 0.5f) / side - 1.0f) * tan_half;
                    float sy = (1.0f - 2.0f * (y + 0.5f) / side) * tan_half;
                    vec3 d = v3_norm(v3_add(fwd, v3_add(v3_scale(right, sx), v3_scale(up, sy))));
                    ray_set(&rays[i++], eye, d, 0.0f, INFINITY);
                }
}

// From random points of random triangles (from their corners when `vertex`) into the hemisphere above them
// (uniform in solid angle).
static void incoherent_rays(const rt_bvh *bvh, rt_ray *rays, uint32_t count, uint64_t seed, bool vertex)
{
    uint64_t s = seed;
    for (uint32_t i = 0; i < count; i++) {
        uint32_t tri = (uint32_t)(splitmix64(&s) % bvh->tri_count);
        const rt_tri *t = &bvh->tris[tri];
        vec3 v0 = v3(t->v0.x, t->v0.y, t->v0.z), v1 = v3(t->v1.x, t->v1.y, t->v1.z), v2 = v3(t->v2x, t->v2y, t->v2z);
        vec3 n = v3_norm(v3_cross(v3_sub(v1, v0), v3_sub(v2, v0)));
        if (n.x == 0 && n.y == 0 && n.z == 0) n = v3(0, 1, 0); // degenerate triangle: any direction will do
        // Uniform point: (1 - sqrt(a), sqrt(a)(1 - b), sqrt(a) b) (Shirley & Chiu / Osada et al. 2002).
        float a = sqrtf(rnd01(&s)), b = rnd01(&s);
        float u = a * (1 - b), v = a * b, w = 1 - u - v;
        vec3 p = v3_add(v3_add(v3_scale(v0, w), v3_scale(v1, u)), v3_scale(v2, v));
        if (vertex) p = b < 1.0f / 3.0f ? v0 : (b < 2.0f / 3.0f ? v1 : v2); // b is uniform in [0, 1)
        // Uniform hemisphere: cos(theta) uniform in [0, 1).
        float z = rnd01(&s), phi = 2.0f * (float)M_PI * rnd01(&s), r = sqrtf(fmaxf(0.0f, 1 - z * z));
        vec3 tt, bb;
        v3_frame(n, &tt, &bb);
        vec3 d = v3_add(v3_add(v3_scale(tt, r * cosf(phi)), v3_scale(bb, r * sinf(phi))), v3_scale(n, z));
        ray_set(&rays[i], rt_offset_ray(p, n), d, 0.0f, INFINITY);
    }
}

void rt_perf_make_rays(const rt_bvh *bvh, rt_perf_ray_kind kind, uint32_t count, uint64_t seed, rt_ray *rays)
{
    BN_CHECK(bvh->tri_count > 0);
    if (kind == RT_PERF_COHERENT) coherent_rays(bvh, rays, count);
    else incoherent_rays(bvh, rays, count, seed ? seed : 1, kind == RT_PERF_VERTEX);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median_rays_s(const rt_bvh *bvh, const rt_ray *rays, rt_hit *hits, uint32_t count, uint32_t flags,
                            uint32_t threads, uint32_t repeats)
{
    double rates[64];
    rt_trace_rays(bvh, rays, count, hits, flags, threads); // warm-up: caches, page faults of `hits`
    for (uint32_t k = 0; k < repeats; k++) {
        double t0 = time_now_s();
        rt_trace_rays(bvh, rays, count, hits, flags, threads);
        double dt = time_now_s() - t0;
        rates[k] = dt > 0 ? count / dt : 0.0;
    }
    qsort(rates, repeats, sizeof rates[0], cmp_double);
    return repeats % 2 ? rates[repeats / 2] : 0.5 * (rates[repeats / 2 - 1] + rates[repeats / 2]);
}

static double hit_fraction(const rt_hit *hits, uint32_t count)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < count; i++) n += hits[i].prim != RT_NO_HIT;
    return count ? (double)n / count : 0.0;
}

bn_result rt_measure_throughput(const rt_bvh *bvh, const rt_perf_desc *desc, rt_perf *out)
{
    rt_perf_desc d = desc ? *desc : (rt_perf_desc){0};
    if (!d.ray_count) d.ray_count = 1u << 18;
    if (!d.threads) d.threads = 1;
    if (!d.repeats) d.repeats = 5;
    if (d.repeats > 64) d.repeats = 64;
    if (!d.seed) d.seed = 1;
    memset(out, 0, sizeof *out);
    if (bvh->tri_count == 0) {
        log_error("ray-casting benchmark: the BVH has no triangles");
        return BN_EINPUT;
    }
    rt_ray *rays = bn_try_alloc(d.ray_count, sizeof(rt_ray), "benchmark rays");
    rt_hit *hits = bn_try_alloc(d.ray_count, sizeof(rt_hit), "benchmark hits");
    if (!rays || !hits) {
        free(rays);
        free(hits);
        return BN_EFAIL;
    }
    out->ray_count = d.ray_count, out->threads = d.threads, out->repeats = d.repeats;

    coherent_rays(bvh, rays, d.ray_count);
    out->closest_coherent_rays_s = median_rays_s(bvh, rays, hits, d.ray_count, 0, d.threads, d.repeats);
    out->coherent_hit_fraction = hit_fraction(hits, d.ray_count);
    out->any_coherent_rays_s = median_rays_s(bvh, rays, hits, d.ray_count, RT_TRACE_ANY_HIT, d.threads, d.repeats);

    incoherent_rays(bvh, rays, d.ray_count, d.seed, false);
    out->closest_incoherent_rays_s = median_rays_s(bvh, rays, hits, d.ray_count, 0, d.threads, d.repeats);
    out->incoherent_hit_fraction = hit_fraction(hits, d.ray_count);
    out->any_incoherent_rays_s = median_rays_s(bvh, rays, hits, d.ray_count, RT_TRACE_ANY_HIT, d.threads, d.repeats);
    free(rays);
    free(hits);
    return BN_OK;
}

void rt_perf_json(const rt_perf *p, json_writer *j)
{
    json_object_begin(j);
    json_kint(j, "rays", p->ray_count);
    json_kint(j, "threads", p->threads);
    json_kint(j, "repeats", p->repeats);
    json_knumber(j, "closest_coherent_rays_s", p->closest_coherent_rays_s);
    json_knumber(j, "any_coherent_rays_s", p->any_coherent_rays_s);
    json_knumber(j, "closest_incoherent_rays_s", p->closest_incoherent_rays_s);
    json_knumber(j, "any_incoherent_rays_s", p->any_incoherent_rays_s);
    json_knumber(j, "coherent_hit_fraction", p->coherent_hit_fraction);
    json_knumber(j, "incoherent_hit_fraction", p->incoherent_hit_fraction);
    json_object_end(j);
}
