// Suite "rt": BVH build time and memory, and rays per second of closest-hit and any-hit queries for coherent
// (pinhole camera, 8x8 tiles), incoherent (uniform hemisphere from random surface points) and vertex rays (the PRT
// bake's: from mesh vertices), on the built-in scenes, the shared Suzanne and MetalRoughSpheresNoTextures: the GPU
// traversal (rt_trace.comp, wall time per submit and timestamps) next to the C traversal on 1 and 2 threads (the
// binary walk of rt_trace_rays and, for any hit, rt_any_hit's 4-wide one, the CPU bake's) and, when bounce_bench was built
// with Intel Embree 3 (Debian libembree-dev; bench/CMakeLists.txt finds it), Embree on 1 and 2 threads, all on
// the same rays in the same run. Rays come from rt_perf_make_rays (src/rt/bvh.h), so every tracer gets exactly
// the same work; the hit fractions are recorded to show it.
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "harness.h"
#include "passes/rt_gpu.h"
#include "scene/scene.h"

#ifdef BOUNCE_HAVE_EMBREE
#include <embree3/rtcore.h>
#endif

typedef struct rt_bench_ctx {
    bench *b;
    progress prog;
    uint64_t done;
    int repeats;
} rt_bench_ctx;

static void tick(rt_bench_ctx *c)
{
    progress_update(&c->prog, ++c->done);
}

// ---- Embree (optional) ------------------------------------------------------------------------------------------
#ifdef BOUNCE_HAVE_EMBREE
typedef struct embree_scene {
    RTCDevice device;
    RTCScene scene;
} embree_scene;

// Builds the scene (releasing an earlier build): geometry buffers, copy, rtcCommitScene, timed as a whole; the
// device is made once, outside the timing (like the C build's thread pool). Returns the build's wall time in ms
// or NAN when Embree fails.
static double embree_build(const scene *s, embree_scene *e)
{
    if (!e->device) e->device = rtcNewDevice("threads=2");
    if (!e->device) return NAN;
    if (e->scene) rtcReleaseScene(e->scene), e->scene = NULL;
    double t0 = time_now_s();
    e->scene = rtcNewScene(e->device);
    RTCGeometry g = rtcNewGeometry(e->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    float *v = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), s->vertex_count);
    unsigned *ix = rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), s->index_count / 3);
    if (!v || !ix) {
        rtcReleaseGeometry(g);
        return NAN;
    }
    memcpy(v, s->positions, (size_t)s->vertex_count * 12);
    memcpy(ix, s->indices, (size_t)s->index_count * 4);
    rtcCommitGeometry(g);
    rtcAttachGeometry(e->scene, g);
    rtcReleaseGeometry(g);
    rtcCommitScene(e->scene);
    double ms = 1e3 * (time_now_s() - t0);
    return rtcGetDeviceError(e->device) == RTC_ERROR_NONE ? ms : NAN;
}

static void embree_destroy(embree_scene *e)
{
    if (e->scene) rtcReleaseScene(e->scene);
    if (e->device) rtcReleaseDevice(e->device);
    memset(e, 0, sizeof *e);
}

typedef struct embree_batch {
    RTCScene scene;
    const rt_ray *rays;
    uint8_t *hit;
    uint32_t count;
    bool any;
    atomic_uint next;
} embree_batch;

static void *embree_worker(void *arg)
{
    embree_batch *eb = arg;
    struct RTCIntersectContext ic;
    rtcInitIntersectContext(&ic);
    for (;;) {
        uint32_t begin = atomic_fetch_add(&eb->next, 1024u);
        if (begin >= eb->count) break;
        uint32_t end = eb->count - begin > 1024u ? begin + 1024u : eb->count;
        for (uint32_t i = begin; i < end; i++) {
            const rt_ray *r = &eb->rays[i];
            struct RTCRayHit rh;
            rh.ray.org_x = r->org_tmin.x, rh.ray.org_y = r->org_tmin.y, rh.ray.org_z = r->org_tmin.z;
            rh.ray.tnear = r->org_tmin.w;
            rh.ray.dir_x = r->dir_tmax.x, rh.ray.dir_y = r->dir_tmax.y, rh.ray.dir_z = r->dir_tmax.z;
            rh.ray.time = 0;
            rh.ray.tfar = r->dir_tmax.w;
            rh.ray.mask = 0xFFFFFFFFu;
            rh.ray.id = 0;
            rh.ray.flags = 0;
            if (eb->any) {
                rtcOccluded1(eb->scene, &ic, &rh.ray);
                eb->hit[i] = rh.ray.tfar == -INFINITY;
            } else {
                rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
                rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
                rtcIntersect1(eb->scene, &ic, &rh);
                eb->hit[i] = rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
            }
        }
    }
    return NULL;
}

