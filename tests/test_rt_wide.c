// The 4-wide occlusion walk (src/rt/bvh_wide.c): rt_any_hit through the wide BVH gives the binary walk's answer
// (rt_any_hit_binary, the GPU's) for every ray, and brute force's over all triangles; the wide tree holds every
// triangle once, under boxes of the binary tree. With the argument "shared" (ctest test_rt_wide_shared): the
// shared Suzanne and MetalRoughSpheresNoTextures with the PRT bake's kind of rays, skipped (77) when absent.
#include "rt/ray.h" // first: no FMA contraction in this file either (the brute force mirrors the BVH's test)

#include "check.h"
#include "rt/bvh.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "scene/scene.h"

#define TEST_MESHES_SEED 9157
#include "test_meshes.h"

static bn_result build(rt_bvh *bvh, const mesh *m)
{
    return rt_bvh_init(bvh, &(rt_bvh_desc){.name = "wide test mesh", .positions = m->pos, .vertex_count = m->nv, .indices = m->idx,
                                           .tri_count = m->nt});
}

static void ray_set(rt_ray *r, vec3 o, vec3 d, float tmin, float tmax)
{
    r->org_tmin = (gvec4){o.x, o.y, o.z, tmin};
    r->dir_tmax = (gvec4){d.x, d.y, d.z, tmax};
}

// Rays of every kind the walk must get right: random, aimed at random points, aimed exactly at vertices and edge
// midpoints (edge functions at or near 0: the lanes that fall back to the double re-evaluation), axis-aligned
// (the parallel-slab form), non-unit, tmin > 0 and finite tmax, and the bake's: from a surface point offset with
// rt_offset_ray into the hemisphere above it.
static int make_rays(const mesh *m, rt_ray *rays, int n, vec3 c, float ext)
{
    for (int i = 0; i < n; i++) {
        vec3 o = v3_add(c, v3(rnd_range(-1.5f, 1.5f) * ext, rnd_range(-1.5f, 1.5f) * ext, rnd_range(-1.5f, 1.5f) * ext)), d;
        uint32_t t = (uint32_t)(rng_u64() % m->nt);
        vec3 a = mesh_v(m, t, 0), b = mesh_v(m, t, 1), cc = mesh_v(m, t, 2);
        float tmin = 0, tmax = INFINITY;
        switch (i % 6) {
        case 0: d = rnd_unit(); break;
        case 1: {
            float x = rnd(), y = rnd() * (1 - x);
            d = v3_sub(v3_add(v3_add(v3_scale(a, 1 - x - y), v3_scale(b, x)), v3_scale(cc, y)), o);
            break;
        }
        case 2: d = v3_sub(i % 12 == 2 ? a : v3_scale(v3_add(a, b), 0.5f), o); break; // vertex or edge midpoint
        case 3: {
            int ax = (int)(rng_u64() % 3);
            float s = rnd() < 0.5f ? -1.0f : 1.0f;
            d = v3(ax == 0 ? s : 0, ax == 1 ? s : 0, ax == 2 ? s : 0);
            break;
        }
        case 4:
            d = v3_scale(rnd_unit(), rnd_range(0.01f, 100));
            tmin = rnd_range(0, 0.5f) * ext / v3_len(d), tmax = tmin + rnd_range(0, 2) * ext / v3_len(d);
            break;
        default: { // the bake's: leave the surface into the hemisphere of the geometric normal
            vec3 nrm = v3_cross(v3_sub(b, a), v3_sub(cc, a));
            if (v3_len(nrm) == 0) nrm = v3(0, 1, 0);
            nrm = v3_norm(nrm);
            float x = rnd(), y = rnd() * (1 - x);
            vec3 p = v3_add(v3_add(v3_scale(a, 1 - x - y), v3_scale(b, x)), v3_scale(cc, y));
            d = rnd_unit();
            if (v3_dot(d, nrm) < 0) d = v3_scale(d, -1);
            o = rt_offset_ray(p, nrm);
        }
        }
        ray_set(&rays[i], o, d, tmin, tmax);
    }
    return n;
}

