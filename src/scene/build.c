// The scene builder (build.h).
#include "scene/build.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "scene/scene_internal.h"

void scene_builder_init(scene_builder *b, const char *name)
{
    memset(b, 0, sizeof *b);
    scene_set_name(b->s.name, sizeof b->s.name, name);
}

void scene_builder_discard(scene_builder *b)
{
    scene_free(&b->s);
    memset(b, 0, sizeof *b);
}

void scene_builder_finish(scene_builder *b, scene *out)
{
    for (uint32_t i = 0; i < b->s.surface_count; i++)
        BN_CHECKF(b->s.surfaces[i].material >= 0 && (uint32_t)b->s.surfaces[i].material < b->s.material_count,
                  "surface %s: material %d", b->s.surfaces[i].name, b->s.surfaces[i].material);
    *out = b->s;
    scene_update_derived(out);
    memset(b, 0, sizeof *b);
}

static void *grow(void *p, uint32_t *cap, uint64_t need, size_t elem)
{
    if (need <= *cap) return p;
    BN_CHECKF(need <= UINT32_MAX, "scene builder: %llu elements", (unsigned long long)need);
    uint64_t c = *cap ? *cap : 16;
    while (c < need) c *= 2;
    if (c > UINT32_MAX) c = UINT32_MAX;
    *cap = (uint32_t)c;
    return bn_xrealloc(p, (size_t)c * elem);
}

scene_material scene_material_diffuse(const char *name, float r, float g, float b)
{
    scene_material m;
    scene_material_defaults(&m, name);
    m.base_color[0] = r, m.base_color[1] = g, m.base_color[2] = b, m.base_color[3] = 1;
    m.metallic = 0, m.roughness = 1;
    return m;
}

int scene_builder_add_material(scene_builder *b, const scene_material *m)
{
    for (int k = 0; k < SCENE_TEX_COUNT; k++) BN_CHECK(scene_material_texture(m, (scene_texture_slot)k) < (int)b->s.texture_count);
    b->s.materials = grow(b->s.materials, &b->material_cap, (uint64_t)b->s.material_count + 1, sizeof *m);
    b->s.materials[b->s.material_count] = *m;
    return (int)b->s.material_count++;
}

int scene_builder_add_mesh(scene_builder *b, const char *name, int material, const float *positions, const float *normals,
                           const float *texcoords, uint32_t vertex_count, const uint32_t *indices, uint32_t index_count,
                           mat4 transform)
{
    scene *s = &b->s;
    BN_CHECK(index_count % 3 == 0 && material >= 0 && (uint32_t)material < s->material_count);
    for (uint32_t i = 0; i < index_count; i++) BN_CHECKF(indices[i] < vertex_count, "%s: index %u", name, i);
    uint64_t nv = (uint64_t)s->vertex_count + vertex_count;
    uint32_t cap = b->vertex_cap;
    s->positions = grow(s->positions, &cap, nv, 3 * sizeof(float));
    cap = b->vertex_cap;
    s->normals = grow(s->normals, &cap, nv, 3 * sizeof(float));
    cap = b->vertex_cap;
    s->texcoords = grow(s->texcoords, &cap, nv, 2 * sizeof(float));
    cap = b->vertex_cap;
    s->colors = grow(s->colors, &cap, nv, 4 * sizeof(float));
    b->vertex_cap = cap;
    s->indices = grow(s->indices, &b->index_cap, (uint64_t)s->index_count + index_count, sizeof *s->indices);
    s->surfaces = grow(s->surfaces, &b->surface_cap, (uint64_t)s->surface_count + 1, sizeof *s->surfaces);

    // Positions by the transform (in double), normals by the inverse transpose of its 3x3 part = its cofactor
    // matrix / det (the 1/det is dropped: only the direction matters, with the sign of det kept).
    const float *m = transform.m;
    double det = m4_det3(transform);
    BN_CHECKF(det != 0 && isfinite(det), "%s: singular transform", name);
    double sg = det < 0 ? -1 : 1, cof[9];
#define A(r, c) (double)m[(c) * 4 + (r)]
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            int r1 = (r + 1) % 3, r2 = (r + 2) % 3, c1 = (c + 1) % 3, c2 = (c + 2) % 3;
            cof[c * 3 + r] = sg * (A(r1, c1) * A(r2, c2) - A(r1, c2) * A(r2, c1));
        }
