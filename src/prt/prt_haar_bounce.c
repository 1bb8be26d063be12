// Interreflected Haar transport on the CPU (prt_haar.h "interreflection"; docs/wavelets.md "Interreflection").
//
// The SH bake gathers bounce b - 1 from the hit points of its rays (prt.h, src/prt/prt_ref.c): with the receiver's
// albedo applied at render time and the cosine-weighted pdf cos/pi,
//     T_k(v) = (1/S) sum_s R_k(w_s),   R_k = Y_k (escaped), a_h T_k^(b-1)(h) (front hit), 0 (back hit).
// The Haar bake samples every cube texel direction w_t instead, with the quadrature weight Omega_t, so the same
// integral (1/pi) int R(w) max(0, n.w) dw becomes (1/pi) sum_t R(w_t) max(0, n.w_t) Omega_t; and its "basis
// function" is the texel itself: row entry t of vertex v is the light v sends out (per unit receiver albedo/pi) when
// the environment is 1 in texel t and 0 elsewhere. The direct part is g_0(v, t) = V(w_t) max(0, n.w_t) (the Haar
// convention keeps 1/pi on the renderer's side: prt_haar_render scales by albedo/pi). A surface point h lit by the
// texel-t environment leaves radiance (a_h/pi) g(h, t), so the light v gathers from its hits adds
//     (1/pi) sum_{j: front hit h_j} max(0, n_v.w_j) Omega_j a_h g(h_j, t)
// with g(h, t) = sum_i b_i g(vertex i of the hit triangle, t), a_h = sum_i b_i a_i, as the SH gather. Per colour c the
// weight of mesh vertex u in vertex v's gather is G(v, u, c) = (1/pi) sum_j [t_i(j) = u] cos_j Omega_j a_h,c b_i(j):
// G is sparse (the vertices of the triangles v sees), made once, and every bounce is g_{b+1} = g_0 + G g_b, i.e.
// g_B = sum_{k <= B} G^k g_0, the SH bake's recursion (prev = the total so far). The texel side t is never weighted
// inside the gather: Omega_t is applied once by the Haar transform (BASIS_TRANSPORT), linear in g.
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "basis/basis.h"
#include "basis/haar.h"
#include "core/util.h"
#include "prt/prt_haar.h"
#include "rt/ray.h"

uint64_t prt_haar_bounce_bytes(uint32_t vertices, uint32_t cube_size)
{
    return (uint64_t)vertices * 6u * cube_size * cube_size * PRT_HAAR_BOUNCE_FIELD_BYTES;
}

uint32_t prt_haar_bounce_max_size(uint32_t vertices)
{
    for (uint32_t r = HAAR_MAX_SIZE; r >= HAAR_MIN_SIZE; r /= 2)
        if (prt_haar_bounce_bytes(vertices, r) <= PRT_HAAR_BOUNCE_BUDGET_BYTES) return r;
    return 0;
}

// One thread's share of the vertices [first, end): the rays (g_0 and the gather entries of each vertex, appended in
// vertex order), then each bounce pass over the same vertices.
typedef struct bounce_job {
    const prt_mesh *m;
    const rt_bvh *bvh;
    const basis *b;
    const float *table;
    uint32_t first, end, texels;
    double *g0;              // V x N, shared (each job writes its own vertices)
    uint64_t *count;         // V: entries of G per vertex
    uint32_t *u;             // this job's entries: mesh vertex, RGB weight
    float *w;
    uint64_t n, cap;
    double *acc;             // V x 3 scratch, zero outside the vertices being accumulated
    uint32_t *touched;       // V
    uint8_t *mark;           // V
    uint64_t rays, hits;
    bool failed;
    prt_haar_step *prog;     // job 0 of the C twin's rays and bounce passes: its share's fraction stands for the pass's
    const float *prev;       // bounce pass: V x 3 x N in, V x 3 x N out
    float *cur;
    const uint64_t *start;   // V + 1: G's rows
    const uint32_t *gu;
    const float *gw;
} bounce_job;

