// PRT glossy transport for the glTF BRDF: tables, the per-vertex estimator and the threaded bake (prt_glossy_gltf.h
// has the derivation).
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#include "brdf_gltf.h"
#include "core/hash.h"
#include "core/util.h"
#include "prt/prt_glossy_gltf.h"
#include "rt/ray.h"

// Outgoing quadrature points per angle (header: about 24 per lobe width, clamped).
static int lobe_points(float roughness)
{
    double a = fmax((double)roughness * roughness, BG_ALPHA_MIN);
    double n = ceil(24.0 / a);
    return n < 64 ? 64 : n > 256 ? 256 : (int)n;
}

// Solves A x = b in place (b becomes x) for a symmetric positive definite n x n A (Cholesky, A overwritten).
static void cholesky_solve(int n, double *a, double *b)
{
    for (int j = 0; j < n; j++) {
        double d = a[j * n + j];
        for (int k = 0; k < j; k++) d -= a[j * n + k] * a[j * n + k];
        a[j * n + j] = sqrt(d);
        for (int i = j + 1; i < n; i++) {
            double v = a[i * n + j];
            for (int k = 0; k < j; k++) v -= a[i * n + k] * a[j * n + k];
            a[i * n + j] = v / a[j * n + j];
        }
    }
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < i; k++) b[i] -= a[i * n + k] * b[k];
        b[i] /= a[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        for (int k = i + 1; k < n; k++) b[i] -= a[k * n + i] * b[k];
        b[i] /= a[i * n + i];
    }
}

// The fit (prt_glossy_gltf.h "The outgoing fit") from the weighted projections in g (node k, corner c at
// g + c cstride + k kstride, entries q) and the grid's weighted Gram matrix h (functions qs[0 .. nq)), per node and corner.
static void lobe_fit(double *g, size_t cstride, size_t kstride, int nq, const int *qs, const double *h)
{
    double sgn[PRT_GLTF_MAX_NK];
    for (int p = 0; p < nq; p++) {
        int l = (int)floor(sqrt((double)qs[p])), m = qs[p] - l * (l + 1);
        sgn[p] = (l + m) % 2 ? -1 : 1; // l + m >= 0, and of the parity of l + |m|
    }
    for (int c = 0; c < 4; c++)
        for (int k = 0; k < PRT_GLTF_MU; k++) {
            double a[PRT_GLTF_MAX_NK * PRT_GLTF_MAX_NK], x[PRT_GLTF_MAX_NK], *gk = g + c * cstride + k * kstride;
            for (int p = 0; p < nq; p++) {
                for (int q = 0; q < nq; q++) a[p * nq + q] = (1 + PRT_GLTF_BELOW * sgn[p] * sgn[q]) * h[p * nq + q];
                x[p] = (1 + PRT_GLTF_BELOW * sgn[p]) * gk[qs[p]];
            }
            cholesky_solve(nq, a, x);
            for (int p = 0; p < nq; p++) gk[qs[p]] = x[p];
        }
}

// The outgoing quadrature of one roughness: n x n (phi_o in [0, pi], doubled: isotropic) or n x 2n points (full,
// phi_o in [0, 2 pi): anisotropic), their weights (times mu_o^P for the fit), directions and SH, and the functions
// qs[0 .. nq) the tables hold (m >= 0 only, or all L^2 when full).
typedef struct lobe_quad {
    int nk, nq, qs[PRT_GLTF_MAX_NK];
    size_t np;
    double *y, *w;
    bg_v3 *o;
} lobe_quad;

