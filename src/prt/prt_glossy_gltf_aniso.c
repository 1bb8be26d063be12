// PRT glossy transport of the glTF BRDF with KHR_materials_anisotropy: the vertices' strength and direction, the
// grid cells and the per-vertex estimator (prt_glossy_gltf.h "Anisotropy" has the derivation; the tables are built
// in prt_glossy_gltf.c with the isotropic ones).
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "brdf_gltf.h"
#include "material_gltf.h"
#include "prt/prt_glossy_gltf.h"
#include "rt/ray.h"
#include "scene/tangent.h"

int prt_gltf_aniso_cell(float strength, double *w)
{
    double s = strength < 0 ? 0 : strength > 1 ? 1 : strength;
    double u = s * s * PRT_GLTF_ANISO_STEPS;
    int k = (int)floor(u);
    k = k > PRT_GLTF_ANISO_STEPS - 1 ? PRT_GLTF_ANISO_STEPS - 1 : k;
    *w = u - k;
    return k;
}

void prt_gltf_aniso_tables_of(float roughness, float strength, int idx[4], double tw[4])
{
    double wr, ws;
    int kr = prt_gltf_rough_cell(roughness, &wr), ks = prt_gltf_aniso_cell(strength, &ws);
    int kr1 = wr > 0 ? kr + 1 : kr, ks1 = ws > 0 ? ks + 1 : ks; // a weight of 0 reads (and needs) one table
    const int A = PRT_GLTF_ANISO_STEPS + 1;
    idx[0] = kr * A + ks, idx[1] = kr1 * A + ks, idx[2] = kr * A + ks1, idx[3] = kr1 * A + ks1;
    tw[0] = (1 - wr) * (1 - ws), tw[1] = wr * (1 - ws), tw[2] = (1 - wr) * ws, tw[3] = wr * ws;
}

bool prt_gltf_any_aniso(const float *an, uint32_t vertex_count)
{
    for (uint32_t v = 0; an && v < vertex_count; v++)
        if (an[PRT_GLTF_ANISO_FLOATS * (size_t)v] > 0) return true;
    return false;
}

// The world anisotropy direction at vertex v of material mat into out (strength, psi).
static void vertex_direction(const scene *s, const prt_mesh *m, const scene_material *mat, uint32_t v, float *out)
{
    bg_v3 an = BG_V3(1.0f, 0.5f, 1.0f); // no texture: direction (1, 0), strength factor x 1
    int ti = mat->anisotropy_texture;
    if (ti >= 0 && (uint32_t)ti < s->texture_count) {
        float uv[2], rgb[3];
        scene_uv_apply(&mat->uv[SCENE_TEX_ANISOTROPY], m->texcoords + 2 * v, m->texcoords + 2 * v, uv);
        prt_texture_sample(&s->textures[ti], uv[0], uv[1], false, rgb); // linear data
        an = BG_V3(rgb[0], rgb[1], rgb[2]);
    }
    bg_material g = mg_material(BG_V3(1, 1, 1), 1, 1, BG_V3(1, 1, 1), mat->anisotropy_strength, mat->anisotropy_rotation, an);
    const float *nf = m->normals + 3 * (size_t)v;
    bg_v3 n = BG_V3(nf[0], nf[1], nf[2]);
    float any[3], tw = 1;
    scene_tangent_any(nf, any);
    bg_v3 t = BG_V3(any[0], any[1], any[2]);
    if (m->tangents) {
        const float *tf = m->tangents + 4 * (size_t)v;
        t = mg_tangent(n, BG_V3(tf[0], tf[1], tf[2]), t), tw = tf[3] < 0 ? -1.0f : 1.0f;
    }
    bg_v3 b = bg_scale(mg_cross(n, t), tw);
    bg_v3 a = bg_add(bg_scale(t, g.aniso_cos), bg_scale(b, g.aniso_sin)); // the direction in the world
    double nd[3] = {nf[0], nf[1], nf[2]}, ft[3], fb[3];
    prt_gltf_frame(nd, ft, fb);
    out[0] = g.anisotropy;
    out[1] = (float)atan2(a.x * fb[0] + a.y * fb[1] + a.z * fb[2], a.x * ft[0] + a.y * ft[1] + a.z * ft[2]);
}

bn_result prt_gltf_vertex_aniso(const scene *s, const prt_mesh *m, float *out)
{
    for (uint32_t i = 0; i < m->surface_count; i++) {
        const scene_surface *sf = &m->surfaces[i];
        const scene_material *mat = prt_surface_material(s, m, i);
        if (!mat) return BN_EINPUT;
        for (uint32_t v = sf->first_vertex; v < sf->first_vertex + sf->vertex_count; v++) {
            float *o = out + PRT_GLTF_ANISO_FLOATS * (size_t)v;
            o[0] = 0, o[1] = 0;
            if (mat->anisotropy_strength > 0) vertex_direction(s, m, mat, v, o);
        }
    }
    return BN_OK;
}