static int cmp_u32(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

static bool job_reserve(bounce_job *j, uint64_t need)
{
    if (need <= j->cap) return true;
    uint64_t c = j->cap ? j->cap : 4096;
    while (c < need) c *= 2;
    uint32_t *u = realloc(j->u, c * sizeof *u);
    if (u) j->u = u;
    float *w = u ? realloc(j->w, c * 3 * sizeof *w) : NULL;
    if (w) j->w = w;
    if (!u || !w) return false;
    j->cap = c;
    return true;
}

// Vertex v: its g_0 row and its gather entries (sorted by mesh vertex, so G does not depend on the thread split).
// rec: the vertex's hits from a trace hook (NULL: the C BVH's closest hits).
static bool trace_vertex(bounce_job *j, uint32_t v, const rt_hit *rec)
{
    const prt_mesh *m = j->m;
    const uint32_t nt = j->texels;
    double *g0 = j->g0 + (size_t)v * nt;
    vec3 p = v3_load(m->positions + 3 * (size_t)v), n = v3_load(m->normals + 3 * (size_t)v);
    vec3 org = rt_offset_ray(p, n);
    uint32_t touched = 0;
    for (uint32_t t = 0; t < nt; t++) {
        const float *e = j->table + 4 * (size_t)t;
        double w[3];
        basis_texel_dir(j->b, t, w);
        double c = n.x * w[0] + n.y * w[1] + n.z * w[2]; // as prt_haar_cpu_field
        g0[t] = 0;
        if (c <= 0) continue;
        j->rays++;
        vec3 dir = v3(e[0], e[1], e[2]);
        rt_hit hit;
        if (rec) hit = rec[t];
        if (rec ? hit.prim == RT_NO_HIT : !rt_closest_hit(j->bvh, org, dir, 0.0f, INFINITY, &hit)) { // escaped: exactly !rt_any_hit
            g0[t] = c;
            continue;
        }
        const uint32_t *tri = m->indices + 3 * (size_t)hit.prim;
        vec3 p0 = v3_load(m->positions + 3 * tri[0]), p1 = v3_load(m->positions + 3 * tri[1]), p2 = v3_load(m->positions + 3 * tri[2]);
        if (v3_dot(v3_cross(v3_sub(p1, p0), v3_sub(p2, p0)), dir) >= 0.0f) continue; // back face: blocked, as the SH gather
        j->hits++;
        double bc[3] = {1.0 - (double)hit.u - (double)hit.v, hit.u, hit.v}, a[3] = {0, 0, 0};
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++) a[k] += bc[i] * m->albedo_exponent[4 * (size_t)tri[i] + k];
        double wt = c * basis_texel_sr(j->b, t) / M_PI;
        for (int i = 0; i < 3; i++) {
            uint32_t u = tri[i];
            if (!j->mark[u]) j->mark[u] = 1, j->touched[touched++] = u;
            for (int k = 0; k < 3; k++) j->acc[3 * (size_t)u + k] += wt * a[k] * bc[i];
        }
    }
    qsort(j->touched, touched, sizeof *j->touched, cmp_u32);
    if (!job_reserve(j, j->n + touched)) return false;
    for (uint32_t i = 0; i < touched; i++) {
        uint32_t u = j->touched[i];
        j->u[j->n] = u;
        for (int k = 0; k < 3; k++) j->w[3 * j->n + k] = (float)j->acc[3 * (size_t)u + k], j->acc[3 * (size_t)u + k] = 0;
        j->mark[u] = 0;
        j->n++;
    }
    j->count[v] = touched;
    return true;
}

struct prt_haar_step {
    progress prog;
    const prt_haar_bounce_report *report;
    char what[64];
};

// A step's line (unless quiet) and hook, from fraction 0.
static void step_begin(prt_haar_step *st, const prt_haar_bounce_report *report, const char *what)
{
    st->report = report;
    snprintf(st->what, sizeof st->what, "%s", what);
    if (!report->quiet) progress_begin_clock(&st->prog, st->what, 1, report->clock, report->clock_user);
    prt_haar_step_update(st, 0);
}