static void quad_init(lobe_quad *qd, float roughness, int order, bool fit, bool full)
{
    int n = lobe_points(roughness), nph = full ? 2 * n : n;
    qd->nk = order * order, qd->nq = 0;
    for (int l = 0; l < order; l++)
        for (int m = full ? -l : 0; m <= l; m++) qd->qs[qd->nq++] = sh_index(l, m); // G0 has no m < 0 part (header)
    qd->np = (size_t)n * nph;
    qd->y = malloc(sizeof(double) * qd->np * qd->nk), qd->w = malloc(sizeof(double) * qd->np), qd->o = malloc(sizeof(bg_v3) * qd->np);
    BN_CHECK(qd->y && qd->w && qd->o);
    double dth = M_PI / 2 / n, dph = M_PI / n;
    for (int a = 0; a < n; a++)
        for (int b = 0; b < nph; b++) {
            size_t p = (size_t)a * nph + b;
            double th = (a + 0.5) * dth, ph = (b + 0.5) * dph;
            double d[3] = {sin(th) * cos(ph), sin(th) * sin(ph), cos(th)};
            qd->o[p] = BG_V3((float)d[0], (float)d[1], (float)d[2]);
            qd->w[p] = (full ? 1.0 : 2.0) * sin(th) * dth * dph; // isotropic: phi_o in [0, pi], doubled: f is even in phi_o
            if (fit) qd->w[p] *= pow(d[2], PRT_GLTF_FIT_POWER);
            sh_eval_d(order, d, qd->y + p * qd->nk);
        }
}

static void quad_free(lobe_quad *qd) { free(qd->y), free(qd->w), free(qd->o); }

// The weighted projections of the four corners' f(w', .) at every mu node (w' in the x-z plane) into g (strides
// as lobe_fit's); mats: the corners with the roughness (and, anisotropic, the strength and direction) set.
static void quad_project(const lobe_quad *qd, const bg_material mats[4], double *g, size_t cstride, size_t kstride)
{
    for (int k = 0; k < PRT_GLTF_MU; k++) {
        double mu = (k + 0.5) / PRT_GLTF_MU;
        bg_v3 wi = BG_V3((float)sqrt(1 - mu * mu), 0.0f, (float)mu);
        for (size_t p = 0; p < qd->np; p++)
            for (int c = 0; c < 4; c++) {
                double f = bg_eval(mats[c], wi, qd->o[p]).x * qd->w[p];
                if (f == 0) continue;
                double *gk = g + c * cstride + k * kstride;
                for (int q = 0; q < qd->nq; q++) gk[qd->qs[q]] += f * qd->y[p * qd->nk + qd->qs[q]];
            }
    }
}

// The weighted Gram matrix h[a][b] = sum_p w_p Y_qs[a] Y_qs[b] of the quadrature.
static void quad_gram(const lobe_quad *qd, double *h)
{
    int nq = qd->nq;
    memset(h, 0, sizeof(double) * nq * nq);
    for (size_t p = 0; p < qd->np; p++)
        for (int a = 0; a < nq; a++)
            for (int b = 0; b < nq; b++) h[a * nq + b] += qd->w[p] * qd->y[p * qd->nk + qd->qs[a]] * qd->y[p * qd->nk + qd->qs[b]];
}

// The four (base, metallic) corners of a roughness (header: f is bilinear in them).
static void corner_materials(float roughness, bg_material mats[4])
{
    for (int c = 0; c < 4; c++) {
        float base = (float)(c >> 1);
        mats[c] = (bg_material){.base = BG_V3(base, base, base), .metallic = (float)(c & 1), .roughness = roughness, .aniso_cos = 1};
    }
}

void prt_gltf_lobe_build(float roughness, int order, bool fit, prt_gltf_lobe *out)
{
    memset(out, 0, sizeof *out);
    out->roughness = roughness, out->order = order;
    lobe_quad qd;
    quad_init(&qd, roughness, order, fit, false);
    bg_material mats[4];
    corner_materials(roughness, mats);
    size_t cs = PRT_GLTF_MU * PRT_GLTF_MAX_NK, ks = PRT_GLTF_MAX_NK;
    quad_project(&qd, mats, &out->g[0][0][0], cs, ks);
    if (fit) {
        double h[PRT_GLTF_MAX_NK * PRT_GLTF_MAX_NK];
        quad_gram(&qd, h);
        lobe_fit(&out->g[0][0][0], cs, ks, qd.nq, qd.qs, h);
    }
    quad_free(&qd);
}

