// Tangent generation from UV derivatives, MikkTSpace-style (tangent.h has the algorithm and its departures).
#include "scene/tangent.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

int scene_uv_orientation(const float uv0[2], const float uv1[2], const float uv2[2])
{
    double du1 = (double)uv1[0] - uv0[0], dv1 = (double)uv1[1] - uv0[1];
    double du2 = (double)uv2[0] - uv0[0], dv2 = (double)uv2[1] - uv0[1];
    double d = du1 * dv2 - du2 * dv1;
    double scale = sqrt((du1 * du1 + dv1 * dv1) * (du2 * du2 + dv2 * dv2));
    if (!(fabs(d) > 1e-12 * scale) || !(scale > 0)) return 0;
    return d > 0 ? 1 : -1;
}

static int triangle_orientation(const float *uv, const uint32_t *t)
{
    return scene_uv_orientation(uv + 2 * (size_t)t[0], uv + 2 * (size_t)t[1], uv + 2 * (size_t)t[2]);
}

uint32_t scene_tangent_split(const float *texcoords, uint32_t *idx, uint64_t index_count, uint32_t base, uint32_t n,
                             uint32_t **dup)
{
    *dup = NULL;
    // votes[v]: bit 0 = used by a positive triangle, bit 1 = by a negative one.
    uint8_t *votes = calloc((size_t)n + 1, 1);
    uint32_t *map = malloc(((size_t)n + 1) * sizeof *map); // vertex -> its negative copy, UINT32_MAX = none
    if (!votes || !map) {
        free(votes), free(map);
        return UINT32_MAX;
    }
    for (uint64_t t = 0; t + 2 < index_count; t += 3) {
        int o = triangle_orientation(texcoords, idx + t);
        for (int k = 0; k < 3 && o; k++) votes[idx[t + k] - base] |= o > 0 ? 1 : 2;
    }
    uint32_t extra = 0;
    for (uint32_t v = 0; v < n; v++) map[v] = votes[v] == 3 ? n + extra++ : UINT32_MAX;
    if (extra) {
        *dup = malloc((size_t)extra * sizeof **dup);
        if (!*dup) {
            free(votes), free(map);
            return UINT32_MAX;
        }
        for (uint32_t v = 0; v < n; v++)
            if (map[v] != UINT32_MAX) (*dup)[map[v] - n] = base + v;
        for (uint64_t t = 0; t + 2 < index_count; t += 3) {
            if (triangle_orientation(texcoords, idx + t) >= 0) continue;
            for (int k = 0; k < 3; k++) {
                uint32_t v = idx[t + k] - base;
                if (map[v] != UINT32_MAX) idx[t + k] = base + map[v];
            }
        }
    }
    free(votes), free(map);
    return extra;
}