void prt_haar_step_update(prt_haar_step *st, double fraction)
{
    if (!st->report->quiet) progress_update_fraction(&st->prog, fraction);
    if (st->report->on_progress) st->report->on_progress(st->report->user, st->what, fraction);
}

// Fraction 1 (a step that failed part way ends where it stopped), then the line's end.
static void step_end(prt_haar_step *st, bool ok)
{
    if (ok) prt_haar_step_update(st, 1);
    if (!st->report->quiet) progress_end(&st->prog);
}

static void *trace_thread(void *arg)
{
    bounce_job *j = arg;
    for (uint32_t v = j->first; v < j->end && !j->failed; v++) {
        j->failed = !trace_vertex(j, v, NULL);
        if (j->prog) prt_haar_step_update(j->prog, (double)(v + 1 - j->first) / (double)(j->end - j->first));
    }
    return NULL;
}

// g_{b+1}(v) = g_0(v) + sum_u G(v, u) g_b(u), per colour, in float (the sum of a vertex's few hundred positive
// terms loses ~1e-5 relative at worst, far below the cube quadrature's own error).
static void *gather_thread(void *arg)
{
    bounce_job *j = arg;
    const uint32_t nt = j->texels;
    for (uint32_t v = j->first; v < j->end; v++) {
        const double *g0 = j->g0 + (size_t)v * nt;
        for (int c = 0; c < 3; c++) {
            float *out = j->cur + ((size_t)v * 3 + c) * nt;
            for (uint32_t t = 0; t < nt; t++) out[t] = (float)g0[t];
            for (uint64_t e = j->start[v]; e < j->start[v + 1]; e++) {
                const float wc = j->gw[3 * e + c], *in = j->prev + ((size_t)j->gu[e] * 3 + c) * nt;
                if (wc == 0.0f) continue;
                for (uint32_t t = 0; t < nt; t++) out[t] += wc * in[t];
            }
        }
        if (j->prog) prt_haar_step_update(j->prog, (double)(v + 1 - j->first) / (double)(j->end - j->first));
    }
    return NULL;
}

static void run2(bounce_job *jobs, void *(*fn)(void *))
{
    pthread_t th[2];
    for (int i = 0; i < 2; i++) BN_CHECK(pthread_create(&th[i], NULL, fn, &jobs[i]) == 0);
    for (int i = 0; i < 2; i++) pthread_join(th[i], NULL);
}

// G from the two jobs' entries (job 0's vertices come first): start (V + 1), gu, gw.
static bn_result join_gather(bounce_job *jobs, uint32_t nv, uint64_t **start, uint32_t **gu, float **gw)
{
    uint64_t total = jobs[0].n + jobs[1].n;
    *start = bn_try_alloc((size_t)nv + 1, sizeof **start, "Haar bounce gather");
    *gu = bn_try_alloc(total ? total : 1, sizeof **gu, "Haar bounce gather");
    *gw = bn_try_alloc(total ? total * 3 : 1, sizeof **gw, "Haar bounce gather");
    if (!*start || !*gu || !*gw) return BN_EFAIL;
    (*start)[0] = 0;
    for (uint32_t v = 0; v < nv; v++) (*start)[v + 1] = (*start)[v] + jobs[0].count[v];
    for (int i = 0, at = 0; i < 2; at += (int)jobs[i].n, i++) {
        if (!jobs[i].n) continue;
        memcpy(*gu + at, jobs[i].u, jobs[i].n * sizeof **gu);
        memcpy(*gw + 3 * (size_t)at, jobs[i].w, jobs[i].n * 3 * sizeof **gw);
    }
    return BN_OK;
}

static bn_result check_budget(const prt_haar_settings *s, uint32_t nv)
{
    uint64_t need = prt_haar_bounce_bytes(nv, s->cube_size);
    if (need <= PRT_HAAR_BOUNCE_BUDGET_BYTES) return BN_OK;
    uint32_t fits = prt_haar_bounce_max_size(nv);
    char best[64] = "none fits";
    if (fits) snprintf(best, sizeof best, "the largest that fits is --cube-size %u", fits);
    log_error("Haar interreflection: --cube-size %u needs %.2f GiB of fields for %u vertices, over the %.0f GiB budget (%s)",
              s->cube_size, need / 1073741824.0, nv, PRT_HAAR_BOUNCE_BUDGET_BYTES / 1073741824.0, best);
    return BN_EINPUT;
}

