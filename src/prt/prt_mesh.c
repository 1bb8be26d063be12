// The bake mesh: the scene's triangles, subdivided by edge splitting (prt.h), and the per-vertex albedo the bake
// gathers at hit points.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "prt/prt.h"
#include "scene/brdf.h"


typedef struct growing {
    float *pos, *nrm, *uv, *col, *tan; // tan: NULL when the scene has no tangents
    uint32_t *surf; // surface of each vertex
    uint32_t count, cap;
} growing;

static bool grow_vertices(growing *g, uint64_t need)
{
    if (need <= g->cap) return true;
    if (need > UINT32_MAX / 2) return false;
    uint64_t cap = g->cap ? g->cap : 64;
    while (cap < need) cap *= 2;
    float *p = realloc(g->pos, cap * 3 * sizeof(float));
    if (p) g->pos = p;
    float *n = realloc(g->nrm, cap * 3 * sizeof(float));
    if (n) g->nrm = n;
    float *u = realloc(g->uv, cap * 2 * sizeof(float));
    if (u) g->uv = u;
    float *c = realloc(g->col, cap * 4 * sizeof(float));
    if (c) g->col = c;
    float *t = g->tan ? realloc(g->tan, cap * 4 * sizeof(float)) : NULL;
    if (t) g->tan = t;
    if (g->tan && !t) return false;
    uint32_t *s = realloc(g->surf, cap * sizeof(uint32_t));
    if (s) g->surf = s;
    if (!p || !n || !u || !c || !s) return false;
    g->cap = (uint32_t)cap;
    return true;
}

