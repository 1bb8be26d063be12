// BVH ray casting (src/rt): closest and any hits against brute force, watertightness on closed meshes, the
// self-intersection offset, degenerate and empty input, the BVH invariants, determinism of the threaded build.
#include "rt/ray.h" // first: no FMA contraction in this file either (the brute force must mirror the BVH's test)

#include "check.h"
#include "rt/bvh.h"
#include "rt/bvh_count.h"

#include <float.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "core/util.h"

// ---- helpers ----------------------------------------------------------------------------------------------------

#define TEST_MESHES_SEED 12345
#include "test_meshes.h"

static bn_result build(rt_bvh *bvh, const mesh *m, uint32_t threads)
{
    return rt_bvh_init(bvh, &(rt_bvh_desc){.name = "test mesh", .positions = m->pos, .vertex_count = m->nv,
                                           .indices = m->idx, .tri_count = m->nt, .threads = threads});
}

// Brute force with the very same triangle test: the lowest t wins, the lowest index on exact ties.
static bool brute_closest(const mesh *m, vec3 o, vec3 d, float tmin, float tmax, rt_hit *hit)
{
    rt_ray_pre r = rt_ray_prepare(o, d, tmin);
    hit->prim = RT_NO_HIT;
    for (uint32_t i = 0; i < m->nt; i++) {
        float t, u, v;
        if (rt_tri_hit(&r, mesh_v(m, i, 0), mesh_v(m, i, 1), mesh_v(m, i, 2), tmax, &t, &u, &v)) {
            tmax = t;
            hit->t = t, hit->u = u, hit->v = v, hit->prim = i;
        }
    }
    return hit->prim != RT_NO_HIT;
}

// The same triangle test on one triangle (for tie checks).
static bool tri_test(const mesh *m, uint32_t i, vec3 o, vec3 d, float tmin, float tmax, float *t, float *u, float *v)
{
    rt_ray_pre r = rt_ray_prepare(o, d, tmin);
    return rt_tri_hit(&r, mesh_v(m, i, 0), mesh_v(m, i, 1), mesh_v(m, i, 2), tmax, t, u, v);
}

// Plain float Moller-Trumbore (1997), not watertight: only to show what the closed-mesh rays would do to it.
static bool mt_float_any(const mesh *m, vec3 o, vec3 d)
{
    for (uint32_t i = 0; i < m->nt; i++) {
        vec3 v0 = mesh_v(m, i, 0), e1 = v3_sub(mesh_v(m, i, 1), v0), e2 = v3_sub(mesh_v(m, i, 2), v0);
        vec3 p = v3_cross(d, e2);
        float det = v3_dot(e1, p);
        if (det == 0) continue;
        float inv = 1.0f / det;
        vec3 s = v3_sub(o, v0);
        float u = v3_dot(s, p) * inv;
        if (u < 0 || u > 1) continue;
        vec3 q = v3_cross(s, e1);
        float v = v3_dot(d, q) * inv;
        if (v < 0 || u + v > 1) continue;
        if (v3_dot(e2, q) * inv >= 0) return true;
    }
    return false;
}

// Double-precision Moller-Trumbore: the independent reference for the float watertight test.
static bool mt_double(vec3 o, vec3 d, vec3 a, vec3 b, vec3 c, double *t, double *u, double *v)
{
    double O[3] = {o.x, o.y, o.z}, D[3] = {d.x, d.y, d.z}, A[3] = {a.x, a.y, a.z};
    double E1[3] = {b.x - (double)a.x, b.y - (double)a.y, b.z - (double)a.z};
    double E2[3] = {c.x - (double)a.x, c.y - (double)a.y, c.z - (double)a.z};
    double P[3] = {D[1] * E2[2] - D[2] * E2[1], D[2] * E2[0] - D[0] * E2[2], D[0] * E2[1] - D[1] * E2[0]};
    double det = E1[0] * P[0] + E1[1] * P[1] + E1[2] * P[2];
    if (det == 0) return false;
    double S[3] = {O[0] - A[0], O[1] - A[1], O[2] - A[2]};
    *u = (S[0] * P[0] + S[1] * P[1] + S[2] * P[2]) / det;
    double Q[3] = {S[1] * E1[2] - S[2] * E1[1], S[2] * E1[0] - S[0] * E1[2], S[0] * E1[1] - S[1] * E1[0]};
    *v = (D[0] * Q[0] + D[1] * Q[1] + D[2] * Q[2]) / det;
    *t = (E2[0] * Q[0] + E2[1] * Q[1] + E2[2] * Q[2]) / det;
    return *u >= 0 && *v >= 0 && *u + *v <= 1;
}

// ---- scenes -----------------------------------------------------------------------------------------------------

// Cube [c - h, c + h]^3 with an n x n grid of quads (two triangles each) per face; vertices on the lattice are
// shared between faces, so the mesh is closed.
static void make_cube(mesh *m, int n, vec3 c, float h)
{
    int N = n + 1;
    uint32_t *id = bn_xmalloc(sizeof(uint32_t) * N * N * N);
    for (int i = 0; i < N * N * N; i++) id[i] = UINT32_MAX;
#define LAT(i, j, k) id[((i) * N + (j)) * N + (k)]
    for (int face = 0; face < 6; face++) {
        int ax = face / 2, side = face % 2;
        int u_ax = (ax + 1) % 3, v_ax = (ax + 2) % 3;
        for (int a = 0; a < n; a++)
            for (int b = 0; b < n; b++) {
                uint32_t q[4];
                for (int corner = 0; corner < 4; corner++) {
                    int l[3];
                    l[ax] = side ? n : 0;
                    l[u_ax] = a + (corner == 1 || corner == 2);
                    l[v_ax] = b + (corner >= 2);
                    uint32_t *slot = &LAT(l[0], l[1], l[2]);
                    if (*slot == UINT32_MAX)
                        *slot = mesh_vertex(m, v3(c.x + h * (2.0f * l[0] / n - 1), c.y + h * (2.0f * l[1] / n - 1),
                                                  c.z + h * (2.0f * l[2] / n - 1)));
                    q[corner] = *slot;
                }
                // Outward winding: (u, v, ax) is right-handed, so (q0, q1, q2) faces +ax; flip for the low side.
                if (side) mesh_tri(m, q[0], q[1], q[2]), mesh_tri(m, q[0], q[2], q[3]);
                else mesh_tri(m, q[0], q[2], q[1]), mesh_tri(m, q[0], q[3], q[2]);
            }
    }
#undef LAT
    free(id);
}

// ---- tests ------------------------------------------------------------------------------------------------------