void prt_gltf_alobe_build(float roughness, float strength, int order, bool fit, prt_gltf_alobe *out)
{
    memset(out, 0, sizeof *out);
    out->roughness = roughness, out->strength = strength, out->order = order;
    lobe_quad qd;
    quad_init(&qd, roughness, order, fit, true);
    double h[PRT_GLTF_MAX_NK * PRT_GLTF_MAX_NK];
    if (fit) quad_gram(&qd, h);
    size_t cs = (size_t)PRT_GLTF_MU * PRT_GLTF_PHI * PRT_GLTF_MAX_NK, ks = (size_t)PRT_GLTF_PHI * PRT_GLTF_MAX_NK;
    for (int j = 0; j < PRT_GLTF_PHI; j++) {
        double pa = M_PI * j / PRT_GLTF_PHI; // w's azimuth from the anisotropy direction; the direction at -pa in F
        bg_material mats[4];
        corner_materials(roughness, mats);
        for (int c = 0; c < 4; c++)
            mats[c].anisotropy = strength, mats[c].aniso_cos = (float)cos(pa), mats[c].aniso_sin = (float)-sin(pa);
        quad_project(&qd, mats, &out->g[0][0][j][0], cs, ks);
        if (fit) lobe_fit(&out->g[0][0][j][0], cs, ks, qd.nq, qd.qs, h);
    }
    quad_free(&qd);
}

void prt_gltf_alobe_from_iso(const prt_gltf_lobe *iso, prt_gltf_alobe *out)
{
    out->roughness = iso->roughness, out->strength = 0, out->order = iso->order;
    for (int c = 0; c < 4; c++)
        for (int k = 0; k < PRT_GLTF_MU; k++)
            for (int j = 0; j < PRT_GLTF_PHI; j++) memcpy(out->g[c][k][j], iso->g[c][k], sizeof iso->g[c][k]);
}

static float clamp01(float x) { return x < 0 ? 0 : x > 1 ? 1 : x; }

void prt_gltf_lobe_mix(const prt_gltf_lobe *a, const prt_gltf_lobe *b, double w, prt_gltf_lobe *out)
{
    out->roughness = (float)((1 - w) * a->roughness + w * b->roughness), out->order = a->order;
    for (int c = 0; c < 4; c++)
        for (int k = 0; k < PRT_GLTF_MU; k++)
            for (int q = 0; q < PRT_GLTF_MAX_NK; q++) out->g[c][k][q] = (1 - w) * a->g[c][k][q] + w * b->g[c][k][q];
}

// The grid cell of a roughness: tables k and k + 1, weight w of k + 1.
int prt_gltf_rough_cell(float r, double *w)
{
    double u = clamp01(r) * PRT_GLTF_ROUGH_STEPS;
    int k = (int)floor(u);
    k = k > PRT_GLTF_ROUGH_STEPS - 1 ? PRT_GLTF_ROUGH_STEPS - 1 : k;
    *w = u - k;
    return k;
}

void prt_gltf_lobe_for(float roughness, int order, bool fit, prt_gltf_lobe *out)
{
    double w;
    int k = prt_gltf_rough_cell(roughness, &w);
    prt_gltf_lobe *hi = malloc(sizeof *hi);
    BN_CHECK(hi);
    prt_gltf_lobe_build((float)k / PRT_GLTF_ROUGH_STEPS, order, fit, out);
    prt_gltf_lobe_build((float)(k + 1) / PRT_GLTF_ROUGH_STEPS, order, fit, hi);
    prt_gltf_lobe_mix(out, hi, w, out);
    free(hi);
}

bn_result prt_gltf_vertex_materials(const scene *s, const prt_mesh *m, float *out)
{
    for (uint32_t i = 0; i < m->surface_count; i++) {
        const scene_surface *sf = &m->surfaces[i];
        const scene_material *mat = prt_surface_material(s, m, i);
        if (!mat) return BN_EINPUT;
        int ti = mat->metallic_roughness_texture;
        const scene_texture *tex = ti >= 0 && (uint32_t)ti < s->texture_count ? &s->textures[ti] : NULL;
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
            float mr[3] = {1, 1, 1}, uv[2];
            if (tex) {
                scene_uv_apply(&mat->uv[SCENE_TEX_METALLIC_ROUGHNESS], m->texcoords + 2 * v, m->texcoords + 2 * v, uv);
                prt_texture_sample(tex, uv[0], uv[1], false, mr); // glTF: roughness in G, metallic in B, linear
            }
            for (int c = 0; c < 3; c++) out[5 * (size_t)v + c] = m->albedo_exponent[4 * (size_t)v + c];
            out[5 * (size_t)v + 3] = clamp01(mat->metallic * mr[2]);
            out[5 * (size_t)v + 4] = clamp01(mat->roughness * mr[1]);
        }
    }
    return BN_OK;
}