#undef A
    uint32_t base = s->vertex_count;
    for (uint32_t v = 0; v < vertex_count; v++) {
        const float *x = positions + 3 * (size_t)v;
        float *o = s->positions + 3 * (size_t)(base + v);
        for (int k = 0; k < 3; k++)
            o[k] = (float)((double)m[k] * x[0] + (double)m[4 + k] * x[1] + (double)m[8 + k] * x[2] + (double)m[12 + k]);
        float *t = s->texcoords + 2 * (size_t)(base + v);
        t[0] = texcoords ? texcoords[2 * (size_t)v] : 0, t[1] = texcoords ? texcoords[2 * (size_t)v + 1] : 0;
        float *c = s->colors + 4 * (size_t)(base + v);
        c[0] = c[1] = c[2] = c[3] = 1;
        if (normals) {
            const float *n = normals + 3 * (size_t)v;
            double y[3];
            for (int k = 0; k < 3; k++) y[k] = cof[k] * n[0] + cof[3 + k] * n[1] + cof[6 + k] * n[2];
            double len = sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2]);
            BN_CHECKF(len > 0, "%s: zero normal at vertex %u", name, v);
            float *o2 = s->normals + 3 * (size_t)(base + v);
            for (int k = 0; k < 3; k++) o2[k] = (float)(y[k] / len);
        }
    }
    uint32_t *idx = s->indices + s->index_count;
    for (uint32_t t = 0; t < index_count; t += 3) {
        idx[t] = base + indices[t];
        idx[t + 1] = base + indices[det < 0 ? t + 2 : t + 1];
        idx[t + 2] = base + indices[det < 0 ? t + 1 : t + 2];
    }
    if (!normals)
        BN_CHECKF(scene_normals_area_weighted(s->positions, idx, index_count, base, vertex_count, s->normals + 3 * (size_t)base), "%s: out of memory", name);
    scene_surface *f = &s->surfaces[s->surface_count];
    memset(f, 0, sizeof *f);
    scene_set_name(f->name, sizeof f->name, name);
    f->first_index = s->index_count, f->index_count = index_count;
    f->first_vertex = base, f->vertex_count = vertex_count;
    f->material = material;
    s->vertex_count += vertex_count;
    s->index_count += index_count;
    return (int)s->surface_count++;
}

// Local arrays for a shape of nv vertices and ni indices.
typedef struct shape {
    float *p, *n, *t;
    uint32_t *i;
    uint32_t nv, ni;
} shape;

static shape shape_alloc(uint64_t nv, uint64_t ni)
{
    BN_CHECK(nv <= UINT32_MAX && ni <= UINT32_MAX);
    shape s = {bn_xmalloc((size_t)nv * 12), bn_xmalloc((size_t)nv * 12), bn_xmalloc((size_t)nv * 8),
               bn_xmalloc((size_t)ni * 4), 0, 0};
    return s;
}

static int shape_add(scene_builder *b, const char *name, int material, shape *s, mat4 transform)
{
    int r = scene_builder_add_mesh(b, name, material, s->p, s->n, s->t, s->nv, s->i, s->ni, transform);
    free(s->p), free(s->n), free(s->t), free(s->i);
    return r;
}

static void put_vertex(shape *s, vec3 p, vec3 n, float u, float v)
{
    v3_store(s->p + 3 * (size_t)s->nv, p);
    v3_store(s->n + 3 * (size_t)s->nv, n);
    s->t[2 * (size_t)s->nv] = u, s->t[2 * (size_t)s->nv + 1] = v;
    s->nv++;
}

static void put_tri(shape *s, uint32_t a, uint32_t b, uint32_t c)
{
    s->i[s->ni++] = a, s->i[s->ni++] = b, s->i[s->ni++] = c;
}