static double dist(const float *a, const float *b)
{
    double dx = (double)a[0] - b[0], dy = (double)a[1] - b[1], dz = (double)a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

// Open-addressing map from an edge (min, max vertex) to its index.
typedef struct edge_map {
    uint64_t *keys;  // UINT64_MAX = empty
    uint32_t *vals;
    size_t mask;
} edge_map;

static bool edge_map_init(edge_map *m, size_t n)
{
    size_t cap = 16;
    while (cap < 2 * n) cap *= 2;
    m->keys = malloc(cap * sizeof *m->keys);
    m->vals = malloc(cap * sizeof *m->vals);
    m->mask = cap - 1;
    if (!m->keys || !m->vals) return false;
    memset(m->keys, 0xff, cap * sizeof *m->keys);
    return true;
}
static void edge_map_free(edge_map *m)
{
    free(m->keys);
    free(m->vals);
}
static inline uint64_t edge_key(uint32_t a, uint32_t b) { return a < b ? ((uint64_t)a << 32) | b : ((uint64_t)b << 32) | a; }
static inline size_t edge_slot(const edge_map *m, uint64_t k)
{
    uint64_t h = k * 0x9E3779B97F4A7C15ull;
    size_t i = (size_t)(h >> 20) & m->mask;
    while (m->keys[i] != UINT64_MAX && m->keys[i] != k) i = (i + 1) & m->mask;
    return i;
}

typedef struct edge_len {
    double len;
    uint32_t edge;
} edge_len;
static int by_length_desc(const void *a, const void *b)
{
    const edge_len *x = a, *y = b;
    if (x->len != y->len) return x->len < y->len ? 1 : -1;
    return x->edge < y->edge ? -1 : x->edge > y->edge;
}

static uint32_t midpoint(growing *g, uint32_t a, uint32_t b)
{
    uint32_t v = g->count++;
    for (int i = 0; i < 3; i++) g->pos[3 * v + i] = 0.5f * (g->pos[3 * a + i] + g->pos[3 * b + i]);
    for (int i = 0; i < 2; i++) g->uv[2 * v + i] = 0.5f * (g->uv[2 * a + i] + g->uv[2 * b + i]);
    for (int i = 0; i < 4; i++) g->col[4 * v + i] = 0.5f * (g->col[4 * a + i] + g->col[4 * b + i]);
    vec3 n = v3_add(v3_load(g->nrm + 3 * a), v3_load(g->nrm + 3 * b));
    float l = v3_len(n);
    v3_store(g->nrm + 3 * v, l > 1e-6f ? v3_scale(n, 1.0f / l) : v3_load(g->nrm + 3 * a));
    if (g->tan) { // the ends' mean, renormalised (the bake orthogonalises it against the normal); a's handedness
        vec3 t = v3_add(v3_load(g->tan + 4 * a), v3_load(g->tan + 4 * b));
        float lt = v3_len(t);
        v3_store(g->tan + 4 * v, lt > 1e-6f ? v3_scale(t, 1.0f / lt) : v3_load(g->tan + 4 * a));
        g->tan[4 * v + 3] = g->tan[4 * a + 3];
    }
    g->surf[v] = g->surf[a];
    return v;
}

// One pass: splits the chosen edges and every triangle touching them. Returns the number of edges split (0: done),
// or -1 when memory runs out.
static int64_t subdivide_pass(growing *g, uint32_t **indices, uint32_t *index_count, uint32_t **tri_surf, double target,
                              uint64_t budget)
{
    uint32_t tris = *index_count / 3;
    uint32_t *idx = *indices;
    edge_map map = {0};
    uint32_t *ends = malloc((size_t)tris * 3 * 2 * sizeof *ends);
    edge_len *lens = malloc((size_t)tris * 3 * sizeof *lens);
    uint32_t *tri_edges = malloc((size_t)tris * 3 * sizeof *tri_edges);
    if (!ends || !lens || !tri_edges || !edge_map_init(&map, (size_t)tris * 3)) {
        free(ends), free(lens), free(tri_edges), edge_map_free(&map);
        return -1;
    }
    uint32_t edges = 0;
    for (uint32_t t = 0; t < tris; t++)
        for (int e = 0; e < 3; e++) {
            uint32_t a = idx[3 * t + e], b = idx[3 * t + (e + 1) % 3];
            uint64_t k = edge_key(a, b);
            size_t s = edge_slot(&map, k);
            if (map.keys[s] == UINT64_MAX) {
                map.keys[s] = k;
                map.vals[s] = edges;
                ends[2 * edges] = a, ends[2 * edges + 1] = b;
                lens[edges] = (edge_len){dist(g->pos + 3 * a, g->pos + 3 * b), edges};
                edges++;
            }
            tri_edges[3 * t + e] = map.vals[s];
        }
    edge_map_free(&map);
    // Candidates: longer than the target and than half the longest candidate (longest first).
    double longest = 0;
    for (uint32_t e = 0; e < edges; e++)
        if (lens[e].len > target && lens[e].len > longest) longest = lens[e].len;
    double cut = fmax(target, 0.5 * longest);
    uint32_t n = 0;
    for (uint32_t e = 0; e < edges; e++)
        if (lens[e].len > cut && lens[e].len > target) lens[n++] = lens[e];
    if (budget && (uint64_t)g->count + n > budget) {
        qsort(lens, n, sizeof *lens, by_length_desc);
        uint64_t room = budget > g->count ? budget - g->count : 0;
        uint32_t keep = (uint32_t)(room < n ? room : n);
        while (keep > 0 && keep < n && lens[keep - 1].len == lens[keep].len) keep--; // never cut a tie
        n = keep;
    }
    int64_t split = n;
    uint32_t *mid = NULL, *out = NULL, *out_surf = NULL;
    if (n == 0 || !grow_vertices(g, (uint64_t)g->count + n)) goto done;
    mid = malloc((size_t)edges * sizeof *mid);
    out = malloc((size_t)tris * 4 * 3 * sizeof *out);
    out_surf = malloc((size_t)tris * 4 * sizeof *out_surf);
    if (!mid || !out || !out_surf) {
        split = -1;
        goto done;
    }
    for (uint32_t e = 0; e < edges; e++) mid[e] = UINT32_MAX;
    // Midpoints in edge order (deterministic numbering); lens[] holds the chosen edges.
    for (uint32_t i = 0; i < n; i++) mid[lens[i].edge] = 0;
    for (uint32_t e = 0; e < edges; e++)
        if (mid[e] == 0) mid[e] = midpoint(g, ends[2 * e], ends[2 * e + 1]);
    uint32_t o = 0;
    for (uint32_t t = 0; t < tris; t++) {
        uint32_t v[3] = {idx[3 * t], idx[3 * t + 1], idx[3 * t + 2]}, m[3];
        int count = 0;
        for (int e = 0; e < 3; e++) count += (m[e] = mid[tri_edges[3 * t + e]]) != UINT32_MAX;
        uint32_t surf = (*tri_surf)[t];
#define EMIT(x, y, z) (out[3 * o] = (x), out[3 * o + 1] = (y), out[3 * o + 2] = (z), out_surf[o++] = surf)
        if (count == 0) {
            EMIT(v[0], v[1], v[2]);
        } else if (count == 1) { // rotate so that the split edge is v0-v1
            int r = m[0] != UINT32_MAX ? 0 : m[1] != UINT32_MAX ? 1 : 2;
            uint32_t a = v[r], b = v[(r + 1) % 3], c = v[(r + 2) % 3], ab = m[r];
            EMIT(a, ab, c);
            EMIT(ab, b, c);
        } else if (count == 2) { // rotate so that the unsplit edge is v2-v0
            int r = m[2] == UINT32_MAX ? 0 : m[0] == UINT32_MAX ? 1 : 2;
            uint32_t a = v[r], b = v[(r + 1) % 3], c = v[(r + 2) % 3], ab = m[r], bc = m[(r + 1) % 3];
            EMIT(ab, b, bc);
            if (dist(g->pos + 3 * a, g->pos + 3 * bc) <= dist(g->pos + 3 * ab, g->pos + 3 * c)) {
                EMIT(a, ab, bc);
                EMIT(a, bc, c);
            } else {
                EMIT(a, ab, c);
                EMIT(ab, bc, c);
            }
        } else {
            EMIT(v[0], m[0], m[2]);
            EMIT(m[0], v[1], m[1]);
            EMIT(m[2], m[1], v[2]);
            EMIT(m[0], m[1], m[2]);
        }
#undef EMIT
    }
    free(*indices);
    free(*tri_surf);
    *indices = out, *tri_surf = out_surf, *index_count = 3 * o;
    out = out_surf = NULL;
done:
    free(mid), free(out), free(out_surf);
    free(ends), free(lens), free(tri_edges);
    return split;
}

static uint64_t default_budget(const scene *s)
{
    return s->vertex_count > PRT_DEFAULT_VERTEX_BUDGET ? s->vertex_count : PRT_DEFAULT_VERTEX_BUDGET;
}

bn_result prt_mesh_check_budget(const scene *s, float max_edge_m, uint32_t max_vertices)
{
    if (max_vertices && max_vertices < s->vertex_count) {
        log_error("%s: a vertex budget of %u is below the scene's %u vertices", s->name, max_vertices, s->vertex_count);
        return BN_EINPUT;
    }
    if (max_vertices || !(max_edge_m > 0)) return BN_OK; // a given budget caps the subdivision
    double area = 0;
    for (uint32_t t = 0; t < s->index_count / 3; t++) {
        const uint32_t *i = s->indices + 3 * (size_t)t;
        vec3 a = v3_load(s->positions + 3 * (size_t)i[0]), b = v3_load(s->positions + 3 * (size_t)i[1]),
             c = v3_load(s->positions + 3 * (size_t)i[2]);
        area += 0.5 * v3_len(v3_cross(v3_sub(b, a), v3_sub(c, a)));
    }
    double e = max_edge_m, need = 0.5 * area / (0.25 * sqrt(3.0) * e * e);
    uint64_t budget = default_budget(s);
    if (need > (double)budget) {
        log_error("%s: --max-edge %g needs at least %.3g vertices, beyond the subdivision's vertex budget of %llu (a larger "
                  "edge, or --max-vertices N to stop at N)", s->name, e, need, (unsigned long long)budget);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result prt_mesh_build(const scene *s, float max_edge_m, uint32_t max_vertices, prt_mesh *out)
{
    memset(out, 0, sizeof *out);
    bn_result r = prt_mesh_check_budget(s, max_edge_m, max_vertices);
    if (r) return r;
    growing g = {0};
    uint32_t index_count = s->index_count;
    uint32_t *idx = malloc((size_t)index_count * sizeof *idx), *tri_surf = malloc((size_t)(index_count / 3 + 1) * sizeof *tri_surf);
    if (s->tangents) g.tan = malloc(sizeof(float) * 4); // grown with the others from here on
    bool ok = idx && tri_surf && (g.tan || !s->tangents) && grow_vertices(&g, s->vertex_count);
    if (ok) {
        if (g.tan) memcpy(g.tan, s->tangents, (size_t)s->vertex_count * 4 * sizeof(float));
        memcpy(g.pos, s->positions, (size_t)s->vertex_count * 3 * sizeof(float));
        memcpy(g.nrm, s->normals, (size_t)s->vertex_count * 3 * sizeof(float));
        memcpy(g.uv, s->texcoords, (size_t)s->vertex_count * 2 * sizeof(float));
        memcpy(g.col, s->colors, (size_t)s->vertex_count * 4 * sizeof(float));
        g.count = s->vertex_count;
        for (uint32_t v = 0; v < s->vertex_count; v++) g.surf[v] = 0;
        memcpy(idx, s->indices, (size_t)index_count * sizeof *idx);
        for (uint32_t i = 0; i < s->surface_count; i++) {
            const scene_surface *sf = &s->surfaces[i];
            for (uint32_t t = sf->first_index / 3; t < (sf->first_index + sf->index_count) / 3; t++) tri_surf[t] = i;
            for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) g.surf[v] = i;
        }
    }
    // Subdivision passes.
    double target = max_edge_m > 0 ? max_edge_m : 0;
    uint64_t budget = max_vertices ? max_vertices : default_budget(s);
    bool subdivide = target > 0 || (max_edge_m == 0 && max_vertices > 0);
    while (ok && subdivide && out->passes < 64) {
        int64_t n = subdivide_pass(&g, &idx, &index_count, &tri_surf, target, budget);
        if (n < 0) ok = false;
        if (n <= 0) break;
        out->passes++;
    }
    // Renumber: the vertices of each surface contiguous, in surface order, original vertices first.
    uint32_t nv = g.count, ns = s->surface_count;
    uint32_t *newid = ok ? malloc((size_t)nv * sizeof *newid) : NULL, *first = calloc(ns + 1, sizeof *first);
    out->surface_count = ns;
    out->surfaces = calloc(ns ? ns : 1, sizeof *out->surfaces);
    out->positions = malloc((size_t)nv * 3 * sizeof(float));
    out->normals = malloc((size_t)nv * 3 * sizeof(float));
    out->texcoords = malloc((size_t)nv * 2 * sizeof(float));
    out->colors = malloc((size_t)nv * 4 * sizeof(float));
    out->albedo_exponent = calloc((size_t)nv * 4, sizeof(float));
    out->tangents = g.tan ? malloc((size_t)nv * 4 * sizeof(float)) : NULL;
    ok = ok && newid && first && out->surfaces && out->positions && out->normals && out->texcoords && out->colors &&
         out->albedo_exponent && (out->tangents || !g.tan);
    if (ok) {
        for (uint32_t v = 0; v < nv; v++) first[g.surf[v] + 1]++;
        for (uint32_t i = 0; i < ns; i++) first[i + 1] += first[i];
        for (uint32_t i = 0; i < ns; i++) {
            out->surfaces[i] = s->surfaces[i];
            out->surfaces[i].first_vertex = first[i];
            out->surfaces[i].vertex_count = first[i + 1] - first[i];
            out->surfaces[i].index_count = 0;
        }
        for (uint32_t v = 0; v < nv; v++) {
            uint32_t d = first[g.surf[v]]++;
            newid[v] = d;
            memcpy(out->positions + 3 * (size_t)d, g.pos + 3 * (size_t)v, 3 * sizeof(float));
            memcpy(out->normals + 3 * (size_t)d, g.nrm + 3 * (size_t)v, 3 * sizeof(float));
            memcpy(out->texcoords + 2 * (size_t)d, g.uv + 2 * (size_t)v, 2 * sizeof(float));
            memcpy(out->colors + 4 * (size_t)d, g.col + 4 * (size_t)v, 4 * sizeof(float));
            if (g.tan) memcpy(out->tangents + 4 * (size_t)d, g.tan + 4 * (size_t)v, 4 * sizeof(float));
        }
        for (uint32_t i = 0; i < index_count; i++) idx[i] = newid[idx[i]];
        // Triangles stayed in surface order (children replace their parent in place).
        uint32_t at = 0;
        for (uint32_t i = 0; i < ns; i++) {
            out->surfaces[i].first_index = at;
            while (at < index_count && tri_surf[at / 3] == i) at += 3;
            out->surfaces[i].index_count = at - out->surfaces[i].first_index;
        }
        BN_CHECK(at == index_count);
        out->vertex_count = nv;
        out->index_count = index_count;
        out->indices = idx;
        idx = NULL;
    }
    free(newid), free(first), free(idx), free(tri_surf);
    free(g.pos), free(g.nrm), free(g.uv), free(g.col), free(g.tan), free(g.surf);
    if (!ok) {
        prt_mesh_free(out);
        log_error("%s: out of memory subdividing the bake mesh", s->name);
        return BN_EFAIL;
    }
    return prt_mesh_derive(s, out);
}

// sRGB transfer function (IEC 61966-2-1), as the GPU's sRGB texture formats decode.
static float srgb_to_linear(uint8_t c)
{
    float x = c / 255.0f;
    return x <= 0.04045f ? x / 12.92f : powf((x + 0.055f) / 1.055f, 2.4f);
}

static int wrap(int i, int n, scene_wrap w)
{
    if (w == SCENE_WRAP_CLAMP) return i < 0 ? 0 : i >= n ? n - 1 : i;
    if (w == SCENE_WRAP_MIRROR) {
        int p = ((i % (2 * n)) + 2 * n) % (2 * n);
        return p < n ? p : 2 * n - 1 - p;
    }
    return ((i % n) + n) % n;
}

// Bilinear (or nearest) lookup of a texture at glTF uv, texel centres at (i + 0.5) / width (decoded to linear when srgb).
void prt_texture_sample(const scene_texture *t, float u, float v, bool srgb, float rgb[3])
{
    float x = u * t->width - 0.5f, y = v * t->height - 0.5f;
    if (!isfinite(x) || !isfinite(y)) x = y = 0;
    if (t->nearest) {
        int ix = wrap((int)floorf(x + 0.5f), (int)t->width, t->wrap_s), iy = wrap((int)floorf(y + 0.5f), (int)t->height, t->wrap_t);
        const uint8_t *p = t->rgba8 + 4 * ((size_t)iy * t->width + ix);
        for (int c = 0; c < 3; c++) rgb[c] = srgb ? srgb_to_linear(p[c]) : p[c] / 255.0f;
        return;
    }
    float fx = floorf(x), fy = floorf(y), ax = x - fx, ay = y - fy;
    int x0 = (int)fx, y0 = (int)fy;
    rgb[0] = rgb[1] = rgb[2] = 0;
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
            int ix = wrap(x0 + i, (int)t->width, t->wrap_s), iy = wrap(y0 + j, (int)t->height, t->wrap_t);
            float w = (i ? ax : 1 - ax) * (j ? ay : 1 - ay);
            const uint8_t *p = t->rgba8 + 4 * ((size_t)iy * t->width + ix);
            for (int c = 0; c < 3; c++) rgb[c] += w * (srgb ? srgb_to_linear(p[c]) : p[c] / 255.0f);
        }
}

const scene_material *prt_surface_material(const scene *s, const prt_mesh *m, uint32_t i)
{
    const scene_surface *sf = &m->surfaces[i];
    if (sf->material < 0 || (uint32_t)sf->material >= s->material_count) {
        log_error("%s: bake mesh surface %u has material %d, the scene has %u", s->name, i, sf->material, s->material_count);
        return NULL;
    }
    return &s->materials[sf->material];
}

bn_result prt_mesh_derive(const scene *s, prt_mesh *m)
{
    for (uint32_t i = 0; i < m->surface_count; i++) {
        const scene_surface *sf = &m->surfaces[i];
        const scene_material *mat = prt_surface_material(s, m, i);
        if (!mat) return BN_EINPUT;
        const scene_texture *tex = mat->base_color_texture >= 0 && (uint32_t)mat->base_color_texture < s->texture_count
                                       ? &s->textures[mat->base_color_texture] : NULL;
        float e = brdf_exponent_from_roughness(mat->roughness);
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
            float rgb[3] = {1, 1, 1};
            if (tex) prt_texture_sample(tex, m->texcoords[2 * v], m->texcoords[2 * v + 1], true, rgb);
            for (int c = 0; c < 3; c++) m->albedo_exponent[4 * v + c] = mat->base_color[c] * m->colors[4 * v + c] * rgb[c];
            m->albedo_exponent[4 * v + 3] = e;
        }
    }
    return BN_OK;
}

uint64_t prt_mesh_bytes(const prt_mesh *m)
{
    return (uint64_t)m->vertex_count * (3 + 3 + 2 + 4 + 4) * sizeof(float) + (uint64_t)m->index_count * sizeof(uint32_t) +
           (uint64_t)m->surface_count * sizeof(scene_surface);
}

void prt_mesh_free(prt_mesh *m)
{
    free(m->positions), free(m->normals), free(m->texcoords), free(m->colors), free(m->indices), free(m->surfaces);
    free(m->albedo_exponent), free(m->tangents);
    memset(m, 0, sizeof *m);
}

double prt_mesh_max_edge(const prt_mesh *m)
{
    double longest = 0;
    for (uint32_t t = 0; t < m->index_count / 3; t++)
        for (int e = 0; e < 3; e++)
            longest = fmax(longest, dist(m->positions + 3 * m->indices[3 * t + e], m->positions + 3 * m->indices[3 * t + (e + 1) % 3]));
    return longest;
}