// Conditioning of a ray/triangle pair for the error bound below: D M / |det|, with D the largest coordinate of
// the vertices relative to the ray origin (what the translation and shear round), M the largest ray-space
// coordinate after the shear (the lateral distance from the ray) and det = U + V + W twice the projected area
// (all in double).
// t is the barycentric mix of the vertex depths z_i (in units of t), so its absolute error is about the
// barycentric error times the spread of the z_i, plus u times their size: *t_scale = amp Zspread + Zmax.
static double tri_condition(const rt_ray_pre *r, vec3 a, vec3 b, vec3 c, double *t_scale)
{
    vec3 v[3] = {a, b, c};
    double x[3], y[3], z[3], dmax = 0, m = 0;
    for (int i = 0; i < 3; i++) {
        double p[3] = {(double)v[i].x - r->org[0], (double)v[i].y - r->org[1], (double)v[i].z - r->org[2]};
        x[i] = p[r->kx] - r->sx * p[r->kz];
        y[i] = p[r->ky] - r->sy * p[r->kz];
        z[i] = r->sz * p[r->kz];
        dmax = fmax(dmax, fmax(fabs(p[0]), fmax(fabs(p[1]), fabs(p[2]))));
        m = fmax(m, fmax(fabs(x[i]), fabs(y[i])));
    }
    double det = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0]);
    double amp = dmax * m / fabs(det);
    double zlo = fmin(z[0], fmin(z[1], z[2])), zhi = fmax(z[0], fmax(z[1], z[2]));
    *t_scale = amp * (zhi - zlo) + fmax(fabs(zlo), fabs(zhi));
    return amp;
}

// The float watertight test against double-precision Moller-Trumbore for rays through interior points.
// Error model: the translated and sheared vertex coordinates carry absolute errors of a few u D (u = 2^-24),
// which move the barycentrics (ratios of projected areas of size ~M^2) by about u D M / |det|, and t by the same
// relative amount; the product roundings in the edge functions add less (u M^2 / |det|). So |error| <=
// K u D M / |det| with a small K, and the same for t in units of its own scale (tri_condition); we require
// K <= 16 and print the largest K seen.
static void test_triangle_accuracy(void)
{
    const double u24 = 1.0 / 16777216.0;
    double max_kt = 0, max_kuv = 0, max_uv = 0;
    int misses = 0, n = 20000;
    for (int i = 0; i < n; i++) {
        vec3 c = v3_scale(rnd_unit(), rnd_range(0, 10));
        vec3 a = v3_madd(c, rnd_unit(), 1), b = v3_madd(c, rnd_unit(), 1), cc = v3_madd(c, rnd_unit(), 1);
        // A target with every barycentric >= 0.05 (away from the edges), from a random origin, not within 1e-5
        // radians of the triangle's plane (near which the distance test rejects hits as too uncertain, ray.h).
        float w1 = rnd_range(0.05f, 0.9f), w2 = rnd_range(0.05f, 0.95f - w1);
        vec3 p = v3_add(v3_add(v3_scale(a, 1 - w1 - w2), v3_scale(b, w1)), v3_scale(cc, w2));
        vec3 o = v3_madd(p, rnd_unit(), rnd_range(0.01f, 20));
        vec3 d = v3_scale(v3_sub(p, o), rnd_range(0.1f, 10));
        vec3 nrm = v3_norm(v3_cross(v3_sub(b, a), v3_sub(cc, a)));
        if (fabsf(v3_dot(nrm, v3_norm(d))) < 1e-5f) { i--; continue; }
        double rt, ru, rv;
        if (!mt_double(o, d, a, b, cc, &rt, &ru, &rv)) { i--; continue; } // the float target fell just outside
        rt_ray_pre r = rt_ray_prepare(o, d, 0);
        float t, u, v;
        if (!rt_tri_hit(&r, a, b, cc, INFINITY, &t, &u, &v)) {
            if (misses++ < 5)
                fprintf(stderr, "interior ray missed: t %g, |o - p| %g, cos %g\n", rt, v3_len(v3_sub(o, p)),
                        v3_dot(v3_norm(d), nrm));
            continue;
        }
        double t_scale, amp = tri_condition(&r, a, b, cc, &t_scale);
        max_kt = fmax(max_kt, fabs(t - rt) / (u24 * t_scale));
        max_kuv = fmax(max_kuv, fmax(fabs(u - ru), fabs(v - rv)) / (u24 * amp));
        max_uv = fmax(max_uv, fmax(fabs(u - ru), fabs(v - rv)));
    }
    printf("triangle test vs double Moller-Trumbore: %d rays, errors in units of u D M/|det|: t %.2f, barycentrics "
           "%.2f (largest barycentric error %.2g)\n", n, max_kt, max_kuv, max_uv);
    CHECK(misses == 0, "%d interior rays missed", misses);
    CHECK(max_kt <= 16, "%g", max_kt);
    CHECK(max_kuv <= 16, "%g", max_kuv);

    // Both windings hit; parallel and behind-the-origin rays do not.
    rt_ray_pre r = rt_ray_prepare(v3(0.25f, 0.25f, 1), v3(0, 0, -1), 0);
    float t, u, v;
    CHECK(rt_tri_hit(&r, v3(0, 0, 0), v3(1, 0, 0), v3(0, 1, 0), INFINITY, &t, &u, &v) && t == 1.0f && u == 0.25f &&
          v == 0.25f);
    CHECK(rt_tri_hit(&r, v3(0, 0, 0), v3(0, 1, 0), v3(1, 0, 0), INFINITY, &t, &u, &v) && t == 1.0f);
    CHECK(!rt_tri_hit(&r, v3(0, 0, 0), v3(1, 0, 0), v3(0, 1, 0), 1.0f, &t, &u, &v), "t < tmax is strict");
    r = rt_ray_prepare(v3(0.25f, 0.25f, -1), v3(0, 0, -1), 0);
    CHECK(!rt_tri_hit(&r, v3(0, 0, 0), v3(1, 0, 0), v3(0, 1, 0), INFINITY, &t, &u, &v), "behind the origin");
    r = rt_ray_prepare(v3(-1, 0.25f, 0), v3(1, 0, 0), 0);
    CHECK(!rt_tri_hit(&r, v3(0, 0, 0), v3(1, 0, 0), v3(0, 1, 0), INFINITY, &t, &u, &v), "ray in the plane");
}

typedef struct agree_stats {
    int rays, hits, ties, wrong, bad_t, bad_uv, any_wrong, batch_wrong;
} agree_stats;

