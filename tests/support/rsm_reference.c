// The one-bounce reference of rsm_reference.h: quadrature cells, direct light with shadow rays, adaptive
// near-field splitting. Plain C on the CPU BVH (no Vulkan).
#include "rt/ray.h" // first: no FMA contraction in the offset arithmetic (rt/ray.h's contract)

#include "support/rsm_reference.h"

#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "core/util.h"
#include "shared.h"

#include "brdf_gltf.h"

static inline double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static inline void sub3(const double *a, const double *b, double *o) { o[0] = a[0] - b[0], o[1] = a[1] - b[1], o[2] = a[2] - b[2]; }
static inline void cross3(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1], o[1] = a[2] * b[0] - a[0] * b[2], o[2] = a[0] * b[1] - a[1] * b[0];
}
static inline vec3 to_v3(const double *a) { return v3((float)a[0], (float)a[1], (float)a[2]); }

int rsm_surface_of_prim(const scene *s, uint32_t prim)
{
    uint32_t idx = 3 * prim;
    int lo = 0, hi = (int)s->surface_count - 1;
    while (lo <= hi) { // surfaces tile the index array in order (scene_check)
        int mid = (lo + hi) / 2;
        const scene_surface *f = &s->surfaces[mid];
        if (idx < f->first_index) hi = mid - 1;
        else if (idx >= f->first_index + f->index_count) lo = mid + 1;
        else return mid;
    }
    return -1;
}

// Shadow ray from y (offset along the side normal n) towards light l: true when unoccluded.
static bool light_visible(const rsm_reference *ref, const scene_light *l, const double y[3], const double n[3])
{
    vec3 org = rt_offset_ray(to_v3(y), to_v3(n));
    if (l->type == SCENE_LIGHT_DIRECTIONAL)
        return !rt_any_hit(ref->desc.bvh, org, v3(-l->direction[0], -l->direction[1], -l->direction[2]), 0.0f, INFINITY);
    vec3 d = v3_sub(v3_load(l->position), org);
    return !rt_any_hit(ref->desc.bvh, org, d, 0.0f, 1.0f);
}

// KHR_lights_punctual irradiance, as shaders/lights.glsl (in double), times the shadow ray's verdict.
void rsm_reference_direct(const rsm_reference *ref, const double y[3], const double n[3], double E[3])
{
    E[0] = E[1] = E[2] = 0;
    for (uint32_t i = 0; i < ref->light_count; i++) {
        const scene_light *l = &ref->lights[i];
        double to[3], atten = 1;
        if (l->type == SCENE_LIGHT_DIRECTIONAL) {
            for (int k = 0; k < 3; k++) to[k] = -l->direction[k];
        } else {
            double d[3] = {l->position[0] - y[0], l->position[1] - y[1], l->position[2] - y[2]};
            double d2 = fmax(dot3(d, d), 1e-8), dist = sqrt(d2);
            for (int k = 0; k < 3; k++) to[k] = d[k] / dist;
            atten = 1.0 / d2;
            if (l->range > 0) {
                double r = dist / l->range, w = fmin(fmax(1.0 - r * r * r * r, 0.0), 1.0);
                atten *= w * w;
            }
            if (l->type == SCENE_LIGHT_SPOT) {
                double cd = -(l->direction[0] * to[0] + l->direction[1] * to[1] + l->direction[2] * to[2]);
                double ci = cos(l->inner_cone), co = cos(l->outer_cone), scale = 1.0 / fmax(0.001, ci - co);
                double a = fmin(fmax(cd * scale - co * scale, 0.0), 1.0);
                atten *= a * a;
            }
        }
        double c = dot3(n, to);
        if (c <= 0 || atten <= 0) continue;
        if (!light_visible(ref, l, y, n)) continue;
        for (int k = 0; k < 3; k++) E[k] += l->color[k] * l->intensity * atten * c;
    }
}

static bool grow(double **p, size_t per_cell, size_t cap)
{
    double *q = realloc(*p, cap * per_cell * sizeof(double));
    if (!q) return false;
    *p = q;
    return true;
}