// Rays per second of one pass over the batch on `threads` threads (our threads call rtcIntersect1/rtcOccluded1,
// as the C traversal's batches do).
static double embree_trace(const embree_scene *e, const rt_ray *rays, uint32_t count, bool any, uint32_t threads, uint8_t *hit)
{
    embree_batch eb = {.scene = e->scene, .rays = rays, .hit = hit, .count = count, .any = any};
    atomic_init(&eb.next, 0u);
    pthread_t th[8];
    uint32_t started = 0;
    double t0 = time_now_s();
    for (uint32_t t = 1; t < threads && t < 8; t++)
        if (pthread_create(&th[started], NULL, embree_worker, &eb) == 0) started++;
    embree_worker(&eb);
    for (uint32_t t = 0; t < started; t++) pthread_join(th[t], NULL);
    double dt = time_now_s() - t0;
    return dt > 0 ? count / dt : NAN; // a clock that did not move: an invalid sample
}
#endif

// ---- measurements -----------------------------------------------------------------------------------------------

static double median_of(double *v, int n)
{
    bench_stats st;
    bench_stats_of(v, n, &st);
    return st.median;
}

static double hit_fraction(const rt_hit *h, uint32_t n)
{
    uint32_t k = 0;
    for (uint32_t i = 0; i < n; i++) k += h[i].prim != RT_NO_HIT;
    return n ? (double)k / n : 0;
}

typedef struct scene_rt {
    const scene *s;
    const char *label;
    rt_bvh bvh;
    rt_gpu_bvh gbvh;
#ifdef BOUNCE_HAVE_EMBREE
    embree_scene emb;
    bool have_embree;
#endif
} scene_rt;