static void check_rays_against_brute(const rt_bvh *bvh, const mesh *m, const rt_ray *rays, int n, agree_stats *s)
{
    rt_hit *h1 = bn_xmalloc(sizeof(rt_hit) * n), *h2 = bn_xmalloc(sizeof(rt_hit) * n);
    rt_hit *a2 = bn_xmalloc(sizeof(rt_hit) * n);
    rt_trace_rays(bvh, rays, n, h2, 0, 2);
    rt_trace_rays(bvh, rays, n, a2, RT_TRACE_ANY_HIT, 2);
    for (int i = 0; i < n; i++) {
        vec3 o = v3(rays[i].org_tmin.x, rays[i].org_tmin.y, rays[i].org_tmin.z);
        vec3 d = v3(rays[i].dir_tmax.x, rays[i].dir_tmax.y, rays[i].dir_tmax.z);
        float tmin = rays[i].org_tmin.w, tmax = rays[i].dir_tmax.w;
        rt_hit ref, got;
        bool hr = brute_closest(m, o, d, tmin, tmax, &ref);
        bool hg = rt_closest_hit(bvh, o, d, tmin, tmax, &got);
        s->rays++;
        s->hits += hr;
        if (memcmp(&got, &h2[i], sizeof got) != 0) s->batch_wrong++;
        bool any = rt_any_hit(bvh, o, d, tmin, tmax);
        if (any != hr || (a2[i].prim != RT_NO_HIT) != hr) s->any_wrong++;
        if (a2[i].prim != RT_NO_HIT) { // the any-hit record must be a real hit of that triangle in range
            float t, u, v;
            if (!tri_test(m, a2[i].prim, o, d, tmin, tmax, &t, &u, &v) || t != a2[i].t) s->any_wrong++;
        }
        if (hr != hg) {
            if (s->wrong++ < 5)
                fprintf(stderr, "ray %d: brute %s, BVH %s\n", i, hr ? "hit" : "miss", hg ? "hit" : "miss");
            continue;
        }
        if (!hr) continue;
        if (got.prim != ref.prim) {
            // A tie: the BVH's triangle must be hit at the same distance.
            float t, u, v;
            if (tri_test(m, got.prim, o, d, tmin, INFINITY, &t, &u, &v) && fabsf(t - ref.t) <= 1e-6f * ref.t &&
                t == got.t) {
                s->ties++;
                continue;
            }
            if (s->wrong++ < 5)
                fprintf(stderr, "ray %d: brute prim %u t %.9g, BVH prim %u t %.9g\n", i, ref.prim, ref.t, got.prim, got.t);
            continue;
        }
        if (!(fabsf(got.t - ref.t) <= 1e-6f * fabsf(ref.t))) s->bad_t++;
        if (!(fabsf(got.u - ref.u) <= 1e-5f && fabsf(got.v - ref.v) <= 1e-5f)) s->bad_uv++;
    }
    free(h1);
    free(h2);
    free(a2);
}

static void random_rays(const mesh *m, rt_ray *rays, int n, vec3 centre, float extent)
{
    for (int i = 0; i < n; i++) {
        vec3 o = v3_add(centre, v3(rnd_range(-1.5f, 1.5f) * extent, rnd_range(-1.5f, 1.5f) * extent,
                                   rnd_range(-1.5f, 1.5f) * extent));
        vec3 d;
        int kind = i % 4;
        if (kind == 0) d = rnd_unit();
        else if (kind == 1) { // aimed at a random point of a random triangle: mostly hits
            uint32_t t = (uint32_t)(rng_u64() % m->nt);
            float a = rnd(), b = rnd() * (1 - a);
            vec3 p = v3_add(v3_add(v3_scale(mesh_v(m, t, 0), 1 - a - b), v3_scale(mesh_v(m, t, 1), a)),
                            v3_scale(mesh_v(m, t, 2), b));
            d = v3_sub(p, o);
        } else if (kind == 2) { // axis-aligned: exercises the zero-direction guard of the slab test
            int ax = (int)(rng_u64() % 3);
            float sgn = rnd() < 0.5f ? -1.0f : 1.0f;
            d = v3(ax == 0 ? sgn : 0, ax == 1 ? sgn : 0, ax == 2 ? sgn : 0);
        } else d = v3_scale(rnd_unit(), rnd_range(0.01f, 100)); // not unit length
        float tmin = (i % 7 == 0) ? rnd_range(0, extent) : 0.0f;
        float tmax = (i % 5 == 0) ? tmin + rnd_range(0, 2 * extent) : INFINITY;
        rays[i].org_tmin = (gvec4){o.x, o.y, o.z, tmin};
        rays[i].dir_tmax = (gvec4){d.x, d.y, d.z, tmax};
    }
}

static void test_against_brute_force(void)
{
    struct { uint32_t n; vec3 centre; float extent, size; int kind; const char *what; } soups[] = {
        {2000, {0, 0, 0}, 1, 0.1f, 0, "uniform soup"},
        {2000, {0, 0, 0}, 1, 0.05f, 1, "mixed scales and slivers"},
        {1500, {1000, -500, 250}, 1, 0.2f, 0, "far from the origin"},
        {2000, {0, 0, 0}, 1, 0.1f, 2, "axis-aligned triangles"},
        {3, {0, 0, 0}, 1, 0.5f, 0, "three triangles"},
    };
    for (size_t k = 0; k < sizeof soups / sizeof soups[0]; k++) {
        mesh m = {0};
        make_soup(&m, soups[k].n, soups[k].centre, soups[k].extent, soups[k].size, soups[k].kind);
        if (soups[k].kind == 2) // exact copies of vertices on the axis planes through the box corners
            for (uint32_t i = 0; i < m.nv; i += 7) m.pos[3 * i] = 0.5f;
        rt_bvh bvh;
        CHECK(build(&bvh, &m, 2) == BN_OK);
        int n = 4000;
        rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * n);
        random_rays(&m, rays, n, soups[k].centre, soups[k].extent);
        agree_stats s = {0};
        check_rays_against_brute(&bvh, &m, rays, n, &s);
        printf("%s: %d rays, %d hits, %d ties; BVH: %u nodes, depth %u, SAH %.1f\n", soups[k].what, s.rays, s.hits,
               s.ties, bvh.stats.node_count, bvh.stats.max_depth, bvh.stats.sah_cost);
        CHECK(s.wrong == 0, "%s: %d closest hits differ from brute force", soups[k].what, s.wrong);
        CHECK(s.bad_t == 0 && s.bad_uv == 0, "%s: %d t and %d barycentrics off", soups[k].what, s.bad_t, s.bad_uv);
        CHECK(s.any_wrong == 0, "%s: %d any-hit answers wrong", soups[k].what, s.any_wrong);
        CHECK(s.batch_wrong == 0, "%s: %d batch results differ from single rays", soups[k].what, s.batch_wrong);
        CHECK(s.hits > n / 8, "%s: only %d hits: the rays do not test much", soups[k].what, s.hits);
        free(rays);
        rt_bvh_finish(&bvh);
        mesh_free(&m);
    }
}