// Grid of (nu+1) x (nv+1) vertices already placed (row-major, u fastest) -> two triangles per cell, with the
// winding given by the caller's orientation: (a, b, c) = (u,v), (u+1,v), (u+1,v+1) is counter-clockwise when
// d/du x d/dv points to the front.
static void grid_triangles(shape *s, uint32_t first, uint32_t nu, uint32_t nv)
{
    for (uint32_t j = 0; j < nv; j++)
        for (uint32_t i = 0; i < nu; i++) {
            uint32_t a = first + j * (nu + 1) + i, b = a + 1, c = a + nu + 2, d = a + nu + 1;
            put_tri(s, a, b, c);
            put_tri(s, a, c, d);
        }
}

static void quad_into(shape *s, vec3 corner, vec3 eu, vec3 ev, uint32_t nu, uint32_t nv)
{
    vec3 n = v3_norm(v3_cross(eu, ev));
    BN_CHECKF(v3_len(n) > 0, "degenerate quad");
    uint32_t first = s->nv;
    for (uint32_t j = 0; j <= nv; j++)
        for (uint32_t i = 0; i <= nu; i++) {
            float fs = (float)i / (float)nu, ft = (float)j / (float)nv;
            put_vertex(s, v3_add(corner, v3_add(v3_scale(eu, fs), v3_scale(ev, ft))), n, fs, 1 - ft);
        }
    grid_triangles(s, first, nu, nv);
}

int scene_builder_add_quad(scene_builder *b, const char *name, int material, vec3 corner, vec3 edge_u, vec3 edge_v,
                           uint32_t nu, uint32_t nv)
{
    BN_CHECK(nu >= 1 && nv >= 1);
    shape s = shape_alloc((uint64_t)(nu + 1) * (nv + 1), 6ull * nu * nv);
    quad_into(&s, corner, edge_u, edge_v, nu, nv);
    return shape_add(b, name, material, &s, m4_identity());
}

int scene_builder_add_box(scene_builder *b, const char *name, int material, mat4 transform, vec3 size)
{
    shape s = shape_alloc(24, 36);
    for (int a = 0; a < 3; a++)
        for (int sign = -1; sign <= 1; sign += 2) {
            // Face normal sign * e_a; e_(a+1) x e_(a+2) = e_a, so (u, v) = (e_(a+1), e_(a+2)) faces +e_a.
            float h[3] = {size.x * 0.5f, size.y * 0.5f, size.z * 0.5f};
            float ca[3] = {0, 0, 0}, cu[3] = {0, 0, 0}, cv[3] = {0, 0, 0};
            int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
            ca[a] = (float)sign * h[a];
            cu[a1] = 2 * h[a1], cv[a2] = 2 * h[a2];
            vec3 u = v3(cu[0], cu[1], cu[2]), v = v3(cv[0], cv[1], cv[2]);
            if (sign < 0) {
                vec3 t = u;
                u = v, v = t;
            }
            vec3 corner = v3_sub(v3(ca[0], ca[1], ca[2]), v3_scale(v3_add(u, v), 0.5f));
            quad_into(&s, corner, u, v, 1, 1);
        }
    return shape_add(b, name, material, &s, transform);
}

int scene_builder_add_uv_sphere(scene_builder *b, const char *name, int material, mat4 transform, float radius,
                                uint32_t segments, uint32_t rings)
{
    BN_CHECK(segments >= 3 && rings >= 2 && radius > 0);
    shape s = shape_alloc((uint64_t)(segments + 1) * (rings + 1), 6ull * segments * (rings - 1));
    // p = r (sin th sin ph, cos th, sin th cos ph): th from +Y (th = 0, v = 0) to -Y, ph = 0 at +Z.
    for (uint32_t i = 0; i <= rings; i++)
        for (uint32_t j = 0; j <= segments; j++) {
            double th = M_PI * i / rings, ph = 2 * M_PI * j / segments;
            vec3 n = v3((float)(sin(th) * sin(ph)), (float)cos(th), (float)(sin(th) * cos(ph)));
            if (i == 0 || i == rings) n = v3(0, i == 0 ? 1.0f : -1.0f, 0);
            put_vertex(&s, v3_scale(n, radius), n, (float)j / (float)segments, (float)i / (float)rings);
        }
    // d/dth x d/dph points outwards: (i, j), (i+1, j), (i+1, j+1) is counter-clockwise seen from outside.
    // The triangles that would collapse onto a pole are left out.
    for (uint32_t i = 0; i < rings; i++)
        for (uint32_t j = 0; j < segments; j++) {
            uint32_t a = i * (segments + 1) + j, bb = a + segments + 1, c = bb + 1, d = a + 1;
            if (i != rings - 1) put_tri(&s, a, bb, c);
            if (i != 0) put_tri(&s, a, c, d);
        }
    return shape_add(b, name, material, &s, transform);
}