bn_result rsm_reference_init(rsm_reference *ref, const rsm_reference_desc *desc)
{
    memset(ref, 0, sizeof *ref);
    ref->desc = *desc;
    if (!(ref->desc.cell_m > 0)) ref->desc.cell_m = 0.03;
    if (!(ref->desc.near_factor > 0)) ref->desc.near_factor = 5.0;
    if (!ref->desc.max_depth) ref->desc.max_depth = 8;
    if (!ref->desc.threads) ref->desc.threads = 2;
    const scene *s = desc->scene;
    for (uint32_t i = 0; i < s->light_count && ref->light_count < RSM_MAX_LIGHTS; i++) ref->lights[ref->light_count++] = s->lights[i];
    size_t cap = 0;
    double area_sum = 0;
    for (uint32_t prim = 0; prim < s->index_count / 3; prim++) {
        int surf = rsm_surface_of_prim(s, prim);
        if (surf < 0) continue;
        const scene_material *m = &s->materials[s->surfaces[surf].material];
        if (m->unlit) continue;
        double v[3][3];
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++) v[k][c] = s->positions[3 * s->indices[3 * prim + k] + c];
        double e1[3], e2[3], e3[3], nrm[3];
        sub3(v[1], v[0], e1), sub3(v[2], v[0], e2), sub3(v[2], v[1], e3);
        cross3(e1, e2, nrm);
        double len = sqrt(dot3(nrm, nrm));
        if (!(len > 0)) continue;
        for (int c = 0; c < 3; c++) nrm[c] /= len;
        double emax = fmax(sqrt(dot3(e1, e1)), fmax(sqrt(dot3(e2, e2)), sqrt(dot3(e3, e3))));
        uint32_t k = (uint32_t)ceil(emax / ref->desc.cell_m);
        if (k < 1) k = 1;
        if (k > 4096) {
            log_error("%s: triangle %u is %.3g m long: too many reference cells at %.3g m", s->name, prim, emax, ref->desc.cell_m);
            rsm_reference_finish(ref);
            return BN_EINPUT;
        }
        double rho[3] = {m->base_color[0], m->base_color[1], m->base_color[2]};
        for (uint32_t i = 0; i < k; i++)
            for (uint32_t j = 0; i + j < k; j++)
                for (int down = 0; down < 2; down++) {
                    if (down && i + j + 2 > k) continue;
                    uint32_t ij[3][2] = {{i, j}, {i + 1, j}, {i, j + 1}};
                    if (down) ij[0][0] = i + 1, ij[0][1] = j, ij[1][0] = i + 1, ij[1][1] = j + 1, ij[2][0] = i, ij[2][1] = j + 1;
                    double t[9], cen[3] = {0, 0, 0};
                    for (int p = 0; p < 3; p++)
                        for (int c = 0; c < 3; c++) {
                            t[3 * p + c] = v[0][c] + e1[c] * ij[p][0] / k + e2[c] * ij[p][1] / k;
                            cen[c] += t[3 * p + c] / 3;
                        }
                    double ef[3], eb[3] = {0, 0, 0}, back[3] = {-nrm[0], -nrm[1], -nrm[2]};
                    rsm_reference_direct(ref, cen, nrm, ef);
                    if (m->double_sided) rsm_reference_direct(ref, cen, back, eb);
                    if (ef[0] + ef[1] + ef[2] + eb[0] + eb[1] + eb[2] <= 0) continue;
                    if (ref->count == cap) {
                        cap = cap ? 2 * cap : 4096;
                        if (!grow(&ref->tri, 9, cap) || !grow(&ref->normal, 3, cap) || !grow(&ref->centroid, 3, cap) ||
                            !grow(&ref->area, 1, cap) || !grow(&ref->edge_len, 1, cap) || !grow(&ref->radiance, 6, cap) ||
                            !grow(&ref->albedo, 3, cap)) {
                            log_error("%s: out of memory for %zu reference cells", s->name, cap);
                            rsm_reference_finish(ref);
                            return BN_EFAIL;
                        }
                        uint8_t *ds = realloc(ref->double_sided, cap);
                        if (!ds) {
                            log_error("%s: out of memory for %zu reference cells", s->name, cap);
                            rsm_reference_finish(ref);
                            return BN_EFAIL;
                        }
                        ref->double_sided = ds;
                    }
                    size_t c = ref->count++;
                    memcpy(ref->tri + 9 * c, t, sizeof t);
                    memcpy(ref->normal + 3 * c, nrm, sizeof nrm);
                    memcpy(ref->centroid + 3 * c, cen, sizeof cen);
                    ref->area[c] = 0.5 * len / ((double)k * k);
                    ref->edge_len[c] = emax / k;
                    area_sum += ref->area[c];
                    for (int q = 0; q < 3; q++) {
                        ref->radiance[6 * c + q] = rho[q] / M_PI * ef[q];
                        ref->radiance[6 * c + 3 + q] = rho[q] / M_PI * eb[q];
                        ref->albedo[3 * c + q] = rho[q];
                        ref->reflected_flux[q] += M_PI * ref->area[c] * (ref->radiance[6 * c + q] + ref->radiance[6 * c + 3 + q]);
                    }
                    ref->double_sided[c] = m->double_sided;
                }
    }
    ref->edge = ref->count ? sqrt(2.0 * area_sum / (double)ref->count) : 0;
    return BN_OK;
}

