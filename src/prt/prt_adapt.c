// Adaptive subdivision of the bake mesh (prt_adapt.h): the growing mesh, the split rule, longest-edge bisection,
// the renumbering, and the mesh-error predictor and measurement.
#include "prt/prt_adapt.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "rt/bvh.h"

static double dist3(const float *a, const float *b)
{
    double d0 = (double)a[0] - b[0], d1 = (double)a[1] - b[1], d2 = (double)a[2] - b[2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

static bool grow(void **p, size_t count, size_t size)
{
    void *q = realloc(*p, count * size > 0 ? count * size : 1);
    if (!q) return false;
    *p = q;
    return true;
}

static bool reserve_vertices(prt_adapt_mesh *a, uint64_t need)
{
    if (need <= a->vertex_cap) return true;
    uint64_t cap = a->vertex_cap ? a->vertex_cap : 64;
    while (cap < need) cap *= 2;
    if (cap > UINT32_MAX) return false;
    bool ok = grow((void **)&a->pos, cap, 3 * sizeof(float)) && grow((void **)&a->nrm, cap, 3 * sizeof(float)) &&
              grow((void **)&a->uv, cap, 2 * sizeof(float)) && grow((void **)&a->col, cap, 4 * sizeof(float)) &&
              grow((void **)&a->alb, cap, 4 * sizeof(float)) && grow((void **)&a->vsurf, cap, sizeof(uint32_t));
    if (ok) a->vertex_cap = (uint32_t)cap;
    return ok;
}

bn_result prt_adapt_mesh_init(prt_adapt_mesh *a, const prt_mesh *m)
{
    memset(a, 0, sizeof *a);
    uint32_t nv = m->vertex_count, nt = m->index_count / 3;
    a->indices = malloc((size_t)(nt ? nt : 1) * 3 * sizeof(uint32_t));
    a->tsurf = malloc((size_t)(nt ? nt : 1) * sizeof(uint32_t));
    a->surfaces = malloc((size_t)(m->surface_count ? m->surface_count : 1) * sizeof *a->surfaces);
    if (!a->indices || !a->tsurf || !a->surfaces || !reserve_vertices(a, nv ? nv : 1)) {
        prt_adapt_mesh_free(a);
        log_error("prt adapt: out of memory for a %u-vertex mesh", nv);
        return BN_EFAIL;
    }
    a->vertex_count = nv, a->tri_count = nt, a->surface_count = m->surface_count;
    memcpy(a->pos, m->positions, (size_t)nv * 3 * sizeof(float));
    memcpy(a->nrm, m->normals, (size_t)nv * 3 * sizeof(float));
    memcpy(a->uv, m->texcoords, (size_t)nv * 2 * sizeof(float));
    memcpy(a->col, m->colors, (size_t)nv * 4 * sizeof(float));
    memcpy(a->alb, m->albedo_exponent, (size_t)nv * 4 * sizeof(float));
    memcpy(a->indices, m->indices, (size_t)nt * 3 * sizeof(uint32_t));
    memcpy(a->surfaces, m->surfaces, (size_t)m->surface_count * sizeof *a->surfaces);
    for (uint32_t v = 0; v < nv; v++) a->vsurf[v] = 0;
    for (uint32_t t = 0; t < nt; t++) a->tsurf[t] = 0;
    for (uint32_t i = 0; i < m->surface_count; i++) {
        const scene_surface *sf = &m->surfaces[i];
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) a->vsurf[v] = i;
        for (uint32_t t = sf->first_index / 3; t < (sf->first_index + sf->index_count) / 3; t++) a->tsurf[t] = i;
    }
    return BN_OK;
}

void prt_adapt_mesh_free(prt_adapt_mesh *a)
{
    free(a->pos), free(a->nrm), free(a->uv), free(a->col), free(a->alb), free(a->vsurf);
    free(a->indices), free(a->tsurf), free(a->surfaces);
    memset(a, 0, sizeof *a);
}

void prt_adapt_mesh_view(const prt_adapt_mesh *a, prt_mesh *view)
{
    *view = (prt_mesh){.vertex_count = a->vertex_count, .index_count = 3 * a->tri_count, .positions = a->pos, .normals = a->nrm,
                       .texcoords = a->uv, .colors = a->col, .indices = a->indices, .albedo_exponent = a->alb, .passes = a->levels};
}

double prt_adapt_edge_difference(const float *t_a, const float *t_b, const float *n_a, const float *n_b, int order, uint32_t channels)
{
    int l = order < PRT_ADAPT_RULE_ORDER ? order : PRT_ADAPT_RULE_ORDER;
    double ua[SH_MAX_COEFFS], ub[SH_MAX_COEFFS], na[3] = {n_a[0], n_a[1], n_a[2]}, nb[3] = {n_b[0], n_b[1], n_b[2]};
    prt_unshadowed_analytic(l, na, ua);
    prt_unshadowed_analytic(l, nb, ub);
    double d = 0, ea = 0, eb = 0;
    for (int k = 0; k < l * l; k++) // [k][channel]: the first l^2 coefficients come first
        for (uint32_t c = 0; c < channels; c++) {
            double x = t_a[k * channels + c], y = t_b[k * channels + c], o = (ua[k] - x) - (ub[k] - y);
            d += o * o, ea += x * x, eb += y * y;
        }
    double e = 0.5 * (ea + eb);
    return e > 0 ? sqrt(d / e) : 0;
}

// ---- the edges of the mesh ------------------------------------------------------------------------------------
typedef struct edge_set {
    uint32_t count;
    uint32_t *ends;      // 2 per edge
    uint32_t *tri_edges; // 3 per triangle: edge e of triangle t joins corners e and e + 1
    double *len;
} edge_set;

static void edge_set_free(edge_set *e) { free(e->ends), free(e->tri_edges), free(e->len); }

static bool edge_set_build(const prt_adapt_mesh *a, edge_set *out)
{
    memset(out, 0, sizeof *out);
    size_t slots = 1;
    while (slots < (size_t)a->tri_count * 6) slots *= 2;
    uint64_t *keys = malloc(slots * sizeof *keys);
    uint32_t *vals = malloc(slots * sizeof *vals);
    out->ends = malloc(((size_t)a->tri_count * 3 + 1) * 2 * sizeof(uint32_t));
    out->tri_edges = malloc(((size_t)a->tri_count * 3 + 1) * sizeof(uint32_t));
    out->len = malloc(((size_t)a->tri_count * 3 + 1) * sizeof(double));
    bool ok = keys && vals && out->ends && out->tri_edges && out->len;
    if (ok) {
        memset(keys, 0xFF, slots * sizeof *keys);
        for (uint32_t t = 0; t < a->tri_count; t++)
            for (int e = 0; e < 3; e++) {
                uint32_t p = a->indices[3 * t + e], q = a->indices[3 * t + (e + 1) % 3];
                uint64_t k = p < q ? (uint64_t)p << 32 | q : (uint64_t)q << 32 | p;
                size_t s = (size_t)((k * 0x9E3779B97F4A7C15ull) >> 20) & (slots - 1);
                while (keys[s] != UINT64_MAX && keys[s] != k) s = (s + 1) & (slots - 1);
                if (keys[s] == UINT64_MAX) {
                    keys[s] = k, vals[s] = out->count;
                    out->ends[2 * out->count] = p < q ? p : q, out->ends[2 * out->count + 1] = p < q ? q : p;
                    out->len[out->count] = dist3(a->pos + 3 * (size_t)p, a->pos + 3 * (size_t)q);
                    out->count++;
                }
                out->tri_edges[3 * t + e] = vals[s];
            }
    }
    free(keys), free(vals);
    if (!ok) edge_set_free(out);
    return ok;
}

// The longest edge of triangle t (ties: the smaller edge number, so the choice does not depend on the corner order).
static int longest_edge(const edge_set *es, uint32_t t)
{
    int best = 0;
    for (int e = 1; e < 3; e++) {
        uint32_t x = es->tri_edges[3 * t + e], y = es->tri_edges[3 * t + best];
        if (es->len[x] > es->len[y] || (es->len[x] == es->len[y] && x < y)) best = e;
    }
    return best;
}

// Closes the marks: every triangle with a marked edge marks its longest edge, until nothing changes. Returns the
// number of marked edges.
static uint32_t close_marks(const prt_adapt_mesh *a, const edge_set *es, uint8_t *mark)
{
    bool changed = true;
    while (changed) {
        changed = false;
        for (uint32_t t = 0; t < a->tri_count; t++) {
            const uint32_t *te = es->tri_edges + 3 * (size_t)t;
            if (!(mark[te[0]] | mark[te[1]] | mark[te[2]])) continue;
            uint32_t l = te[longest_edge(es, t)];
            if (!mark[l]) mark[l] = 1, changed = true;
        }
    }
    uint32_t n = 0;
    for (uint32_t e = 0; e < es->count; e++) n += mark[e];
    return n;
}

typedef struct edge_score {
    double d;
    uint32_t edge;
} edge_score;
static int by_score_desc(const void *x, const void *y)
{
    const edge_score *a = x, *b = y;
    if (a->d != b->d) return a->d < b->d ? 1 : -1;
    return a->edge < b->edge ? -1 : a->edge > b->edge;
}

static uint32_t add_midpoint(prt_adapt_mesh *a, uint32_t p, uint32_t q)
{
    uint32_t v = a->vertex_count++;
    for (int i = 0; i < 3; i++) a->pos[3 * v + i] = 0.5f * (a->pos[3 * p + i] + a->pos[3 * q + i]);
    for (int i = 0; i < 2; i++) a->uv[2 * v + i] = 0.5f * (a->uv[2 * p + i] + a->uv[2 * q + i]);
    for (int i = 0; i < 4; i++) a->col[4 * v + i] = 0.5f * (a->col[4 * p + i] + a->col[4 * q + i]);
    for (int i = 0; i < 4; i++) a->alb[4 * v + i] = 0.5f * (a->alb[4 * p + i] + a->alb[4 * q + i]);
    vec3 n = v3_add(v3_load(a->nrm + 3 * p), v3_load(a->nrm + 3 * q));
    float l = v3_len(n);
    v3_store(a->nrm + 3 * v, l > 1e-6f ? v3_scale(n, 1.0f / l) : v3_load(a->nrm + 3 * p));
    a->vsurf[v] = a->vsurf[p];
    return v;
}

// Triangle (c0, c1, c2) whose edge c0-c1 is its longest, with the midpoints m01 (always), m12 and m20 (UINT32_MAX
// when not split): bisect from m01 to c2, then bisect each half whose outer edge is split from that midpoint to m01.
// Every split edge is cut at its midpoint and every child's corners are among the parent's corners and midpoints, so
// neighbours that share a split edge meet at the same vertex.
static uint32_t emit_bisected(uint32_t *out, uint32_t c0, uint32_t c1, uint32_t c2, uint32_t m01, uint32_t m12, uint32_t m20)
{
    uint32_t n = 0;
#define EMIT(x, y, z) (out[3 * n] = (x), out[3 * n + 1] = (y), out[3 * n + 2] = (z), n++)
    if (m20 == UINT32_MAX) EMIT(c0, m01, c2);
    else EMIT(c0, m01, m20), EMIT(m20, m01, c2);
    if (m12 == UINT32_MAX) EMIT(m01, c1, c2);
    else EMIT(m01, c1, m12), EMIT(m01, m12, c2);
#undef EMIT
    return n;
}

// Splits the marked edges (new vertices in edge order) and replaces every touched triangle in place.
static bool split_marked(prt_adapt_mesh *a, const edge_set *es, const uint8_t *mark, uint32_t marked)
{
    uint32_t *mid = malloc(((size_t)es->count + 1) * sizeof *mid);
    uint32_t *idx = malloc(((size_t)a->tri_count * 4 + 1) * 3 * sizeof *idx), *ts = malloc(((size_t)a->tri_count * 4 + 1) * sizeof *ts);
    bool ok = mid && idx && ts && reserve_vertices(a, (uint64_t)a->vertex_count + marked);
    if (ok) {
        for (uint32_t e = 0; e < es->count; e++)
            mid[e] = mark[e] ? add_midpoint(a, es->ends[2 * e], es->ends[2 * e + 1]) : UINT32_MAX;
        uint32_t o = 0;
        for (uint32_t t = 0; t < a->tri_count; t++) {
            const uint32_t *v = a->indices + 3 * (size_t)t, *te = es->tri_edges + 3 * (size_t)t;
            uint32_t n;
            if (!mark[te[0]] && !mark[te[1]] && !mark[te[2]]) {
                memcpy(idx + 3 * (size_t)o, v, 3 * sizeof *v);
                n = 1;
            } else {
                int r = longest_edge(es, t); // marked, by the closure
                n = emit_bisected(idx + 3 * (size_t)o, v[r], v[(r + 1) % 3], v[(r + 2) % 3], mid[te[r]], mid[te[(r + 1) % 3]],
                                  mid[te[(r + 2) % 3]]);
            }
            for (uint32_t i = 0; i < n; i++) ts[o + i] = a->tsurf[t];
            o += n;
        }
        free(a->indices), free(a->tsurf);
        a->indices = idx, a->tsurf = ts, a->tri_count = o;
        idx = ts = NULL;
    }
    free(mid), free(idx), free(ts);
    return ok;
}

bn_result prt_adapt_split(prt_adapt_mesh *a, const float *transport, int order, uint32_t channels, float budget, float ref_edge_m,
                          uint32_t max_vertices, uint32_t *split)
{
    *split = 0;
    edge_set es;
    if (!edge_set_build(a, &es)) {
        log_error("prt adapt: out of memory listing the edges of a %u-triangle mesh", a->tri_count);
        return BN_EFAIL;
    }
    size_t nf = prt_diffuse_floats(order, channels);
    uint8_t *mark = calloc(es.count + 1, 1);
    edge_score *sc = malloc(((size_t)es.count + 1) * sizeof *sc);
    bn_result r = mark && sc ? BN_OK : BN_EFAIL;
    uint32_t n = 0;
    for (uint32_t e = 0; e < es.count && !r; e++) {
        uint32_t p = es.ends[2 * e], q = es.ends[2 * e + 1];
        double d = prt_adapt_edge_difference(transport + p * nf, transport + q * nf, a->nrm + 3 * (size_t)p, a->nrm + 3 * (size_t)q, order,
                                             channels) *
                   (ref_edge_m > 0 ? es.len[e] / ref_edge_m : 1.0);
        if (d > budget) sc[n++] = (edge_score){d, e};
    }
    uint64_t room = max_vertices > a->vertex_count ? max_vertices - a->vertex_count : 0;
    uint32_t keep = n, marked = 0;
    if (!r && n) qsort(sc, n, sizeof *sc, by_score_desc);
    while (!r && keep > 0) { // the largest differences first; fewer until the closure fits the budget
        memset(mark, 0, es.count);
        for (uint32_t i = 0; i < keep; i++) mark[sc[i].edge] = 1;
        marked = close_marks(a, &es, mark);
        if (!max_vertices || marked <= room) break;
        keep /= 2, marked = 0;
    }
    if (!r && marked) {
        if (split_marked(a, &es, mark, marked)) *split = marked, a->levels++;
        else r = BN_EFAIL;
    }
    if (r) log_error("prt adapt: out of memory splitting a %u-vertex mesh", a->vertex_count);
    free(mark), free(sc);
    edge_set_free(&es);
    return r;
}

bn_result prt_adapt_finish(const prt_adapt_mesh *a, const scene *sc, const float *transport, size_t floats, prt_mesh *out,
                           float **transport_out)
{
    memset(out, 0, sizeof *out);
    *transport_out = NULL;
    uint32_t nv = a->vertex_count, ns = a->surface_count, ni = 3 * a->tri_count;
    uint32_t *first = calloc((size_t)ns + 1, sizeof *first), *newid = malloc(((size_t)nv + 1) * sizeof *newid);
    out->surfaces = calloc(ns ? ns : 1, sizeof *out->surfaces);
    out->positions = malloc(((size_t)nv + 1) * 3 * sizeof(float));
    out->normals = malloc(((size_t)nv + 1) * 3 * sizeof(float));
    out->texcoords = malloc(((size_t)nv + 1) * 2 * sizeof(float));
    out->colors = malloc(((size_t)nv + 1) * 4 * sizeof(float));
    out->albedo_exponent = calloc(((size_t)nv + 1) * 4, sizeof(float));
    out->indices = malloc(((size_t)ni + 1) * sizeof(uint32_t));
    float *t = malloc(((size_t)nv * floats + 1) * sizeof(float));
    if (!first || !newid || !out->surfaces || !out->positions || !out->normals || !out->texcoords || !out->colors ||
        !out->albedo_exponent || !out->indices || !t) {
        free(first), free(newid), free(t);
        prt_mesh_free(out);
        log_error("prt adapt: out of memory for the final %u-vertex mesh", nv);
        return BN_EFAIL;
    }
    for (uint32_t v = 0; v < nv; v++) first[a->vsurf[v] + 1]++;
    for (uint32_t i = 0; i < ns; i++) first[i + 1] += first[i];
    for (uint32_t i = 0; i < ns; i++) {
        out->surfaces[i] = a->surfaces[i];
        out->surfaces[i].first_vertex = first[i];
        out->surfaces[i].vertex_count = first[i + 1] - first[i];
    }
    for (uint32_t v = 0; v < nv; v++) {
        uint32_t d = newid[v] = first[a->vsurf[v]]++;
        memcpy(out->positions + 3 * (size_t)d, a->pos + 3 * (size_t)v, 3 * sizeof(float));
        memcpy(out->normals + 3 * (size_t)d, a->nrm + 3 * (size_t)v, 3 * sizeof(float));
        memcpy(out->texcoords + 2 * (size_t)d, a->uv + 2 * (size_t)v, 2 * sizeof(float));
        memcpy(out->colors + 4 * (size_t)d, a->col + 4 * (size_t)v, 4 * sizeof(float));
        memcpy(t + floats * d, transport + floats * v, floats * sizeof(float));
    }
    for (uint32_t i = 0; i < ni; i++) out->indices[i] = newid[a->indices[i]];
    uint32_t at = 0; // triangles stayed in surface order
    for (uint32_t i = 0; i < ns; i++) {
        out->surfaces[i].first_index = 3 * at;
        while (at < a->tri_count && a->tsurf[at] == i) at++;
        out->surfaces[i].index_count = 3 * at - out->surfaces[i].first_index;
    }
    BN_CHECK(at == a->tri_count);
    out->vertex_count = nv, out->index_count = ni, out->surface_count = ns, out->passes = a->levels;
    free(first), free(newid);
    bn_result r = prt_mesh_derive(sc, out);
    if (r) {
        free(t);
        prt_mesh_free(out);
        return r;
    }
    *transport_out = t;
    return BN_OK;
}

// ---- predictor and measurement ----------------------------------------------------------------------------------
void prt_adapt_shade(const prt_data *d, const double *light, float *shade)
{
    uint32_t nk = (uint32_t)(d->settings.order * d->settings.order), ch = d->channels;
    for (uint32_t v = 0; v < d->mesh.vertex_count; v++) {
        const float *t = d->diffuse + (size_t)v * nk * ch;
        double s = 0;
        for (uint32_t k = 0; k < nk; k++)
            for (uint32_t c = 0; c < ch; c++) s += (double)t[k * ch + c] * light[k];
        shade[v] = (float)(s / ch);
    }
}

static double tri_area(const prt_mesh *m, const uint32_t *t)
{
    vec3 p0 = v3_load(m->positions + 3 * (size_t)t[0]), p1 = v3_load(m->positions + 3 * (size_t)t[1]),
         p2 = v3_load(m->positions + 3 * (size_t)t[2]);
    return 0.5 * v3_len(v3_cross(v3_sub(p1, p0), v3_sub(p2, p0)));
}

double prt_adapt_predict(const prt_mesh *m, const float *shade)
{
    double e2 = 0, mean = 0, area = 0;
    for (uint32_t i = 0; i < m->index_count; i += 3) {
        const uint32_t *t = m->indices + i;
        double A = tri_area(m, t), s0 = shade[t[0]], s1 = shade[t[1]], s2 = shade[t[2]];
        e2 += A * ((s0 - s1) * (s0 - s1) + (s1 - s2) * (s1 - s2) + (s2 - s0) * (s2 - s0)) / 3.0;
        mean += A * (fabs(s0) + fabs(s1) + fabs(s2)) / 3.0;
        area += A;
    }
    if (!(area > 0) || !(mean > 0)) return 0;
    return sqrt(PRT_ADAPT_KAPPA * e2 / area) / (mean / area);
}

bn_result prt_adapt_measure(const prt_mesh *m, const float *shade, const prt_mesh *ref, const float *ref_shade, double *error,
                            uint32_t *missed)
{
    *error = 0, *missed = 0;
    rt_bvh bvh;
    bn_result r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "prt adapt measure", .positions = m->positions, .vertex_count = m->vertex_count,
                                                   .indices = m->indices, .tri_count = m->index_count / 3});
    if (r) return r;
    double *w = calloc((size_t)ref->vertex_count + 1, sizeof *w);
    if (!w) {
        rt_bvh_finish(&bvh);
        return BN_EFAIL;
    }
    for (uint32_t i = 0; i < ref->index_count; i += 3) {
        double A = tri_area(ref, ref->indices + i) / 3.0;
        for (int c = 0; c < 3; c++) w[ref->indices[i + c]] += A;
    }
    double size = 0;
    for (int i = 0; i < 3; i++) size = fmax(size, (double)bvh.bounds_max[i] - bvh.bounds_min[i]);
    float eps = (float)(1e-4 * (size > 0 ? size : 1));
    double se = 0, mean = 0, wsum = 0;
    for (uint32_t v = 0; v < ref->vertex_count; v++) {
        vec3 p = v3_load(ref->positions + 3 * (size_t)v), n = v3_load(ref->normals + 3 * (size_t)v);
        rt_hit h;
        bool hit = rt_closest_hit(&bvh, v3_add(p, v3_scale(n, eps)), v3_scale(n, -1.0f), 0.0f, 2.0f * eps, &h) ||
                   rt_closest_hit(&bvh, v3_sub(p, v3_scale(n, eps)), n, 0.0f, 2.0f * eps, &h);
        if (!hit) {
            (*missed)++;
            continue;
        }
        const uint32_t *t = m->indices + 3 * (size_t)h.prim;
        double s = (1.0 - h.u - h.v) * shade[t[0]] + h.u * shade[t[1]] + h.v * shade[t[2]], d = s - ref_shade[v];
        se += w[v] * d * d, mean += w[v] * fabs(ref_shade[v]), wsum += w[v];
    }
    free(w);
    rt_bvh_finish(&bvh);
    *error = wsum > 0 && mean > 0 ? sqrt(se / wsum) / (mean / wsum) : 0;
    return BN_OK;
}
