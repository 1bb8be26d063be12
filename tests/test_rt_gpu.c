// GPU ray casting (src/passes/rt_gpu.h, shaders/rt_trace.comp) against the C traversal (src/rt), with validation
// and synchronization validation on: random soups, closed meshes (rays aimed at every vertex and edge midpoint from
// inside must never escape), boxes of separate quads (rays at every edge and vertex must never escape), the shared
// Suzanne; closest hit and any hit; random, surface-leaving, aimed,
// axis-aligned and non-unit rays, tmin > 0 and finite tmax; batches longer than one dispatch.
//
// Tolerance: on lavapipe (Mesa llvmpipe) the GLSL runs the same IEEE operations as the C code (LLVM's division is
// correctly rounded), so every ray must give bit-identical results: hit or miss, prim, t, u, v, for both kinds of
// query (any hit reports the same triangle because the traversal order is the same). On other devices GLSL
// division is exact to 2.5 ulp only (rt_ray.glsl): there t, u, v must agree to 1e-5 (relative for t), and the
// hit/miss or the triangle may differ only for rays whose C hit lies within 1e-4 (barycentric) of an edge of its
// triangle or that tie (another triangle hit within 1e-5 relative of the same t), at most 0.1% of the rays.
#include "rt/ray.h" // first: no FMA contraction here either

#include <float.h>
#include <stdlib.h>
#include <string.h>

#include "gpu_test.h"
#include "passes/rt_gpu.h"
#include "scene/build.h"

#define TEST_MESHES_SEED 987654321
#include "test_meshes.h"

// ---- meshes -----------------------------------------------------------------------------------------------------

static void mesh_from_scene(const scene *sc, mesh *m)
{
    memset(m, 0, sizeof *m);
    for (uint32_t i = 0; i < sc->vertex_count; i++) mesh_vertex(m, v3_load(sc->positions + 3 * i));
    for (uint32_t t = 0; t < sc->index_count / 3; t++) mesh_tri(m, sc->indices[3 * t], sc->indices[3 * t + 1], sc->indices[3 * t + 2]);
}

static bn_result build(rt_bvh *bvh, const mesh *m)
{
    return rt_bvh_init(bvh, &(rt_bvh_desc){.name = "test mesh", .positions = m->pos, .vertex_count = m->nv, .indices = m->idx,
                                           .tri_count = m->nt});
}

// ---- rays -------------------------------------------------------------------------------------------------------

static void ray_set(rt_ray *r, vec3 o, vec3 d, float tmin, float tmax)
{
    r->org_tmin = (gvec4){o.x, o.y, o.z, tmin};
    r->dir_tmax = (gvec4){d.x, d.y, d.z, tmax};
}

// Every kind of ray the traversal must handle, n of them: origins inside and outside the bounds in random, aimed
// (at a random point of a random triangle), axis-aligned, non-unit and surface-leaving (offset, both sides)
// forms; a quarter with tmin > 0 or a finite tmax.
static void make_rays(const mesh *m, const rt_bvh *bvh, rt_ray *rays, int n)
{
    vec3 lo = v3_load(bvh->bounds_min), hi = v3_load(bvh->bounds_max), c = v3_scale(v3_add(lo, hi), 0.5f);
    float r = 0.5f * v3_len(v3_sub(hi, lo));
    for (int i = 0; i < n; i++) {
        uint32_t tri = (uint32_t)(rng_u64() % m->nt);
        vec3 a = mesh_v(m, tri, 0), b = mesh_v(m, tri, 1), cc = mesh_v(m, tri, 2);
        float w1 = rnd(), w2 = rnd() * (1 - w1);
        vec3 p = v3_add(v3_add(v3_scale(a, 1 - w1 - w2), v3_scale(b, w1)), v3_scale(cc, w2));
        vec3 o = v3_madd(c, rnd_unit(), rnd_range(0, 1.5f) * r), d = rnd_unit();
        float tmin = 0, tmax = INFINITY;
        switch (i % 5) {
        case 0: break;                                      // random
        case 1: d = v3_sub(p, o); break;                    // aimed, non-unit
        case 2: {                                           // axis-aligned
            int ax = (int)(rng_u64() % 3);
            d = v3(ax == 0, ax == 1, ax == 2);
            if (rng_u64() & 1) d = v3_scale(d, -1);
            o = v3_madd(p, d, -rnd_range(0.1f, 2) * r);
            break;
        }
        case 3: d = v3_scale(v3_norm(v3_sub(p, o)), rnd_range(0.01f, 100)); break; // aimed, scaled
        default: {                                          // leaving the surface, either side
            vec3 nrm = v3_norm(v3_cross(v3_sub(b, a), v3_sub(cc, a)));
            if (nrm.x == 0 && nrm.y == 0 && nrm.z == 0) nrm = v3(0, 1, 0);
            if (rng_u64() & 1) nrm = v3_scale(nrm, -1);
            d = rnd_unit();
            if (v3_dot(d, nrm) < 0) d = v3_scale(d, -1);
            o = rt_offset_ray(p, nrm);
        }
        }
        if (i % 4 == 3) tmin = rnd_range(0, r), tmax = tmin + rnd_range(0, 2 * r);
        ray_set(&rays[i], o, d, tmin, tmax);
    }
}