// Every ray: the wide walk against the binary walk (must be equal: the claim of bvh_wide.c) and, when `brute`,
// against the same triangle test over all triangles. Returns the rays that disagree with the binary walk.
typedef struct wide_stats {
    int rays, hits, binary_differ, brute_differ, uncertain;
} wide_stats;

static void check_rays(const rt_bvh *bvh, const mesh *m, const rt_ray *rays, int n, bool brute, wide_stats *s)
{
    for (int i = 0; i < n; i++) {
        vec3 o = v3(rays[i].org_tmin.x, rays[i].org_tmin.y, rays[i].org_tmin.z);
        vec3 d = v3(rays[i].dir_tmax.x, rays[i].dir_tmax.y, rays[i].dir_tmax.z);
        float tmin = rays[i].org_tmin.w, tmax = rays[i].dir_tmax.w;
        bool w = rt_any_hit(bvh, o, d, tmin, tmax), b = rt_any_hit_binary(bvh, o, d, tmin, tmax);
        s->rays++, s->hits += w, s->binary_differ += w != b;
        if (!brute) continue;
        rt_ray_pre r = rt_ray_prepare(o, d, tmin);
        bool any = false, unsure = false;
        for (uint32_t k = 0; k < m->nt; k++) {
            float t, u, v;
            vec3 a = mesh_v(m, k, 0), bb = mesh_v(m, k, 1), c = mesh_v(m, k, 2);
            if (!any && rt_tri_hit(&r, a, bb, c, tmax, &t, &u, &v)) any = true;
            // The sheared vertices as rt_tri_hit forms them: is an edge function within its rounding bound?
            float A[3] = {a.x - r.org[0], a.y - r.org[1], a.z - r.org[2]};
            float B[3] = {bb.x - r.org[0], bb.y - r.org[1], bb.z - r.org[2]}, C[3] = {c.x - r.org[0], c.y - r.org[1], c.z - r.org[2]};
            float Ax = A[r.kx] - r.sx * A[r.kz], Ay = A[r.ky] - r.sy * A[r.kz], Bx = B[r.kx] - r.sx * B[r.kz];
            float By = B[r.ky] - r.sy * B[r.kz], Cx = C[r.kx] - r.sx * C[r.kz], Cy = C[r.ky] - r.sy * C[r.kz];
            float pu = Cx * By, qu = Cy * Bx, pv = Ax * Cy, qv = Ay * Cx, pw = Bx * Ay, qw = By * Ax;
            unsure |= rt_edge_uncertain_(pu - qu, pu, qu) || rt_edge_uncertain_(pv - qv, pv, qv) ||
                      rt_edge_uncertain_(pw - qw, pw, qw);
        }
        s->brute_differ += any != w;
        s->uncertain += unsure;
    }
}