uint64_t prt_gltf_brdf_key(int order, const float *mat, const float *an, uint32_t vertex_count)
{
    double params[4] = {PRT_GLTF_MU, PRT_GLTF_ROUGH_STEPS, PRT_GLTF_FIT_POWER, PRT_GLTF_BELOW};
    uint64_t h = hash64(HASH64_INIT, params, sizeof params);
    for (int k = 0; k <= PRT_GLTF_ROUGH_STEPS; k++) h = hash64_u64(h, (uint64_t)lobe_points((float)k / PRT_GLTF_ROUGH_STEPS));
    h = hash64_u64(h, (uint64_t)order);
    prt_gltf_lobe *fp = malloc(sizeof *fp); // the roughness-1 table: 64^2 outgoing points, cheap
    BN_CHECK(fp);
    prt_gltf_lobe_build(1.0f, order, true, fp);
    h = hash64(h, fp->g, sizeof fp->g);
    free(fp);
    h = hash64_u64(h, vertex_count);
    h = hash64(h, mat, sizeof(float) * 5 * (size_t)vertex_count);
    if (prt_gltf_any_aniso(an, vertex_count)) { // only then: scenes without anisotropy keep their key
        double ap[3] = {PRT_GLTF_PHI, PRT_GLTF_ANISO_STEPS, 2 /* the anisotropic tables' layout version */};
        h = hash64(h, ap, sizeof ap);
        h = hash64(h, an, sizeof(float) * PRT_GLTF_ANISO_FLOATS * (size_t)vertex_count);
    }
    return h ? h : 1; // 0 means "not the glTF BRDF"
}

bn_result prt_gltf_brdf_key_of(const scene *s, const prt_mesh *m, int order, uint64_t *key)
{
    size_t nv = m->vertex_count ? m->vertex_count : 1;
    float *mat = malloc(sizeof(float) * 5 * nv), *an = malloc(sizeof(float) * PRT_GLTF_ANISO_FLOATS * nv);
    bn_result r = mat && an ? prt_gltf_vertex_materials(s, m, mat) : BN_EFAIL;
    if (!r) r = prt_gltf_vertex_aniso(s, m, an);
    if (!r) *key = prt_gltf_brdf_key(order, mat, an, m->vertex_count);
    free(mat), free(an);
    return r;
}

void prt_gltf_frame(const double n[3], double t[3], double b[3])
{
    double a[3] = {fabs(n[0]) > 0.9 ? 0 : 1, fabs(n[0]) > 0.9 ? 1 : 0, 0};
    double d = a[0] * n[0] + a[1] * n[1];
    for (int c = 0; c < 3; c++) t[c] = a[c] - d * n[c];
    double l = sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    for (int c = 0; c < 3; c++) t[c] /= l;
    b[0] = n[1] * t[2] - n[2] * t[1], b[1] = n[2] * t[0] - n[0] * t[2], b[2] = n[0] * t[1] - n[1] * t[0];
}