// ---- comparison -------------------------------------------------------------------------------------------------

typedef struct cmp_stats {
    int rays, hits, mismatched, explained, bad_values, nonfinite;
} cmp_stats;

static bool exact_device;

static float min_bary(const rt_hit *h) { return fminf(fminf(h->u, h->v), 1 - h->u - h->v); }

static void compare(const rt_ray *rays, const rt_hit *gpu, const rt_hit *c, int n, bool any, cmp_stats *s)
{
    for (int i = 0; i < n; i++) {
        const rt_hit *g = &gpu[i], *h = &c[i];
        s->rays++;
        s->hits += h->prim != RT_NO_HIT;
        if (!isfinite(g->t) || !isfinite(g->u) || !isfinite(g->v)) s->nonfinite++;
        if (exact_device) {
            if (memcmp(g, h, sizeof *g) != 0) {
                if (s->mismatched++ < 5)
                    fprintf(stderr, "ray %d (%s): gpu prim %u t %.9g u %.9g v %.9g, C prim %u t %.9g u %.9g v %.9g\n", i,
                            any ? "any" : "closest", g->prim, g->t, g->u, g->v, h->prim, h->t, h->u, h->v);
            }
            continue;
        }
        bool same_hit = (g->prim == RT_NO_HIT) == (h->prim == RT_NO_HIT);
        if (any) { // only the answer to "is anything there" is defined
            if (!same_hit) s->mismatched++, s->explained += (h->prim != RT_NO_HIT && min_bary(h) < 1e-4f) ||
                                                             (g->prim != RT_NO_HIT && min_bary(g) < 1e-4f);
            continue;
        }
        if (g->prim == h->prim) {
            if (h->prim != RT_NO_HIT && (fabsf(g->t - h->t) > 1e-5f * h->t + 1e-7f || fabsf(g->u - h->u) > 1e-5f ||
                                         fabsf(g->v - h->v) > 1e-5f))
                s->bad_values++;
            continue;
        }
        s->mismatched++;
        bool edge = (h->prim != RT_NO_HIT && min_bary(h) < 1e-4f) || (g->prim != RT_NO_HIT && min_bary(g) < 1e-4f);
        bool tie = g->prim != RT_NO_HIT && h->prim != RT_NO_HIT && fabsf(g->t - h->t) <= 1e-5f * h->t;
        s->explained += edge || tie;
        (void)rays;
    }
}

static void check_stats(const char *what, const cmp_stats *s)
{
    printf("  %-48s %7d rays, %5.1f%% hit: %d differ from C%s\n", what, s->rays, 100.0 * s->hits / (s->rays ? s->rays : 1),
           s->mismatched, exact_device ? " (bit-exact device)" : "");
    CHECK(s->nonfinite == 0, "%s: %d non-finite GPU hit records", what, s->nonfinite);
    if (exact_device) {
        CHECK(s->mismatched == 0, "%s: %d rays differ from the C traversal", what, s->mismatched);
    } else {
        CHECK(s->bad_values == 0, "%s: %d hits with t, u, v off by more than 1e-5", what, s->bad_values);
        CHECK(s->mismatched == s->explained, "%s: %d mismatches not at an edge or a tie", what, s->mismatched - s->explained);
        CHECK(s->mismatched <= s->rays / 1000, "%s: %d of %d rays differ", what, s->mismatched, s->rays);
    }
}