void rsm_reference_finish(rsm_reference *ref)
{
    free(ref->tri);
    free(ref->normal);
    free(ref->centroid);
    free(ref->area);
    free(ref->edge_len);
    free(ref->radiance);
    free(ref->albedo);
    free(ref->double_sided);
    memset(ref, 0, sizeof *ref);
}


// Visibility between receiver x (normal n) and a point y on a cell (side normal ns facing x).
static bool mutually_visible(const rsm_reference *ref, const double x[3], const double n[3], const double y[3], const double ns[3])
{
    vec3 a = rt_offset_ray(to_v3(x), to_v3(n)), b = rt_offset_ray(to_v3(y), to_v3(ns));
    return !rt_any_hit(ref->desc.bvh, a, v3_sub(b, a), 0.0f, 1.0f);
}

// One cell's contribution, split into four while it is near x. L holds front and back radiance (6 doubles).
// The glossy receiver's weight of light arriving from direction d (unit, towards the light): f(l, v) per channel, or 1
// (Lambert: the caller sums irradiance). brdf_gltf.h's float BRDF; the frame is any tangent (isotropic materials).
static void receiver_weight(const rsm_reference_gltf *g, const double n[3], const double d[3], double w[3])
{
    if (!g) {
        w[0] = w[1] = w[2] = 1;
        return;
    }
    double t[3] = {fabs(n[0]) > 0.9 ? 0 : 1, fabs(n[0]) > 0.9 ? 1 : 0, 0}, b[3];
    double tn = dot3(t, n);
    for (int c = 0; c < 3; c++) t[c] -= n[c] * tn;
    double tl = sqrt(dot3(t, t));
    for (int c = 0; c < 3; c++) t[c] /= tl;
    cross3(n, t, b);
    bg_material m = {.base = {(float)g->base[0], (float)g->base[1], (float)g->base[2]}, .metallic = g->metallic,
                     .roughness = g->roughness, .anisotropy = 0, .aniso_cos = 1, .aniso_sin = 0};
    bg_v3 l = {(float)dot3(d, t), (float)dot3(d, b), (float)dot3(d, n)};
    bg_v3 v = {(float)dot3(g->view, t), (float)dot3(g->view, b), (float)dot3(g->view, n)};
    bg_v3 f = bg_eval(m, l, v);
    w[0] = f.x, w[1] = f.y, w[2] = f.z;
}