// G^loc(w) for the per-vertex tables P (the part without base colour) and Q (the base colour's coefficient) at
// mu = n.w, turned about z to the direction's azimuth (cphi, sphi).
static void lobe_at(int order, const double (*P)[PRT_GLTF_MAX_NK], const double (*Q)[PRT_GLTF_MAX_NK], double mu, double cphi,
                    double sphi, double *gp, double *gq)
{
    double u = mu * PRT_GLTF_MU - 0.5;
    int k0 = (int)floor(u);
    k0 = k0 < 0 ? 0 : k0 > PRT_GLTF_MU - 2 ? PRT_GLTF_MU - 2 : k0;
    double fr = u - k0;
    fr = fr < 0 ? 0 : fr > 1 ? 1 : fr;
    double cm = 1, sm = 0;
    for (int m = 0; m < order; m++) {
        if (m > 0) {
            double c2 = cm * cphi - sm * sphi;
            sm = sm * cphi + cm * sphi, cm = c2;
        }
        for (int l = m; l < order; l++) {
            int q = sh_index(l, m);
            double p = (1 - fr) * P[k0][q] + fr * P[k0 + 1][q], g = (1 - fr) * Q[k0][q] + fr * Q[k0 + 1][q];
            if (m == 0) {
                gp[q] = p, gq[q] = g;
                continue;
            }
            gp[q] = p * cm, gq[q] = g * cm;
            gp[sh_index(l, -m)] = p * sm, gq[sh_index(l, -m)] = g * sm;
        }
    }
}

void prt_gltf_vertex_finish(const double n[3], const float mat[5], uint32_t rays, int order, const double *ap, const double *aq,
                            double *out)
{
    int nk = order * order;
    double t[3], b[3];
    prt_gltf_frame(n, t, b);
    // Local outgoing index q to the world frame: world = R local, R's columns t, b, n.
    double R[3][3] = {{t[0], b[0], n[0]}, {t[1], b[1], n[1]}, {t[2], b[2], n[2]}}, scale = M_PI / rays;
    sh_rotation rot;
    sh_rotation_init(&rot, order, R);
    for (int i = 0; i < nk; i++) {
        sh_coeffs c;
        sh_coeffs_zero(&c, order);
        for (int q = 0; q < nk; q++)
            for (int ch = 0; ch < 3; ch++) c.c[q][ch] = scale * (ap[q * nk + i] + mat[ch] * aq[q * nk + i]);
        sh_rotation_apply(&rot, &c, &c);
        for (int j = 0; j < nk; j++)
            for (int ch = 0; ch < 3; ch++) out[((size_t)j * nk + i) * 3 + ch] = c.c[j][ch];
    }
}

void prt_gltf_vertex_sums(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, uint32_t vertex, prt_gltf_lobe_fn lobe,
                          const void *arg, double n[3], double *ap, double *aq)
{
    int L = s->order, nk = L * L;
    vec3 nf = v3_load(m->normals + 3 * (size_t)vertex), org = rt_offset_ray(v3_load(m->positions + 3 * (size_t)vertex), nf);
    double t[3], b[3];
    n[0] = nf.x, n[1] = nf.y, n[2] = nf.z;
    prt_gltf_frame(n, t, b);
    memset(ap, 0, sizeof(double) * nk * nk), memset(aq, 0, sizeof(double) * nk * nk);
    uint32_t sx, sy;
    prt_strata(s->rays, &sx, &sy);
    for (uint32_t si = 0; si < s->rays; si++) {
        vec3 w = prt_direction(s->seed, vertex, si, sx, sy, nf);
        if (rt_any_hit(bvh, org, w, 0.0f, INFINITY)) continue;
        double wd[3] = {w.x, w.y, w.z}, yw[PRT_GLTF_MAX_NK], gp[PRT_GLTF_MAX_NK], gq[PRT_GLTF_MAX_NK];
        double mu = wd[0] * n[0] + wd[1] * n[1] + wd[2] * n[2];
        if (!(mu > 0)) continue;
        double x = wd[0] * t[0] + wd[1] * t[1] + wd[2] * t[2], y = wd[0] * b[0] + wd[1] * b[1] + wd[2] * b[2], r = sqrt(x * x + y * y);
        sh_eval_d(L, wd, yw);
        lobe(arg, mu, r > 0 ? x / r : 1, r > 0 ? y / r : 0, gp, gq);
        for (int q = 0; q < nk; q++)
            for (int i = 0; i < nk; i++) ap[q * nk + i] += gp[q] * yw[i], aq[q * nk + i] += gq[q] * yw[i];
    }
}

typedef struct iso_lobe {
    int order;
    double P[PRT_GLTF_MU][PRT_GLTF_MAX_NK], Q[PRT_GLTF_MU][PRT_GLTF_MAX_NK];
} iso_lobe;