static void measure_rays(rt_bench_ctx *c, scene_rt *sr, rt_gpu_tracer *tracer, rt_perf_ray_kind kind, uint32_t n)
{
    bench *b = c->b;
    gpu_context *ctx = b->ctx;
    rt_ray *rays = bn_try_alloc(n, sizeof(rt_ray), "benchmark rays");
    rt_hit *ch = bn_try_alloc(n, sizeof(rt_hit), "benchmark hits"), *gh = bn_try_alloc(n, sizeof(rt_hit), "benchmark hits");
    uint8_t *eh = bn_try_alloc(n, 1, "benchmark hits");
    gpu_buffer rb = {0}, hb = {0};
    if (!rays || !ch || !gh || !eh) goto out;
    rt_perf_make_rays(&sr->bvh, kind, n, 1, rays);
    if (gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "bench.rays", .size = (VkDeviceSize)n * sizeof(rt_ray),
                                                  .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT}, &rb) ||
        gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "bench.hits", .size = (VkDeviceSize)n * sizeof(rt_hit),
                                                  .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, .memory = GPU_MEMORY_READBACK}, &hb) ||
        gpu_buffer_upload(ctx, &rb, 0, rays, (VkDeviceSize)n * sizeof(rt_ray)))
        goto out;
    const int reps = c->repeats;
    const char *kind_name = kind == RT_PERF_COHERENT ? "coherent" : kind == RT_PERF_INCOHERENT ? "incoherent" : "vertex";
    for (int any = 0; any < 2; any++) {
        uint32_t flags = any ? RT_TRACE_ANY_HIT : 0;
        double c1[64], c2[64], gw[64], gt[64], w1[64], w2[64];
        int ngpu = 0;
        for (int threads = 1; threads <= 2; threads++) {
            double *dst = threads == 1 ? c1 : c2;
            rt_trace_rays(&sr->bvh, rays, n, ch, flags, (uint32_t)threads); // warm-up
            for (int k = 0; k < reps; k++) {
                double t0 = time_now_s();
                rt_trace_rays(&sr->bvh, rays, n, ch, flags, (uint32_t)threads);
                double dt = time_now_s() - t0;
                dst[k] = dt > 0 ? n / dt : NAN;
                tick(c);
            }
        }
        uint32_t wide_differ = 0;
        if (any) // rt_any_hit's 4-wide walk (the PRT bake's CPU path), on the same rays
            for (int threads = 1; threads <= 2; threads++) {
                double *dst = threads == 1 ? w1 : w2;
                rt_any_hit_rays(&sr->bvh, rays, n, eh, (uint32_t)threads); // warm-up
                for (int k = 0; k < reps; k++) {
                    double t0 = time_now_s();
                    rt_any_hit_rays(&sr->bvh, rays, n, eh, (uint32_t)threads);
                    double dt = time_now_s() - t0;
                    dst[k] = dt > 0 ? n / dt : NAN;
                    tick(c);
                }
                for (uint32_t i = 0; i < n && threads == 2; i++) wide_differ += eh[i] != (ch[i].prim != RT_NO_HIT);
            }
        for (int k = 0; k < b->warmup + reps; k++) {
            VkCommandBuffer cmd = gpu_cmd_begin(ctx, "bench.rt");
            gpu_timer_frame_begin(ctx, &tracer->timer, cmd);
            gpu_timer_begin(ctx, &tracer->timer, cmd, RT_GPU_SCOPE_TRACE);
            rt_gpu_trace_record(ctx, cmd, tracer, &sr->gbvh, &rb, &hb, 0, n, flags);
            gpu_timer_end(ctx, &tracer->timer, cmd, RT_GPU_SCOPE_TRACE);
            double ms;
            if (gpu_cmd_submit_wait(ctx, cmd, &ms)) break;
            gpu_timer_collect(ctx, &tracer->timer);
            if (k < b->warmup) continue;
            double g = gpu_timer_ms(&tracer->timer, RT_GPU_SCOPE_TRACE);
            gw[ngpu] = ms > 0 ? n / (1e-3 * ms) : NAN;
            gt[ngpu++] = isfinite(g) && g > 0 ? n / (1e-3 * g) : NAN;
            tick(c);
        }
        gpu_buffer_readback(ctx, &hb, 0, gh, (VkDeviceSize)n * sizeof(rt_hit));
        uint32_t differ = 0;
        for (uint32_t i = 0; i < n; i++) differ += (gh[i].prim == RT_NO_HIT) != (ch[i].prim == RT_NO_HIT);
        bench_begin(b, "rt.rays");
        bench_param_str(b, "scene", sr->label);
        bench_param_num(b, "triangles", sr->bvh.tri_count);
        bench_param_str(b, "rays_kind", kind_name);
        bench_param_str(b, "query", any ? "any_hit" : "closest_hit");
        bench_param_num(b, "rays", n);
        bench_param_num(b, "hit_fraction", hit_fraction(ch, n));
        bench_param_num(b, "gpu_hit_disagreements", differ);
        bench_param_str(b, "gpu_shader", tracer->fp64 ? "rt_trace.comp" : "rt_trace_f.comp");
        bench_samples(b, "c_1thread_rays_s", c1, reps);
        bench_samples(b, "c_2threads_rays_s", c2, reps);
        if (any) {
            bench_param_num(b, "wide_binary_disagreements", wide_differ);
            bench_samples(b, "c_wide_1thread_rays_s", w1, reps);
            bench_samples(b, "c_wide_2threads_rays_s", w2, reps);
        }
        double gw_med = median_of(gw, ngpu);
        bench_samples(b, "gpu_wall_rays_s", gw, ngpu);
        bench_samples(b, "gpu_timestamp_rays_s", gt, ngpu);
        double e2_med = NAN;
#ifdef BOUNCE_HAVE_EMBREE
        if (sr->have_embree) {
            double e1[64], e2[64];
            embree_trace(&sr->emb, rays, n, any, 1, eh); // warm-up
            for (int k = 0; k < reps; k++) e1[k] = embree_trace(&sr->emb, rays, n, any, 1, eh), tick(c);
            for (int k = 0; k < reps; k++) e2[k] = embree_trace(&sr->emb, rays, n, any, 2, eh), tick(c);
            uint32_t ediff = 0;
            for (uint32_t i = 0; i < n; i++) ediff += eh[i] != (ch[i].prim != RT_NO_HIT);
            bench_param_num(b, "embree_hit_disagreements", ediff);
            e2_med = median_of(e2, reps);
            bench_samples(b, "embree_1thread_rays_s", e1, reps);
            bench_samples(b, "embree_2threads_rays_s", e2, reps);
            bench_param_num(b, "gpu_wall_over_embree_2threads", gw_med / e2_med);
            if (any) bench_param_num(b, "c_wide_2threads_over_embree_2threads", median_of(w2, reps) / e2_med);
        }
#endif
        bench_end(b);
        printf("  %-28s %-10s %-7s C1 %6.2f  C2 %6.2f  GPU %6.2f (ts %6.2f)", sr->label, kind_name, any ? "any" : "closest",
               1e-6 * median_of(c1, reps), 1e-6 * median_of(c2, reps), 1e-6 * gw_med, 1e-6 * median_of(gt, ngpu));
        if (any) printf("  wide1 %6.2f  wide2 %6.2f", 1e-6 * median_of(w1, reps), 1e-6 * median_of(w2, reps));
        if (isfinite(e2_med)) printf("  Embree2 %6.2f  GPU/Embree2 %.2f", 1e-6 * e2_med, gw_med / e2_med);
        if (isfinite(e2_med) && any) printf("  wide2/Embree2 %.2f", median_of(w2, reps) / e2_med);
        printf(" M rays/s\n");
    }
