// Flattening the default scene (docs/scenes.md): world matrices composed down the node tree (in double),
// vertices transformed, normals by the inverse transpose (generated, area-weighted, when absent), winding flipped
// under a negative determinant, strips and fans triangulated, cameras and lights placed. Runs after
// gltf_check_document: every index and range it follows has been checked.
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "core/vmath.h"
#include "scene/gltf_internal.h"
#include "scene/scene_internal.h"
#include "scene/tangent.h"

// ---------------------------------------------------------------------------------------------------------------
// 4. Flattening

typedef struct dmat { double m[16]; } dmat; // column-major, like glTF

static dmat dm_identity(void)
{
    dmat r = {{0}};
    r.m[0] = r.m[5] = r.m[10] = r.m[15] = 1;
    return r;
}

static dmat dm_mul(const dmat *a, const dmat *b)
{
    dmat r;
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double s = 0;
            for (int k = 0; k < 4; k++) s += a->m[k * 4 + row] * b->m[c * 4 + k];
            r.m[c * 4 + row] = s;
        }
    return r;
}

// The node's local matrix: its matrix, or T * R * S (glTF 2.0 spec 3.5.3).
static dmat node_local(const gltf_node *n)
{
    dmat r = dm_identity();
    if (n->matrix_len == 16) {
        memcpy(r.m, n->matrix, sizeof r.m);
        r.m[3] = r.m[7] = r.m[11] = 0, r.m[15] = 1;
        return r;
    }
    double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
    if (n->translation_len == 3) memcpy(t, n->translation, sizeof t);
    if (n->rotation_len == 4) {
        double len = sqrt(n->rotation[0] * n->rotation[0] + n->rotation[1] * n->rotation[1] + n->rotation[2] * n->rotation[2] +
                          n->rotation[3] * n->rotation[3]);
        for (int k = 0; k < 4; k++) q[k] = n->rotation[k] / len;
    }
    if (n->scale_len == 3) memcpy(s, n->scale, sizeof s);
    double x = q[0], y = q[1], z = q[2], w = q[3];
    double rot[9] = {1 - 2 * (y * y + z * z), 2 * (x * y + z * w), 2 * (x * z - y * w),  // column 0
                     2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w),  // column 1
                     2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)}; // column 2
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++) r.m[c * 4 + row] = rot[c * 3 + row] * s[c];
    r.m[12] = t[0], r.m[13] = t[1], r.m[14] = t[2];
    return r;
}

static double dm_det3(const dmat *a)
{
    const double *m = a->m;
    return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) + m[8] * (m[1] * m[6] - m[5] * m[2]);
}

// Normal matrix: the inverse transpose of the upper 3x3 = cofactor matrix / det; the 1/det only scales (and, for
// det < 0, flips) the normal, so the cofactors times sign(det) are used and the result renormalised.
static void dm_normal_matrix(const dmat *a, double det, double n[9])
{
    const double *m = a->m;
    double s = det < 0 ? -1 : 1;
    // n is column-major 3x3; cofactor C_ij of the matrix A (A_rc = m[c*4 + r]).
#define A(r, c) m[(c) * 4 + (r)]
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
            n[c * 3 + r] = s * (A(r1, c1) * A(r2, c2) - A(r1, c2) * A(r2, c1));
        }
#undef A
}


static bool reserve(loader *L, void **p, uint64_t *cap, uint64_t need, size_t elem, const char *what)
{
    if (need <= *cap) return true;
    uint64_t c = *cap ? *cap : need;
    while (c < need) c *= 2;
    void *q = c <= SIZE_MAX / elem ? realloc(*p, (size_t)c * elem) : NULL;
    if (!q) {
        gltf_fail(L, BN_EFAIL, "out of memory for %s (%llu)", what, (unsigned long long)need);
        return false;
    }
    *p = q;
    *cap = c;
    return true;
}

// The per-vertex arrays of a loaded scene (a loaded scene always has texcoords1 and tangents) and their floats.
#define VERTEX_ARRAYS 6
static const size_t vertex_floats[VERTEX_ARRAYS] = {3, 3, 2, 4, 2, 4};
#define VERTEX_BYTES (4 * (3 + 3 + 2 + 4 + 2 + 4))

static bool reserve_vertices(loader *L, uint64_t need)
{
    if (need <= L->vertex_cap) return true;
    scene *s = L->s;
    uint64_t c = L->vertex_cap ? L->vertex_cap : need;
    while (c < need) c *= 2;
    if (c > UINT32_MAX) c = UINT32_MAX;
    float **arrays[VERTEX_ARRAYS] = {&s->positions, &s->normals, &s->texcoords, &s->colors, &s->texcoords1, &s->tangents};
    for (int k = 0; k < VERTEX_ARRAYS; k++) {
        float *q = realloc(*arrays[k], (size_t)c * vertex_floats[k] * sizeof(float));
        if (!q) {
            gltf_fail(L, BN_EFAIL, "out of memory for %llu vertices", (unsigned long long)need);
            return false;
        }
        *arrays[k] = q;
    }
    L->vertex_cap = (uint32_t)c;
    return true;
}