static void iso_lobe_at(const void *arg, double mu, double cphi, double sphi, double *gp, double *gq)
{
    const iso_lobe *l = arg;
    lobe_at(l->order, l->P, l->Q, mu, cphi, sphi, gp, gq);
}

void prt_gltf_bake_vertex(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, const float mat[5], const prt_gltf_lobe *lobe,
                          uint32_t vertex, double *out)
{
    int L = s->order, nk = L * L;
    static _Thread_local iso_lobe l;
    static _Thread_local double ap[PRT_GLTF_MAX_NK * PRT_GLTF_MAX_NK], aq[PRT_GLTF_MAX_NK * PRT_GLTF_MAX_NK];
    double mt = mat[3], n[3];
    l.order = L;
    for (int k = 0; k < PRT_GLTF_MU; k++)
        for (int q = 0; q < nk; q++) {
            l.P[k][q] = (1 - mt) * lobe->g[0][k][q] + mt * lobe->g[1][k][q];
            l.Q[k][q] = (1 - mt) * (lobe->g[2][k][q] - lobe->g[0][k][q]) + mt * (lobe->g[3][k][q] - lobe->g[1][k][q]);
        }
    prt_gltf_vertex_sums(m, bvh, s, vertex, iso_lobe_at, &l, n, ap, aq);
    prt_gltf_vertex_finish(n, mat, s->rays, L, ap, aq, out);
}

// ---- the threaded bake ----------------------------------------------------------------------------------------
typedef struct bake_job {
    const prt_mesh *m;
    const prt_settings *s;
    rt_bvh bvh;
    const float *mat, *an; // an: NULL or PRT_GLTF_ANISO_FLOATS per vertex
    prt_gltf_lobe *lobes[PRT_GLTF_ROUGH_STEPS + 1];
    int keys[PRT_GLTF_ROUGH_STEPS + 1], key_count, order;
    prt_gltf_alobe *atab[PRT_GLTF_ATABLES];
    int akeys[PRT_GLTF_ATABLES], akey_count;
    atomic_uint next;
    int phase; // 0: tables, 1: vertices, 2: anisotropic tables
    float *glossy;
} bake_job;


#define BLOCK 16u
static void *bake_thread(void *arg)
{
    bake_job *j = arg;
    size_t ng = prt_glossy_floats(j->order, 3);
    double *acc = malloc(sizeof(double) * ng);
    prt_gltf_lobe *mix = malloc(sizeof *mix);
    BN_CHECK(acc && mix);
    for (;;) {
        unsigned first = atomic_fetch_add(&j->next, j->phase == 1 ? BLOCK : 1u);
        if (j->phase == 0) {
            if (first >= (unsigned)j->key_count) break;
            int k = j->keys[first];
            prt_gltf_lobe_build((float)k / PRT_GLTF_ROUGH_STEPS, j->order, true, j->lobes[k]);
            continue;
        }
        if (j->phase == 2) {
            if (first >= (unsigned)j->akey_count) break;
            int k = j->akeys[first], kr = k / (PRT_GLTF_ANISO_STEPS + 1), ks = k % (PRT_GLTF_ANISO_STEPS + 1);
            prt_gltf_alobe_build((float)kr / PRT_GLTF_ROUGH_STEPS, (float)sqrt((double)ks / PRT_GLTF_ANISO_STEPS), j->order, true, j->atab[k]);
            continue;
        }
        if (first >= j->m->vertex_count) break;
        for (uint32_t v = first; v < first + BLOCK && v < j->m->vertex_count; v++) {
            if (j->an && j->an[PRT_GLTF_ANISO_FLOATS * (size_t)v] > 0) {
                int idx[4];
                double tw[4];
                const float *mv = j->mat + 5 * (size_t)v, *av = j->an + PRT_GLTF_ANISO_FLOATS * (size_t)v;
                prt_gltf_aniso_tables_of(mv[4], av[0], idx, tw);
                const prt_gltf_alobe *tab[4] = {j->atab[idx[0]], j->atab[idx[1]], j->atab[idx[2]], j->atab[idx[3]]};
                prt_gltf_bake_vertex_aniso(j->m, &j->bvh, j->s, mv, av, tab, tw, v, acc);
                for (size_t e = 0; e < ng; e++) j->glossy[(size_t)v * ng + e] = (float)acc[e];
                continue;
            }
            double w;
            int k = prt_gltf_rough_cell(j->mat[5 * (size_t)v + 4], &w);
            prt_gltf_lobe_mix(j->lobes[k], j->lobes[k + 1], w, mix);
            prt_gltf_bake_vertex(j->m, &j->bvh, j->s, j->mat + 5 * (size_t)v, mix, v, acc);
            for (size_t e = 0; e < ng; e++) j->glossy[(size_t)v * ng + e] = (float)acc[e];
        }
    }
    free(acc), free(mix);
    return NULL;
}

