#include "support/gltf_brute.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/log.h"
#include "sh/sh.h"

static void unit(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int c = 0; c < 3; c++) v[c] /= l;
}
static void cross(const double a[3], const double b[3], double o[3])
{
    o[0] = a[1] * b[2] - a[2] * b[1], o[1] = a[2] * b[0] - a[0] * b[2], o[2] = a[0] * b[1] - a[1] * b[0];
}

void gltf_brute_matrix(int order, const double n[3], const double a[3], bg_material mat, int nt, double *m)
{
    const int nk = order * order, np = 4 * nt;
    double b[3];
    cross(n, a, b);
    size_t count = (size_t)nt * np;
    double *y = malloc(sizeof(double) * count * nk), *wt = malloc(sizeof(double) * count), *g = malloc(sizeof(double) * nk * 3);
    bg_v3 *loc = malloc(sizeof(bg_v3) * count);
    BN_CHECK(y && wt && g && loc);
    double dth = M_PI / 2 / nt, dph = 2 * M_PI / np;
    for (int i = 0; i < nt; i++)
        for (int k = 0; k < np; k++) {
            size_t p = (size_t)i * np + k;
            double th = (i + 0.5) * dth, ph = (k + 0.5) * dph, l[3] = {sin(th) * cos(ph), sin(th) * sin(ph), cos(th)}, w[3];
            for (int c = 0; c < 3; c++) w[c] = l[0] * a[c] + l[1] * b[c] + l[2] * n[c];
            sh_eval_d(order, w, y + p * nk);
            wt[p] = sin(th) * dth * dph;
            loc[p] = BG_V3((float)l[0], (float)l[1], (float)l[2]);
        }
    memset(m, 0, sizeof(double) * nk * nk * 3);
    for (size_t pw = 0; pw < count; pw++) {
        memset(g, 0, sizeof(double) * nk * 3);
        for (size_t po = 0; po < count; po++) {
            bg_v3 f = bg_eval(mat, loc[pw], loc[po]);
            double fw[3] = {f.x * wt[po], f.y * wt[po], f.z * wt[po]};
            for (int j = 0; j < nk; j++)
                for (int c = 0; c < 3; c++) g[j * 3 + c] += fw[c] * y[po * nk + j];
        }
        double cw = loc[pw].z * wt[pw];
        for (int j = 0; j < nk; j++)
            for (int i = 0; i < nk; i++)
                for (int c = 0; c < 3; c++) m[(j * nk + i) * 3 + c] += cw * y[pw * nk + i] * g[j * 3 + c];
    }
    free(y), free(wt), free(g), free(loc);
}

void gltf_one_triangle(const double n[3], const float *albedo, prt_mesh *m, rt_bvh *bvh)
{
    memset(m, 0, sizeof *m);
    m->vertex_count = 3, m->index_count = 3, m->surface_count = 1;
    m->positions = calloc(9, sizeof(float)), m->normals = calloc(9, sizeof(float)), m->texcoords = calloc(6, sizeof(float));
    m->colors = calloc(12, sizeof(float)), m->indices = calloc(3, sizeof(uint32_t)), m->surfaces = calloc(1, sizeof(scene_surface));
    m->albedo_exponent = calloc(12, sizeof(float));
    BN_CHECK(m->positions && m->normals && m->texcoords && m->colors && m->indices && m->surfaces && m->albedo_exponent);
    double t[3] = {1, 0, 0}, b[3];
    cross(n, t, b), unit(b), cross(b, n, t);
    for (int v = 0; v < 3; v++) {
        double a = 2 * M_PI * v / 3;
        for (int c = 0; c < 3; c++) {
            m->positions[3 * v + c] = (float)(0.01 * (cos(a) * t[c] + sin(a) * b[c]));
            m->normals[3 * v + c] = (float)n[c];
            if (albedo) m->albedo_exponent[4 * v + c] = albedo[c];
        }
        m->indices[v] = (uint32_t)v;
    }
    m->surfaces[0] = (scene_surface){.index_count = 3, .vertex_count = 3, .material = 0};
    BN_CHECK(rt_bvh_init(bvh, &(rt_bvh_desc){.name = "test", .positions = m->positions, .vertex_count = 3, .indices = m->indices,
                                             .tri_count = 1}) == BN_OK);
}