static bool finite_all(const double *v, uint64_t n)
{
    for (uint64_t i = 0; i < n; i++)
        if (!isfinite(v[i])) return false;
    return true;
}

static const gltf_accessor *find_attribute(const gltf_doc *d, const gltf_primitive *p, const char *name)
{
    for (int a = 0; a < p->attribute_count; a++)
        if (strcmp(p->attributes[a].name, name) == 0) return &d->accessors[p->attributes[a].accessor];
    return NULL;
}

static bool is_float_or_normalized_unsigned(const gltf_accessor *a)
{
    return a->component == GLTF_FLOAT ||
           (a->normalized && (a->component == GLTF_UNSIGNED_BYTE || a->component == GLTF_UNSIGNED_SHORT));
}

// Triangle list (local indices) of a primitive: indices read and checked against the vertex count, strips and
// fans triangulated (glTF 2.0 spec 3.7.2.1: strip triangle i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}, fan triangle
// i = {v_{i+1}, v_{i+2}, v_0}). *out_count = 3 x the triangle count (0 = nothing to draw).
static bn_result primitive_triangles(loader *L, const char *where, const gltf_primitive *p, uint64_t vertex_count,
                                     uint32_t **out, uint64_t *out_count)
{
    const gltf_doc *d = L->d;
    *out = NULL;
    *out_count = 0;
    uint64_t n = vertex_count;
    uint32_t *src = NULL;
    if (p->indices >= 0) {
        // check_primitive has checked the accessor's type and every value against the vertex count.
        const gltf_accessor *a = &d->accessors[p->indices];
        n = a->count;
        src = malloc((size_t)n * sizeof *src);
        if (!src) return gltf_fail(L, BN_EFAIL, "%s: out of memory reading %llu indices", where, (unsigned long long)n);
        gltf_read_indices(d, a, src);
        for (uint64_t i = 0; i < n; i++)
            BN_CHECKF(src[i] < vertex_count, "%s: index %llu", where, (unsigned long long)i);
    }
    uint64_t tris;
    if (p->mode == GLTF_TRIANGLES) {
        tris = n / 3;
        if (n % 3) gltf_note(L, "%s: %llu trailing indices that make no triangle ignored", where, (unsigned long long)(n % 3));
    } else {
        tris = n >= 3 ? n - 2 : 0;
    }
    if (!tris) {
        free(src);
        return BN_OK;
    }
    uint32_t *t = malloc((size_t)tris * 3 * sizeof *t);
    if (!t) {
        free(src);
        return gltf_fail(L, BN_EFAIL, "%s: out of memory (%llu triangles)", where, (unsigned long long)tris);
    }
#define V(i) (src ? src[i] : (uint32_t)(i))
    for (uint64_t i = 0; i < tris; i++) {
        uint32_t *o = t + 3 * i;
        if (p->mode == GLTF_TRIANGLES) o[0] = V(3 * i), o[1] = V(3 * i + 1), o[2] = V(3 * i + 2);
        else if (p->mode == GLTF_TRIANGLE_STRIP) o[0] = V(i), o[1] = V(i + 1 + i % 2), o[2] = V(i + 2 - i % 2);
        else o[0] = V(i + 1), o[1] = V(i + 2), o[2] = V(0);
    }
#undef V
    free(src);
    *out = t;
    *out_count = tris * 3;
    return BN_OK;
}

// "<node>/<mesh>#<primitive>", unnamed nodes and meshes as node<N> and mesh<M>.
static void primitive_name(loader *L, char *out, size_t cap, int node, int mesh, int prim)
{
    const gltf_node *n = &L->d->nodes[node];
    const gltf_mesh *m = &L->d->meshes[mesh];
    char nn[32], mn[32];
    snprintf(nn, sizeof nn, "node%d", node);
    snprintf(mn, sizeof mn, "mesh%d", mesh);
    snprintf(out, cap, "%.40s/%.40s#%d", *n->name ? n->name : nn, *m->name ? m->name : mn, prim);
}

// One primitive being emitted: its attributes (type-checked), its vertex range in the scene and its world matrix.
typedef struct prim_out {
    const char *where;
    const gltf_accessor *pos, *nrm, *uv, *col, *uv1, *tan;
    const dmat *world;
    double det;
    uint32_t base;      // first scene vertex
    uint64_t n;         // vertices
    uint64_t tri_count; // indices (3 per triangle)
    double *tmp;        // n x 4 doubles of scratch
} prim_out;

