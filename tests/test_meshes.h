// Test meshes shared by test_rt.c and test_rt_gpu.c: a seeded RNG, an indexed triangle mesh that grows, random
// triangle soups and icospheres. Define TEST_MESHES_SEED before including (each test keeps its own sequence).
#pragma once
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "core/vmath.h"
#include "rt/bvh.h" // rt_ray

#ifndef TEST_MESHES_SEED
#error "define TEST_MESHES_SEED before including test_meshes.h"
#endif

static uint64_t rng_state = TEST_MESHES_SEED;
static uint64_t rng_u64(void)
{
    uint64_t z = (rng_state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}
static float rnd(void) { return (float)(rng_u64() >> 40) * (1.0f / 16777216.0f); } // [0, 1)
static float rnd_range(float a, float b) { return a + (b - a) * rnd(); }
static vec3 rnd_unit(void)
{
    float z = rnd_range(-1, 1), phi = rnd_range(0, 2 * (float)M_PI), r = sqrtf(fmaxf(0, 1 - z * z));
    return v3(r * cosf(phi), r * sinf(phi), z);
}

typedef struct mesh {
    float *pos;
    uint32_t nv, cap_v;
    uint32_t *idx;
    uint32_t nt, cap_t;
} mesh;

static uint32_t mesh_vertex(mesh *m, vec3 p)
{
    if (m->nv == m->cap_v) m->cap_v = m->cap_v ? 2 * m->cap_v : 64, m->pos = bn_xrealloc(m->pos, m->cap_v * 12);
    v3_store(m->pos + 3 * m->nv, p);
    return m->nv++;
}
static void mesh_tri(mesh *m, uint32_t a, uint32_t b, uint32_t c)
{
    if (m->nt == m->cap_t) m->cap_t = m->cap_t ? 2 * m->cap_t : 64, m->idx = bn_xrealloc(m->idx, m->cap_t * 12);
    m->idx[3 * m->nt] = a, m->idx[3 * m->nt + 1] = b, m->idx[3 * m->nt + 2] = c;
    m->nt++;
}
static void mesh_free(mesh *m)
{
    free(m->pos);
    free(m->idx);
    memset(m, 0, sizeof *m);
}
static vec3 mesh_v(const mesh *m, uint32_t tri, int c) { return v3_load(m->pos + 3 * m->idx[3 * tri + c]); }

// Random triangle soup: n triangles, vertices within `size` of random centres in a box of half-extent `extent`
// around `centre`. Every kind adds a twist: 1 mixes scales (tiny, large, slivers), 2 adds axis-aligned triangles.
static void make_soup(mesh *m, uint32_t n, vec3 centre, float extent, float size, int kind)
{
    for (uint32_t i = 0; i < n; i++) {
        vec3 c = v3_add(centre, v3(rnd_range(-extent, extent), rnd_range(-extent, extent), rnd_range(-extent, extent)));
        float s = size;
        if (kind == 1) s = (i % 3 == 0) ? size * 0.001f : (i % 7 == 0 ? size * 10.0f : size);
        uint32_t a, b, cc;
        if (kind == 2 && i % 2 == 0) { // axis-aligned right triangle in a plane x, y or z = const
            int ax = (int)(i / 2 % 3);
            vec3 e1 = ax == 0 ? v3(0, s, 0) : v3(s, 0, 0), e2 = ax == 2 ? v3(0, s, 0) : v3(0, 0, s);
            a = mesh_vertex(m, c), b = mesh_vertex(m, v3_add(c, e1)), cc = mesh_vertex(m, v3_add(c, e2));
        } else if (kind == 1 && i % 5 == 0) { // sliver
            vec3 dir = rnd_unit();
            a = mesh_vertex(m, c), b = mesh_vertex(m, v3_madd(c, dir, s * 5));
            cc = mesh_vertex(m, v3_add(v3_madd(c, dir, s * 2.5f), v3_scale(rnd_unit(), s * 0.01f)));
        } else {
            a = mesh_vertex(m, v3_madd(c, rnd_unit(), s)), b = mesh_vertex(m, v3_madd(c, rnd_unit(), s));
            cc = mesh_vertex(m, v3_madd(c, rnd_unit(), s));
        }
        mesh_tri(m, a, b, cc);
    }
}

// Icosphere (shared vertices: each subdivision midpoint is created once) of radius r around c.
typedef struct edge_key { uint32_t a, b, mid; } edge_key;
static uint32_t midpoint(mesh *m, edge_key *keys, uint32_t *nkeys, uint32_t a, uint32_t b)
{
    if (a > b) { uint32_t t = a; a = b, b = t; }
    for (uint32_t i = 0; i < *nkeys; i++)
        if (keys[i].a == a && keys[i].b == b) return keys[i].mid;
    vec3 p = v3_norm(v3_scale(v3_add(v3_load(m->pos + 3 * a), v3_load(m->pos + 3 * b)), 0.5f));
    uint32_t id = mesh_vertex(m, p);
    keys[(*nkeys)++] = (edge_key){a, b, id};
    return id;
}
static void make_icosphere(mesh *m, int levels, vec3 c, float r)
{
    const float t = (1.0f + sqrtf(5.0f)) / 2.0f;
    const float v[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                            {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    const uint32_t f[20][3] = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                               {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                               {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    mesh s = {0};
    for (int i = 0; i < 12; i++) mesh_vertex(&s, v3_norm(v3_load(v[i])));
    for (int i = 0; i < 20; i++) mesh_tri(&s, f[i][0], f[i][1], f[i][2]);
    for (int l = 0; l < levels; l++) {
        mesh n = {0};
        for (uint32_t i = 0; i < s.nv; i++) mesh_vertex(&n, v3_load(s.pos + 3 * i));
        edge_key *keys = bn_xmalloc(sizeof(edge_key) * s.nt * 3);
        uint32_t nkeys = 0;
        for (uint32_t i = 0; i < s.nt; i++) {
            uint32_t a = s.idx[3 * i], b = s.idx[3 * i + 1], cc = s.idx[3 * i + 2];
            uint32_t ab = midpoint(&n, keys, &nkeys, a, b), bc = midpoint(&n, keys, &nkeys, b, cc),
                     ca = midpoint(&n, keys, &nkeys, cc, a);
            mesh_tri(&n, a, ab, ca), mesh_tri(&n, b, bc, ab), mesh_tri(&n, cc, ca, bc), mesh_tri(&n, ab, bc, ca);
        }
        free(keys);
        mesh_free(&s);
        s = n;
    }
    for (uint32_t i = 0; i < s.nv; i++) v3_store(s.pos + 3 * i, v3_madd(c, v3_load(s.pos + 3 * i), r));
    *m = s;
}

// ---- boxes of separate quads ------------------------------------------------------------------------------------
// A closed box made like a scene of separate meshes (a Cornell box of floor, walls and ceiling quads): each of its
// 6 faces is an n x n grid of quads, and every quad has its own 4 vertices, so no index is shared between quads:
// neighbouring quads only share coordinates. All coordinates come from one function of the lattice point, so a
// point shared by several quads is bit-identical in each. Without rotation (rot = NULL) the quads are exactly
// axis-aligned: each has a zero-thickness bounding box, and the rays below have zero direction components.
typedef struct quad_box {
    vec3 centre, half;
    int n;
    bool rotated;
    mat4 rot; // rotation about the centre (when rotated)
} quad_box;

// The point at lattice coordinates (i, j, k) in [0, n]^3 (not necessarily integers).
static vec3 quad_box_point(const quad_box *b, float i, float j, float k)
{
    float n = (float)b->n;
    vec3 l = v3(b->half.x * (2.0f * i / n - 1), b->half.y * (2.0f * j / n - 1), b->half.z * (2.0f * k / n - 1));
    if (b->rotated) l = m4_dir(b->rot, l);
    return v3_add(b->centre, l);
}
static vec3 quad_box_dir(const quad_box *b, vec3 d) { return b->rotated ? m4_dir(b->rot, d) : d; }

static void make_quad_box(mesh *m, const quad_box *b)
{
    int n = b->n;
    for (int face = 0; face < 6; face++) {
        int ax = face / 2, side = face % 2, u_ax = (ax + 1) % 3, v_ax = (ax + 2) % 3;
        for (int a = 0; a < n; a++)
            for (int c = 0; c < n; c++) {
                uint32_t q[4];
                for (int corner = 0; corner < 4; corner++) {
                    float l[3];
                    l[ax] = side ? (float)n : 0.0f;
                    l[u_ax] = (float)(a + (corner == 1 || corner == 2));
                    l[v_ax] = (float)(c + (corner >= 2));
                    q[corner] = mesh_vertex(m, quad_box_point(b, l[0], l[1], l[2]));
                }
                if (side) mesh_tri(m, q[0], q[1], q[2]), mesh_tri(m, q[0], q[2], q[3]);
                else mesh_tri(m, q[0], q[2], q[1]), mesh_tri(m, q[0], q[3], q[2]);
            }
    }
}

// Rays at every vertex and edge of every quad of the box (its corners, the midpoints of its edges and the points
// a third along them, computed in float), none of which may escape the closed box:
//  - from inside: from the centre (zero direction components towards edge midpoints of an unrotated box) and
//    from random interior points;
//  - from outside, within the cone where every face around the target faces the origin (a convex corner seen
//    from outside is covered by those faces only there);
//  - unrotated boxes only: axis-parallel rays from the interior along the grid lines, which run exactly in the
//    planes of the quads' edges (slab distances 0 x huge and zero-thickness boxes), and rays in the plane of a
//    face (from a point on it, the normal component +0 or -0), which reach the edge where it meets another face.
// Returns the number of rays written (at most quad_box_ray_cap).
static int quad_box_ray_cap(const quad_box *b) { return 6 * b->n * b->n * (12 * 5 + 4) + 6 * (b->n + 1) * (b->n + 1) * 2; }
static void quad_box_ray_(rt_ray *r, vec3 o, vec3 d)
{
    r->org_tmin = (gvec4){o.x, o.y, o.z, 0};
    r->dir_tmax = (gvec4){d.x, d.y, d.z, INFINITY};
}
static int quad_box_rays(const quad_box *b, rt_ray *rays)
{
    int n = b->n, count = 0;
    vec3 centre = quad_box_point(b, 0.5f * (float)n, 0.5f * (float)n, 0.5f * (float)n);
    for (int face = 0; face < 6; face++) {
        int ax = face / 2, side = face % 2, u_ax = (ax + 1) % 3, v_ax = (ax + 2) % 3;
        for (int a = 0; a < n; a++)
            for (int c = 0; c < n; c++) {
                // The quad's corners and 8 edge points, as lattice coordinates, then in float space.
                float corner[4][3];
                for (int k = 0; k < 4; k++) {
                    corner[k][ax] = side ? (float)n : 0.0f;
                    corner[k][u_ax] = (float)(a + (k == 1 || k == 2));
                    corner[k][v_ax] = (float)(c + (k >= 2));
                }
                for (int t = 0; t < 12; t++) {
                    const float *l = corner[t % 4], *l2 = corner[(t + 1) % 4];
                    vec3 p0 = quad_box_point(b, l[0], l[1], l[2]), p1 = quad_box_point(b, l2[0], l2[1], l2[2]);
                    vec3 p = t < 4 ? p0 : t < 8 ? v3_scale(v3_add(p0, p1), 0.5f) : v3_add(v3_scale(p0, 2.0f / 3.0f),
                                                                                          v3_scale(p1, 1.0f / 3.0f));
                    float lw[3]; // lattice coordinates of p (for its outward direction)
                    for (int k = 0; k < 3; k++)
                        lw[k] = t < 4 ? l[k] : t < 8 ? 0.5f * (l[k] + l2[k]) : (2 * l[k] + l2[k]) / 3.0f;
                    quad_box_ray_(&rays[count++], centre, v3_sub(p, centre));
                    for (int k = 0; k < 2; k++) {
                        vec3 o = quad_box_point(b, rnd_range(0.05f, 0.95f) * n, rnd_range(0.05f, 0.95f) * n,
                                                rnd_range(0.05f, 0.95f) * n);
                        quad_box_ray_(&rays[count++], o, v3_sub(p, o));
                    }
                    // Outward: the sum of the normals of the box faces p lies on.
                    vec3 out_l = v3(lw[0] == 0 ? -1.0f : lw[0] == n ? 1.0f : 0.0f, lw[1] == 0 ? -1.0f : lw[1] == n ? 1.0f : 0.0f,
                                    lw[2] == 0 ? -1.0f : lw[2] == n ? 1.0f : 0.0f);
                    for (int k = 0; k < 2; k++) {
                        vec3 dl = v3_norm(v3_add(v3_norm(out_l), v3_scale(rnd_unit(), 0.05f)));
                        if ((out_l.x != 0 && dl.x * out_l.x <= 0.05f) || (out_l.y != 0 && dl.y * out_l.y <= 0.05f) ||
                            (out_l.z != 0 && dl.z * out_l.z <= 0.05f)) { k--; continue; }
                        vec3 o = v3_madd(p, quad_box_dir(b, dl), rnd_range(0.1f, 3) * v3_len(b->half));
                        quad_box_ray_(&rays[count++], o, v3_sub(p, o));
                    }
                }
            }
    }
    if (!b->rotated) // axis-parallel rays along the grid lines, both ways, through every lattice point of a face
        for (int ax = 0; ax < 3; ax++) {
            int u_ax = (ax + 1) % 3, v_ax = (ax + 2) % 3;
            for (int a = 0; a <= n; a++)
                for (int c = 0; c <= n; c++)
                    for (int side = 0; side < 2; side++) {
                        float l[3];
                        l[ax] = 0.5f * (float)n;
                        l[u_ax] = (float)a, l[v_ax] = (float)c;
                        float d[3] = {0, 0, 0};
                        d[ax] = side ? 1.0f : -1.0f;
                        quad_box_ray_(&rays[count++], quad_box_point(b, l[0], l[1], l[2]), v3(d[0], d[1], d[2]));
                    }
            for (int side = 0; side < 2; side++)
                for (int k = 0; k < 2 * n * n; k++) {
                    float l[3], d[3];
                    l[ax] = side ? (float)n : 0.0f;
                    l[u_ax] = rnd_range(0.05f, 0.95f) * n, l[v_ax] = rnd_range(0.05f, 0.95f) * n;
                    float phi = rnd_range(0, 2 * (float)M_PI);
                    d[ax] = k % 2 ? -0.0f : 0.0f;
                    d[u_ax] = cosf(phi), d[v_ax] = sinf(phi);
                    quad_box_ray_(&rays[count++], quad_box_point(b, l[0], l[1], l[2]), v3(d[0], d[1], d[2]));
                }
        }
    return count;
}

// The boxes both ray-casting tests use: unrotated (cubes and not, at and far from the origin), the Cornell box's
// rotation (glTF's rounded quaternion for 90 degrees about x: nearly, not exactly, axis-aligned) and general ones.
static int quad_boxes(quad_box *out)
{
    int k = 0;
    out[k++] = (quad_box){.centre = {0, 0, 0}, .half = {1, 1, 1}, .n = 1};
    out[k++] = (quad_box){.centre = {2.5f, -1.25f, 7}, .half = {1.5f, 0.75f, 2}, .n = 4};
    out[k++] = (quad_box){.centre = {1000.3f, -400.7f, 250.1f}, .half = {0.37f, 0.41f, 0.29f}, .n = 3};
    out[k++] = (quad_box){.centre = {0.1f, 0.2f, -0.3f}, .half = {1, 1, 1}, .n = 2, .rotated = true,
                          .rot = m4_from_quat((quat){0.7071068286895752f, 0, 0, 0.7071068286895752f})};
    out[k++] = (quad_box){.centre = {-3, 2, 1}, .half = {0.8f, 1.2f, 0.5f}, .n = 3, .rotated = true,
                          .rot = m4_rotate_axis(v3(1, 2, 3), 0.7f)};
    out[k++] = (quad_box){.centre = {0, 0, 0}, .half = {1, 1, 1}, .n = 2, .rotated = true,
                          .rot = m4_rotate_axis(v3(0, 1, 0), (float)M_PI / 4)};
    return k;
}