// Area of a polyhedral surface of revolution made of S planar isosceles trapezoids per band: between two
// parallel chords of half-angle pi/S at horizontal radii r0, r1 and heights y0, y1, the chord lengths are
// 2 r sin(pi/S), their midpoints at radius r cos(pi/S), so the trapezoid's height is
// h = sqrt((cos(pi/S) (r1 - r0))^2 + (y1 - y0)^2) and its area (a + b) h / 2 = sin(pi/S) (r0 + r1) h.
static double band_area(double r0, double y0, double r1, double y1, uint32_t S)
{
    double c = cos(M_PI / S), h = sqrt(c * c * (r1 - r0) * (r1 - r0) + (y1 - y0) * (y1 - y0));
    return S * sin(M_PI / S) * (r0 + r1) * h;
}

double scene_uv_sphere_area(double radius, uint32_t segments, uint32_t rings)
{
    double a = 0;
    for (uint32_t i = 0; i < rings; i++) {
        double t0 = M_PI * i / rings, t1 = M_PI * (i + 1) / rings;
        a += band_area(radius * sin(t0), radius * cos(t0), radius * sin(t1), radius * cos(t1), segments);
    }
    return a;
}

double scene_torus_area(double major, double minor, uint32_t seg_major, uint32_t seg_minor)
{
    double a = 0;
    for (uint32_t k = 0; k < seg_minor; k++) {
        double t0 = 2 * M_PI * k / seg_minor, t1 = 2 * M_PI * (k + 1) / seg_minor;
        a += band_area(major + minor * cos(t0), minor * sin(t0), major + minor * cos(t1), minor * sin(t1), seg_major);
    }
    return a;
}

int scene_builder_add_torus(scene_builder *b, const char *name, int material, mat4 transform, float major, float minor,
                            uint32_t seg_major, uint32_t seg_minor)
{
    BN_CHECK(seg_major >= 3 && seg_minor >= 3 && minor > 0 && minor < major);
    shape s = shape_alloc((uint64_t)(seg_major + 1) * (seg_minor + 1), 6ull * seg_major * seg_minor);
    // p = ((R + r cos th) sin ph, r sin th, (R + r cos th) cos ph); d/dph x d/dth is the outward normal, so the
    // grid (ph fastest) is wound by grid_triangles with u = ph, v = th.
    for (uint32_t k = 0; k <= seg_minor; k++)
        for (uint32_t j = 0; j <= seg_major; j++) {
            double th = 2 * M_PI * k / seg_minor, ph = 2 * M_PI * j / seg_major;
            vec3 n = v3((float)(cos(th) * sin(ph)), (float)sin(th), (float)(cos(th) * cos(ph)));
            double rr = major + minor * cos(th);
            vec3 p = v3((float)(rr * sin(ph)), (float)(minor * sin(th)), (float)(rr * cos(ph)));
            put_vertex(&s, p, n, (float)j / (float)seg_major, (float)k / (float)seg_minor);
        }
    grid_triangles(&s, 0, seg_major, seg_minor);
    return shape_add(b, name, material, &s, transform);
}

typedef struct dv3 { double x, y, z; } dv3;
static dv3 d3(double x, double y, double z) { return (dv3){x, y, z}; }
static dv3 d3_sub(dv3 a, dv3 b) { return d3(a.x - b.x, a.y - b.y, a.z - b.z); }
static dv3 d3_madd(dv3 a, dv3 b, double s) { return d3(a.x + b.x * s, a.y + b.y * s, a.z + b.z * s); }
static double d3_dot(dv3 a, dv3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
static dv3 d3_cross(dv3 a, dv3 b) { return d3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x); }
static dv3 d3_norm(dv3 a)
{
    double l = sqrt(d3_dot(a, a));
    return d3(a.x / l, a.y / l, a.z / l);
}