// The attributes a primitive is drawn with; *skip when it has nothing to draw (points, lines, no POSITION).
static bn_result primitive_attributes(loader *L, const gltf_primitive *p, prim_out *o, bool *skip)
{
    const gltf_doc *d = L->d;
    const char *where = o->where;
    *skip = true;
    if (p->mode < GLTF_TRIANGLES) {
        static const char *const names[] = {"points", "lines", "line loop", "line strip"};
        gltf_note(L, "%s: %s primitive skipped (only triangles are drawn)", where, names[p->mode]);
        return BN_OK;
    }
    const gltf_accessor *pos = o->pos = find_attribute(d, p, "POSITION");
    if (!pos) {
        gltf_note(L, "%s: primitive without POSITION skipped", where);
        return BN_OK;
    }
    const gltf_accessor *nrm = o->nrm = find_attribute(d, p, "NORMAL"), *uv = o->uv = find_attribute(d, p, "TEXCOORD_0"),
                        *col = o->col = find_attribute(d, p, "COLOR_0");
    CHECK_OR_FAIL(pos->type == GLTF_VEC3 && pos->component == GLTF_FLOAT && !pos->normalized,
                  "%s: POSITION must be float VEC3 (found %s of componentType %d)", where, gltf_type_name(pos->type), pos->component);
    CHECK_OR_FAIL(!nrm || (nrm->type == GLTF_VEC3 && nrm->component == GLTF_FLOAT && !nrm->normalized), "%s: NORMAL must be float VEC3",
                  where);
    CHECK_OR_FAIL(!uv || (uv->type == GLTF_VEC2 && is_float_or_normalized_unsigned(uv)),
                  "%s: TEXCOORD_0 must be VEC2 of floats or normalized unsigned bytes/shorts", where);
    const gltf_accessor *uv1 = o->uv1 = find_attribute(d, p, "TEXCOORD_1"), *tan = o->tan = find_attribute(d, p, "TANGENT");
    CHECK_OR_FAIL(!uv1 || (uv1->type == GLTF_VEC2 && is_float_or_normalized_unsigned(uv1)),
                  "%s: TEXCOORD_1 must be VEC2 of floats or normalized unsigned bytes/shorts", where);
    CHECK_OR_FAIL(!tan || (tan->type == GLTF_VEC4 && tan->component == GLTF_FLOAT && !tan->normalized), "%s: TANGENT must be float VEC4",
                  where);
    CHECK_OR_FAIL(!col || ((col->type == GLTF_VEC3 || col->type == GLTF_VEC4) && is_float_or_normalized_unsigned(col)),
                  "%s: COLOR_0 must be VEC3/VEC4 of floats or normalized unsigned bytes/shorts", where);
    o->n = pos->count;
    for (int a = 0; a < p->attribute_count; a++) {
        const gltf_accessor *acc = &d->accessors[p->attributes[a].accessor];
        CHECK_OR_FAIL(acc->count == o->n, "%s: attribute %s has %llu elements but POSITION has %llu", where, p->attributes[a].name,
                      (unsigned long long)acc->count, (unsigned long long)o->n);
    }
    if (p->target_count) gltf_note(L, "%s: morph targets ignored (the base shape is drawn)", where);
    *skip = false;
    return BN_OK;
}

// Positions to world space, and the triangles (local indices `tri`) as global indices, wound counter-clockwise.
static bn_result emit_positions(loader *L, const prim_out *o, const uint32_t *tri)
{
    scene *s = L->s;
    const double *m = o->world->m, *tmp = o->tmp;
    gltf_read_accessor(L->d, o->pos, o->tmp);
    if (!finite_all(tmp, 3 * o->n)) return gltf_fail(L, BN_EINPUT, "%s: POSITION has a non-finite value", o->where);
    for (uint64_t v = 0; v < o->n; v++) {
        const double *x = tmp + 3 * v;
        float *p = s->positions + 3 * (size_t)(o->base + v);
        for (int k = 0; k < 3; k++) p[k] = (float)(m[k] * x[0] + m[4 + k] * x[1] + m[8 + k] * x[2] + m[12 + k]);
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            return gltf_fail(L, BN_EINPUT, "%s: vertex %llu is not finite in world space", o->where, (unsigned long long)v);
    }
    // Winding: a mirroring world matrix (det < 0) turns counter-clockwise triangles clockwise; swap two corners.
    uint32_t *idx = s->indices + s->index_count, base = o->base;
    for (uint64_t t = 0; t < o->tri_count; t += 3) {
        idx[t] = base + tri[t];
        idx[t + 1] = base + (o->det < 0 ? tri[t + 2] : tri[t + 1]);
        idx[t + 2] = base + (o->det < 0 ? tri[t + 1] : tri[t + 2]);
    }
    return BN_OK;
}