void scene_tangent_any(const float n[3], float t[3])
{
    float sign = copysignf(1.0f, n[2]);
    float a = -1.0f / (sign + n[2]);
    float b = n[0] * n[1] * a;
    t[0] = 1.0f + sign * n[0] * n[0] * a, t[1] = sign * b, t[2] = -sign * n[0];
    float l = sqrtf(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
    t[0] /= l, t[1] /= l, t[2] /= l;
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Projects x onto the plane of unit n and normalises; false when nothing is left.
static bool orthonormalise(double x[3], const double n[3])
{
    double d = dot3(x, n);
    for (int k = 0; k < 3; k++) x[k] -= d * n[k];
    double l = sqrt(dot3(x, x));
    if (!(l > 1e-20) || !isfinite(l)) return false;
    for (int k = 0; k < 3; k++) x[k] /= l;
    return true;
}

// The angle at corner p0 between p1 - p0 and p2 - p0.
static double corner_angle(const double p0[3], const double p1[3], const double p2[3])
{
    double a[3], b[3];
    for (int k = 0; k < 3; k++) a[k] = p1[k] - p0[k], b[k] = p2[k] - p0[k];
    double la = sqrt(dot3(a, a)), lb = sqrt(dot3(b, b));
    if (!(la > 0) || !(lb > 0)) return 0;
    double c = dot3(a, b) / (la * lb);
    return acos(c < -1 ? -1 : c > 1 ? 1 : c);
}

bool scene_tangents_generate(const float *positions, const float *normals, const float *texcoords, const uint32_t *idx,
                             uint64_t index_count, uint32_t base, uint32_t n, float *out)
{
    double *acc = calloc((size_t)n * 6 + 1, sizeof *acc); // per vertex: tangent sum, bitangent (dP/dv) sum
    int8_t *orient = calloc((size_t)n + 1, 1);
    if (!acc || !orient) {
        free(acc), free(orient);
        return false;
    }
    for (uint64_t t = 0; t + 2 < index_count; t += 3) {
        const uint32_t *tri = idx + t;
        double p[3][3], uv[3][2];
        for (int c = 0; c < 3; c++) {
            for (int k = 0; k < 3; k++) p[c][k] = positions[3 * (size_t)tri[c] + k];
            for (int k = 0; k < 2; k++) uv[c][k] = texcoords[2 * (size_t)tri[c] + k];
        }
        int o = triangle_orientation(texcoords, tri);
        if (!o) continue;
        double du1 = uv[1][0] - uv[0][0], dv1 = uv[1][1] - uv[0][1], du2 = uv[2][0] - uv[0][0], dv2 = uv[2][1] - uv[0][1];
        double d = du1 * dv2 - du2 * dv1, tf[3], bf[3];
        for (int k = 0; k < 3; k++) {
            tf[k] = ((p[1][k] - p[0][k]) * dv2 - (p[2][k] - p[0][k]) * dv1) / d; // dP/du
            bf[k] = ((p[2][k] - p[0][k]) * du1 - (p[1][k] - p[0][k]) * du2) / d; // dP/dv
        }
        for (int c = 0; c < 3; c++) {
            uint32_t v = tri[c] - base;
            double nv[3] = {normals[3 * (size_t)tri[c]], normals[3 * (size_t)tri[c] + 1], normals[3 * (size_t)tri[c] + 2]};
            double x[3] = {tf[0], tf[1], tf[2]}, y[3] = {bf[0], bf[1], bf[2]};
            if (!orthonormalise(x, nv)) continue;
            double w = corner_angle(p[c], p[(c + 1) % 3], p[(c + 2) % 3]);
            for (int k = 0; k < 3; k++) acc[6 * (size_t)v + k] += w * x[k];
            if (orthonormalise(y, nv))
                for (int k = 0; k < 3; k++) acc[6 * (size_t)v + 3 + k] += w * y[k];
            orient[v] = (int8_t)o;
        }
    }
    for (uint32_t v = 0; v < n; v++) {
        const float *nf = normals + 3 * (size_t)(base + v);
        const double *a = acc + 6 * (size_t)v;
        double nv[3] = {nf[0], nf[1], nf[2]}, x[3] = {a[0], a[1], a[2]}, c[3];
        float *o = out + 4 * (size_t)v;
        if (orient[v] && orthonormalise(x, nv)) {
            o[0] = (float)x[0], o[1] = (float)x[1], o[2] = (float)x[2];
            // glTF's bitangent w cross(N, T) must point along -dP/dv (v runs down the image). With the winding
            // and the normal agreeing and positive UV orientation, cross(N, dP/du) is along +dP/dv, so w = -1 and
            // mirrored UVs get +1; the accumulated dP/dv decides, so that normals that disagree with the winding
            // still get the frame their UVs define (the orientation is the fallback where dP/dv vanished).
            c[0] = nv[1] * x[2] - nv[2] * x[1], c[1] = nv[2] * x[0] - nv[0] * x[2], c[2] = nv[0] * x[1] - nv[1] * x[0];
            double side = c[0] * a[3] + c[1] * a[4] + c[2] * a[5];
            o[3] = side != 0 ? (side > 0 ? -1.0f : 1.0f) : orient[v] > 0 ? -1.0f : 1.0f;
        } else {
            scene_tangent_any(nf, o);
            o[3] = 1.0f;
        }
    }
    free(acc), free(orient);
    return true;
}

void scene_normal_map(const float n[3], const float t[4], const float rgb[3], float scale, float out[3])
{
    double N[3] = {n[0], n[1], n[2]}, T[3] = {t[0], t[1], t[2]}, B[3], x[3];
    double l = sqrt(dot3(N, N));
    for (int k = 0; k < 3; k++) N[k] /= l;
    if (!orthonormalise(T, N)) {
        float nf[3] = {(float)N[0], (float)N[1], (float)N[2]}, tf[3];
        scene_tangent_any(nf, tf);
        T[0] = tf[0], T[1] = tf[1], T[2] = tf[2];
    }
    double w = t[3] < 0 ? -1 : 1;
    B[0] = w * (N[1] * T[2] - N[2] * T[1]), B[1] = w * (N[2] * T[0] - N[0] * T[2]), B[2] = w * (N[0] * T[1] - N[1] * T[0]);
    double tx = (2.0 * rgb[0] - 1) * scale, ty = (2.0 * rgb[1] - 1) * scale, tz = 2.0 * rgb[2] - 1;
    for (int k = 0; k < 3; k++) x[k] = tx * T[k] + ty * B[k] + tz * N[k];
    double lx = sqrt(dot3(x, x));
    if (!(lx > 0)) lx = 1, x[0] = N[0], x[1] = N[1], x[2] = N[2];
    for (int k = 0; k < 3; k++) out[k] = (float)(x[k] / lx);
}