static void run_phase(bake_job *j, int phase, uint32_t threads)
{
    j->phase = phase;
    atomic_store(&j->next, 0u);
    pthread_t th[256];
    uint32_t started = 0;
    for (; started < threads; started++)
        if (pthread_create(&th[started], NULL, bake_thread, j) != 0) break;
    if (started == 0) bake_thread(j); // no thread could start: this one does it all
    for (uint32_t t = 0; t < started; t++) pthread_join(th[t], NULL);
}

// The grid tables some vertex needs into j->lobes (keys, key_count), built on nt threads.
static bn_result build_tables(bake_job *j, const float *mat, uint32_t vertex_count, uint32_t nt)
{
    for (uint32_t v = 0; v < vertex_count; v++) {
        double w;
        int k0 = prt_gltf_rough_cell(mat[5 * (size_t)v + 4], &w);
        for (int k = k0; k <= k0 + 1; k++) {
            if (j->lobes[k]) continue;
            if (!(j->lobes[k] = malloc(sizeof(prt_gltf_lobe)))) return BN_EFAIL;
            j->keys[j->key_count++] = k;
        }
    }
    run_phase(j, 0, nt);
    return BN_OK;
}

bn_result prt_gltf_tables(const float *mat, uint32_t vertex_count, int order, uint32_t threads, prt_gltf_lobe **lobes, int *count)
{
    bake_job *j = calloc(1, sizeof *j);
    if (!j) return BN_EFAIL;
    j->order = order;
    bn_result r = build_tables(j, mat, vertex_count, prt_cpu_threads(threads));
    memcpy(lobes, j->lobes, sizeof j->lobes);
    *count = j->key_count;
    free(j);
    if (r) prt_gltf_tables_free(lobes);
    return r;
}

void prt_gltf_tables_free(prt_gltf_lobe **lobes)
{
    for (int k = 0; k <= PRT_GLTF_ROUGH_STEPS; k++) free(lobes[k]), lobes[k] = NULL;
}

// The anisotropic grid tables the vertices need into j->atab (akeys, akey_count), after build_tables: strength 0 from
// the isotropic tables, the others built on nt threads.
static bn_result build_atables(bake_job *j, const float *mat, const float *an, uint32_t vertex_count, uint32_t nt)
{
    for (uint32_t v = 0; an && v < vertex_count; v++) {
        if (!(an[PRT_GLTF_ANISO_FLOATS * (size_t)v] > 0)) continue;
        int idx[4];
        double tw[4];
        prt_gltf_aniso_tables_of(mat[5 * (size_t)v + 4], an[PRT_GLTF_ANISO_FLOATS * (size_t)v], idx, tw);
        for (int t = 0; t < 4; t++) {
            int k = idx[t], kr = k / (PRT_GLTF_ANISO_STEPS + 1), ks = k % (PRT_GLTF_ANISO_STEPS + 1);
            if (tw[t] == 0 || j->atab[k]) continue; // a weight of 0 is never read (the GPU's cells: prt_gltf_bake.c)
            if (!(j->atab[k] = malloc(sizeof(prt_gltf_alobe)))) return BN_EFAIL;
            if (ks == 0) prt_gltf_alobe_from_iso(j->lobes[kr], j->atab[k]); // build_tables made both roughness tables
            else j->akeys[j->akey_count++] = k;
        }
    }
    run_phase(j, 2, nt);
    return BN_OK;
}