// g_B in f (V x 3 x N floats) by the C twin: B passes of gather_thread on 2 threads, ping-ponging with a second field.
static bn_result cpu_bounces(bounce_job *jobs, const prt_haar_gather_matrix *g, int bounces, float *f, const prt_haar_bounce_report *report)
{
    const uint32_t nv = g->vertex_count, nt = g->texel_count;
    float *other = bn_try_alloc((size_t)nv * 3 * nt, sizeof(float), "Haar bounce fields");
    if (!other) return BN_EFAIL;
    // Pass k reads field[(k - 1) & 1] and writes field[k & 1]; the one that pass B writes must be f.
    float *field[2] = {bounces & 1 ? other : f, bounces & 1 ? f : other};
    for (size_t i = 0; i < (size_t)nv * nt; i++)
        for (int c = 0; c < 3; c++) field[0][(i / nt * 3 + c) * nt + i % nt] = (float)g->g0[i];
    for (int k = 1; k <= bounces; k++) {
        for (int i = 0; i < 2; i++)
            jobs[i].prev = field[(k - 1) & 1], jobs[i].cur = field[k & 1], jobs[i].start = g->start, jobs[i].gu = g->u, jobs[i].gw = g->w;
        char what[64];
        snprintf(what, sizeof what, "haar interreflection bounce %d/%d", k, bounces);
        prt_haar_step step;
        step_begin(&step, report, what);
        jobs[0].prog = &step;
        run2(jobs, gather_thread);
        jobs[0].prog = NULL;
        step_end(&step, true);
    }
    free(other);
    return BN_OK;
}

// The rows through the transform hook: per call up to transform_batch fields (ch per vertex: 3 planar channels of g_B,
// or g_0), each texel times Omega_t in double and rounded to float once, then the coefficients' rows in double.
static bn_result rows_transformed(prt_haar_data *d, const basis *b, const prt_haar_gather_matrix *g, const float *last,
                                  const prt_haar_bounce_hooks *hooks, prt_haar_bounce_stats *st)
{
    const uint32_t nv = d->mesh.vertex_count, nt = b->texel_count, ch = last ? 3 : 1, per = hooks->transform_batch / ch;
    BN_CHECK(per >= 1);
    float *w = bn_try_alloc((size_t)per * ch * nt, sizeof *w, "Haar bounce weighted fields"),
          *cf = bn_try_alloc((size_t)per * ch * nt, sizeof *cf, "Haar bounce coefficients");
    double *coef = bn_try_alloc((size_t)4 * nt, sizeof *coef, "Haar bounce row");
    bn_result r = w && cf && coef ? BN_OK : BN_EFAIL;
    for (uint32_t first = 0; !r && first < nv; first += per) {
        const uint32_t count = nv - first < per ? nv - first : per;
        for (uint32_t i = 0; i < count; i++)
            for (uint32_t c = 0; c < ch; c++)
                for (uint32_t t = 0; t < nt; t++) {
                    const size_t at = ((size_t)(first + i) * ch + c) * nt + t;
                    w[((size_t)i * ch + c) * nt + t] = (float)((last ? last[at] : g->g0[at]) * basis_texel_sr(b, t));
                }
        double t0 = time_now_s();
        r = hooks->transform(hooks->user, w, count * ch, cf);
        st->transform_s += time_now_s() - t0;
        for (uint32_t i = 0; !r && i < count; i++) {
            for (size_t k = 0; k < (size_t)ch * nt; k++) coef[k] = cf[(size_t)i * ch * nt + k];
            r = ch == 3 ? prt_haar_rows_add_rgb_coeffs(d, first + i, coef, coef + 3 * (size_t)nt) : prt_haar_rows_add_coeffs(d, first + i, coef);
        }
    }
    free(w), free(cf), free(coef);
    return r;
}