out:
    gpu_buffer_destroy(ctx, &rb);
    gpu_buffer_destroy(ctx, &hb);
    free(rays);
    free(ch);
    free(gh);
    free(eh);
}

// Both builds the same way: one warm-up build, then `builds` timed ones, their median; the last one is kept.
static void measure_scene(rt_bench_ctx *c, rt_gpu_tracer *tracer, const scene *s, const char *label, bool rays)
{
    bench *b = c->b;
    scene_rt sr = {.s = s, .label = label};
    enum { BUILDS = 5 };
    int builds = b->smoke ? 3 : BUILDS;
    double build_ms[BUILDS];
    for (int k = 0; k <= builds; k++) {
        if (k) rt_bvh_finish(&sr.bvh);
        if (rt_bvh_init_scene(&sr.bvh, s, NULL)) return;
        if (k) build_ms[k - 1] = 1e3 * sr.bvh.stats.build_s;
    }
    if (rays) tick(c);
    if (rt_gpu_bvh_create(b->ctx, &sr.bvh, "bench", &sr.gbvh)) {
        rt_bvh_finish(&sr.bvh);
        return;
    }
    const rt_bvh_stats *st = &sr.bvh.stats;
    bench_begin(b, "rt.build");
    bench_param_str(b, "scene", label);
    bench_param_num(b, "triangles", st->prim_count);
    bench_param_num(b, "bvh_triangles", st->tri_count);
    bench_param_num(b, "nodes", st->node_count);
    bench_param_num(b, "depth", st->max_depth);
    bench_param_num(b, "avg_leaf_tris", st->avg_leaf_tris);
    bench_param_num(b, "sah_cost", st->sah_cost);
    bench_param_num(b, "build_threads", st->threads);
    bench_param_num(b, "gpu_bytes", (double)sr.gbvh.bytes);
    bench_param_num(b, "total_bytes", (double)st->total_bytes);
    bench_param_num(b, "bytes_per_triangle", st->tri_count ? (double)st->total_bytes / st->tri_count : 0);
    bench_samples(b, "build_ms", build_ms, builds);
#ifdef BOUNCE_HAVE_EMBREE
    double emb_ms[BUILDS];
    sr.have_embree = isfinite(embree_build(s, &sr.emb)); // warm-up
    for (int k = 0; k < builds && sr.have_embree; k++) sr.have_embree = isfinite(emb_ms[k] = embree_build(s, &sr.emb));
    if (sr.have_embree) bench_samples(b, "embree_build_ms", emb_ms, builds);
    else bench_failed(b, "Embree: the scene build failed");
#endif
    bench_end(b);
    printf("  %-28s %8u triangles: build median %.2f ms (of %d after a warm-up), %u nodes, depth %u, %.2f MiB on the GPU,"
           " %.2f MiB total\n", label, st->prim_count, median_of(build_ms, builds), builds, st->node_count, st->max_depth,
           sr.gbvh.bytes / 1048576.0, st->total_bytes / 1048576.0);
#ifdef BOUNCE_HAVE_EMBREE
    if (sr.have_embree) printf("  %-28s Embree build median %.2f ms (the same count)\n", "", median_of(emb_ms, builds));
#endif
    if (rays && sr.bvh.tri_count) {
        uint32_t n = b->smoke ? 4096u : 1u << 18;
        measure_rays(c, &sr, tracer, RT_PERF_COHERENT, n);
        measure_rays(c, &sr, tracer, RT_PERF_INCOHERENT, n);
        measure_rays(c, &sr, tracer, RT_PERF_VERTEX, n); // the PRT bake's rays (rt_perf_ray_kind)
    }
#ifdef BOUNCE_HAVE_EMBREE
    embree_destroy(&sr.emb);
#endif
    rt_gpu_bvh_destroy(b->ctx, &sr.gbvh);
    rt_bvh_finish(&sr.bvh);
}

