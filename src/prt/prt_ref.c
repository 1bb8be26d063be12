// CPU references of the transport: the twin of the GPU bake (same directions, float, CPU BVH) and an independent
// Monte Carlo estimate in double (prt.h).
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "prt/prt.h"
#include "rt/ray.h"
#include "scene/brdf.h"

// ---- the twin of the GPU bake -----------------------------------------------------------------------------------

typedef struct hit_info {
    bool escaped;       // the ray left the scene
    bool front;         // it hit the front side of a triangle (then tri, b[] are set)
    uint32_t tri;
    float b[3];
} hit_info;

static hit_info trace_ray(const prt_mesh *m, const rt_bvh *bvh, vec3 org, vec3 w, bool closest)
{
    hit_info h = {0};
    if (!closest) {
        h.escaped = !rt_any_hit(bvh, org, w, 0.0f, INFINITY);
        return h;
    }
    rt_hit hit;
    if (!rt_closest_hit(bvh, org, w, 0.0f, INFINITY, &hit)) {
        h.escaped = true;
        return h;
    }
    h.tri = hit.prim;
    const uint32_t *t = m->indices + 3 * (size_t)hit.prim;
    vec3 p0 = v3_load(m->positions + 3 * t[0]), p1 = v3_load(m->positions + 3 * t[1]), p2 = v3_load(m->positions + 3 * t[2]);
    vec3 g = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
    h.front = v3_dot(g, w) < 0.0f;
    h.b[0] = 1.0f - hit.u - hit.v, h.b[1] = hit.u, h.b[2] = hit.v;
    return h;
}

// One vertex's sums while its rays come in, in ray order.
typedef struct twin_vertex {
    uint32_t v;
    vec3 n, org;
    float phi[PRT_MAX_GLOSSY_ORDER];
    float *acc, *accg;  // nk * channels, and (glossy) nk * nk * channels
} twin_vertex;

static void twin_begin(const prt_mesh *m, int order, bool glossy, size_t nd, uint32_t vertex, float *acc, float *accg, twin_vertex *tv)
{
    *tv = (twin_vertex){.v = vertex, .acc = acc, .accg = accg};
    vec3 p = v3_load(m->positions + 3 * (size_t)vertex);
    tv->n = v3_load(m->normals + 3 * (size_t)vertex);
    tv->org = rt_offset_ray(p, tv->n);
    if (glossy) {
        double phid[PRT_MAX_GLOSSY_ORDER];
        brdf_phong_zh(m->albedo_exponent[4 * (size_t)vertex + 3], order, phid);
        for (int l = 0; l < order; l++) tv->phi[l] = (float)phid[l];
    }
    memset(acc, 0, nd * sizeof(float));
    if (glossy) memset(accg, 0, nd * order * order * sizeof(float));
}

// Ray w of the vertex with what it met, h: R(w) added to the sums (and the glossy matrix).
static void twin_add(const prt_mesh *m, int order, prt_trace trace, bool glossy, uint32_t channels, const float *prev, twin_vertex *tv,
                     vec3 w, const hit_info *h)
{
    int nk = order * order;
    size_t nd = (size_t)nk * channels;
    float r_in[SH_MAX_COEFFS * 3];
    if (h->escaped) {
        float y[SH_MAX_COEFFS], wd[3] = {w.x, w.y, w.z};
        sh_eval_f(order, wd, y);
        for (int k = 0; k < nk; k++)
            for (uint32_t c = 0; c < channels; c++) r_in[k * channels + c] = y[k];
    } else if (h->front && trace == PRT_TRACE_GATHER) {
        const uint32_t *t = m->indices + 3 * (size_t)h->tri;
        float a[3] = {0, 0, 0};
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 3; c++) a[c] += h->b[i] * m->albedo_exponent[4 * (size_t)t[i] + c];
        for (int k = 0; k < nk; k++)
            for (uint32_t c = 0; c < channels; c++) {
                float g = 0;
                for (int i = 0; i < 3; i++) g += h->b[i] * prev[((size_t)t[i] * nk + k) * channels + c];
                r_in[k * channels + c] = a[c] * g;
            }
    } else {
        return; // blocked: R = 0
    }
    for (size_t i = 0; i < nd; i++) tv->acc[i] += r_in[i];
    if (glossy) {
        vec3 rw = brdf_reflect(w, tv->n);
        float yr[SH_MAX_COEFFS], rd[3] = {rw.x, rw.y, rw.z};
        sh_eval_f(order, rd, yr);
        for (int l = 0; l < order; l++)
            for (int mm = -l; mm <= l; mm++) {
                int j = sh_index(l, mm);
                float pj = tv->phi[l] * yr[j];
                for (size_t i = 0; i < nd; i++) tv->accg[(size_t)j * nd + i] += r_in[i] * pj;
            }
    }
}