static void cell_term(const rsm_reference *ref, const double x[3], const double n[3], const rsm_reference_gltf *gr, const double *t,
                      const double *nc, double area, double edge, const double *L, const double *rho, bool double_sided, int depth,
                      double E[3])
{
    double y[3], d[3];
    for (int c = 0; c < 3; c++) y[c] = (t[c] + t[3 + c] + t[6 + c]) / 3;
    sub3(y, x, d);
    double d2 = dot3(d, d), dist = sqrt(d2);
    if (depth < ref->desc.max_depth && dist < ref->desc.near_factor * edge) {
        // Nothing to refine where the whole cell lies on or below the receiver's tangent plane (cos theta_x <= 0
        // at every point of it), or the receiver lies in the cell's plane (cos theta_c = 0 at every point).
        double below = 0, plane = 0;
        for (int k = 0; k < 3; k++) {
            double v[3];
            sub3(t + 3 * k, x, v);
            below = fmax(below, dot3(n, v));
        }
        plane = fabs(dot3(nc, d));
        if (below <= 1e-12 * edge || plane <= 1e-12 * edge) return;
        double m[3][3], kids[4][9];
        for (int c = 0; c < 3; c++) {
            m[0][c] = 0.5 * (t[c] + t[3 + c]);     // ab
            m[1][c] = 0.5 * (t[3 + c] + t[6 + c]); // bc
            m[2][c] = 0.5 * (t[6 + c] + t[c]);     // ca
        }
        const double *A = t, *B = t + 3, *C = t + 6;
        const double *tris[4][3] = {{A, m[0], m[2]}, {m[0], B, m[1]}, {m[2], m[1], C}, {m[0], m[1], m[2]}};
        for (int k = 0; k < 4; k++) {
            double cen[3] = {0, 0, 0};
            for (int p = 0; p < 3; p++)
                for (int c = 0; c < 3; c++) kids[k][3 * p + c] = tris[k][p][c], cen[c] += tris[k][p][c] / 3;
            double ef[3], eb[3] = {0, 0, 0}, back[3] = {-nc[0], -nc[1], -nc[2]}, Lk[6];
            rsm_reference_direct(ref, cen, nc, ef);
            if (double_sided) rsm_reference_direct(ref, cen, back, eb);
            for (int q = 0; q < 3; q++) Lk[q] = rho[q] / M_PI * ef[q], Lk[3 + q] = rho[q] / M_PI * eb[q];
            cell_term(ref, x, n, gr, kids[k], nc, 0.25 * area, 0.5 * edge, Lk, rho, double_sided, depth + 1, E);
        }
        return;
    }
    if (!(dist > 0)) return;
    double cx = dot3(n, d) / dist;
    if (cx <= 0) return;
    double cc = -dot3(nc, d) / dist;
    const double *Ls = L;
    double ns[3] = {nc[0], nc[1], nc[2]};
    if (cc < 0) {
        if (!double_sided) return;
        cc = -cc, Ls = L + 3;
        for (int c = 0; c < 3; c++) ns[c] = -ns[c];
    }
    if (Ls[0] + Ls[1] + Ls[2] <= 0) return;
    if (ref->desc.visibility && !mutually_visible(ref, x, n, y, ns)) return;
    double g = area * cx * cc / d2, w[3], dir[3] = {d[0] / dist, d[1] / dist, d[2] / dist};
    receiver_weight(gr, n, dir, w);
    for (int q = 0; q < 3; q++) E[q] += Ls[q] * g * w[q];
}

void rsm_reference_irradiance(const rsm_reference *ref, const double x[3], const double n[3], double E[3])
{
    rsm_reference_radiance_gltf(ref, x, n, NULL, E);
}

void rsm_reference_radiance_gltf(const rsm_reference *ref, const double x[3], const double n[3], const rsm_reference_gltf *gr,
                                 double E[3])
{
    E[0] = E[1] = E[2] = 0;
    double nf2 = ref->desc.near_factor * ref->desc.near_factor;
    for (size_t c = 0; c < ref->count; c++) {
        const double *y = ref->centroid + 3 * c;
        double d[3] = {y[0] - x[0], y[1] - x[1], y[2] - x[2]};
        double d2 = dot3(d, d), cx = dot3(n, d);
        if (d2 < nf2 * ref->edge_len[c] * ref->edge_len[c] || ref->desc.visibility) {
            cell_term(ref, x, n, gr, ref->tri + 9 * c, ref->normal + 3 * c, ref->area[c], ref->edge_len[c], ref->radiance + 6 * c,
                      ref->albedo + 3 * c, ref->double_sided[c], 0, E);
            continue;
        }
        // The far field, inline: midpoint rule on the cell.
        if (cx <= 0) continue;
        double cc = -dot3(ref->normal + 3 * c, d);
        const double *L = ref->radiance + 6 * c;
        if (cc < 0) {
            if (!ref->double_sided[c]) continue;
            cc = -cc, L += 3;
        }
        double g = ref->area[c] * cx * cc / (d2 * d2), w[3], dist = sqrt(d2), dir[3] = {d[0] / dist, d[1] / dist, d[2] / dist};
        receiver_weight(gr, n, dir, w);
        E[0] += L[0] * g * w[0], E[1] += L[1] * g * w[1], E[2] += L[2] * g * w[2];
    }
}