static gpu_context ctx;
static rt_gpu_tracer tracer;

// Traces `rays` on the GPU and in C, both query kinds, and compares.
static void trace_and_compare(const char *what, const rt_bvh *bvh, const rt_ray *rays, int n)
{
    rt_gpu_bvh g;
    CHECK(rt_gpu_bvh_create(&ctx, bvh, "test", &g) == BN_OK);
    rt_hit *gh = bn_xmalloc(sizeof(rt_hit) * n), *ch = bn_xmalloc(sizeof(rt_hit) * n);
    for (int any = 0; any < 2; any++) {
        uint32_t flags = any ? RT_TRACE_ANY_HIT : 0;
        memset(gh, 0xff, sizeof(rt_hit) * n);
        CHECK(rt_gpu_trace(&ctx, &tracer, &g, rays, (uint32_t)n, gh, flags, NULL, NULL) == BN_OK);
        rt_trace_rays(bvh, rays, (uint32_t)n, ch, flags, 2);
        cmp_stats s = {0};
        compare(rays, gh, ch, n, any, &s);
        char label[160];
        snprintf(label, sizeof label, "%s, %s hit", what, any ? "any" : "closest");
        check_stats(label, &s);
    }
    free(gh);
    free(ch);
    rt_gpu_bvh_destroy(&ctx, &g);
}

static void test_mesh(const char *what, const mesh *m, int nrays)
{
    rt_bvh bvh;
    if (build(&bvh, m) != BN_OK) {
        CHECK(false, "%s: BVH build failed", what);
        return;
    }
    rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * nrays);
    make_rays(m, &bvh, rays, nrays);
    trace_and_compare(what, &bvh, rays, nrays);
    free(rays);
    rt_bvh_finish(&bvh);
}

// Rays from interior points aimed exactly at every vertex and edge midpoint of a closed mesh: none may escape,
// on the GPU as in C.
static void test_watertight(const char *what, const mesh *m, const vec3 *inside, int ninside)
{
    rt_bvh bvh;
    CHECK(build(&bvh, m) == BN_OK);
    int cap = (int)(m->nv + 3 * m->nt) * ninside, n = 0;
    rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * cap);
    for (int k = 0; k < ninside; k++) {
        vec3 o = inside[k];
        for (uint32_t i = 0; i < m->nv; i++) ray_set(&rays[n++], o, v3_sub(v3_load(m->pos + 3 * i), o), 0, INFINITY);
        for (uint32_t t = 0; t < m->nt; t++)
            for (int e = 0; e < 3; e++) {
                uint32_t a = m->idx[3 * t + e], b = m->idx[3 * t + (e + 1) % 3];
                if (a < b) {
                    vec3 p = v3_scale(v3_add(v3_load(m->pos + 3 * a), v3_load(m->pos + 3 * b)), 0.5f);
                    ray_set(&rays[n++], o, v3_sub(p, o), 0, INFINITY);
                }
            }
    }
    rt_gpu_bvh g;
    CHECK(rt_gpu_bvh_create(&ctx, &bvh, "test", &g) == BN_OK);
    rt_hit *gh = bn_xmalloc(sizeof(rt_hit) * n);
    int escapes[2] = {0, 0};
    for (int any = 0; any < 2; any++) {
        CHECK(rt_gpu_trace(&ctx, &tracer, &g, rays, (uint32_t)n, gh, any ? RT_TRACE_ANY_HIT : 0, NULL, NULL) == BN_OK);
        for (int i = 0; i < n; i++) escapes[any] += gh[i].prim == RT_NO_HIT;
    }
    printf("  %-48s %7d rays at vertices and edge midpoints from inside: %d + %d escapes (closest, any)\n", what, n,
           escapes[0], escapes[1]);
    CHECK(escapes[0] == 0 && escapes[1] == 0, "%s: %d + %d rays escaped on the GPU", what, escapes[0], escapes[1]);
    free(gh);
    rt_gpu_bvh_destroy(&ctx, &g);
    trace_and_compare(what, &bvh, rays, n);
    free(rays);
    rt_bvh_finish(&bvh);
}