// Checks the flattened tree: every triangle in exactly one leaf, child boxes enclose their subtrees, depths.
static uint32_t check_subtree(const rt_bvh *bvh, uint32_t ref, const float lo[3], const float hi[3], uint32_t depth,
                              uint8_t *seen, int *bad)
{
    if (ref & RT_LEAF_BIT) {
        uint32_t first = ref & RT_LEAF_FIRST_MASK, count = (ref >> RT_LEAF_COUNT_SHIFT) & RT_LEAF_COUNT_MASK;
        if (count > bvh->stats.max_leaf || first + count > bvh->tri_count) { (*bad)++; return depth; }
        for (uint32_t i = first; i < first + count; i++) {
            const rt_tri *t = &bvh->tris[i];
            float v[3][3] = {{t->v0.x, t->v0.y, t->v0.z}, {t->v1.x, t->v1.y, t->v1.z}, {t->v2x, t->v2y, t->v2z}};
            for (int c = 0; c < 3; c++)
                for (int k = 0; k < 3; k++)
                    if (v[c][k] < lo[k] || v[c][k] > hi[k]) (*bad)++;
            if (seen[i]++) (*bad)++;
            if (bvh->tri_of_prim[t->prim] != i) (*bad)++;
        }
        return depth;
    }
    if (ref >= bvh->node_count) { (*bad)++; return depth; }
    const rt_node *n = &bvh->nodes[ref];
    float lo0[3] = {n->c0_xy.x, n->c0_xy.z, n->c01_z.x}, hi0[3] = {n->c0_xy.y, n->c0_xy.w, n->c01_z.y};
    float lo1[3] = {n->c1_xy.x, n->c1_xy.z, n->c01_z.z}, hi1[3] = {n->c1_xy.y, n->c1_xy.w, n->c01_z.w};
    for (int k = 0; k < 3; k++)
        if (lo0[k] < lo[k] || hi0[k] > hi[k] || lo1[k] < lo[k] || hi1[k] > hi[k]) (*bad)++;
    uint32_t d0 = check_subtree(bvh, n->child.x, lo0, hi0, depth + 1, seen, bad);
    uint32_t d1 = check_subtree(bvh, n->child.y, lo1, hi1, depth + 1, seen, bad);
    return d0 > d1 ? d0 : d1;
}

static void test_structure(void)
{
    mesh m = {0};
    make_soup(&m, 60000, v3(0, 0, 0), 10, 0.2f, 1);
    rt_bvh b1, b2;
    CHECK(build(&b1, &m, 1) == BN_OK);
    CHECK(build(&b2, &m, 2) == BN_OK);
    CHECK(b2.stats.threads == 2);
    // The threaded build makes the same tree: identical flattened arrays.
    CHECK(b1.node_count == b2.node_count && b1.tri_count == b2.tri_count &&
          memcmp(b1.nodes, b2.nodes, sizeof(rt_node) * b1.node_count) == 0 &&
          memcmp(b1.tris, b2.tris, sizeof(rt_tri) * b1.tri_count) == 0, "threaded build differs");
    uint8_t *seen = bn_xcalloc(b1.tri_count, 1);
    int bad = 0;
    float inf_lo[3] = {-INFINITY, -INFINITY, -INFINITY}, inf_hi[3] = {INFINITY, INFINITY, INFINITY};
    uint32_t depth = check_subtree(&b1, 0, inf_lo, inf_hi, 0, seen, &bad);
    uint32_t missing = 0;
    for (uint32_t i = 0; i < b1.tri_count; i++) missing += seen[i] != 1;
    CHECK(bad == 0, "%d structural errors", bad);
    // (a tiny sliver of the soup may round to zero area and be left out)
    CHECK(missing == 0 && b1.tri_count + b1.stats.degenerate_count == m.nt && b1.stats.degenerate_count < 10,
          "%u triangles not in exactly one leaf", missing);
    CHECK(depth == b1.stats.max_depth && depth <= RT_STACK_SIZE, "depth %u, stats %u", depth, b1.stats.max_depth);
    CHECK(b1.stats.max_leaf_tris <= 4 && b1.stats.leaf_count >= m.nt / 4);
    CHECK(b1.stats.node_bytes == b1.node_count * sizeof(rt_node) && b1.stats.tri_bytes == b1.tri_count * sizeof(rt_tri));
    // SAH cost bounds: at least one node visit plus one triangle test; a good tree costs far less than testing
    // all 60k triangles (< 1 %).
    CHECK(b1.stats.sah_cost >= 2.0 && b1.stats.sah_cost < 0.01 * m.nt, "SAH %g", b1.stats.sah_cost);
    rt_bvh_stats_log(&b1, "60k soup");
    free(seen);
    rt_bvh_finish(&b1);
    rt_bvh_finish(&b2);

    // The depth guard: a limit well below the natural SAH depth still gives a correct tree within the limit.
    mesh s = {0};
    make_soup(&s, 3000, v3(0, 0, 0), 1, 0.02f, 1);
    rt_bvh free_tree, capped;
    CHECK(build(&free_tree, &s, 1) == BN_OK);
    CHECK(rt_bvh_init(&capped, &(rt_bvh_desc){.name = "capped", .positions = s.pos, .vertex_count = s.nv,
                                               .indices = s.idx, .tri_count = s.nt, .max_depth = 11}) == BN_OK);
    printf("depth guard: natural depth %u, capped at 11: depth %u, SAH %.2f -> %.2f\n", free_tree.stats.max_depth,
           capped.stats.max_depth, free_tree.stats.sah_cost, capped.stats.sah_cost);
    CHECK(free_tree.stats.max_depth > 11, "the guard is not exercised (natural depth %u)", free_tree.stats.max_depth);
    CHECK(capped.stats.max_depth <= 11);
    int n = 3000;
    rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * n);
    random_rays(&s, rays, n, v3(0, 0, 0), 1);
    agree_stats st = {0};
    check_rays_against_brute(&capped, &s, rays, n, &st);
    CHECK(st.wrong == 0 && st.any_wrong == 0 && st.bad_t == 0, "capped tree: %d wrong", st.wrong);
    free(rays);
    rt_bvh_finish(&capped);
    // 3000 triangles need 10 levels of 4-triangle leaves: a cap of 9 is refused with one error line.
    int errors = log_error_count();
    CHECK(rt_bvh_init(&capped, &(rt_bvh_desc){.name = "too shallow", .positions = s.pos, .vertex_count = s.nv,
                                               .indices = s.idx, .tri_count = s.nt, .max_depth = 9}) == BN_EINPUT);
    CHECK(log_error_count() == errors + 1);
    rt_bvh_finish(&capped);
    rt_bvh_finish(&free_tree);
    mesh_free(&s);
    mesh_free(&m);
}

