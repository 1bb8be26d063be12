// The threaded CPU bake (prt.h prt_cpu_bake_run): the passes of the GPU bake through its C twin on every core.
// Threads take groups of PRT_CPU_GROUP neighbouring vertices (Morton order) from one atomic counter and bake each
// group direction-major (prt_cpu_bake_group: coherent rays). Every vertex's sums depend only on its index
// (directions from (seed, vertex, stratum), summed in ray order), so the result is bit-identical whatever the thread
// count, the grouping and however groups fall to threads.
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "core/log.h"
#include "core/util.h"
#include "prt/prt.h"

#define MAX_THREADS 256u

uint32_t prt_cpu_threads(uint32_t want)
{
    if (want == 0) {
        long n = sysconf(_SC_NPROCESSORS_ONLN);
        want = n > 0 ? (uint32_t)n : 1u;
    }
    return want > MAX_THREADS ? MAX_THREADS : want;
}

typedef struct cpu_pass {
    const prt_mesh *m;
    const rt_bvh *bvh;
    const prt_settings *s;
    prt_trace trace;
    bool glossy;
    uint32_t channels;
    const float *prev;
    float *out, *out_glossy;
    const uint32_t *order;   // the range's vertices, groups of neighbours (spatial order)
    uint32_t count, groups, stride; // vertices, groups of PRT_CPU_GROUP, the order groups are taken in (work_group)
    size_t scratch_floats;
    atomic_uint next, done;
    double frac0, frac_per_vertex; // progress: the fraction of the bake before this pass, and per vertex of it
} cpu_pass;

// Group k of a pass is group (k * stride) mod groups of the spatial order, stride coprime with the count and near
// groups / golden ratio: every prefix of the pass is spread over the whole mesh, so the cost per vertex done so far is
// the pass's average (the ETA's premise) even where costs differ from one part of the scene to another.
static uint32_t gcd(uint32_t a, uint32_t b)
{
    while (b) {
        uint32_t r = a % b;
        a = b, b = r;
    }
    return a;
}

static uint32_t group_stride(uint32_t groups)
{
    if (groups <= 2) return 1;
    uint32_t s = (uint32_t)(groups * 0.6180339887);
    while (gcd(groups, s) != 1) s++; // ends at groups - 1 at the latest
    return s;
}

// Bakes the next group of vertices; false when none is left.
static bool work_group(cpu_pass *p, float *scratch)
{
    uint32_t k = atomic_fetch_add(&p->next, 1u);
    if (k >= p->groups) return false;
    uint32_t first = (uint32_t)((uint64_t)k * p->stride % p->groups) * PRT_CPU_GROUP;
    uint32_t n = p->count - first < PRT_CPU_GROUP ? p->count - first : PRT_CPU_GROUP;
    prt_cpu_bake_group(p->m, p->bvh, p->s, p->trace, p->glossy, p->channels, p->prev, p->order + first, n, scratch, p->out,
                       p->out_glossy);
    atomic_fetch_add(&p->done, n);
    return true;
}

static void *pass_thread(void *arg)
{
    cpu_pass *p = arg;
    float *scratch = malloc(p->scratch_floats * sizeof(float));
    if (!scratch) return NULL; // the other threads (the caller's among them) take its share
    while (work_group(p, scratch)) {
    }
    free(scratch);
    return NULL;
}

// One pass on `threads` threads (the caller's among them, which reports progress after each group when `report`).
static bn_result run_pass(cpu_pass *p, uint32_t threads, const prt_cpu_run *run, bool report)
{
    pthread_t th[MAX_THREADS];
    uint32_t started = 0;
    atomic_init(&p->next, 0u);
    atomic_init(&p->done, 0u);
    float *scratch = bn_try_alloc(p->scratch_floats, sizeof(float), "PRT cpu bake scratch");
    if (!scratch) return BN_EFAIL;
    for (uint32_t t = 1; t < threads && p->count > PRT_CPU_GROUP; t++) {
        if (pthread_create(&th[started], NULL, pass_thread, p) != 0) break; // fewer threads, same result
        started++;
    }
    while (work_group(p, scratch))
        if (report) run->progress(run->user, p->frac0 + p->frac_per_vertex * atomic_load(&p->done));
    for (uint32_t t = 0; t < started; t++) pthread_join(th[t], NULL);
    free(scratch);
    if (report) run->progress(run->user, p->frac0 + p->frac_per_vertex * p->count);
    return BN_OK;
}