void bench_suite_rt(bench *b)
{
    rt_gpu_tracer tracer;
    if (rt_gpu_tracer_create(b->ctx, &tracer)) return;
    const char *builtins[] = {"cornell", "cornell-open", "prt-object"};
    // Shared models: build time and memory for all of them (Box .. MetalRoughSpheresNoTextures), rays for the
    // three that are more than a few boxes.
    static const struct { const char *label, *path; bool rays; } shared[] = {
        {"Box", "gltf/Box/glTF-Binary/Box.glb", false},
        {"BoxTextured", "gltf/BoxTextured/glTF-Binary/BoxTextured.glb", false},
        {"TwoSidedPlane", "gltf/TwoSidedPlane/glTF/TwoSidedPlane.gltf", false},
        {"NegativeScaleTest", "gltf/NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb", false},
        {"OrientationTest", "gltf/OrientationTest/glTF-Binary/OrientationTest.glb", false},
        {"TextureCoordinateTest", "gltf/TextureCoordinateTest/glTF-Binary/TextureCoordinateTest.glb", false},
        {"EmissiveStrengthTest", "gltf/EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb", false},
        {"CesiumMilkTruck", "gltf/CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb", true},
        {"Suzanne", "gltf/Suzanne/glTF/Suzanne.gltf", true},
        {"MetalRoughSpheresNoTextures", "gltf/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb", true},
    };
    int nshared = b->smoke ? 0 : (int)(sizeof shared / sizeof *shared); // --smoke: built-ins only
    int nshared_rays = 0;
    for (int i = 0; i < nshared; i++) nshared_rays += shared[i].rays;
    rt_bench_ctx c = {.b = b, .repeats = b->frames < 9 ? b->frames : 9};
    if (c.repeats < 1) c.repeats = 1;
    int scenes = 3 + nshared_rays;
#ifdef BOUNCE_HAVE_EMBREE
    int per_query = 6 * c.repeats; // C 1 and 2 threads, GPU, Embree 1 and 2 threads, (any hit) the wide walk
    printf("  Embree %s on the same rays\n", RTC_VERSION_STRING);
#else
    int per_query = 4 * c.repeats;
    printf("  Embree 3: not built in (install libembree-dev and reconfigure to compare)\n");
#endif
    progress_begin(&c.prog, "rt suite", (uint64_t)scenes * (1 + 6 * per_query)); // 3 ray kinds x 2 queries
    for (int i = 0; i < 3; i++) {
        scene s;
        if (scene_builtin(builtins[i], &s)) continue;
        measure_scene(&c, &tracer, &s, builtins[i], true);
        scene_free(&s);
    }
    for (int i = 0; i < nshared; i++) {
        const char *p = bench_shared(b, shared[i].path);
        scene s;
        if (!p) {
            printf("  %s: shared test data not found, skipped\n", shared[i].label);
            continue;
        }
        if (scene_load(p, &(scene_load_opts){0}, &s)) continue;
        measure_scene(&c, &tracer, &s, shared[i].label, shared[i].rays);
        scene_free(&s);
    }
    progress_end(&c.prog);
    rt_gpu_tracer_destroy(b->ctx, &tracer);
}