static void twin_end(const twin_vertex *tv, uint32_t rays, bool glossy, size_t nd, size_t nk, float *out_diffuse, float *out_glossy)
{
    for (size_t i = 0; i < nd; i++) out_diffuse[i] = tv->acc[i] / (float)rays;
    if (glossy) {
        float scale = (float)M_PI / (float)rays;
        for (size_t i = 0; i < nd * nk; i++) out_glossy[i] = tv->accg[i] * scale;
    }
}

size_t prt_cpu_group_scratch_floats(const prt_settings *s, uint32_t channels)
{
    size_t nd = prt_diffuse_floats(s->order, channels), nk = (size_t)s->order * s->order;
    size_t ray = (sizeof(vec3) + sizeof(hit_info) + sizeof(float) - 1) / sizeof(float);
    return PRT_CPU_GROUP * (nd + nd * nk + PRT_CPU_RAY_CHUNK * ray);
}

// Direction-major: for a chunk of strata, stratum s of every vertex of the group is traced before stratum s + 1
// (neighbouring vertices' rays of one stratum are nearly parallel from nearby origins: they walk the same nodes,
// which stay in cache), then each vertex's rays of the chunk are summed in ray order. Every vertex's sums see the
// same rays in the same order as a vertex baked alone, so the grouping changes nothing in the result.
void prt_cpu_bake_group(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, prt_trace trace, bool glossy, uint32_t channels,
                        const float *prev, const uint32_t *vertices, uint32_t count, float *scratch, float *out_diffuse,
                        float *out_glossy)
{
    BN_CHECK(count <= PRT_CPU_GROUP);
    int order = s->order;
    size_t nk = (size_t)order * order, nd = nk * channels;
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    twin_vertex tv[PRT_CPU_GROUP];
    float *acc = scratch, *accg = acc + PRT_CPU_GROUP * nd;
    vec3 *dirs = (vec3 *)(accg + PRT_CPU_GROUP * nd * nk);
    hit_info *hits = (hit_info *)(dirs + PRT_CPU_GROUP * PRT_CPU_RAY_CHUNK);
    for (uint32_t i = 0; i < count; i++)
        twin_begin(m, order, glossy, nd, vertices[i], acc + i * nd, accg + i * nd * nk, &tv[i]);
    for (uint32_t s0 = 0; s0 < s->rays; s0 += PRT_CPU_RAY_CHUNK) {
        uint32_t n = s->rays - s0 < PRT_CPU_RAY_CHUNK ? s->rays - s0 : PRT_CPU_RAY_CHUNK;
        for (uint32_t j = 0; j < n; j++)
            for (uint32_t i = 0; i < count; i++) {
                vec3 w = dirs[i * PRT_CPU_RAY_CHUNK + j] = prt_direction(s->seed, tv[i].v, s0 + j, sx, sy, tv[i].n);
                hits[i * PRT_CPU_RAY_CHUNK + j] = trace == PRT_TRACE_NONE ? (hit_info){.escaped = true}
                                                                           : trace_ray(m, bvh, tv[i].org, w, trace == PRT_TRACE_GATHER);
            }
        for (uint32_t i = 0; i < count; i++)
            for (uint32_t j = 0; j < n; j++)
                twin_add(m, order, trace, glossy, channels, prev, &tv[i], dirs[i * PRT_CPU_RAY_CHUNK + j], &hits[i * PRT_CPU_RAY_CHUNK + j]);
    }
    for (uint32_t i = 0; i < count; i++)
        twin_end(&tv[i], s->rays, glossy, nd, nk, out_diffuse + (size_t)tv[i].v * nd, glossy ? out_glossy + (size_t)tv[i].v * nd * nk : NULL);
}