// 30-bit Morton code of a position in the mesh's bounding box (10 bits per axis).
static uint32_t spread10(uint32_t x)
{
    x &= 1023u;
    x = (x | (x << 16)) & 0x030000FFu;
    x = (x | (x << 8)) & 0x0300F00Fu;
    x = (x | (x << 4)) & 0x030C30C3u;
    return (x | (x << 2)) & 0x09249249u;
}

static int by_key(const void *a, const void *b)
{
    const uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

// The vertices [v0, v1) in Morton order of their positions (ties by index), so that a group of PRT_CPU_GROUP
// consecutive ones are neighbours. The order only schedules the work: results do not depend on it.
static uint32_t *spatial_order(const prt_mesh *m, uint32_t v0, uint32_t v1)
{
    uint32_t n = v1 - v0;
    uint64_t *keys = bn_try_alloc(n ? n : 1, sizeof *keys, "PRT cpu bake order");
    uint32_t *out = bn_try_alloc(n ? n : 1, sizeof *out, "PRT cpu bake order");
    if (!keys || !out) {
        free(keys), free(out);
        return NULL;
    }
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t v = v0; v < v1; v++)
        for (int a = 0; a < 3; a++) lo[a] = fminf(lo[a], m->positions[3 * (size_t)v + a]), hi[a] = fmaxf(hi[a], m->positions[3 * (size_t)v + a]);
    for (uint32_t v = v0; v < v1; v++) {
        uint32_t code = 0;
        for (int a = 0; a < 3; a++) {
            float ext = hi[a] - lo[a], f = ext > 0 ? (m->positions[3 * (size_t)v + a] - lo[a]) / ext : 0;
            code |= spread10((uint32_t)(fminf(fmaxf(f, 0), 1) * 1023.0f)) << a;
        }
        keys[v - v0] = (uint64_t)code << 32 | v;
    }
    qsort(keys, n, sizeof *keys, by_key);
    for (uint32_t i = 0; i < n; i++) out[i] = (uint32_t)keys[i];
    free(keys);
    return out;
}

// The progress of a bake as the fraction of its cost (docs/prt.md "ETA"): the passes' costs per vertex differ by
// up to 10x (no rays, shadow rays that stop at the first hit, closest hits that gather 3 L^2 values), so each
// kind of pass is timed on a pilot: groups of vertices spread over the spatial order (PILOT_FRACTION of them, at
// least PILOT_MIN_GROUPS), baked into the outputs that the real passes overwrite (a gather reads `zeros`, a pass's
// previous or a zeroed buffer: the cost does not depend on the values), on every thread, timed in the process's CPU
// time: the passes' relative costs are what matters, and CPU time does not count what other processes of a loaded
// machine take from this one. Sets each pass's frac0 and frac_per_vertex.
#define PILOT_FRACTION 0.01
#define PILOT_MIN_GROUPS 8u
static double process_cpu_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static bn_result pilot(cpu_pass *passes, int p0, int p1, uint32_t threads, const prt_cpu_run *run, const float *zeros, float *diffuse,
                       float *glossy)
{
    uint32_t count = passes[p0].count, groups = passes[p0].groups;
    if (!count) return BN_OK; // nothing to bake, nothing to weigh
    uint32_t want = (uint32_t)(groups * PILOT_FRACTION) < PILOT_MIN_GROUPS ? PILOT_MIN_GROUPS : (uint32_t)(groups * PILOT_FRACTION);
    if (want > groups) want = groups;
    uint32_t *list = bn_try_alloc((size_t)want * PRT_CPU_GROUP, sizeof *list, "PRT cpu bake pilot"), n = 0;
    if (!list) return BN_EFAIL;
    for (uint32_t g = 0; g < want; g++) {
        uint32_t first = (uint32_t)((uint64_t)g * groups / want) * PRT_CPU_GROUP;
        for (uint32_t i = first; i < first + PRT_CPU_GROUP && i < count; i++) list[n++] = passes[p0].order[i];
    }
    double cost[1 + PRT_MAX_BOUNCES], total = 0, start = process_cpu_s();
    bn_result r = BN_OK;
    for (int p = p0; p <= p1 && !r; p++) {
        int same = -1; // a pass of a kind already timed
        for (int q = p0; q < p && same < 0; q++)
            if (passes[q].trace == passes[p].trace && passes[q].glossy == passes[p].glossy) same = q;
        if (same >= 0) {
            cost[p] = cost[same];
        } else {
            cpu_pass pp = passes[p];
            pp.order = list, pp.count = n, pp.groups = (n + PRT_CPU_GROUP - 1) / PRT_CPU_GROUP, pp.stride = 1;
            pp.out = diffuse, pp.out_glossy = glossy, pp.prev = zeros;
            double t0 = process_cpu_s();
            r = run_pass(&pp, threads, run, false);
            cost[p] = (process_cpu_s() - t0) / n + 1e-12; // CPU seconds per vertex (never 0)
        }
        total += cost[p] * count;
    }
    // The pilot is work done too (the progress line's clock runs through it): its share comes first.
    double before = process_cpu_s() - start;
    total += before;
    for (int p = p0; p <= p1; p++) {
        passes[p].frac0 = before / total, passes[p].frac_per_vertex = cost[p] / total;
        before += cost[p] * count;
    }
    free(list);
    return r;
}