// G^loc at mu for the per-vertex tables P, Q ([mu node][phi node][q]) at phi_a (u = phi_a PRT_GLTF_PHI / pi, any
// real), turned about z to w's azimuth (cphi, sphi) (header: the pair rotation).
static void lobe_at_aniso(int order, const double *P, const double *Q, double mu, double u, double cphi, double sphi, double *gp,
                          double *gq)
{
    double t = mu * PRT_GLTF_MU - 0.5;
    int k0 = (int)floor(t);
    k0 = k0 < 0 ? 0 : k0 > PRT_GLTF_MU - 2 ? PRT_GLTF_MU - 2 : k0;
    double fr = t - k0;
    fr = fr < 0 ? 0 : fr > 1 ? 1 : fr;
    u -= PRT_GLTF_PHI * floor(u / PRT_GLTF_PHI); // periodic: [0, PRT_GLTF_PHI)
    int j0 = (int)floor(u);
    j0 = j0 < 0 ? 0 : j0 > PRT_GLTF_PHI - 1 ? PRT_GLTF_PHI - 1 : j0;
    int j1 = (j0 + 1) % PRT_GLTF_PHI;
    double fj = u - j0, wt[4] = {(1 - fr) * (1 - fj), (1 - fr) * fj, fr * (1 - fj), fr * fj};
    size_t at[4] = {((size_t)k0 * PRT_GLTF_PHI + j0) * PRT_GLTF_MAX_NK, ((size_t)k0 * PRT_GLTF_PHI + j1) * PRT_GLTF_MAX_NK,
                    ((size_t)(k0 + 1) * PRT_GLTF_PHI + j0) * PRT_GLTF_MAX_NK, ((size_t)(k0 + 1) * PRT_GLTF_PHI + j1) * PRT_GLTF_MAX_NK};
    int nk = order * order;
    double lp[PRT_GLTF_MAX_NK], lq[PRT_GLTF_MAX_NK];
    for (int q = 0; q < nk; q++) {
        lp[q] = wt[0] * P[at[0] + q] + wt[1] * P[at[1] + q] + wt[2] * P[at[2] + q] + wt[3] * P[at[3] + q];
        lq[q] = wt[0] * Q[at[0] + q] + wt[1] * Q[at[1] + q] + wt[2] * Q[at[2] + q] + wt[3] * Q[at[3] + q];
    }
    double cm = 1, sm = 0;
    for (int m = 0; m < order; m++) {
        if (m > 0) {
            double c2 = cm * cphi - sm * sphi;
            sm = sm * cphi + cm * sphi, cm = c2;
        }
        for (int l = m; l < order; l++) {
            int q = sh_index(l, m), qn = sh_index(l, -m);
            if (m == 0) {
                gp[q] = lp[q], gq[q] = lq[q];
                continue;
            }
            gp[q] = lp[q] * cm - lp[qn] * sm, gp[qn] = lp[q] * sm + lp[qn] * cm;
            gq[q] = lq[q] * cm - lq[qn] * sm, gq[qn] = lq[q] * sm + lq[qn] * cm;
        }
    }
}

typedef struct aniso_lobe {
    int order;
    const double *P, *Q;
    double cpsi, spsi;
} aniso_lobe;

static void aniso_lobe_at(const void *arg, double mu, double cphi, double sphi, double *gp, double *gq)
{
    const aniso_lobe *l = arg;
    double pa = atan2(sphi * l->cpsi - cphi * l->spsi, cphi * l->cpsi + sphi * l->spsi); // phi_w - psi
    lobe_at_aniso(l->order, l->P, l->Q, mu, pa * (PRT_GLTF_PHI / M_PI), cphi, sphi, gp, gq);
}

void prt_gltf_bake_vertex_aniso(const prt_mesh *m, const rt_bvh *bvh, const prt_settings *s, const float mat[5], const float an[2],
                                const prt_gltf_alobe *const tab[4], const double tw[4], uint32_t vertex, double *out)
{
    int L = s->order, nk = L * L;
    size_t per = (size_t)PRT_GLTF_MU * PRT_GLTF_PHI * PRT_GLTF_MAX_NK, nm = (size_t)nk * nk;
    double *P = calloc(2 * per + 2 * nm, sizeof(double)), *Q = P + per, *ap = Q + per, *aq = ap + nm, mt = mat[3], n[3];
    BN_CHECK(P);
    // The vertex's lobe: the four tables' mix; only the order's L^2 coefficients of each node (the rest stay 0).
    for (int t = 0; t < 4; t++) {
        if (tw[t] == 0) continue;
        const double *g0 = &tab[t]->g[0][0][0][0], *g1 = &tab[t]->g[1][0][0][0], *g2 = &tab[t]->g[2][0][0][0], *g3 = &tab[t]->g[3][0][0][0];
        for (size_t node = 0; node < per; node += PRT_GLTF_MAX_NK)
            for (size_t e = node; e < node + (size_t)nk; e++) {
                P[e] += tw[t] * ((1 - mt) * g0[e] + mt * g1[e]);
                Q[e] += tw[t] * ((1 - mt) * (g2[e] - g0[e]) + mt * (g3[e] - g1[e]));
            }
    }
    aniso_lobe l = {.order = L, .P = P, .Q = Q, .cpsi = cos(an[1]), .spsi = sin(an[1])};
    prt_gltf_vertex_sums(m, bvh, s, vertex, aniso_lobe_at, &l, n, ap, aq);
    prt_gltf_vertex_finish(n, mat, s->rays, L, ap, aq, out);
    free(P);
}