// Normals by the normal matrix; generated (area-weighted, in world space, after the winding fix) when the
// primitive has none, and in place of its zero-length ones when it has.
static bn_result emit_normals(loader *L, const prim_out *o)
{
    scene *s = L->s;
    const uint64_t n = o->n;
    const uint32_t base = o->base, *idx = s->indices + s->index_count;
    uint64_t degenerate_normals = 0;
    if (o->nrm) {
        gltf_read_accessor(L->d, o->nrm, o->tmp);
        if (!finite_all(o->tmp, 3 * n)) return gltf_fail(L, BN_EINPUT, "%s: NORMAL has a non-finite value", o->where);
        double nm[9];
        dm_normal_matrix(o->world, o->det, nm);
        for (uint64_t v = 0; v < n; v++) {
            const double *x = o->tmp + 3 * v;
            double y[3];
            for (int k = 0; k < 3; k++) y[k] = nm[k] * x[0] + nm[3 + k] * x[1] + nm[6 + k] * x[2];
            double len = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
            float *p = s->normals + 3 * (size_t)(base + v);
            if (len > 1e-30 && isfinite(len)) p[0] = (float)(y[0] / len), p[1] = (float)(y[1] / len), p[2] = (float)(y[2] / len);
            else p[0] = p[1] = p[2] = 0, degenerate_normals++;
        }
    }
    if (o->nrm && !degenerate_normals) return BN_OK;
    float *gen = o->nrm ? malloc((size_t)n * 3 * sizeof *gen) : s->normals + 3 * (size_t)base;
    if (!gen) return gltf_fail(L, BN_EFAIL, "%s: out of memory", o->where);
    if (!scene_normals_area_weighted(s->positions, idx, o->tri_count, base, (uint32_t)n, gen)) {
        if (o->nrm) free(gen);
        return gltf_fail(L, BN_EFAIL, "%s: out of memory generating normals", o->where);
    }
    if (o->nrm) {
        gltf_note(L, "%s: %llu zero-length normals replaced by generated ones", o->where, (unsigned long long)degenerate_normals);
        for (uint64_t v = 0; v < n; v++) {
            float *p = s->normals + 3 * (base + v);
            if (p[0] == 0 && p[1] == 0 && p[2] == 0) memcpy(p, gen + 3 * v, 3 * sizeof *p);
        }
        free(gen);
    }
    return BN_OK;
}

// TEXCOORD_0 and _1 (0 when absent) and COLOR_0 (clamped to [0, 1], the spec's range; white when absent).
static bn_result emit_texcoords_colors(loader *L, const prim_out *o)
{
    scene *s = L->s;
    const uint64_t n = o->n;
    const uint32_t base = o->base;
    const gltf_accessor *sets[2] = {o->uv, o->uv1};
    float *dst[2] = {s->texcoords, s->texcoords1};
    for (int k = 0; k < 2; k++) {
        if (sets[k]) {
            gltf_read_accessor(L->d, sets[k], o->tmp);
            if (!finite_all(o->tmp, 2 * n)) return gltf_fail(L, BN_EINPUT, "%s: TEXCOORD_%d has a non-finite value", o->where, k);
            for (uint64_t v = 0; v < 2 * n; v++) dst[k][2 * (size_t)base + v] = (float)o->tmp[v];
        } else {
            memset(dst[k] + 2 * (size_t)base, 0, (size_t)n * 2 * sizeof(float));
        }
    }
    if (o->col) {
        int nc = gltf_type_components(o->col->type);
        gltf_read_accessor(L->d, o->col, o->tmp);
        if (!finite_all(o->tmp, (uint64_t)nc * n)) return gltf_fail(L, BN_EINPUT, "%s: COLOR_0 has a non-finite value", o->where);
        for (uint64_t v = 0; v < n; v++) {
            float *p = s->colors + 4 * (size_t)(base + v);
            for (int k = 0; k < 4; k++) {
                double c = k < nc ? o->tmp[(uint64_t)nc * v + (uint64_t)k] : 1.0;
                p[k] = (float)(c < 0 ? 0 : c > 1 ? 1 : c);
            }
        }
    } else {
        for (uint64_t v = 0; v < 4 * n; v++) s->colors[4 * (size_t)base + v] = 1;
    }
    return BN_OK;
}