// Rays aimed exactly at the vertices and edge midpoints of closed meshes never escape.
static void watertight_mesh(const char *what, const mesh *m, vec3 centre, float radius, bool sphere)
{
    rt_bvh bvh;
    CHECK(build(&bvh, m, 2) == BN_OK);
    // Targets: every vertex, every edge midpoint (computed in float), with the outward direction around each.
    int ntargets = 0, cap = (int)(m->nv + 3 * m->nt);
    vec3 *target = bn_xmalloc(sizeof(vec3) * cap);
    for (uint32_t i = 0; i < m->nv; i++) target[ntargets++] = v3_load(m->pos + 3 * i);
    for (uint32_t t = 0; t < m->nt; t++)
        for (int e = 0; e < 3; e++) {
            uint32_t a = m->idx[3 * t + e], b = m->idx[3 * t + (e + 1) % 3];
            if (a < b) target[ntargets++] = v3_scale(v3_add(v3_load(m->pos + 3 * a), v3_load(m->pos + 3 * b)), 0.5f);
        }
    int escapes_in = 0, escapes_out = 0, rays_in = 0, rays_out = 0, mt_escapes = 0;
    for (int i = 0; i < ntargets; i++) {
        vec3 p = target[i];
        // From inside: the centre and random interior points.
        for (int k = 0; k < 4; k++) {
            vec3 o = k == 0 ? centre : v3_madd(centre, rnd_unit(), rnd_range(0, 0.5f) * radius);
            vec3 d = v3_sub(p, o);
            rt_hit h;
            rays_in++;
            if (!rt_closest_hit(&bvh, o, d, 0, INFINITY, &h)) escapes_in++;
            if (!rt_any_hit(&bvh, o, d, 0, INFINITY)) escapes_in++;
            if (k < 2 && !mt_float_any(m, o, d)) mt_escapes++;
        }
        // From outside, within the cone where every face around the target faces the origin: the ray's
        // neighbourhood of the target is then covered by those faces. The outward direction of a convex mesh:
        // radial for the sphere; for the cube the sign vector of the axes on which the point lies on the surface.
        vec3 q = v3_sub(p, centre);
        vec3 out;
        if (sphere) out = v3_norm(q);
        else {
            float lim = radius * 0.9999f;
            out = v3_norm(v3(fabsf(q.x) > lim ? copysignf(1, q.x) : 0, fabsf(q.y) > lim ? copysignf(1, q.y) : 0,
                             fabsf(q.z) > lim ? copysignf(1, q.z) : 0));
        }
        for (int k = 0; k < 2; k++) {
            vec3 dir = v3_norm(v3_add(out, v3_scale(rnd_unit(), 0.05f)));
            if (!sphere) { // stay strictly inside the cone of the faces around an edge or corner
                if ((out.x != 0 && dir.x * out.x <= 0.05f) || (out.y != 0 && dir.y * out.y <= 0.05f) ||
                    (out.z != 0 && dir.z * out.z <= 0.05f)) { k--; continue; }
            }
            vec3 o = v3_madd(p, dir, rnd_range(0.1f, 3) * radius);
            rt_hit h;
            rays_out++;
            if (!rt_closest_hit(&bvh, o, v3_sub(p, o), 0, INFINITY, &h)) escapes_out++;
            if (!rt_any_hit(&bvh, o, v3_sub(p, o), 0, INFINITY)) escapes_out++;
        }
    }
    printf("%s (%u triangles): %d rays from inside, %d from outside at vertices and edge midpoints: %d + %d escapes "
           "(float Moller-Trumbore: %d of %d from inside)\n", what, m->nt, rays_in, rays_out, escapes_in, escapes_out,
           mt_escapes, ntargets * 2);
    CHECK(escapes_in == 0, "%s: %d rays from inside escaped", what, escapes_in);
    CHECK(escapes_out == 0, "%s: %d rays from outside escaped", what, escapes_out);
    free(target);
    rt_bvh_finish(&bvh);
}

static void test_watertight(void)
{
    mesh m = {0};
    make_icosphere(&m, 3, v3(0, 0, 0), 1);
    watertight_mesh("icosphere at the origin", &m, v3(0, 0, 0), 1, true);
    mesh_free(&m);
    make_icosphere(&m, 3, v3(103.7f, -41.3f, 12.9f), 2.7f);
    watertight_mesh("icosphere off the origin", &m, v3(103.7f, -41.3f, 12.9f), 2.7f, true);
    mesh_free(&m);
    make_cube(&m, 1, v3(0, 0, 0), 1);
    watertight_mesh("cube of 12 triangles", &m, v3(0, 0, 0), 1, false);
    mesh_free(&m);
    make_cube(&m, 7, v3(-3.3f, 0.7f, 5.1f), 0.37f);
    watertight_mesh("7x7 grid cube off the origin", &m, v3(-3.3f, 0.7f, 5.1f), 0.37f, false);
    mesh_free(&m);
}

