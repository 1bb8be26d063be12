// Indirect visibility for the RSM gather: the C twin of shaders/rsm_visibility.glsl, operation for operation in
// float (the derivation, the citations and the three modes are in that file's header and docs/rsm.md "Indirect
// visibility"). rsm_gather_vis_cpu (rsm_cpu.c) multiplies every gathered term by rsm_visibility_cpu.
#include <math.h>
#include <string.h>

#include "passes/rsm.h"

uint32_t rsm_visibility_flags(uint32_t mode)
{
    switch (mode) {
    case RSM_VISIBILITY_RSM: return RSM_FLAG_VIS_LIGHT;
    case RSM_VISIBILITY_SCREEN: return RSM_FLAG_VIS_SCREEN;
    case RSM_VISIBILITY_BOTH: return RSM_FLAG_VIS_LIGHT | RSM_FLAG_VIS_SCREEN;
    default: return 0;
    }
}

rsm_vis_cpu rsm_vis_setup(const rsm_settings *s, const render_camera *cam, const float *gb_position)
{
    uint32_t mode = s->visibility ? s->visibility : RSM_DEFAULT_VISIBILITY;
    rsm_vis_cpu v = {.flags = rsm_visibility_flags(mode), .steps = s->vis_steps ? s->vis_steps : RSM_DEFAULT_VIS_STEPS,
                     .bias = s->vis_bias > 0 ? s->vis_bias : RSM_DEFAULT_VIS_BIAS, .gb_position = gb_position,
                     .width = cam->width, .height = cam->height, .view_proj = cam->view_proj, .cam_position = cam->position,
                     .cam_forward = cam->forward, .ortho = cam->ortho};
    // As fill_params (rsm.c).
    v.pix = cam->ortho ? 0.0f : 2.0f * tanf(0.5f * cam->yfov) / (float)cam->height;
    v.ortho_pix = cam->ortho ? 2.0f / (fabsf(cam->proj.m[5]) * (float)cam->height) : 0.0f;
    return v;
}

static float vis_offset(uint32_t k)
{
    return (float)((k * 2654435769u) >> 8u) * (1.0f / 16777216.0f);
}

static vec4 lerp4(vec4 a, vec4 b, float t)
{
    return (vec4){a.x + (b.x - a.x) * t, a.y + (b.y - a.y) * t, a.z + (b.z - a.z) * t, a.w + (b.w - a.w) * t};
}

// The clip position's uv in [0, 1)^2, false when behind the eye or outside.
static bool clip_uv(vec4 c, float *u, float *v)
{
    if (c.w <= 1e-6f) return false;
    *u = c.x / c.w * 0.5f + 0.5f, *v = c.y / c.w * 0.5f + 0.5f;
    return *u >= 0.0f && *v >= 0.0f && *u < 1.0f && *v < 1.0f;
}

static uint32_t texel_of(float u, uint32_t n)
{
    uint32_t i = (uint32_t)(u * (float)n);
    return i < n ? i : n - 1;
}

// clamp(pi a_p / fp, fp, 16 fp): the light's slope-scaled bias in units of kb (the shader's comment derives it).
static float slope_bias(float a_p, float fp)
{
    float b = (float)M_PI * a_p / fp;
    return fminf(fmaxf(b, fp), 16.0f * fp);
}

static bool hidden_light(const rsm_layer_cpu *m, vec4 c, vec3 y, float kb, bool *outside)
{
    float u, v;
    *outside = !clip_uv(c, &u, &v);
    if (*outside) return false;
    uint32_t S = m->size;
    const float *ps = m->position + 4 * ((size_t)texel_of(v, S) * S + texel_of(u, S));
    if (ps[3] == 0.0f) return false;
    const rsm_light *L = &m->light;
    vec3 p = v3(ps[0], ps[1], ps[2]);
    if ((int)L->position_type.w == LIGHT_DIRECTIONAL) {
        vec3 dir = v3(L->direction_range.x, L->direction_range.y, L->direction_range.z);
        float fp = sqrtf(L->params.z);
        return v3_dot(v3_sub(y, p), dir) > kb * slope_bias(ps[3], fp);
    }
    vec3 lp = v3(L->position_type.x, L->position_type.y, L->position_type.z);
    float ds = v3_len(v3_sub(p, lp));
    float fp = (2.0f * L->params.z / L->params.w) * ds;
    return v3_len(v3_sub(y, lp)) > ds + kb * slope_bias(ps[3], fp);
}

static bool hidden_camera(const rsm_vis_cpu *vc, vec4 c, vec3 y, bool *outside)
{
    float u, v;
    *outside = !clip_uv(c, &u, &v);
    if (*outside) return false;
    const float *ps = vc->gb_position + 4 * ((size_t)texel_of(v, vc->height) * vc->width + texel_of(u, vc->width));
    if (ps[3] == 0.0f) return false;
    vec3 p = v3(ps[0], ps[1], ps[2]);
    if (vc->ortho) return v3_dot(v3_sub(y, p), vc->cam_forward) > vc->bias * vc->ortho_pix;
    float ds = v3_len(v3_sub(p, vc->cam_position));
    return v3_len(v3_sub(y, vc->cam_position)) > ds + vc->bias * vc->pix * ds;
}

float rsm_visibility_cpu(const rsm_layer_cpu *maps, uint32_t l, const rsm_vis_cpu *v, vec3 x, vec3 xp, uint32_t k)
{
    const rsm_layer_cpu *m = &maps[l];
    bool use_l = (v->flags & RSM_FLAG_VIS_LIGHT) != 0, use_c = (v->flags & RSM_FLAG_VIS_SCREEN) != 0;
    mat4 lvp;
    memcpy(lvp.m, m->light.view_proj.m, sizeof lvp.m);
    vec4 x4 = {x.x, x.y, x.z, 1}, p4 = {xp.x, xp.y, xp.z, 1};
    vec4 lx = m4_mul_v4(lvp, x4), lp = m4_mul_v4(lvp, p4), cx = m4_mul_v4(v->view_proj, x4), cp = m4_mul_v4(v->view_proj, p4);
    float h = vis_offset(k), inv_k = 1.0f / (float)v->steps;
    for (uint32_t s = 0; s < v->steps; s++) {
        float t = ((float)s + h) * inv_k;
        vec3 y = v3(x.x + (xp.x - x.x) * t, x.y + (xp.y - x.y) * t, x.z + (xp.z - x.z) * t);
        bool out_l = true, out_c = true;
        bool hl = use_l && hidden_light(m, lerp4(lx, lp, t), y, v->bias, &out_l);
        bool hc = use_c && hidden_camera(v, lerp4(cx, cp, t), y, &out_c);
        bool blocked = use_l && use_c ? (hl || out_l) && (hc || out_c) && !(out_l && out_c) : hl || hc;
        if (blocked) return 0.0f;
    }
    return 1.0f;
}