int scene_builder_add_torus_knot(scene_builder *b, const char *name, int material, mat4 transform, int p, int q,
                                 float scale, float tube, uint32_t segments, uint32_t sides)
{
    BN_CHECK(segments >= 8 && sides >= 3 && tube > 0 && scale > 0 && p != 0 && q != 0);
    dv3 *c = bn_xmalloc(((size_t)segments + 1) * sizeof *c), *t = bn_xmalloc(((size_t)segments + 1) * sizeof *t),
        *r = bn_xmalloc(((size_t)segments + 1) * sizeof *r);
    for (uint32_t i = 0; i <= segments; i++) {
        double u = 2 * M_PI * (i % segments) / segments, ru = 2 + cos(q * u);
        c[i] = d3(scale * ru * cos(p * u), -scale * sin(q * u), scale * ru * sin(p * u));
        // c'(u)
        t[i] = d3_norm(d3(-q * sin(q * u) * cos(p * u) - p * ru * sin(p * u), -q * cos(q * u),
                          -q * sin(q * u) * sin(p * u) + p * ru * cos(p * u)));
    }
    // Rotation-minimising frame by double reflection (Wang, Juttler, Zheng, Liu 2008, "Computation of rotation
    // minimizing frames", ACM TOG 27(1), algorithm "double reflection").
    dv3 seed = fabs(t[0].y) < 0.9 ? d3(0, 1, 0) : d3(1, 0, 0);
    r[0] = d3_norm(d3_cross(t[0], d3_cross(seed, t[0])));
    for (uint32_t i = 0; i < segments; i++) {
        dv3 v1 = d3_sub(c[i + 1 == segments ? 0 : i + 1], c[i]);
        double c1 = d3_dot(v1, v1);
        dv3 rl = d3_madd(r[i], v1, -2 / c1 * d3_dot(v1, r[i]));
        dv3 tl = d3_madd(t[i], v1, -2 / c1 * d3_dot(v1, t[i]));
        dv3 v2 = d3_sub(t[i + 1], tl);
        double c2 = d3_dot(v2, v2);
        r[i + 1] = c2 > 0 ? d3_madd(rl, v2, -2 / c2 * d3_dot(v2, rl)) : rl;
    }
    // After one turn the frame has rotated by alpha about t[0] (the curve's total torsion): spread -alpha evenly.
    double alpha = atan2(d3_dot(t[0], d3_cross(r[segments], r[0])), d3_dot(r[segments], r[0]));
    shape s = shape_alloc((uint64_t)segments * sides, 6ull * segments * sides);
    for (uint32_t i = 0; i < segments; i++) {
        double beta = alpha * i / segments;
        dv3 bi = d3_cross(t[i], r[i]);
        dv3 ri = d3_norm(d3_madd(d3(r[i].x * cos(beta), r[i].y * cos(beta), r[i].z * cos(beta)), bi, sin(beta)));
        dv3 bb = d3_cross(t[i], ri);
        for (uint32_t j = 0; j < sides; j++) {
            double ph = 2 * M_PI * j / sides;
            dv3 n = d3_madd(d3(ri.x * cos(ph), ri.y * cos(ph), ri.z * cos(ph)), bb, sin(ph));
            dv3 x = d3_madd(c[i], n, tube);
            put_vertex(&s, v3((float)x.x, (float)x.y, (float)x.z), v3((float)n.x, (float)n.y, (float)n.z),
                       (float)i / (float)segments, (float)j / (float)sides);
        }
    }
    // The surface tangent along ph is t x n, and (t x n) x t = n: triangles (i, j), (i, j+1), (i+1, j+1) face out.
    for (uint32_t i = 0; i < segments; i++)
        for (uint32_t j = 0; j < sides; j++) {
            uint32_t i1 = (i + 1) % segments, j1 = (j + 1) % sides;
            uint32_t a = i * sides + j, bq = i * sides + j1, cq = i1 * sides + j1, d = i1 * sides + j;
            put_tri(&s, a, bq, cq);
            put_tri(&s, a, cq, d);
        }
    free(c), free(t), free(r);
    return shape_add(b, name, material, &s, transform);
}