// Tangents from the file's TANGENT: xyz by the world matrix (tangents are surface directions, like edges),
// orthogonalised against the world normal and normalised; w's sign flipped under a mirroring matrix (the
// bitangent w cross(N, T) must follow the mirrored surface, and cross(MN, MT) = det(M) M cross(N, T) for
// orthogonal M). Vertices whose TANGENT is degenerate get the vertex's generated one.
static bn_result file_tangents(loader *L, const prim_out *o, uint64_t *degenerate)
{
    scene *s = L->s;
    const double *m = o->world->m;
    gltf_read_accessor(L->d, o->tan, o->tmp);
    if (!finite_all(o->tmp, 4 * o->n)) return gltf_fail(L, BN_EINPUT, "%s: TANGENT has a non-finite value", o->where);
    *degenerate = 0;
    for (uint64_t v = 0; v < o->n; v++) {
        const double *x = o->tmp + 4 * v;
        const float *nf = s->normals + 3 * (size_t)(o->base + v);
        double y[3];
        for (int k = 0; k < 3; k++) y[k] = m[k] * x[0] + m[4 + k] * x[1] + m[8 + k] * x[2];
        double d = y[0] * nf[0] + y[1] * nf[1] + y[2] * nf[2];
        for (int k = 0; k < 3; k++) y[k] -= d * nf[k];
        double len = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
        float *t = s->tangents + 4 * (size_t)(o->base + v);
        if (!(len > 1e-12) || !isfinite(len)) {
            t[3] = 0; // marks it for the generated one
            (*degenerate)++;
            continue;
        }
        for (int k = 0; k < 3; k++) t[k] = (float)(y[k] / len);
        t[3] = ((x[3] < 0) != (o->det < 0)) ? -1.0f : 1.0f;
    }
    return BN_OK;
}

// The texture coordinates the material's normal map is sampled with (they define its tangent frame).
static const float *normal_map_texcoords(loader *L, const gltf_primitive *p)
{
    const scene *s = L->s;
    if (p->material >= 0 && s->materials[p->material].normal_texture >= 0 && s->materials[p->material].uv[SCENE_TEX_NORMAL].texcoord == 1)
        return s->texcoords1;
    return s->texcoords;
}

// Duplicates the vertices scene_tangent_split asked for (every attribute) after the primitive's own.
static bn_result append_split_vertices(loader *L, prim_out *o, const uint32_t *dup, uint32_t extra)
{
    scene *s = L->s;
    if ((uint64_t)o->base + o->n + extra > UINT32_MAX || L->out_bytes + (uint64_t)extra * VERTEX_BYTES > L->max_bytes)
        return gltf_fail(L, BN_EINPUT, "%s: the scene exceeds the size limit (splitting %u mirrored-UV vertices)", o->where, extra);
    L->out_bytes += (uint64_t)extra * VERTEX_BYTES;
    if (!reserve_vertices(L, o->base + o->n + extra)) return BN_EFAIL;
    float *arrays[VERTEX_ARRAYS] = {s->positions, s->normals, s->texcoords, s->colors, s->texcoords1, s->tangents};
    for (uint32_t k = 0; k < extra; k++)
        for (int a = 0; a < VERTEX_ARRAYS; a++)
            memcpy(arrays[a] + vertex_floats[a] * (o->base + o->n + k), arrays[a] + vertex_floats[a] * dup[k], vertex_floats[a] * sizeof(float));
    o->n += extra;
    return BN_OK;
}

// TANGENT from the file, else, where the material has a normal map or anisotropy, generated (scene/tangent.h:
// MikkTSpace-style; vertices on mirrored-UV seams are split first, so this may add vertices to the primitive).
static bn_result emit_tangents(loader *L, const gltf_primitive *p, prim_out *o)
{
    scene *s = L->s;
    uint32_t *idx = s->indices + s->index_count;
    uint64_t degenerate = 0;
    bn_result r;
    if (o->tan) {
        if ((r = file_tangents(L, o, &degenerate))) return r;
        if (!degenerate) return BN_OK;
        gltf_note(L, "%s: %llu degenerate tangents replaced by generated ones", o->where, (unsigned long long)degenerate);
    }
    const float *uv = normal_map_texcoords(L, p);
    uint32_t extra = 0, *dup = NULL;
    // Only a normal map or anisotropy reads the frame: other primitives without TANGENT keep their vertices as
    // stored (the mesh a file describes is what PRT bakes per vertex) and get any frame around the normal
    // (generating for every primitive added 80-180 ms to the 1M-triangle MetalRoughSpheres load, ~40 %).
    const scene_material *mat = p->material >= 0 ? &s->materials[p->material] : NULL;
    bool frame_used = mat && (mat->normal_texture >= 0 || mat->anisotropy_strength > 0 || mat->anisotropy_texture >= 0);
    if (!o->tan && !frame_used) {
        for (uint64_t v = 0; v < o->n; v++) {
            float *t = s->tangents + 4 * (size_t)(o->base + v);
            scene_tangent_any(s->normals + 3 * (size_t)(o->base + v), t);
            t[3] = 1;
        }
        return BN_OK;
    }
    if (!o->tan) {
        extra = scene_tangent_split(uv, idx, o->tri_count, o->base, (uint32_t)o->n, &dup);
        if (extra == UINT32_MAX) return gltf_fail(L, BN_EFAIL, "%s: out of memory splitting tangent frames", o->where);
        r = extra ? append_split_vertices(L, o, dup, extra) : BN_OK;
        free(dup);
        if (r) return r;
        if (extra) gltf_note(L, "%s: %u vertices split where mirrored UVs meet (tangent handedness)", o->where, extra);
        uv = normal_map_texcoords(L, p); // the arrays may have moved
        idx = s->indices + s->index_count;
    }
    float *gen = o->tan ? malloc((size_t)o->n * 4 * sizeof *gen) : s->tangents + 4 * (size_t)o->base;
    if (!gen || !scene_tangents_generate(s->positions, s->normals, uv, idx, o->tri_count, o->base, (uint32_t)o->n, gen)) {
        if (o->tan) free(gen);
        return gltf_fail(L, BN_EFAIL, "%s: out of memory generating tangents", o->where);
    }
    if (o->tan) {
        for (uint64_t v = 0; v < o->n; v++)
            if (s->tangents[4 * (size_t)(o->base + v) + 3] == 0) memcpy(s->tangents + 4 * (size_t)(o->base + v), gen + 4 * v, 4 * sizeof *gen);
        free(gen);
    }
    return BN_OK;
}