void prt_cpu_bake_vertex(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, prt_trace trace, bool glossy,
                         uint32_t channels, const float *prev, uint32_t vertex, float *out_diffuse, float *out_glossy)
{
    int order = s->order;
    size_t nk = (size_t)order * order, nd = nk * channels;
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    float *acc = calloc(nd, sizeof(float)), *accg = glossy ? calloc(nd * nk, sizeof(float)) : NULL;
    BN_CHECK(acc && (!glossy || accg));
    twin_vertex tv;
    twin_begin(m, order, glossy, nd, vertex, acc, accg, &tv);
    for (uint32_t si = 0; si < s->rays; si++) {
        vec3 w = prt_direction(s->seed, vertex, si, sx, sy, tv.n);
        hit_info h = trace == PRT_TRACE_NONE ? (hit_info){.escaped = true} : trace_ray(m, bvh, tv.org, w, trace == PRT_TRACE_GATHER);
        twin_add(m, order, trace, glossy, channels, prev, &tv, w, &h);
    }
    twin_end(&tv, s->rays, glossy, nd, nk, out_diffuse, out_glossy);
    free(acc);
    free(accg);
}

bn_result prt_cpu_bake(const prt_mesh *m, const prt_settings *s, prt_data *out)
{
    rt_bvh bvh;
    bn_result r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "prt cpu bake", .positions = m->positions, .vertex_count = m->vertex_count,
                                                   .indices = m->indices, .tri_count = m->index_count / 3});
    if (r) return r;
    out->channels = prt_channels(s);
    out->settings = *s;
    if (!out->diffuse && (r = prt_data_alloc(out))) {
        rt_bvh_finish(&bvh);
        return r;
    }
    double t0 = time_now_s();
    r = prt_cpu_bake_run(m, &bvh, s, &(prt_cpu_run){0}, out->diffuse, out->glossy);
    out->bake_s = time_now_s() - t0;
    snprintf(out->device, sizeof out->device, "%s", PRT_CPU_DEVICE);
    rt_bvh_finish(&bvh);
    return r;
}

// ---- independent Monte Carlo in double ---------------------------------------------------------------------------

typedef struct mc_ctx {
    const prt_mesh *m;
    const rt_bvh *bvh;
    int order, nk;
    bool shadowed;
    const uint32_t *rays;
    uint64_t state;
    uint32_t channels;
} mc_ctx;