// Walks the wide tree: child boxes of inner children enclose their own children's, leaves are binary leaves,
// the blocks hold exactly the node's leaf triangles (each lane tagged with its leaf's slot), every triangle once,
// depth within the stack bound. Returns the number of violations.
static int check_node(const rt_bvh *bvh, uint32_t w, uint32_t depth, uint8_t *seen)
{
    const rt_node4 *n = &bvh->wide[w];
    int bad = depth > RT_STACK_SIZE || n->count > 4 || (w != 0 && n->count == 0);
    uint32_t leaf_tris = 0, lanes = 0;
    for (uint32_t i = 0; i < n->count; i++) {
        uint32_t ref = n->child[i];
        bad += ((n->leaf_mask >> i) & 1u) != ((ref & RT_LEAF_BIT) != 0);
        if (ref & RT_LEAF_BIT) {
            uint32_t first = ref & RT_LEAF_FIRST_MASK, cnt = (ref >> RT_LEAF_COUNT_SHIFT) & RT_LEAF_COUNT_MASK;
            bad += cnt == 0;
            for (uint32_t t = first; t < first + cnt; t++) {
                const rt_tri *tr = &bvh->tris[t];
                float v[3][3] = {{tr->v0.x, tr->v0.y, tr->v0.z}, {tr->v1.x, tr->v1.y, tr->v1.z}, {tr->v2x, tr->v2y, tr->v2z}};
                for (int k = 0; k < 3; k++)
                    for (int a = 0; a < 3; a++) bad += v[k][a] < n->lo[a][i] || v[k][a] > n->hi[a][i];
            }
            leaf_tris += cnt;
            continue;
        }
        bad += ref >= bvh->wide_count;
        if (ref >= bvh->wide_count) continue;
        const rt_node4 *c = &bvh->wide[ref];
        for (uint32_t j = 0; j < c->count; j++)
            for (int a = 0; a < 3; a++) bad += c->lo[a][j] < n->lo[a][i] || c->hi[a][j] > n->hi[a][i];
        bad += check_node(bvh, ref, depth + 1, seen);
    }
    for (uint32_t k = n->block_first; k < n->block_first + n->block_count; k++) {
        const rt_tri4 *b = &bvh->blocks[k];
        for (int l = 0; l < 4; l++) {
            if (!b->lane_bit[l]) continue;
            uint32_t slot = (uint32_t)__builtin_ctz(b->lane_bit[l]), ref = n->child[slot], t = b->tri[l];
            uint32_t first = ref & RT_LEAF_FIRST_MASK, cnt = (ref >> RT_LEAF_COUNT_SHIFT) & RT_LEAF_COUNT_MASK;
            bad += !(n->leaf_mask >> slot & 1u) || t < first || t >= first + cnt || seen[t]++ ||
                   b->v[0][0][l] != bvh->tris[t].v0.x || b->v[2][2][l] != bvh->tris[t].v2z;
            lanes++;
        }
    }
    return bad + (lanes != leaf_tris);
}

static void check_structure(const rt_bvh *bvh, const char *what)
{
    uint8_t *seen = calloc(bvh->tri_count + 1, 1);
    int bad = check_node(bvh, 0, 1, seen);
    uint32_t missing = 0;
    for (uint32_t t = 0; t < bvh->tri_count; t++) missing += seen[t] != 1;
    CHECK(bad == 0 && missing == 0, "%s: wide tree: %d violations, %u triangles not exactly once", what, bad, missing);
    CHECK(bvh->wide_count <= bvh->node_count && bvh->stats.wide_nodes == bvh->wide_count, "%s: %u wide nodes for %u binary", what,
          bvh->wide_count, bvh->node_count);
    free(seen);
}

static void run_mesh(const char *what, const mesh *m, int n, bool brute)
{
    rt_bvh bvh;
    CHECK(build(&bvh, m) == BN_OK, "%s builds", what);
    check_structure(&bvh, what);
    vec3 c = v3_scale(v3_add(v3_load(bvh.bounds_min), v3_load(bvh.bounds_max)), 0.5f);
    float ext = 0.5f * v3_len(v3_sub(v3_load(bvh.bounds_max), v3_load(bvh.bounds_min)));
    rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * (size_t)n);
    make_rays(m, rays, n, c, ext);
    wide_stats s = {0};
    check_rays(&bvh, m, rays, n, brute, &s);
    printf("%s: %u triangles, %u binary / %u wide nodes, %u blocks; %d rays, %d hit, %d near an edge (an uncertain edge "
           "function)\n", what,
           bvh.tri_count, bvh.node_count, bvh.wide_count, bvh.block_count, s.rays, s.hits, s.uncertain);
    CHECK(s.binary_differ == 0, "%s: %d rays answer differently from the binary walk", what, s.binary_differ);
    CHECK(s.brute_differ == 0, "%s: %d rays answer differently from brute force", what, s.brute_differ);
    CHECK(s.hits > n / 10 && s.hits < n - n / 10, "%s: %d of %d rays hit: the rays do not test both answers", what, s.hits, n);
    free(rays);
    rt_bvh_finish(&bvh);
}