// Boxes of separate quads (test_meshes.h): rays aimed exactly at every edge and vertex never escape, by closest
// and by any hit. Neighbouring quads share only coordinates, so a ray at their common edge must be kept by the
// slab test of at least one of their (often zero-thickness) boxes: the conservative slab test (ray.h).
static void test_watertight_quads(void)
{
    quad_box boxes[8];
    int nboxes = quad_boxes(boxes), total = 0, escapes_total = 0;
    for (int k = 0; k < nboxes; k++) {
        mesh m = {0};
        make_quad_box(&m, &boxes[k]);
        rt_bvh bvh;
        CHECK(build(&bvh, &m, 2) == BN_OK);
        rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * quad_box_ray_cap(&boxes[k]));
        int n = quad_box_rays(&boxes[k], rays), escapes[2] = {0, 0}, brute_escapes = 0;
        for (int i = 0; i < n; i++) {
            vec3 o = v3(rays[i].org_tmin.x, rays[i].org_tmin.y, rays[i].org_tmin.z);
            vec3 d = v3(rays[i].dir_tmax.x, rays[i].dir_tmax.y, rays[i].dir_tmax.z);
            rt_hit h;
            escapes[0] += !rt_closest_hit(&bvh, o, d, 0, INFINITY, &h);
            escapes[1] += !rt_any_hit(&bvh, o, d, 0, INFINITY);
            brute_escapes += !brute_closest(&m, o, d, 0, INFINITY, &h);
        }
        printf("quad box %d (%u separate quads%s): %d rays at edges and vertices: %d + %d escapes (closest, any), "
               "%d without the BVH\n", k, m.nt / 2, boxes[k].rotated ? ", rotated" : "", n, escapes[0], escapes[1],
               brute_escapes);
        CHECK(escapes[0] == 0 && escapes[1] == 0, "quad box %d: %d + %d rays escaped", k, escapes[0], escapes[1]);
        CHECK(brute_escapes == 0, "quad box %d: %d rays escape the triangle test itself", k, brute_escapes);
        total += n, escapes_total += escapes[0] + escapes[1];
        free(rays);
        rt_bvh_finish(&bvh);
        mesh_free(&m);
    }
    printf("boxes of separate quads: %d rays, %d escapes\n", total, escapes_total);
}

// Rays leaving a surface point (offset by rt_offset_ray) never hit their own triangle.
static void test_self_intersection(void)
{
    struct { float scale; vec3 centre; } cases[] = {
        {1e-3f, {0, 0, 0}}, {1, {0, 0, 0}}, {1, {100, -50, 30}}, {1e3f, {0, 0, 0}}, {10, {1e4f, 2e4f, -3e4f}},
        {1e-2f, {0.01f, 0.0f, -0.02f}},
    };
    int self_hits = 0, raw_self_hits = 0, rays = 0;
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        mesh m = {0};
        make_soup(&m, 500, cases[k].centre, 2 * cases[k].scale, cases[k].scale, k % 2);
        rt_bvh bvh;
        CHECK(build(&bvh, &m, 1) == BN_OK);
        for (uint32_t t = 0; t < m.nt; t++)
            for (int j = 0; j < 20; j++) {
                // Barycentrics anywhere on the triangle, including its edges and corners.
                float u = rnd(), v = rnd() * (1 - u);
                if (j == 0) u = 0, v = 0;
                if (j == 1) u = 1, v = 0;
                if (j == 2) u = 0.5f, v = 0.5f;
                if (j == 3) v = 0;
                rt_hit at = {.t = 0, .u = u, .v = v, .prim = t};
                vec3 p = rt_hit_point(&bvh, &at);
                vec3 n = rt_prim_normal(&bvh, t);
                if (n.x == 0 && n.y == 0 && n.z == 0) continue;
                // Either side of the surface, any direction of that hemisphere, grazing ones included.
                if (j % 2) n = v3_scale(n, -1);
                vec3 tt, bb;
                v3_frame(n, &tt, &bb);
                float z = (j % 4 == 3) ? rnd_range(1e-4f, 1e-2f) : rnd_range(1e-4f, 1);
                float phi = rnd_range(0, 2 * (float)M_PI), r = sqrtf(1 - z * z);
                vec3 d = v3_add(v3_add(v3_scale(tt, r * cosf(phi)), v3_scale(bb, r * sinf(phi))), v3_scale(n, z));
                rt_hit h;
                rays++;
                if (rt_closest_hit(&bvh, rt_offset_ray(p, n), d, 0, INFINITY, &h) && h.prim == t && self_hits++ < 5)
                    fprintf(stderr, "self hit: triangle %u at t %g (u %g, v %g from u %g, v %g)\n", t, h.t, h.u, h.v, u, v);
                if (rt_closest_hit(&bvh, p, d, 0, INFINITY, &h) && h.prim == t) raw_self_hits++;
            }
        rt_bvh_finish(&bvh);
        mesh_free(&m);
    }
    printf("self-intersection: %d rays, %d hit their own triangle with the offset, %d without\n", rays, self_hits,
           raw_self_hits);
    CHECK(self_hits == 0, "%d self hits", self_hits);
    CHECK(raw_self_hits > 0, "the rays do not exercise the offset (no self hit even without it)");

    // On closed convex meshes: rays leaving outwards hit nothing, rays going inwards hit the far side.
    mesh m = {0};
    make_icosphere(&m, 4, v3(5, -2, 1), 1.5f);
    mesh c = {0};
    make_cube(&c, 6, v3(0.3f, 0.2f, -0.1f), 0.5f);
    const mesh *ms[2] = {&m, &c};
    const vec3 centres[2] = {v3(5, -2, 1), v3(0.3f, 0.2f, -0.1f)};
    const float inradius[2] = {1.45f, 0.5f};
    int out_hits = 0, in_bad = 0, n = 0;
    for (int k = 0; k < 2; k++) {
        rt_bvh bvh;
        CHECK(build(&bvh, ms[k], 2) == BN_OK);
        for (uint32_t t = 0; t < ms[k]->nt; t++)
            for (int j = 0; j < 6; j++) {
                float u = rnd(), v = rnd() * (1 - u);
                if (j == 0) u = 0, v = 0; // a vertex
                if (j == 1) v = 0;        // an edge
                rt_hit at = {.t = 0, .u = u, .v = v, .prim = t};
                vec3 p = rt_hit_point(&bvh, &at), nrm = rt_prim_normal(&bvh, t);
                vec3 tt, bb;
                v3_frame(nrm, &tt, &bb);
                float z = rnd_range(1e-3f, 1), phi = rnd_range(0, 2 * (float)M_PI), r = sqrtf(1 - z * z);
                vec3 d = v3_add(v3_add(v3_scale(tt, r * cosf(phi)), v3_scale(bb, r * sinf(phi))), v3_scale(nrm, z));
                rt_hit h;
                n++;
                if (rt_closest_hit(&bvh, rt_offset_ray(p, nrm), d, 0, INFINITY, &h)) out_hits++;
                // Inwards: towards a point of the inscribed ball (a half-space of one face is not inside the
                // solid at an edge or corner of the cube).
                vec3 to_c = v3_sub(centres[k], p);
                vec3 din = v3_madd(to_c, rnd_unit(), 0.5f * inradius[k]);
                if (!rt_closest_hit(&bvh, rt_offset_ray(p, v3_scale(nrm, -1)), din, 0, INFINITY, &h) || h.prim == t)
                    in_bad++;
            }
        rt_bvh_finish(&bvh);
    }
    printf("closed convex meshes: %d surface points; outward rays hitting anything: %d; inward rays missing or "
           "hitting their own triangle: %d\n", n, out_hits, in_bad);
    CHECK(out_hits == 0 && in_bad == 0);
    mesh_free(&m);
    mesh_free(&c);
}