// Boxes of separate quads (test_meshes.h): rays aimed exactly at every edge and vertex, axis-parallel rays along
// the quads' edges and rays in the faces' planes; none may escape on the GPU, and every result must match C.
static void test_watertight_quads(void)
{
    quad_box boxes[8];
    int nboxes = quad_boxes(boxes);
    for (int k = 0; k < nboxes; k++) {
        mesh m = {0};
        make_quad_box(&m, &boxes[k]);
        rt_bvh bvh;
        CHECK(build(&bvh, &m) == BN_OK);
        rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * quad_box_ray_cap(&boxes[k]));
        int n = quad_box_rays(&boxes[k], rays);
        rt_gpu_bvh g;
        CHECK(rt_gpu_bvh_create(&ctx, &bvh, "test", &g) == BN_OK);
        rt_hit *gh = bn_xmalloc(sizeof(rt_hit) * n);
        int escapes[2] = {0, 0};
        for (int any = 0; any < 2; any++) {
            CHECK(rt_gpu_trace(&ctx, &tracer, &g, rays, (uint32_t)n, gh, any ? RT_TRACE_ANY_HIT : 0, NULL, NULL) == BN_OK);
            for (int i = 0; i < n; i++) escapes[any] += gh[i].prim == RT_NO_HIT;
        }
        char what[96];
        snprintf(what, sizeof what, "box of %u separate quads%s", m.nt / 2, boxes[k].rotated ? ", rotated" : "");
        printf("  %-48s %7d rays at edges and vertices: %d + %d escapes (closest, any)\n", what, n, escapes[0], escapes[1]);
        CHECK(escapes[0] == 0 && escapes[1] == 0, "%s: %d + %d rays escaped on the GPU", what, escapes[0], escapes[1]);
        free(gh);
        rt_gpu_bvh_destroy(&ctx, &g);
        trace_and_compare(what, &bvh, rays, n);
        free(rays);
        rt_bvh_finish(&bvh);
        mesh_free(&m);
    }
}

// A batch longer than one dispatch (RT_GPU_MAX_DISPATCH_RAYS): the split by buffer offsets must keep every
// ray in its place. Most rays miss the bounds (cheap); every 97th is a real one.
static void test_long_batch(void)
{
    mesh m = {0};
    make_soup(&m, 500, v3(0, 0, 0), 1, 0.2f, 0);
    rt_bvh bvh;
    CHECK(build(&bvh, &m) == BN_OK);
    uint32_t n = RT_GPU_MAX_DISPATCH_RAYS + 64 * 3 + 13;
    rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * n);
    rt_ray real[97];
    make_rays(&m, &bvh, real, 97);
    for (uint32_t i = 0; i < n; i++) {
        if (i % 97 == 0) rays[i] = real[(i / 97) % 97];
        else ray_set(&rays[i], v3(5, 5, 5), v3(1, (float)(i % 13), 0.5f), 0, INFINITY);
    }
    rt_gpu_bvh g;
    CHECK(rt_gpu_bvh_create(&ctx, &bvh, "test", &g) == BN_OK);
    rt_hit *gh = bn_xmalloc(sizeof(rt_hit) * n), *ch = bn_xmalloc(sizeof(rt_hit) * n);
    double wall = 0;
    CHECK(rt_gpu_trace(&ctx, &tracer, &g, rays, n, gh, 0, &wall, NULL) == BN_OK);
    rt_trace_rays(&bvh, rays, n, ch, 0, 2);
    cmp_stats s = {0};
    compare(rays, gh, ch, (int)n, false, &s);
    check_stats("soup, batch of 2 dispatches", &s);
    CHECK(s.hits > 1000, "%d", s.hits);
    free(gh);
    free(ch);
    free(rays);
    rt_gpu_bvh_destroy(&ctx, &g);
    rt_bvh_finish(&bvh);
    mesh_free(&m);
}