scene_light scene_light_spot(const char *name, vec3 position, vec3 direction, float intensity_cd, float inner_cone,
                             float outer_cone, vec3 color)
{
    scene_light l;
    memset(&l, 0, sizeof l);
    scene_set_name(l.name, sizeof l.name, name);
    l.type = SCENE_LIGHT_SPOT;
    v3_store(l.color, color);
    l.intensity = intensity_cd;
    v3_store(l.position, position);
    v3_store(l.direction, v3_norm(direction));
    l.inner_cone = inner_cone, l.outer_cone = outer_cone;
    return l;
}

scene_light scene_light_point(const char *name, vec3 position, float intensity_cd, vec3 color)
{
    scene_light l = scene_light_spot(name, position, v3(0, -1, 0), intensity_cd, 0, 0, color);
    l.type = SCENE_LIGHT_POINT;
    return l;
}

scene_light scene_light_directional(const char *name, vec3 direction, float illuminance_lux, vec3 color)
{
    scene_light l = scene_light_spot(name, v3(0, 0, 0), direction, illuminance_lux, 0, 0, color);
    l.type = SCENE_LIGHT_DIRECTIONAL;
    return l;
}

void scene_builder_add_light(scene_builder *b, const scene_light *l)
{
    BN_CHECK(l->type == SCENE_LIGHT_DIRECTIONAL || l->type == SCENE_LIGHT_POINT || l->type == SCENE_LIGHT_SPOT);
    BN_CHECK(l->intensity >= 0 && isfinite(l->intensity) && l->range >= 0);
    BN_CHECKF(fabsf(v3_len(v3_load(l->direction)) - 1) < 1e-5f, "light %s: direction must be unit", l->name);
    if (l->type == SCENE_LIGHT_SPOT)
        BN_CHECKF(l->inner_cone >= 0 && l->inner_cone < l->outer_cone && l->outer_cone <= (float)(M_PI / 2),
                  "light %s: cone angles", l->name);
    b->s.lights = grow(b->s.lights, &b->light_cap, (uint64_t)b->s.light_count + 1, sizeof *l);
    b->s.lights[b->s.light_count++] = *l;
}

scene_camera scene_camera_look_at(const char *name, vec3 eye, vec3 target, vec3 up, float yfov, float znear, float zfar)
{
    scene_camera c;
    memset(&c, 0, sizeof c);
    scene_set_name(c.name, sizeof c.name, name);
    c.type = SCENE_CAMERA_PERSPECTIVE;
    c.yfov = yfov, c.znear = znear, c.zfar = zfar;
    vec3 z = v3_norm(v3_sub(eye, target)); // the camera looks down its -Z
    vec3 x = v3_norm(v3_cross(up, z));
    BN_CHECKF(v3_len(x) > 0, "camera %s: up is parallel to the view direction", name);
    vec3 y = v3_cross(z, x);
    c.world_from_camera = m4_identity();
    v3_store(c.world_from_camera.m, x);
    v3_store(c.world_from_camera.m + 4, y);
    v3_store(c.world_from_camera.m + 8, z);
    v3_store(c.world_from_camera.m + 12, eye);
    return c;
}

void scene_builder_add_camera(scene_builder *b, const scene_camera *c)
{
    BN_CHECK(c->type == SCENE_CAMERA_PERSPECTIVE ? c->yfov > 0 && c->yfov < (float)M_PI && c->znear > 0 &&
                                                       (c->zfar == 0 || c->zfar > c->znear)
                                                 : c->xmag != 0 && c->ymag != 0 && c->zfar > c->znear);
    b->s.cameras = grow(b->s.cameras, &b->camera_cap, (uint64_t)b->s.camera_count + 1, sizeof *c);
    b->s.cameras[b->s.camera_count++] = *c;
}

void scene_builder_set_environment(scene_builder *b, const char *spec)
{
    scene_set_name(b->s.environment, sizeof b->s.environment, spec);
}
