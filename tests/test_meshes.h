// Test meshes shared by test_rt.c and test_rt_gpu.c: a seeded RNG, an indexed triangle mesh that grows, random
// triangle soups and icospheres. Define TEST_MESHES_SEED before including (each test keeps its own sequence).
#pragma once
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "core/vmath.h"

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