// The surface of an emitted primitive; a primitive without a material gets glTF's default material (appended
// once: every property at its default, baseColor 1, metallic 1, roughness 1).
static void append_surface(loader *L, const gltf_primitive *p, const prim_out *o)
{
    scene *s = L->s;
    scene_surface *f = &s->surfaces[s->surface_count++];
    memset(f, 0, sizeof *f);
    scene_set_name(f->name, sizeof f->name, o->where);
    f->first_index = s->index_count, f->index_count = (uint32_t)o->tri_count;
    f->first_vertex = o->base, f->vertex_count = (uint32_t)o->n;
    if (p->material >= 0) {
        f->material = p->material;
    } else {
        if (L->default_material < 0) {
            scene_material_defaults(&s->materials[s->material_count], "default");
            L->default_material = (int)s->material_count++;
        }
        f->material = L->default_material;
    }
    s->vertex_count = o->base + (uint32_t)o->n;
    s->index_count += (uint32_t)o->tri_count;
}

static bn_result emit_primitive(loader *L, int node, const dmat *world, int mesh, int prim)
{
    scene *s = L->s;
    const gltf_primitive *p = &L->d->meshes[mesh].primitives[prim];
    char where[160];
    primitive_name(L, where, sizeof where, node, mesh, prim);
    prim_out o = {.where = where, .world = world};
    bool skip;
    bn_result r = primitive_attributes(L, p, &o, &skip);
    if (r || skip) return r;
    o.det = dm_det3(world);
    if (!(fabs(o.det) > 1e-300) || !isfinite(o.det)) {
        gltf_note(L, "%s: skipped: the node's world matrix is singular (zero scale)", where);
        return BN_OK;
    }
    uint32_t *tri = NULL;
    if ((r = primitive_triangles(L, where, p, o.n, &tri, &o.tri_count))) return r;
    if (!o.tri_count) {
        gltf_note(L, "%s: no triangles", where);
        return BN_OK;
    }
    // Limits: 32-bit global vertex and index counts, and max_bytes for everything the scene holds.
    uint64_t n = o.n, bytes = n * VERTEX_BYTES + o.tri_count * 4;
    if ((uint64_t)s->vertex_count + n > UINT32_MAX || (uint64_t)s->index_count + o.tri_count > UINT32_MAX ||
        L->out_bytes + bytes > L->max_bytes) {
        free(tri);
        return gltf_fail(L, BN_EINPUT, "%s: the scene exceeds the size limit (%llu vertices, %llu indices, limit %llu bytes)", where,
                         (unsigned long long)(s->vertex_count + n), (unsigned long long)(s->index_count + o.tri_count),
                         (unsigned long long)L->max_bytes);
    }
    L->out_bytes += bytes;
    o.base = s->vertex_count;
    uint64_t surface_cap = L->surface_cap;
    o.tmp = malloc((size_t)n * 4 * sizeof *o.tmp);
    if (!o.tmp || !reserve_vertices(L, o.base + n) ||
        !reserve(L, (void **)&s->indices, &L->index_cap, s->index_count + o.tri_count, 4, "indices") ||
        !reserve(L, (void **)&s->surfaces, &surface_cap, (uint64_t)s->surface_count + 1, sizeof *s->surfaces, "surfaces")) {
        free(o.tmp), free(tri);
        return gltf_fail(L, BN_EFAIL, "%s: out of memory", where);
    }
    L->surface_cap = (uint32_t)surface_cap;
    r = emit_positions(L, &o, tri);
    free(tri);
    if (!r) r = emit_normals(L, &o);
    if (!r) r = emit_texcoords_colors(L, &o);
    if (!r) r = emit_tangents(L, p, &o);
    free(o.tmp);
    if (!r) append_surface(L, p, &o);
    return r;
}