// The shared Suzanne (the ctest entry test_rt_gpu_shared): skipped (77) when absent.
static void test_shared_model(void)
{
    const char *suz = test_shared_or_skip("gltf/Suzanne/glTF/Suzanne.gltf");
    scene s;
    mesh m = {0};
    if (scene_load(suz, &(scene_load_opts){0}, &s) == BN_OK) {
        mesh_from_scene(&s, &m);
        test_mesh("Suzanne (3936)", &m, 20000);
        mesh_free(&m);
        scene_free(&s);
    } else {
        CHECK(false, "Suzanne did not load");
    }
}

// With the argument "shared" (the ctest entry test_rt_gpu_shared): the shared model only, skipped when absent.
int main(int argc, char **argv)
{
    bool shared = test_shared_part(argc, argv);
    if (shared) test_shared_or_skip("gltf/Suzanne/glTF/Suzanne.gltf"); // before the device exists
    gpu_test_init(&ctx, true);
    exact_device = ctx.driver.driverID == VK_DRIVER_ID_MESA_LLVMPIPE;
    if (!exact_device) printf("not lavapipe: comparing with the tolerances of the header comment\n");
    CHECK(rt_gpu_tracer_create(&ctx, &tracer) == BN_OK);
    printf("traversal shader: %s\n", tracer.fp64 ? "rt_trace.comp (double re-evaluation)" : "rt_trace_f.comp (RT_NO_FP64)");
    if (shared) {
        test_shared_model();
        rt_gpu_tracer_destroy(&ctx, &tracer);
        gpu_test_finish(&ctx);
        return check_report();
    }

    mesh m = {0};
    make_soup(&m, 3000, v3(0, 0, 0), 1, 0.1f, 0);
    test_mesh("uniform soup (3000)", &m, 6000);
    mesh_free(&m);
    make_soup(&m, 3000, v3(0, 0, 0), 1, 0.1f, 1);
    test_mesh("mixed scales and slivers (3000)", &m, 6000);
    mesh_free(&m);
    make_soup(&m, 2000, v3(1000, -400, 250), 1, 0.1f, 2);
    test_mesh("axis-aligned, 1000 m away (2000)", &m, 6000);
    mesh_free(&m);

    make_icosphere(&m, 3, v3(0, 0, 0), 1);
    vec3 inside[3] = {v3(0, 0, 0), v3(0.3f, -0.2f, 0.1f), v3(-0.5f, 0.4f, 0.2f)};
    test_watertight("icosphere (1280)", &m, inside, 3);
    mesh_free(&m);
    make_icosphere(&m, 3, v3(103.7f, -41.3f, 12.9f), 2);
    vec3 inside_far[2] = {v3(103.7f, -41.3f, 12.9f), v3(104.1f, -40.6f, 12.0f)};
    test_watertight("icosphere far from the origin (1280)", &m, inside_far, 2);
    mesh_free(&m);

    // A closed mesh with strong concavities from the scene builder: the torus knot's tube is closed in both
    // directions without duplicated seams; points of its spine are inside.
    scene_builder b;
    scene_builder_init(&b, "knot");
    scene_material mat = scene_material_diffuse("m", 1, 1, 1);
    int mi = scene_builder_add_material(&b, &mat);
    scene_builder_add_torus_knot(&b, "knot", mi, m4_identity(), 2, 3, 0.5f, 0.15f, 96, 10);
    scene knot;
    scene_builder_finish(&b, &knot);
    mesh_from_scene(&knot, &m);
    vec3 spine[4];
    for (int k = 0; k < 4; k++) { // c(t) = scale ((2 + cos qt) cos pt, -sin qt, (2 + cos qt) sin pt)
        float t = 2 * (float)M_PI * (k + 0.37f) / 4;
        spine[k] = v3_scale(v3((2 + cosf(3 * t)) * cosf(2 * t), -sinf(3 * t), (2 + cosf(3 * t)) * sinf(2 * t)), 0.5f);
    }
    test_watertight("torus knot (1920)", &m, spine, 4);
    test_watertight_quads();
    mesh_free(&m);
    scene_free(&knot);

    test_long_batch();

    rt_gpu_tracer_destroy(&ctx, &tracer);
    gpu_test_finish(&ctx);
    return check_report();
}