static void test_degenerate_and_empty(void)
{
    // Empty input.
    rt_bvh bvh;
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "empty"}) == BN_OK);
    CHECK(bvh.tri_count == 0 && bvh.node_count == 1 && bvh.nodes && bvh.tris);
    rt_hit h;
    CHECK(!rt_closest_hit(&bvh, v3(0, 0, 0), v3(0, 0, 1), 0, INFINITY, &h) && h.prim == RT_NO_HIT);
    CHECK(!rt_any_hit(&bvh, v3(0, 0, 0), v3(1, 0, 0), 0, INFINITY));
    rt_bvh_finish(&bvh);
    rt_bvh_finish(&bvh); // finish twice is harmless

    // Only degenerate triangles: a point, a line, collinear, NaN and infinite vertices.
    float nan = NAN;
    float pos[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0, nan, 0, 0, INFINITY, 1, 1, 0.5f, 0.5f, 0.5f};
    uint32_t idx[] = {0, 0, 0, 0, 1, 2, 0, 1, 1, 4, 1, 3, 5, 1, 3, 6, 6, 0};
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "degenerate", .positions = pos, .vertex_count = 7, .indices = idx,
                                           .tri_count = 6}) == BN_OK);
    CHECK(bvh.stats.skipped_count == 2 && bvh.stats.degenerate_count == 4 && bvh.tri_count == 0,
          "skipped %u degenerate %u", bvh.stats.skipped_count, bvh.stats.degenerate_count);
    for (int i = 0; i < 6; i++) CHECK(bvh.tri_of_prim[i] == RT_NO_HIT);
    int hits = 0;
    for (int i = 0; i < 2000; i++) {
        vec3 o = v3_scale(rnd_unit(), 3);
        vec3 d = i % 2 ? v3_sub(v3(rnd(), 0, 0), o) : rnd_unit(); // half aimed at the degenerate line
        hits += rt_closest_hit(&bvh, o, d, 0, INFINITY, &h) + rt_any_hit(&bvh, o, d, 0, INFINITY);
    }
    CHECK(hits == 0, "%d hits on degenerate triangles", hits);
    rt_bvh_finish(&bvh);

    // Degenerate and non-finite triangles mixed into a soup change nothing for the others.
    mesh m = {0};
    make_soup(&m, 1000, v3(0, 0, 0), 1, 0.1f, 0);
    uint32_t a = mesh_vertex(&m, v3(0.1f, 0.1f, 0.1f)), b = mesh_vertex(&m, v3(nan, 0, 0));
    uint32_t c = mesh_vertex(&m, v3(0.3f, 0.3f, 0.3f));
    for (int i = 0; i < 50; i++) mesh_tri(&m, a, a, c), mesh_tri(&m, a, b, c), mesh_tri(&m, c, c, c);
    CHECK(build(&bvh, &m, 1) == BN_OK);
    int n = 2000;
    rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * n);
    mesh valid = m;
    valid.nt = 1000; // aim only at the valid triangles
    random_rays(&valid, rays, n, v3(0, 0, 0), 1);
    agree_stats s = {0};
    check_rays_against_brute(&bvh, &m, rays, n, &s);
    CHECK(s.wrong == 0 && s.any_wrong == 0 && s.bad_t == 0 && s.bad_uv == 0, "%d wrong", s.wrong);
    free(rays);
    rt_bvh_finish(&bvh);
    mesh_free(&m);

    // One triangle (the root is a single leaf) and a non-indexed list.
    float tri[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "one", .positions = tri, .vertex_count = 3, .tri_count = 1}) == BN_OK);
    CHECK(bvh.node_count == 1 && bvh.stats.leaf_count == 1);
    CHECK(rt_closest_hit(&bvh, v3(0.2f, 0.3f, 1), v3(0, 0, -2), 0, INFINITY, &h) && h.prim == 0 && h.t == 0.5f &&
          h.u == 0.2f && h.v == 0.3f, "t %g u %g v %g", h.t, h.u, h.v);
    CHECK(!rt_closest_hit(&bvh, v3(0.2f, 0.3f, 1), v3(0, 0, -2), 0, 0.5f, &h));
    CHECK(!rt_closest_hit(&bvh, v3(0.2f, 0.3f, 1), v3(0, 0, -2), 0.6f, INFINITY, &h), "tmin");
    rt_bvh_finish(&bvh);

    // Bad input: one error line each, nothing allocated.
    int errors = log_error_count();
    uint32_t bad_idx[] = {0, 1, 3};
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "bad index", .positions = tri, .vertex_count = 3, .indices = bad_idx,
                                           .tri_count = 1}) == BN_EINPUT);
    CHECK(bvh.nodes == NULL && bvh.tris == NULL && bvh.tri_of_prim == NULL);
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "short", .positions = tri, .vertex_count = 3, .tri_count = 2}) ==
          BN_EINPUT);
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "bins", .positions = tri, .vertex_count = 3, .tri_count = 1,
                                           .bins = 200}) == BN_EINPUT);
    CHECK(rt_bvh_init(&bvh, &(rt_bvh_desc){.name = "leaf", .positions = tri, .vertex_count = 3, .tri_count = 1,
                                           .max_leaf = RT_MAX_LEAF + 1}) == BN_EINPUT);
    CHECK(log_error_count() == errors + 4, "%d error lines", log_error_count() - errors);
}

static void test_offset_function(void)
{
    // The offset moves every coordinate by at most 256 ULPs (or 1/65536 near the origin) in the normal's direction.
    int bad = 0;
    for (int i = 0; i < 10000; i++) {
        vec3 p = v3_scale(rnd_unit(), powf(10, rnd_range(-4, 5)));
        vec3 n = rnd_unit();
        vec3 q = rt_offset_ray(p, n);
        float pc[3] = {p.x, p.y, p.z}, qc[3] = {q.x, q.y, q.z}, nc[3] = {n.x, n.y, n.z};
        for (int k = 0; k < 3; k++) {
            float d = qc[k] - pc[k];
            // 256 ULPs of |p|, twice that when the step crosses into the next binade.
            float ulp = nextafterf(fabsf(pc[k]), INFINITY) - fabsf(pc[k]);
            float lim = fabsf(pc[k]) < RT_OFFSET_ORIGIN ? RT_OFFSET_FLOAT_SCALE : 2 * 256 * ulp;
            if (fabsf(d) > lim * 1.0001f || (d != 0 && (d > 0) != (nc[k] > 0))) {
                if (bad++ < 5) fprintf(stderr, "offset of %.9g by n %g: %.9g (limit %g)\n", pc[k], nc[k], qc[k], lim);
            }
        }
        if (v3_dot(v3_sub(q, p), n) <= 0) bad++;
    }
    CHECK(bad == 0, "%d offsets out of bounds or against the normal", bad);
}