// The B bounce passes (the hook's or the C twin's) and the rows of the result (g_0's rows when B = 0: one channel, as
// prt_haar_cpu_bake).
static bn_result bounce_rows(prt_haar_data *d, const basis *b, bounce_job *jobs, const prt_haar_gather_matrix *g,
                             const prt_haar_bounce_hooks *hooks, prt_haar_bounce_stats *st)
{
    const uint32_t nv = d->mesh.vertex_count, nt = b->texel_count;
    const int bounces = d->settings.bounces;
    float *last = NULL;
    double *field = bn_try_alloc((size_t)nt * 4, sizeof *field, "Haar bounce row"),
           *scratch = bn_try_alloc((size_t)nt * 4, sizeof *scratch, "Haar bounce row");
    bn_result r = field && scratch ? BN_OK : BN_EFAIL;
    if (!r && bounces > 0 && !(last = bn_try_alloc((size_t)nv * 3 * nt, sizeof(float), "Haar bounce fields"))) r = BN_EFAIL;
    double t0 = time_now_s();
    if (!r && bounces > 0 && hooks->gather) {
        char what[64];
        snprintf(what, sizeof what, "haar interreflection bounces %d (GPU)", bounces);
        prt_haar_step step;
        step_begin(&step, &hooks->report, what);
        r = hooks->gather(hooks->user, g, bounces, last, &step);
        step_end(&step, !r);
    } else if (!r && bounces > 0) {
        r = cpu_bounces(jobs, g, bounces, last, &hooks->report);
    }
    st->gather_s = time_now_s() - t0;
    t0 = time_now_s();
    if (!r && hooks->transform) r = rows_transformed(d, b, g, last, hooks, st);
    for (uint32_t v = 0; !r && !hooks->transform && v < nv; v++) {
        if (!last) {
            r = prt_haar_rows_add(d, b, v, g->g0 + (size_t)v * nt, false, field);
            continue;
        }
        for (size_t i = 0; i < 3 * (size_t)nt; i++) field[i] = last[(size_t)v * 3 * nt + i]; // 3 planar channels
        r = prt_haar_rows_add_rgb(d, b, v, field, scratch);
    }
    st->rows_s = time_now_s() - t0;
    free(last), free(field), free(scratch);
    return r;
}

// The rays and G: on 2 threads through the C BVH, or from the trace hook's hits, folded in vertex order by job 0
// (the fold is the C twin's own code, so G differs only by what the two tracers return).
static bn_result trace_all(bounce_job *jobs, uint32_t nv, const prt_haar_bounce_hooks *hooks)
{
    prt_haar_step step; // the rays' progress (then the bounces': cpu_bounces, bounce_rows)
    if (!hooks->trace) {
        step_begin(&step, &hooks->report, "haar interreflection rays");
        jobs[0].prog = &step;
        run2(jobs, trace_thread);
        jobs[0].prog = NULL;
        step_end(&step, !jobs[0].failed && !jobs[1].failed);
    } else {
        const uint32_t nt = jobs[0].texels, batch = hooks->batch ? hooks->batch : 1;
        rt_hit *rec = bn_try_alloc((size_t)batch * nt, sizeof *rec, "Haar bounce hits");
        if (!rec) return BN_EFAIL;
        jobs[0].first = 0, jobs[0].end = nv, jobs[1].first = jobs[1].end = nv;
        step_begin(&step, &hooks->report, "haar interreflection rays (GPU)");
        bn_result r = BN_OK;
        for (uint32_t first = 0; first < nv && !jobs[0].failed && !r; first += batch) { // a batch's fraction after its fold
            uint32_t count = nv - first < batch ? nv - first : batch;
            if ((r = hooks->trace(hooks->user, first, count, rec))) break;
            for (uint32_t i = 0; i < count && !jobs[0].failed; i++) jobs[0].failed = !trace_vertex(&jobs[0], first + i, rec + (size_t)i * nt);
            prt_haar_step_update(&step, (double)(first + count) / nv);
        }
        step_end(&step, !r && !jobs[0].failed);
        free(rec);
        if (r) return r;
    }
    if (jobs[0].failed || jobs[1].failed) {
        log_error("Haar interreflection: out of memory for the gather entries");
        return BN_EFAIL;
    }
    return BN_OK;
}