bn_result prt_cpu_bake_run(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, const prt_cpu_run *run, float *diffuse,
                           float *glossy)
{
    uint32_t v0 = run->range_first, v1 = run->range_end, ch = prt_channels(s);
    if (!v0 && !v1) v1 = m->vertex_count;
    int p0 = run->single_pass ? run->pass : 0, p1 = run->single_pass ? run->pass : s->bounces;
    if (v0 > v1 || v1 > m->vertex_count || p0 < 0 || p1 > s->bounces || ((v0 > 0 || v1 < m->vertex_count) && p0 != p1) ||
        (p0 > 0 && !run->previous) || (s->transport == PRT_GLOSSY && p1 == s->bounces && !glossy)) {
        log_error("prt cpu bake: vertices %u..%u, passes %d..%d of a %u-vertex bake with %d bounces cannot be baked on their own", v0, v1,
                  p0, p1, m->vertex_count, s->bounces);
        return BN_EINPUT;
    }
    size_t nd = (size_t)m->vertex_count * prt_diffuse_floats(s->order, ch);
    float *bufs[2] = {NULL, NULL};
    const float *prev = run->previous;
    uint32_t threads = prt_cpu_threads(run->threads);
    prt_trace first = s->transport == PRT_UNSHADOWED ? PRT_TRACE_NONE : PRT_TRACE_ANY;
    uint32_t *order = spatial_order(m, v0, v1);
    if (!order) return BN_EFAIL;
    bn_result r = BN_OK;
    cpu_pass passes[1 + PRT_MAX_BOUNCES];
    for (int p = p0; p <= p1; p++)
        passes[p] = (cpu_pass){.m = m, .bvh = bvh, .s = s, .trace = p ? PRT_TRACE_GATHER : first,
                               .glossy = s->transport == PRT_GLOSSY && p == s->bounces, .channels = ch, .order = order,
                               .count = v1 - v0, .groups = (v1 - v0 + PRT_CPU_GROUP - 1) / PRT_CPU_GROUP,
                               .stride = group_stride((v1 - v0 + PRT_CPU_GROUP - 1) / PRT_CPU_GROUP),
                               .scratch_floats = prt_cpu_group_scratch_floats(s, ch)};
    for (int p = p0; p <= p1 && !r; p++) // intermediate passes of a whole bake: every vertex, into buffers of their own
        if (p < p1 && !bufs[p % 2] && !(bufs[p % 2] = bn_try_alloc(nd, sizeof(float), "PRT cpu bake pass"))) r = BN_EFAIL;
    if (!r && run->progress) r = pilot(passes, p0, p1, threads, run, p0 < p1 ? bufs[p0 % 2] : run->previous, diffuse, glossy);
    for (int p = p0; p <= p1 && !r; p++) {
        float *dst = p < p1 ? bufs[p % 2] : diffuse;
        passes[p].prev = prev, passes[p].out = dst, passes[p].out_glossy = glossy;
        r = run_pass(&passes[p], threads, run, run->progress != NULL);
        prev = dst;
    }
    free(order);
    free(bufs[0]), free(bufs[1]);
    return r;
}