// The shared models (the ctest entry test_rt_shared): skipped as a whole (77) when either is absent.
static void test_shared_models(void)
{
    const char *models[] = {"gltf/Suzanne/glTF/Suzanne.gltf",
                            "gltf/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb"};
    for (int k = 0; k < 2; k++) test_shared_or_skip(models[k]);
    for (int k = 0; k < 2; k++) {
        const char *path = test_shared(models[k]);
        scene s;
        if (scene_load(path, &(scene_load_opts){0}, &s) != BN_OK) {
            CHECK(0, "%s does not load", path);
            continue;
        }
        rt_bvh bvh;
        CHECK(rt_bvh_init_scene(&bvh, &s, NULL) == BN_OK);
        rt_bvh_stats_log(&bvh, path_basename(models[k]));
        CHECK(bvh.tri_count + bvh.stats.skipped_count + bvh.stats.degenerate_count == s.index_count / 3 &&
              bvh.stats.max_depth <= RT_STACK_SIZE);
        // A few rays against brute force over the whole model.
        mesh m = {.pos = s.positions, .nv = s.vertex_count, .idx = s.indices, .nt = s.index_count / 3};
        int n = k == 0 ? 2000 : 40;
        rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * n);
        vec3 c = v3_scale(v3_add(v3_load(bvh.bounds_min), v3_load(bvh.bounds_max)), 0.5f);
        float ext = 0.5f * v3_len(v3_sub(v3_load(bvh.bounds_max), v3_load(bvh.bounds_min)));
        random_rays(&m, rays, n, c, ext);
        agree_stats st = {0};
        check_rays_against_brute(&bvh, &m, rays, n, &st);
        CHECK(st.wrong == 0 && st.any_wrong == 0 && st.bad_t == 0 && st.bad_uv == 0, "%s: %d wrong", path, st.wrong);
        free(rays);
        rt_bvh_finish(&bvh);
        scene_free(&s);
    }
}

// rt_trace_count (bvh_count.h, the roofline's counts of the GPU traversal's work): the counting walk gives the same
// answers as the uncounted ones, bit for bit, and its counts hold their invariants: every ray visits the root, a
// test hits at most once per test and at least once per ray that hits, closest hit tests no fewer triangles than any
// hit on the same ray, and the touched sets are within the visits. A ray that misses the root's boxes visits the
// root only and tests nothing.
static void test_trace_counts(void)
{
    mesh m = {0};
    make_soup(&m, 2000, v3(0, 0, 0), 1, 0.1f, 0);
    rt_bvh bvh;
    CHECK(build(&bvh, &m, 2) == BN_OK);
    int n = 2000, differ = 0, bad = 0;
    rt_ray *rays = bn_xmalloc(sizeof(rt_ray) * n);
    random_rays(&m, rays, n, v3(0, 0, 0), 1);
    rt_trace_counts any = {0}, closest = {0};
    closest.node_touched = bn_xcalloc(bvh.node_count, 1);
    closest.tri_touched = bn_xcalloc(bvh.tri_count, 1);
    for (int i = 0; i < n; i++) {
        vec3 o = v3(rays[i].org_tmin.x, rays[i].org_tmin.y, rays[i].org_tmin.z), d = v3(rays[i].dir_tmax.x, rays[i].dir_tmax.y, rays[i].dir_tmax.z);
        float tmin = rays[i].org_tmin.w, tmax = rays[i].dir_tmax.w;
        rt_hit a, b;
        uint64_t tests_any = any.tri_tests, tests_closest = closest.tri_tests;
        bool got = rt_closest_hit(&bvh, o, d, tmin, tmax, &a), counted = rt_trace_count(&bvh, o, d, tmin, tmax, false, &b, &closest);
        differ += got != counted || memcmp(&a, &b, sizeof a) != 0;
        differ += rt_any_hit_binary(&bvh, o, d, tmin, tmax) != rt_trace_count(&bvh, o, d, tmin, tmax, true, NULL, &any);
        bad += any.tri_tests - tests_any > closest.tri_tests - tests_closest;
    }
    CHECK(differ == 0, "%d rays answered differently by the counting walk", differ);
    CHECK(bad == 0, "%d rays with more any-hit than closest-hit triangle tests", bad);
    CHECK(closest.rays == (uint64_t)n && any.rays == (uint64_t)n && closest.hits == any.hits && closest.hits > (uint64_t)n / 8);
    CHECK(closest.node_visits >= closest.rays && any.node_visits >= any.rays);
    CHECK(closest.tri_hits >= closest.hits && closest.tri_hits <= closest.tri_tests && any.tri_hits == any.hits);
    uint64_t nodes = 0, tris = 0;
    for (uint32_t i = 0; i < bvh.node_count; i++) nodes += closest.node_touched[i];
    for (uint32_t i = 0; i < bvh.tri_count; i++) tris += closest.tri_touched[i];
    CHECK(closest.node_touched[0] == 1 && nodes <= closest.node_visits && tris <= closest.tri_tests && tris > 0);
    rt_trace_counts miss = {0};
    CHECK(!rt_trace_count(&bvh, v3(10, 10, 10), v3(1, 0, 0), 0, INFINITY, false, NULL, &miss));
    CHECK(miss.node_visits == 1 && miss.tri_tests == 0 && miss.rays == 1 && miss.hits == 0);
    free(closest.node_touched), free(closest.tri_touched);
    free(rays);
    rt_bvh_finish(&bvh);
    mesh_free(&m);
}

// With the argument "shared" (the ctest entry test_rt_shared): the shared models only, skipped when absent.
int main(int argc, char **argv)
{
    const char *seed = getenv("RT_TEST_SEED"); // to run the random cases with other draws
    if (seed) rng_state = strtoull(seed, NULL, 10);
    if (test_shared_part(argc, argv)) {
        test_shared_models();
        return check_report();
    }
    test_triangle_accuracy();
    test_offset_function();
    test_against_brute_force();
    test_structure();
    test_watertight();
    test_watertight_quads();
    test_self_intersection();
    test_degenerate_and_empty();
    test_trace_counts();
    return check_report();
}