bn_result prt_haar_bounce_bake(prt_haar_data *d, const prt_haar_settings *s, const prt_haar_bounce_report *report,
                               prt_haar_bounce_stats *stats)
{
    return prt_haar_bounce_bake_with(d, s, &(prt_haar_bounce_hooks){.report = report ? *report : (prt_haar_bounce_report){0}}, stats);
}

bn_result prt_haar_bounce_bake_with(prt_haar_data *d, const prt_haar_settings *s, const prt_haar_bounce_hooks *hooks,
                                    prt_haar_bounce_stats *stats)
{
    prt_haar_bounce_stats st = {0};
    bn_result r = prt_haar_settings_check(s, "Haar interreflection");
    if (r) return r;
    BN_CHECK(s->transport == PRT_INTERREFLECTED);
    const prt_mesh *m = &d->mesh;
    const uint32_t nv = m->vertex_count;
    if ((r = check_budget(s, nv))) return r;
    double t0 = time_now_s();
    d->settings = *s;
    rt_bvh bvh;
    if ((r = rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "haar bounce bake", .positions = m->positions, .vertex_count = nv,
                                               .indices = m->indices, .tri_count = m->index_count / 3})))
        return r;
    basis b;
    if ((r = basis_init(&b, &(basis_desc){.kind = BASIS_HAAR, .cube_size = s->cube_size, .what = "Haar interreflection"}))) {
        rt_bvh_finish(&bvh);
        return r;
    }
    const uint32_t nt = b.texel_count, half = nv / 2;
    float *table = NULL;
    uint64_t *start = NULL;
    uint32_t *gu = NULL;
    float *gw = NULL;
    double *g0 = bn_try_alloc((size_t)nv * nt, sizeof *g0, "Haar bounce fields");
    uint64_t *count = bn_try_alloc(nv ? nv : 1, sizeof *count, "Haar bounce gather");
    bounce_job jobs[2];
    for (int i = 0; i < 2; i++)
        jobs[i] = (bounce_job){.m = m, .bvh = &bvh, .b = &b, .first = i ? half : 0, .end = i ? nv : half, .texels = nt, .g0 = g0,
                               .count = count, .acc = calloc((size_t)nv * 3 + 1, sizeof(double)),
                               .touched = malloc(((size_t)nv + 1) * sizeof(uint32_t)), .mark = calloc((size_t)nv + 1, 1)};
    if (!g0 || !count || !jobs[0].acc || !jobs[0].touched || !jobs[0].mark || !jobs[1].acc || !jobs[1].touched || !jobs[1].mark) {
        log_error("Haar interreflection: out of memory for %u vertices x %u texels", nv, nt);
        r = BN_EFAIL;
    }
    if (!r) r = prt_haar_texel_table(s->cube_size, &table);
    if (!r) r = prt_haar_rows_begin(d);
    if (!r) {
        jobs[0].table = jobs[1].table = table;
        r = trace_all(jobs, nv, hooks);
        st.trace_s = time_now_s() - t0;
    }
    if (!r) r = join_gather(jobs, nv, &start, &gu, &gw);
    if (!r) {
        st.rays = jobs[0].rays + jobs[1].rays, st.hits = jobs[0].hits + jobs[1].hits, st.gather_entries = start[nv];
        prt_haar_gather_matrix g = {.vertex_count = nv, .texel_count = nt, .g0 = g0, .start = start, .u = gu, .w = gw};
        r = bounce_rows(d, &b, jobs, &g, hooks, &st);
    }
    for (int i = 0; i < 2; i++) free(jobs[i].u), free(jobs[i].w), free(jobs[i].acc), free(jobs[i].touched), free(jobs[i].mark);
    free(g0), free(count), free(table), free(start), free(gu), free(gw);
    basis_finish(&b);
    rt_bvh_finish(&bvh);
    d->bake_s = time_now_s() - t0;
    if (stats) *stats = st;
    return r;
}