// Rigid frame of a world matrix (scale and shear removed, mirroring dropped): -Z (the viewing / light direction)
// kept, +Y made orthogonal to it, X = Y x Z.
static bool rigid_frame(const dmat *w, double x[3], double y[3], double z[3])
{
    const double *m = w->m;
    double zl = sqrt(m[8] * m[8] + m[9] * m[9] + m[10] * m[10]);
    if (!(zl > 1e-30) || !isfinite(zl)) return false;
    for (int k = 0; k < 3; k++) z[k] = m[8 + k] / zl;
    double d = m[4] * z[0] + m[5] * z[1] + m[6] * z[2];
    for (int k = 0; k < 3; k++) y[k] = m[4 + k] - d * z[k];
    double yl = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
    if (!(yl > 1e-9 * zl) || !isfinite(yl)) return false;
    for (int k = 0; k < 3; k++) y[k] /= yl;
    x[0] = y[1] * z[2] - y[2] * z[1], x[1] = y[2] * z[0] - y[0] * z[2], x[2] = y[0] * z[1] - y[1] * z[0];
    return true;
}

static bn_result emit_camera(loader *L, int node, const dmat *world)
{
    const gltf_camera *c = &L->d->cameras[L->d->nodes[node].camera];
    scene *s = L->s;
    double x[3], y[3], z[3];
    CHECK_OR_FAIL(rigid_frame(world, x, y, z), "node %d: camera orientation is undefined (singular world matrix)", node);
    uint64_t cap = L->camera_cap;
    if (!reserve(L, (void **)&s->cameras, &cap, (uint64_t)s->camera_count + 1, sizeof *s->cameras, "cameras")) return BN_EFAIL;
    L->camera_cap = (uint32_t)cap;
    scene_camera *o = &s->cameras[s->camera_count++];
    memset(o, 0, sizeof *o);
    scene_set_name(o->name, sizeof o->name, *c->name ? c->name : L->d->nodes[node].name);
    o->type = c->type == GLTF_CAMERA_PERSPECTIVE ? SCENE_CAMERA_PERSPECTIVE : SCENE_CAMERA_ORTHOGRAPHIC;
    o->yfov = (float)c->yfov, o->aspect = (float)c->aspect;
    o->xmag = (float)c->xmag, o->ymag = (float)c->ymag;
    o->znear = (float)c->znear, o->zfar = (float)c->zfar;
    o->world_from_camera = m4_identity();
    for (int k = 0; k < 3; k++) {
        o->world_from_camera.m[k] = (float)x[k];
        o->world_from_camera.m[4 + k] = (float)y[k];
        o->world_from_camera.m[8 + k] = (float)z[k];
        o->world_from_camera.m[12 + k] = (float)world->m[12 + k];
    }
    for (int k = 0; k < 16; k++)
        CHECK_OR_FAIL(isfinite(o->world_from_camera.m[k]), "node %d: camera position is not finite", node);
    return BN_OK;
}

static bn_result emit_light(loader *L, int node, const dmat *world)
{
    const gltf_light *l = &L->d->lights[L->d->nodes[node].light];
    scene *s = L->s;
    if (l->type == GLTF_LIGHT_INVALID) {
        log_warn("%s: KHR_lights_punctual light %d has a type other than directional, point or spot; ignored", L->path,
                 L->d->nodes[node].light);
        return BN_OK;
    }
    // KHR_lights_punctual: the light points down the node's local -Z, i.e. along minus the world matrix's third
    // column (normalised: scale does not change a direction).
    double z[3] = {world->m[8], world->m[9], world->m[10]};
    double zl = sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2]);
    if (l->type != GLTF_LIGHT_POINT)
        CHECK_OR_FAIL(zl > 1e-30 && isfinite(zl), "node %d: light direction is undefined (singular world matrix)", node);
    uint64_t cap = L->light_cap;
    if (!reserve(L, (void **)&s->lights, &cap, (uint64_t)s->light_count + 1, sizeof *s->lights, "lights")) return BN_EFAIL;
    L->light_cap = (uint32_t)cap;
    scene_light *o = &s->lights[s->light_count++];
    memset(o, 0, sizeof *o);
    scene_set_name(o->name, sizeof o->name, *l->name ? l->name : L->d->nodes[node].name);
    o->type = l->type == GLTF_LIGHT_DIRECTIONAL ? SCENE_LIGHT_DIRECTIONAL : l->type == GLTF_LIGHT_POINT ? SCENE_LIGHT_POINT : SCENE_LIGHT_SPOT;
    for (int k = 0; k < 3; k++) o->color[k] = l->color_len == 3 ? (float)l->color[k] : 1.0f;
    o->intensity = (float)l->intensity;
    o->range = (float)l->range;
    for (int k = 0; k < 3; k++) o->position[k] = (float)world->m[12 + k];
    if (l->type == GLTF_LIGHT_POINT) {
        o->direction[1] = -1; // unused; unit for safety
    } else {
        for (int k = 0; k < 3; k++) o->direction[k] = (float)(-z[k] / zl);
    }
    if (l->type == GLTF_LIGHT_SPOT) o->inner_cone = (float)l->inner_cone, o->outer_cone = (float)l->outer_cone;
    CHECK_OR_FAIL(isfinite(o->position[0]) && isfinite(o->position[1]) && isfinite(o->position[2]) && isfinite(o->intensity) &&
                      isfinite(o->range),
                  "node %d: light position or intensity is not finite", node);
    return BN_OK;
}