static double mc_rand(mc_ctx *c) // splitmix64 -> [0, 1)
{
    uint64_t z = (c->state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

// Cosine-weighted direction about n (Malley's method), double.
static void mc_direction(mc_ctx *c, const double n[3], double w[3])
{
    double r = sqrt(mc_rand(c)), ph = 2 * M_PI * mc_rand(c);
    double x = r * cos(ph), y = r * sin(ph), z = sqrt(fmax(0, 1 - r * r));
    double s = copysign(1.0, n[2]), a = -1.0 / (s + n[2]), b = n[0] * n[1] * a;
    double t[3] = {1 + s * n[0] * n[0] * a, s * b, -s * n[0]}, bt[3] = {b, s + n[1] * n[1] * a, -n[1]};
    double l = 0;
    for (int i = 0; i < 3; i++) w[i] = t[i] * x + bt[i] * y + n[i] * z, l += w[i] * w[i];
    for (int i = 0; i < 3; i++) w[i] /= sqrt(l);
}

// T(x, b) = E[V Y(w) + (1 - V) front a_h T(h, b - 1)] for b levels of bounces left; out: nk * channels.
static void mc_estimate(mc_ctx *c, const double p[3], const double n[3], int bounces, int level, double *out, double *sq)
{
    uint32_t nr = c->rays[level];
    size_t nd = (size_t)c->nk * c->channels;
    double *sample = calloc(nd, sizeof(double)), *sub = calloc(nd, sizeof(double));
    BN_CHECK(sample && sub);
    memset(out, 0, nd * sizeof(double));
    if (sq) memset(sq, 0, nd * sizeof(double));
    vec3 org = rt_offset_ray(v3((float)p[0], (float)p[1], (float)p[2]), v3((float)n[0], (float)n[1], (float)n[2]));
    for (uint32_t s = 0; s < nr; s++) {
        double w[3];
        mc_direction(c, n, w);
        vec3 wf = v3((float)w[0], (float)w[1], (float)w[2]);
        memset(sample, 0, nd * sizeof(double));
        bool escaped = true;
        rt_hit hit;
        if (c->shadowed) escaped = bounces > 0 ? !rt_closest_hit(c->bvh, org, wf, 0, INFINITY, &hit) : !rt_any_hit(c->bvh, org, wf, 0, INFINITY);
        if (escaped) {
            double y[SH_MAX_COEFFS];
            sh_eval_d(c->order, w, y);
            for (int k = 0; k < c->nk; k++)
                for (uint32_t ch = 0; ch < c->channels; ch++) sample[k * c->channels + ch] = y[k];
        } else if (bounces > 0) {
            const uint32_t *t = c->m->indices + 3 * (size_t)hit.prim;
            double b[3] = {1.0 - hit.u - hit.v, hit.u, hit.v}, hp[3] = {0}, hn[3] = {0}, a[3] = {0};
            for (int i = 0; i < 3; i++)
                for (int d = 0; d < 3; d++) {
                    hp[d] += b[i] * c->m->positions[3 * t[i] + d];
                    hn[d] += b[i] * c->m->normals[3 * t[i] + d];
                    a[d] += b[i] * c->m->albedo_exponent[4 * t[i] + d];
                }
            vec3 p0 = v3_load(c->m->positions + 3 * t[0]), p1 = v3_load(c->m->positions + 3 * t[1]), p2 = v3_load(c->m->positions + 3 * t[2]);
            vec3 g = v3_cross(v3_sub(p1, p0), v3_sub(p2, p0));
            if (v3_dot(g, wf) < 0) { // front side
                double l = sqrt(hn[0] * hn[0] + hn[1] * hn[1] + hn[2] * hn[2]);
                for (int d = 0; d < 3; d++) hn[d] /= l;
                mc_estimate(c, hp, hn, bounces - 1, level + 1, sub, NULL);
                for (size_t i = 0; i < nd; i++) sample[i] = a[i % c->channels] * sub[i];
            }
        }
        for (size_t i = 0; i < nd; i++) {
            out[i] += sample[i];
            if (sq) sq[i] += sample[i] * sample[i];
        }
    }
    for (size_t i = 0; i < nd; i++) {
        out[i] /= nr;
        if (sq) sq[i] = sqrt(fmax(0, sq[i] / nr - out[i] * out[i]) / nr);
    }
    free(sample);
    free(sub);
}

void prt_mc_reference(const prt_mesh *m, const rt_bvh *bvh, int order, bool shadowed, int bounces, const uint32_t *rays,
                      const double p[3], const double n[3], uint64_t seed, double *t, double *stderr_out)
{
    mc_ctx c = {m, bvh, order, order * order, shadowed || bounces > 0, rays, seed * 0x2545F4914F6CDD1Dull + 1, bounces > 0 ? 3u : 1u};
    mc_estimate(&c, p, n, bounces, 0, t, stderr_out);
}