static void test_soups_and_meshes(void)
{
    struct { uint32_t n; vec3 centre; float size; int kind; const char *what; } soups[] = {
        {3000, {0, 0, 0}, 0.1f, 0, "uniform soup"},
        {3000, {0, 0, 0}, 0.05f, 1, "mixed scales and slivers"},
        {2000, {1000, -500, 250}, 0.2f, 0, "far from the origin"},
        {3000, {0, 0, 0}, 0.1f, 2, "axis-aligned triangles"},
        {5, {0, 0, 0}, 0.5f, 0, "five triangles"},
    };
    for (size_t k = 0; k < sizeof soups / sizeof *soups; k++) {
        mesh m = {0};
        make_soup(&m, soups[k].n, soups[k].centre, 1, soups[k].size, soups[k].kind);
        run_mesh(soups[k].what, &m, 6000, true);
        mesh_free(&m);
    }
    mesh ico = {0};
    make_icosphere(&ico, 4, v3(103.7f, -41.3f, 12.9f), 2);
    run_mesh("icosphere level 4", &ico, 6000, true);
    mesh_free(&ico);
    quad_box boxes[8];
    int nb = quad_boxes(boxes);
    for (int k = 0; k < nb; k++) { // edge rays of separate quads: the watertight cases, wide against binary
        mesh m = {0};
        make_quad_box(&m, &boxes[k]);
        rt_bvh bvh;
        CHECK(build(&bvh, &m) == BN_OK);
        rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * (size_t)quad_box_ray_cap(&boxes[k]));
        int n = quad_box_rays(&boxes[k], rays);
        wide_stats s = {0};
        check_rays(&bvh, &m, rays, n, false, &s);
        CHECK(s.binary_differ == 0 && s.hits > 0, "quad box %d: %d of %d edge rays differ", k, s.binary_differ, n);
        free(rays);
        rt_bvh_finish(&bvh);
        mesh_free(&m);
    }
    const char *builtins[] = {"cornell", "prt-object"};
    for (int k = 0; k < 2; k++) {
        scene s;
        CHECK(scene_builtin(builtins[k], &s) == BN_OK);
        mesh m = {.pos = s.positions, .nv = s.vertex_count, .idx = s.indices, .nt = s.index_count / 3};
        run_mesh(builtins[k], &m, 6000, true);
        scene_free(&s);
    }
}

static void test_empty_and_single(void)
{
    rt_bvh bvh;
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "empty"}) == BN_OK);
    CHECK(bvh.wide_count == 1 && bvh.wide[0].count == 0 && !rt_any_hit(&bvh, v3(0, 0, 0), v3(0, 0, 1), 0, INFINITY));
    rt_bvh_finish(&bvh);
    const float p[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "one", .positions = p, .vertex_count = 3, .tri_count = 1}) == BN_OK);
    CHECK(bvh.wide_count == 1 && bvh.wide[0].count == 1 && bvh.block_count == 1);
    CHECK(rt_any_hit(&bvh, v3(0.2f, 0.3f, 1), v3(0, 0, -2), 0, INFINITY) &&
              !rt_any_hit(&bvh, v3(0.2f, 0.3f, 1), v3(0, 0, -2), 0, 0.5f) && !rt_any_hit(&bvh, v3(0.7f, 0.7f, 1), v3(0, 0, -1), 0, INFINITY), "single triangle");
    rt_bvh_finish(&bvh);
}

// The shared models with the bake's rays (and the rest): Suzanne against brute force, MetalRoughSpheresNoTextures
// (1M triangles) against the binary walk.
static void test_shared_models(void)
{
    const char *models[] = {"gltf/Suzanne/glTF/Suzanne.gltf",
                            "gltf/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb"};
    for (int k = 0; k < 2; k++) test_shared_or_skip(models[k]);
    for (int k = 0; k < 2; k++) {
        scene s;
        if (scene_load(test_shared(models[k]), &(scene_load_opts){0}, &s) != BN_OK) {
            CHECK(0, "%s does not load", models[k]);
            continue;
        }
        mesh m = {.pos = s.positions, .nv = s.vertex_count, .idx = s.indices, .nt = s.index_count / 3};
        run_mesh(path_basename(models[k]), &m, k == 0 ? 3000 : 60000, k == 0);
        if (k == 0) run_mesh("Suzanne (wide against binary only)", &m, 200000, false);
        scene_free(&s);
    }
}

int main(int argc, char **argv)
{
    if (test_shared_part(argc, argv)) {
        test_shared_models();
        return check_report();
    }
    test_empty_and_single();
    test_soups_and_meshes();
    return check_report();
}