bn_result rsm_receivers_from_camera(const scene *s, const rt_bvh *bvh, const render_camera *cam, rsm_receivers *out)
{
    memset(out, 0, sizeof *out);
    size_t n = (size_t)cam->width * cam->height;
    out->width = cam->width, out->height = cam->height;
    out->camera[0] = cam->position.x, out->camera[1] = cam->position.y, out->camera[2] = cam->position.z;
    out->position = bn_try_alloc(3 * n, sizeof(double), "receivers");
    out->normal = bn_try_alloc(3 * n, sizeof(double), "receivers");
    out->surface = bn_try_alloc(n, sizeof(int32_t), "receivers");
    if (!out->position || !out->normal || !out->surface) {
        rsm_receivers_free(out);
        return BN_EFAIL;
    }
    for (uint32_t py = 0; py < cam->height; py++)
        for (uint32_t px = 0; px < cam->width; px++) {
            size_t i = (size_t)py * cam->width + px;
            out->surface[i] = -1;
            vec3 o, d;
            camera_pixel_ray(cam, (float)px, (float)py, &o, &d);
            rt_hit h;
            if (!rt_closest_hit(bvh, o, d, 0.0f, INFINITY, &h)) continue;
            vec3 p = rt_hit_point(bvh, &h), gn = rt_prim_normal(bvh, h.prim);
            int surf = rsm_surface_of_prim(s, h.prim);
            if (surf < 0) continue;
            const scene_material *m = &s->materials[s->surfaces[surf].material];
            bool front = v3_dot(gn, d) < 0;
            if (m->unlit || (!front && !m->double_sided)) continue; // the G-buffer culls single-sided back faces
            // A hit on a triangle's boundary may lie exactly on an edge where another surface meets this one (a
            // wall's foot on the floor): there the integrand's limit and its value differ (the other surface's
            // cells are seen edge-on, cos = 0), so such measure-zero receivers are left out.
            if (fminf(h.u, fminf(h.v, 1.0f - h.u - h.v)) < 1e-5f) continue;
            if (!front) gn = v3_scale(gn, -1);
            out->position[3 * i] = p.x, out->position[3 * i + 1] = p.y, out->position[3 * i + 2] = p.z;
            out->normal[3 * i] = gn.x, out->normal[3 * i + 1] = gn.y, out->normal[3 * i + 2] = gn.z;
            out->surface[i] = surf;
        }
    return BN_OK;
}

void rsm_receivers_free(rsm_receivers *r)
{
    free(r->position);
    free(r->normal);
    free(r->surface);
    memset(r, 0, sizeof *r);
}

typedef struct job {
    const rsm_reference *ref;
    const rsm_receivers *rcv;
    double *E;
    atomic_size_t next, done;
} job;

static void *worker(void *arg)
{
    job *j = arg;
    size_t n = (size_t)j->rcv->width * j->rcv->height;
    for (;;) {
        size_t i = atomic_fetch_add(&j->next, 1);
        if (i >= n) break;
        double *E = j->E + 3 * i;
        E[0] = E[1] = E[2] = 0;
        if (j->rcv->surface[i] >= 0) rsm_reference_irradiance(j->ref, j->rcv->position + 3 * i, j->rcv->normal + 3 * i, E);
        atomic_fetch_add(&j->done, 1);
    }
    return NULL;
}

bn_result rsm_reference_image(const rsm_reference *ref, const rsm_receivers *rcv, double *E)
{
    job j = {.ref = ref, .rcv = rcv, .E = E};
    atomic_init(&j.next, 0);
    atomic_init(&j.done, 0);
    uint32_t nt = ref->desc.threads > 16 ? 16 : ref->desc.threads;
    pthread_t th[16];
    uint32_t started = 0;
    for (uint32_t t = 1; t < nt; t++)
        if (pthread_create(&th[started], NULL, worker, &j) == 0) started++;
    size_t n = (size_t)rcv->width * rcv->height;
    progress p;
    progress_begin(&p, "rsm reference", n);
    // The calling thread works too, and reports progress between its receivers.
    for (;;) {
        size_t i = atomic_fetch_add(&j.next, 1);
        if (i >= n) break;
        double *e = E + 3 * i;
        e[0] = e[1] = e[2] = 0;
        if (rcv->surface[i] >= 0) rsm_reference_irradiance(ref, rcv->position + 3 * i, rcv->normal + 3 * i, e);
        atomic_fetch_add(&j.done, 1);
        progress_update(&p, atomic_load(&j.done));
    }
    for (uint32_t t = 0; t < started; t++) pthread_join(th[t], NULL);
    progress_end(&p);
    return BN_OK;
}
