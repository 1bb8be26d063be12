// C twins of the glTF material that the path-tracer tests (test_path_gltf.c, test_path_gltf_shared.c) compare the
// GPU with: the directional albedo E(mu) of a material (shaders/brdf_gltf.h compiled as C), and the nearest texel
// and texture-transformed uv of a material slot (material_gltf.h's mg_uv). Header-only: brdf_gltf.h and
// material_gltf.h are static inline in C.
#pragma once
#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#include "brdf_gltf.h"
#include "material_gltf.h"
#include "scene/scene.h"

// E(mu) = int f(l, v) l_n dl for a white metal by midpoint quadrature over the half vector (theta = pi/2 u^2).
static inline double albedo(bg_material m, double mu)
{
    bg_v3 v = BG_V3((float)sqrt(fmax(0, 1 - mu * mu)), 0, (float)mu);
    double s = 0;
    const int nu = 512, nphi = 256;
    for (int i = 0; i < nu; i++) {
        double u = (i + 0.5) / nu, th = M_PI / 2 * u * u, w = sin(th) * M_PI * u / nu * 2 * M_PI / nphi;
        for (int j = 0; j < nphi; j++) {
            double ph = 2 * M_PI * (j + 0.5) / nphi;
            bg_v3 h = BG_V3((float)(sin(th) * cos(ph)), (float)(sin(th) * sin(ph)), (float)cos(th));
            float vh = bg_dot(v, h);
            if (!(vh > 0)) continue;
            bg_v3 l = bg_add(bg_scale(h, 2 * vh), bg_scale(v, -1));
            if (!(l.z > 0)) continue;
            s += w * bg_eval(m, l, v).y * l.z * 4 * vh;
        }
    }
    return s;
}

static inline float srgb_dec(float c) { return c > 0.04045f ? powf((c + 0.055f) / 1.055f, 2.4f) : c / 12.92f; }
// Nearest texel of texture t at uv (repeat wrap, as the test's textures are made); *edge set when uv is within
// 0.02 texel of a boundary (where the GPU's and C's float hit points may pick different texels).
static inline bg_v3 texel_at(const scene *s, int t, const float uv[2], bool srgb, float *alpha, bool *edge)
{
    const scene_texture *tx = &s->textures[t];
    float px = uv[0] * tx->width, py = uv[1] * tx->height;
    float fx = px - floorf(px), fy = py - floorf(py);
    *edge |= fx < 0.02f || fx > 0.98f || fy < 0.02f || fy > 0.98f;
    int x = ((int)floorf(px) % (int)tx->width + (int)tx->width) % (int)tx->width;
    int y = ((int)floorf(py) % (int)tx->height + (int)tx->height) % (int)tx->height;
    const uint8_t *c = tx->rgba8 + 4 * ((size_t)y * tx->width + x);
    float r = c[0] / 255.0f, g = c[1] / 255.0f, b = c[2] / 255.0f;
    if (alpha) *alpha = c[3] / 255.0f;
    return srgb ? BG_V3(srgb_dec(r), srgb_dec(g), srgb_dec(b)) : BG_V3(r, g, b);
}
static inline void slot_uv_c(const scene_material *m, scene_texture_slot k, const float uv0[2], const float uv1[2], float out[2])
{
    const scene_uv_transform *t = &m->uv[k];
    float c = cosf(t->rotation), sn = sinf(t->rotation);
    bg_v3 r0 = BG_V3(c * t->scale[0], sn * t->scale[1], t->offset[0]), r1 = BG_V3(-sn * t->scale[0], c * t->scale[1], t->offset[1]);
    const float *uv = t->texcoord ? uv1 : uv0;
    bg_v3 o = mg_uv(r0, r1, uv[0], uv[1]);
    out[0] = o.x, out[1] = o.y;
}