bn_result prt_gltf_atables(const float *mat, const float *an, uint32_t vertex_count, int order, uint32_t threads, prt_gltf_lobe **lobes,
                           prt_gltf_alobe **atab, int *count)
{
    bake_job *j = calloc(1, sizeof *j);
    if (!j) return BN_EFAIL;
    j->order = order;
    memcpy(j->lobes, lobes, sizeof j->lobes);
    bn_result r = build_atables(j, mat, an, vertex_count, prt_cpu_threads(threads));
    memcpy(atab, j->atab, sizeof j->atab);
    *count = j->akey_count;
    free(j);
    if (r) prt_gltf_atables_free(atab);
    return r;
}

void prt_gltf_atables_free(prt_gltf_alobe **atab)
{
    for (int k = 0; k < PRT_GLTF_ATABLES; k++) free(atab[k]), atab[k] = NULL;
}

bn_result prt_gltf_bake(const scene *sc, prt_mesh *m, const prt_settings *s, uint32_t threads, prt_data *out)
{
    if (!prt_gltf_settings_ok(s)) return BN_EINPUT;
    double t0 = time_now_s();
    bake_job *j = calloc(1, sizeof *j);
    size_t nv = m->vertex_count ? m->vertex_count : 1;
    float *mat = malloc(sizeof(float) * 5 * nv), *an = malloc(sizeof(float) * PRT_GLTF_ANISO_FLOATS * nv);
    bn_result r = j && mat && an ? BN_OK : BN_EFAIL;
    if (!r) r = prt_gltf_vertex_materials(sc, m, mat);
    if (!r) r = prt_gltf_vertex_aniso(sc, m, an);
    if (!r) r = rt_bvh_init(&j->bvh, &(rt_bvh_desc){.name = "prt gltf bake", .positions = m->positions, .vertex_count = m->vertex_count,
                                                    .indices = m->indices, .tri_count = m->index_count / 3});
    if (r) {
        free(j), free(mat), free(an);
        return r;
    }
    *out = (prt_data){.settings = *s, .scene_hash = sc->content_hash, .mesh = *m, .channels = 3};
    out->settings.brdf_key = prt_gltf_brdf_key(s->order, mat, an, m->vertex_count);
    memset(m, 0, sizeof *m);
    if (!(r = prt_data_alloc(out))) {
        j->m = &out->mesh, j->s = s, j->mat = mat, j->glossy = out->glossy, j->order = s->order;
        j->an = prt_gltf_any_aniso(an, out->mesh.vertex_count) ? an : NULL;
        uint32_t nt = prt_cpu_threads(threads);
        double ta = 0;
        if (!(r = build_tables(j, mat, out->mesh.vertex_count, nt))) {
            ta = time_now_s();
            r = build_atables(j, mat, j->an, out->mesh.vertex_count, nt);
            ta = time_now_s() - ta;
        }
        if (!r) run_phase(j, 1, nt);
        log_verbose("prt: glTF glossy bake, order %d, %u rays, %u vertices, %d roughness tables, %d anisotropic tables (%.2f s), %u threads",
                    s->order, s->rays, out->mesh.vertex_count, j->key_count, j->akey_count, ta, nt);
    }
    prt_gltf_tables_free(j->lobes);
    prt_gltf_atables_free(j->atab);
    rt_bvh_finish(&j->bvh);
    free(j), free(mat), free(an);
    out->bake_s = time_now_s() - t0;
    snprintf(out->device, sizeof out->device, "%s", PRT_GLTF_CPU_DEVICE);
    if (r) prt_data_free(out);
    return r;
}

bool prt_gltf_settings_ok(const prt_settings *s)
{
    if (s->transport == PRT_GLOSSY && s->bounces == 0 && s->order >= 1 && s->order <= PRT_MAX_GLOSSY_ORDER) return true;
    log_error("prt: the glTF glossy transport is shadowed glossy (no bounces) of order 1..%d", PRT_MAX_GLOSSY_ORDER);
    return false;
}