typedef struct stack_item {
    int node;
    dmat parent_world;
} stack_item;

bn_result gltf_flatten(loader *L, const int *parent)
{
    const gltf_doc *d = L->d;
    int scene_index = d->default_scene >= 0 ? d->default_scene : d->scene_count > 0 ? 0 : -1;
    const int *roots = NULL;
    int root_count = 0;
    int *all_roots = NULL;
    if (scene_index >= 0) {
        roots = d->scenes[scene_index].nodes, root_count = d->scenes[scene_index].node_count;
        if (d->scenes[scene_index].environment)
            scene_set_name(L->s->environment, sizeof L->s->environment, d->scenes[scene_index].environment);
        if (d->scene_count > 1) gltf_note(L, "drawing scene %d of %d", scene_index, d->scene_count);
    } else {
        // No scene: draw every root node (the spec leaves this to the application).
        all_roots = malloc(((size_t)d->node_count + 1) * sizeof *all_roots);
        if (!all_roots) return gltf_fail(L, BN_EFAIL, "out of memory");
        for (int i = 0; i < d->node_count; i++)
            if (parent[i] == -1) all_roots[root_count++] = i;
        roots = all_roots;
        if (root_count) gltf_note(L, "no scene defined: drawing all %d root nodes", root_count);
    }
    // Depth-first, pre-order, children in file order; the hierarchy is a tree, so each node is pushed once.
    stack_item *stack = malloc(((size_t)d->node_count + 1) * sizeof *stack);
    if (!stack) {
        free(all_roots);
        return gltf_fail(L, BN_EFAIL, "out of memory");
    }
    // A first pass counts vertices and indices, so the scene arrays are allocated once (no realloc copies).
    uint64_t nv = 0, ni = 0;
    int top = 0;
    for (int k = 0; k < root_count; k++) stack[top++].node = roots[k];
    while (top > 0) {
        const gltf_node *n = &d->nodes[stack[--top].node];
        for (int p = 0; n->mesh >= 0 && p < d->meshes[n->mesh].primitive_count; p++) {
            const gltf_primitive *pr = &d->meshes[n->mesh].primitives[p];
            const gltf_accessor *pos = find_attribute(d, pr, "POSITION");
            if (pr->mode < GLTF_TRIANGLES || !pos) continue;
            uint64_t c = pr->indices >= 0 ? d->accessors[pr->indices].count : pos->count;
            nv += pos->count;
            ni += pr->mode == GLTF_TRIANGLES ? c / 3 * 3 : c >= 3 ? 3 * (c - 2) : 0;
        }
        for (int c = 0; c < n->child_count; c++) stack[top++].node = n->children[c];
    }
    if (nv && nv <= UINT32_MAX && ni <= UINT32_MAX && nv * VERTEX_BYTES + ni * 4 <= L->max_bytes) {
        if (!reserve_vertices(L, nv) || !reserve(L, (void **)&L->s->indices, &L->index_cap, ni, 4, "indices")) {
            free(all_roots), free(stack);
            return BN_EFAIL;
        }
    }
    top = 0;
    for (int k = root_count - 1; k >= 0; k--) stack[top].node = roots[k], stack[top++].parent_world = dm_identity();
    free(all_roots);
    bn_result r = BN_OK;
    while (top > 0 && !r) {
        stack_item it = stack[--top];
        const gltf_node *n = &d->nodes[it.node];
        dmat local = node_local(n);
        dmat world = dm_mul(&it.parent_world, &local);
        if (n->skin >= 0) gltf_note(L, "node %d: skin ignored (the mesh is drawn with the node's transform)", it.node);
        if (n->mesh >= 0)
            for (int p = 0; p < d->meshes[n->mesh].primitive_count && !r; p++) r = emit_primitive(L, it.node, &world, n->mesh, p);
        if (!r && n->camera >= 0) r = emit_camera(L, it.node, &world);
        if (!r && n->light >= 0) r = emit_light(L, it.node, &world);
        for (int c = n->child_count - 1; c >= 0 && !r; c--) stack[top].node = n->children[c], stack[top++].parent_world = world;
    }
    free(stack);
    return r;
}
