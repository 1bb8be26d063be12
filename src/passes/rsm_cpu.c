// The CPU side of the RSM: light setup and the mirror of shaders/rsm_common.glsl and rsm_gather.comp (same
// operations, float where the shader's choices (texel selection, solid angle) depend on float rounding, double
// for the sums). docs/rsm.md derives every formula.
#include <math.h>
#include <string.h>

#include "image/image.h"
#include "passes/rsm.h"
#include "passes/rsm_temporal.h"
#include "passes/shadow.h"

#include "brdf_gltf.h"

// A point light's cube face is a spot layer without a cone: params.x, y = 0, 1 make the cone factor 1, and the
// face's 90 degrees (no margin) give tan(fov/2) = 1, so q = range window * texel solid angle (docs/rsm.md).
static void point_setup(const scene *s, const scene_light *l, uint32_t size, rsm_light out[6])
{
    gpu_shadow_view v[6];
    shadow_cube_views(s, l, size, 0.0f, v);
    gpu_light g = gpu_light_from_scene(l, -1, 0);
    static const float axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    for (int f = 0; f < 6; f++) {
        memset(&out[f], 0, sizeof out[f]);
        memcpy(out[f].view_proj.m, v[f].view_proj.m, sizeof out[f].view_proj.m);
        out[f].position_type = (gvec4){l->position[0], l->position[1], l->position[2], LIGHT_POINT};
        out[f].direction_range = (gvec4){axes[f][0], axes[f][1], axes[f][2], l->range};
        out[f].color = g.color;
        out[f].params = (gvec4){0.0f, 1.0f, 0.5f * v[f].params.x * (float)size, (float)size};
    }
}

uint32_t rsm_light_setup(const scene *s, const scene_light *l, uint32_t size, rsm_light *out)
{
    if (l->type == SCENE_LIGHT_POINT) {
        point_setup(s, l, size, out);
        return 6;
    }
    memset(out, 0, sizeof *out);
    gpu_shadow_view v;
    uint32_t count = 0;
    shadow_light_views(s, l, size, &v, &count);
    BN_CHECK(count == 1);
    memcpy(out->view_proj.m, v.view_proj.m, sizeof out->view_proj.m);
    gpu_light g = gpu_light_from_scene(l, -1, 0);
    bool dir = l->type == SCENE_LIGHT_DIRECTIONAL;
    out->position_type = (gvec4){l->position[0], l->position[1], l->position[2], dir ? LIGHT_DIRECTIONAL : LIGHT_SPOT};
    out->direction_range = (gvec4){l->direction[0], l->direction[1], l->direction[2], l->range};
    out->color = g.color;
    // shadow_light_views: params.x = 2 tan(fov/2) / size (perspective) or the texel's side in metres (ortho).
    float texel = v.params.x;
    out->params = (gvec4){g.spot.x, g.spot.y, dir ? texel * texel : 0.5f * texel * (float)size, (float)size};
    return 1;
}

float rsm_texel_solid_angle(float i, float j, float S, float t)
{
    float h = 2.0f * t / S;
    float cx = ((i + 0.5f) * (2.0f / S) - 1.0f) * t, cy = ((j + 0.5f) * (2.0f / S) - 1.0f) * t;
    float g = h * 0.28867513459481287f;
    float sum = 0.0f;
    for (int k = 0; k < 4; k++) {
        float px = cx + ((k & 1) ? g : -g), py = cy + ((k & 2) ? g : -g);
        float r2 = 1.0f + (px * px + py * py);
        sum += 1.0f / (r2 * sqrtf(r2));
    }
    return 0.25f * h * h * sum;
}

// The solid angle of the rectangle [0, X] x [0, Y] of the unit-distance plane, seen from the origin, is
// atan(X Y / sqrt(1 + X^2 + Y^2)) (e.g. the cube-map texel solid angle of Driscoll's "Cubemap texel solid
// angle"; it follows from integrating dX dY / (1 + X^2 + Y^2)^(3/2) twice). A texel is the signed sum over its
// four corners.
static double corner(double x, double y) { return atan2(x * y, sqrt(1.0 + x * x + y * y)); }

double rsm_texel_solid_angle_exact(uint32_t i, uint32_t j, uint32_t S, double t)
{
    double x0 = (2.0 * i / S - 1.0) * t, x1 = (2.0 * (i + 1) / S - 1.0) * t;
    double y0 = (2.0 * j / S - 1.0) * t, y1 = (2.0 * (j + 1) / S - 1.0) * t;
    return corner(x1, y1) - corner(x0, y1) - corner(x1, y0) + corner(x0, y0);
}

double rsm_frustum_solid_angle(double t)
{
    double s = sin(atan(t));
    return 4.0 * asin(s * s);
}

float rsm_texel_flux_factor(const rsm_light *L, float i, float j, vec3 to_surface, float dist)
{
    if ((int)L->position_type.w == LIGHT_DIRECTIONAL) return L->params.z;
    float cd = L->direction_range.x * to_surface.x + L->direction_range.y * to_surface.y + L->direction_range.z * to_surface.z;
    float a = fminf(fmaxf(cd * L->params.x + L->params.y, 0.0f), 1.0f);
    float q = a * a * rsm_texel_solid_angle(i, j, L->params.w, L->params.z);
    float range = L->direction_range.w;
    if (range > 0.0f) {
        float r = dist / range;
        float w = fminf(fmaxf(1.0f - r * r * r * r, 0.0f), 1.0f);
        q *= w * w;
    }
    return q;
}

static double radical_inverse2(uint32_t k)
{
    k = (k << 16) | (k >> 16);
    k = ((k & 0x00ff00ffu) << 8) | ((k & 0xff00ff00u) >> 8);
    k = ((k & 0x0f0f0f0fu) << 4) | ((k & 0xf0f0f0f0u) >> 4);
    k = ((k & 0x33333333u) << 2) | ((k & 0xccccccccu) >> 2);
    k = ((k & 0x55555555u) << 1) | ((k & 0xaaaaaaaau) >> 1);
    return (double)k * (1.0 / 4294967296.0);
}

void rsm_sample_table(uint32_t n, float (*out)[4])
{
    for (uint32_t k = 0; k < n; k++) {
        double xi1 = (k + 0.5) / n, xi2 = radical_inverse2(k);
        out[k][0] = (float)(xi1 * sin(2.0 * M_PI * xi2));
        out[k][1] = (float)(xi1 * cos(2.0 * M_PI * xi2));
        out[k][2] = (float)(xi1 * xi1);
        out[k][3] = (float)xi1;
    }
}

// Normalised estimator (docs/rsm.md): with xi1, xi2 uniform, the sample at distance r = r_max xi1 from (s, t) has
// the density p(u) = 1 / (2 pi r r_max) per unit of uv area; the texels' values, spread over their 1/S^2 of uv
// area, form f(u) = S^2 E_p(u), whose integral is the sum over texels. Monte Carlo: (1/N) sum f(u_i) / p(u_i)
// = (2 pi r_max^2 S^2 / N) sum xi1_i E_p(u_i).
double rsm_norm_normalized(uint32_t n, double r_max, uint32_t S)
{
    return n ? 2.0 * M_PI * r_max * r_max * (double)S * S / n : 0.0;
}

// The paper's xi1^2 weights, scaled so that a constant E_p over the disc (pi r_max^2 S^2 texels) is summed
// exactly: C sum xi1_i^2 = pi r_max^2 S^2.
double rsm_norm_paper(const float (*table)[4], uint32_t n, double r_max, uint32_t S)
{
    double sum = 0;
    for (uint32_t k = 0; k < n; k++) sum += table[k][2];
    return sum > 0 ? M_PI * r_max * r_max * (double)S * S / sum : 0.0;
}

float rsm_pixel_turns(uint32_t x, uint32_t y, float offset)
{
    uint32_t v = x * 1664525u + y * 22695477u + 1013904223u;
    uint32_t s = v * 747796405u + 2891336453u;
    uint32_t w = ((s >> ((s >> 28u) + 4u)) ^ s) * 277803737u;
    w = (w >> 22u) ^ w;
    float f = (float)(w >> 8u) * (1.0f / 16777216.0f) + offset;
    return f - floorf(f);
}

float rsm_texel_decode(const rsm_layer_cpu *m, uint32_t i, uint32_t j, vec3 *normal, vec3 *albedo)
{
    const uint32_t *q = m->normal_flux + 4 * ((size_t)j * m->size + i);
    float nx = image_half_to_float((uint16_t)(q[0] & 0xffff)), ny = image_half_to_float((uint16_t)(q[0] >> 16));
    float nz = image_half_to_float((uint16_t)(q[1] & 0xffff)), r = image_half_to_float((uint16_t)(q[1] >> 16));
    float g = image_half_to_float((uint16_t)(q[2] & 0xffff)), b = image_half_to_float((uint16_t)(q[2] >> 16));
    if (normal) *normal = v3(nx, ny, nz);
    if (albedo) *albedo = v3(r, g, b);
    float f;
    memcpy(&f, &q[3], 4);
    return f;
}

vec3 rsm_texel_flux(const rsm_layer_cpu *m, uint32_t i, uint32_t j)
{
    vec3 rho;
    float q = rsm_texel_decode(m, i, j, NULL, &rho);
    return v3(rho.x * m->light.color.x * q, rho.y * m->light.color.y * q, rho.z * m->light.color.z * q);
}

void rsm_texel_term_cpu(const rsm_layer_cpu *m, uint32_t i, uint32_t j, vec3 x, vec3 n, double w, double acc[3])
{
    const float *p = m->position + 4 * ((size_t)j * m->size + i);
    vec3 np, rho;
    double q = rsm_texel_decode(m, i, j, &np, &rho);
    double d[3] = {(double)p[0] - x.x, (double)p[1] - x.y, (double)p[2] - x.z};
    double d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    double cp = fmax(0.0, -(np.x * d[0] + np.y * d[1] + np.z * d[2])), cx = fmax(0.0, n.x * d[0] + n.y * d[1] + n.z * d[2]);
    double k = w * q * cp * cx / fmax(d2 * (d2 + p[3]), 1e-30);
    acc[0] += k * rho.x, acc[1] += k * rho.y, acc[2] += k * rho.z;
}

void rsm_project_cpu(const rsm_light *L, vec3 x, float st[2])
{
    mat4 vp;
    memcpy(vp.m, L->view_proj.m, sizeof vp.m);
    vec4 c = m4_mul_v4(vp, (vec4){x.x, x.y, x.z, 1});
    if (c.w <= 1e-6f) {
        st[0] = st[1] = 0.5f;
        return;
    }
    st[0] = fminf(fmaxf(c.x / c.w * 0.5f + 0.5f, 0.0f), 1.0f);
    st[1] = fminf(fmaxf(c.y / c.w * 0.5f + 0.5f, 0.0f), 1.0f);
}

void rsm_gather_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                    double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                    double E[3])
{
    rsm_gather_vis_cpu(maps, map_count, table, n, r_max, norm, flags, rotation_turns, px, py, x, nrm, NULL, E);
}

// The receiver's side of a texel, as the shader tests it before marching: dot(n, x_p - x) > 0 in float.
static bool front_of(vec3 x, vec3 nrm, const float *p)
{
    return nrm.x * (p[0] - x.x) + nrm.y * (p[1] - x.y) + nrm.z * (p[2] - x.z) > 0.0f;
}

void rsm_gather_vis_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                        double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                        const rsm_vis_cpu *vis, double E[3])
{
    rsm_gather_gltf_cpu(maps, map_count, table, n, r_max, norm, flags, rotation_turns, px, py, x, nrm, NULL, vis, E);
}

vec3 rsm_view_dir(const render_camera *cam, vec3 x)
{
    return cam->ortho ? v3(-cam->forward.x, -cam->forward.y, -cam->forward.z) : v3_norm(v3_sub(cam->position, x));
}

// The glossy receiver of rsm_gather.comp (receiver_gltf): material, frame (t, b, n: n bent to n.v >= 1e-3), view
// direction in it, pi / m per channel.
typedef struct receiver {
    bg_material m;
    vec3 t, b, n;
    bg_v3 v;
    float k[3];
} receiver;

static receiver receiver_setup(const rsm_receiver_cpu *rc, vec3 n)
{
    receiver r;
    vec3 v = rc->view;
    float nv = v3_dot(n, v);
    if (nv < 1e-3f) n = v3_norm(v3_add(n, v3_scale(v, 1e-3f - nv)));
    nv = fmaxf(v3_dot(n, v), 1e-3f);
    r.m = (bg_material){.base = {rc->base.x, rc->base.y, rc->base.z}, .metallic = rc->metallic, .roughness = rc->roughness,
                        .anisotropy = 0, .aniso_cos = 1, .aniso_sin = 0};
    vec3 t = fabsf(n.x) > 0.9f ? v3(0, 1, 0) : v3(1, 0, 0);
    vec3 a = v3(rc->aniso[0], rc->aniso[1], rc->aniso[2]);
    vec3 ta = v3_sub(a, v3_scale(n, v3_dot(n, a)));
    if (rc->aniso[3] > 0 && v3_dot(ta, ta) > 1e-12f) t = ta, r.m.anisotropy = fminf(fmaxf(rc->aniso[3], 0), 1);
    t = v3_norm(v3_sub(t, v3_scale(n, v3_dot(n, t))));
    r.t = t, r.b = v3_cross(n, t), r.n = n;
    r.v = (bg_v3){v3_dot(v, r.t), v3_dot(v, r.b), nv};
    const float *base = &rc->base.x;
    for (int c = 0; c < 3; c++) r.k[c] = (float)M_PI / fmaxf(base[c], RSM_GLTF_MIN_BASE);
    return r;
}

// One texel's term (rsm_texel_term_cpu), times pi f(l, v) / m at a glossy receiver (rg non-NULL).
static void texel_term(const rsm_layer_cpu *m, uint32_t i, uint32_t j, vec3 x, vec3 n, double w, const receiver *rg, double acc[3])
{
    if (!rg) {
        rsm_texel_term_cpu(m, i, j, x, n, w, acc);
        return;
    }
    double t[3] = {0, 0, 0};
    rsm_texel_term_cpu(m, i, j, x, n, w, t);
    const float *p = m->position + 4 * ((size_t)j * m->size + i);
    vec3 d = v3(p[0] - x.x, p[1] - x.y, p[2] - x.z);
    float d2 = v3_dot(d, d);
    if (!(d2 > 0)) return;
    vec3 l = v3_scale(d, 1.0f / sqrtf(d2));
    bg_v3 f = bg_eval(rg->m, (bg_v3){v3_dot(l, rg->t), v3_dot(l, rg->b), v3_dot(l, rg->n)}, rg->v);
    acc[0] += t[0] * f.x * rg->k[0], acc[1] += t[1] * f.y * rg->k[1], acc[2] += t[2] * f.z * rg->k[2];
}

void rsm_gather_gltf_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                         double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                         const rsm_receiver_cpu *rc, const rsm_vis_cpu *vis, double E[3])
{
    receiver rgv, *rg = NULL;
    if (rc) rgv = receiver_setup(rc, nrm), rg = &rgv, nrm = rgv.n;
    bool use_vis = vis && vis->flags;
    E[0] = E[1] = E[2] = 0;
    float turns = (flags & RSM_FLAG_ROTATE)       ? rsm_pixel_turns(px, py, rotation_turns)
                  : (flags & RSM_FLAG_INTERLEAVE) ? rsm_interleave_turns(px, py, rotation_turns)
                                                  : rotation_turns;
    float c = cosf(2.0f * (float)M_PI * turns), s = sinf(2.0f * (float)M_PI * turns);
    for (uint32_t l = 0; l < map_count; l++) {
        const rsm_layer_cpu *m = &maps[l];
        uint32_t S = m->size;
        double acc[3] = {0, 0, 0};
        if (flags & RSM_FLAG_EXHAUSTIVE) {
            for (uint32_t j = 0; j < S; j++)
                for (uint32_t i = 0; i < S; i++) {
                    const float *p = m->position + 4 * ((size_t)j * S + i);
                    float v = use_vis && p[3] != 0.0f && front_of(x, nrm, p) ? rsm_visibility_cpu(maps, l, vis, x, v3(p[0], p[1], p[2]), j * S + i) : 1.0f;
                    texel_term(m, i, j, x, nrm, v, rg, acc);
                }
        } else {
            float st[2];
            rsm_project_cpu(&m->light, x, st);
            for (uint32_t k = 0; k < n; k++) {
                const float *t = table[k];
                float u = st[0] + r_max * (c * t[0] - s * t[1]), v = st[1] + r_max * (s * t[0] + c * t[1]);
                if (!(u >= 0.0f && v >= 0.0f && u < 1.0f && v < 1.0f)) continue;
                int ti = (int)floorf(u * (float)S), tj = (int)floorf(v * (float)S);
                ti = ti < 0 ? 0 : ti > (int)S - 1 ? (int)S - 1 : ti;
                tj = tj < 0 ? 0 : tj > (int)S - 1 ? (int)S - 1 : tj;
                float w = (flags & RSM_FLAG_PAPER) ? t[2] : t[3];
                const float *p = m->position + 4 * ((size_t)tj * S + (uint32_t)ti);
                if (use_vis && p[3] != 0.0f && front_of(x, nrm, p)) w *= rsm_visibility_cpu(maps, l, vis, x, v3(p[0], p[1], p[2]), k);
                texel_term(m, (uint32_t)ti, (uint32_t)tj, x, nrm, w, rg, acc);
            }
            for (int k = 0; k < 3; k++) acc[k] *= norm;
        }
        E[0] += acc[0] * m->light.color.x / M_PI;
        E[1] += acc[1] * m->light.color.y / M_PI;
        E[2] += acc[2] * m->light.color.z / M_PI;
    }
}

void rsm_gather_gltf_list_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                              double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                              const rsm_receiver_cpu *rc, const rsm_vis_cpu *vis, double E[3])
{
    bool average = rc && (flags & RSM_FLAG_INTERLEAVE) && !(flags & (RSM_FLAG_ROTATE | RSM_FLAG_EXHAUSTIVE));
    uint32_t cells = average ? RSM_GLTF_LIST_CELLS : 1;
    E[0] = E[1] = E[2] = 0;
    for (uint32_t k = 0; k < cells; k++) {
        double e[3];
        rsm_gather_gltf_cpu(maps, map_count, table, n, r_max, norm, flags, rotation_turns, px + (k & 1u), py + (k >> 1), x, nrm, rc, vis, e);
        for (int c = 0; c < 3; c++) E[c] += e[c] / cells;
    }
}

float rsm_interleave_turns(uint32_t x, uint32_t y, float offset)
{
    static const uint32_t bayer[16] = {0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5};
    float t = ((float)bayer[(y & 3u) * 4u + (x & 3u)] + 0.5f) * (1.0f / 16.0f) + offset;
    return t - floorf(t);
}

rsm_filter_push rsm_filter_params(const rsm_settings *s, const render_camera *cam, uint32_t w, uint32_t h, uint32_t step,
                                  const rsm_filter_history *hist)
{
    // A pixel's world size at unit distance (perspective), or minus its world size (orthographic; as fill_params
    // (rsm.c): an orthographic projection's m[5] is -1/ymag, 2 ymag / H per pixel).
    float pix = cam->ortho ? -2.0f / (fabsf(cam->proj.m[5]) * (float)cam->height) : 2.0f * tanf(0.5f * cam->yfov) / (float)cam->height;
    float k = s->filter_normal > 0 ? s->filter_normal : RSM_DEFAULT_FILTER_NORMAL;
    float plane = s->filter_plane > 0 ? s->filter_plane : RSM_DEFAULT_FILTER_PLANE;
    uint32_t passes = s->filter_passes ? s->filter_passes : RSM_DEFAULT_FILTER_PASSES;
    bool relax = hist && hist->buffer && hist->m0 > 0;
    rsm_filter_push p = {.size = {w, h, step, s->lowres ? s->lowres : 1},
                         .camera = {cam->position.x, cam->position.y, cam->position.z, pix},
                         .sigma = {k, plane, relax ? hist->m0 : 0.0f, step >= 1u << (passes - 1) ? 1.0f : 0.0f},
                         .history = {(float)s->width, (float)s->height, relax ? hist->plane : 0.0f, relax ? hist->normal_cos : 0.0f}};
    if (relax) memcpy(p.prev_view_proj.m, hist->prev_view_proj.m, sizeof p.prev_view_proj.m);
    return p;
}

static float atrous_h(int k)
{
    return k == 0 ? 0.375f : (k == 1 || k == -1) ? 0.25f : 0.0625f;
}

// rsm_filter_edge of rsm_common.glsl.
static float filter_edge(const gvec4 *np, const gvec4 *xp, const gvec4 *nq, const gvec4 *xq, float covered, float k, float inv)
{
    if (covered == 0.0f) return 0.0f;
    float c = np->x * nq->x + np->y * nq->y + np->z * nq->z;
    float wn = c > 0.0f ? powf(c, k) : 0.0f;
    float dx = xq->x - xp->x, dy = xq->y - xp->y, dz = xq->z - xp->z;
    float t = fabsf(np->x * dx + np->y * dy + np->z * dz) * inv, r2 = (dx * dx + dy * dy + dz * dz) * (inv * inv) * (1.0f / 16.0f);
    return wn * expf(-(t * t + r2));
}

// The last pass's relaxation of sample i (rsm_filter.comp): e (the passes' result) -> U + w (e - U).
static void relax_cpu(const rsm_lowres_sample *c, const gvec4 *raw, const rsm_temporal_texel *hist, const rsm_filter_push *p, float pix,
                      float e[3])
{
    const float *u = p->size.z == 1 ? &c->irradiance.x : &raw->x;
    float h[4];
    rsm_history_cpu(p->prev_view_proj.m, (int)p->history.x, (int)p->history.y, hist, &c->position.x, &c->normal.x, p->history.z * pix,
                    p->history.w, h);
    if (!(h[3] > 0.0f)) return;
    float w = p->sigma.z / (p->sigma.z + h[3]);
    for (int k = 0; k < 3; k++) e[k] = u[k] + w * (e[k] - u[k]);
}

void rsm_filter_cpu(const rsm_lowres_sample *src, rsm_lowres_sample *dst, gvec4 *raw, const rsm_temporal_texel *hist, const rsm_filter_push *p)
{
    int W = (int)p->size.x, H = (int)p->size.y, step = (int)p->size.z;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++) {
            const rsm_lowres_sample *c = &src[y * W + x];
            rsm_lowres_sample *o = &dst[y * W + x];
            if (c->irradiance.w == 0.0f) {
                *o = *c;
                continue;
            }
            const gvec4 *cp = &c->position;
            float ex = cp->x - p->camera.x, ey = cp->y - p->camera.y, ez = cp->z - p->camera.z;
            float pix = p->camera.w > 0.0f ? p->camera.w * sqrtf(ex * ex + ey * ey + ez * ez) : -p->camera.w;
            float fp = p->sigma.y * pix * (float)(p->size.w * p->size.z);
            float inv = 1.0f / (fp > 1e-30f ? fp : 1e-30f);
            float sum[3] = {0, 0, 0}, wsum = 0;
            for (int dy = -2; dy <= 2; dy++)
                for (int dx = -2; dx <= 2; dx++) {
                    int qx = x + dx * step, qy = y + dy * step;
                    if (qx < 0 || qy < 0 || qx >= W || qy >= H) continue;
                    const rsm_lowres_sample *q = &src[qy * W + qx];
                    float w = atrous_h(dx) * atrous_h(dy) * filter_edge(&c->normal, cp, &q->normal, &q->position, q->irradiance.w, p->sigma.x, inv);
                    sum[0] += w * q->irradiance.x, sum[1] += w * q->irradiance.y, sum[2] += w * q->irradiance.z;
                    wsum += w;
                }
            float e[3] = {sum[0] / wsum, sum[1] / wsum, sum[2] / wsum};
            if (p->sigma.z > 0.0f) {
                bool last = p->sigma.w != 0.0f;
                if (step == 1 && !last) raw[y * W + x] = c->irradiance;
                if (last) relax_cpu(c, &raw[y * W + x], hist, p, pix, e);
            }
            *o = (rsm_lowres_sample){.irradiance = {e[0], e[1], e[2], 1.0f}, .position = c->position, .normal = c->normal};
        }
}

// ---- the low-resolution grid (rsm_gather.comp's sample_pixel and upsampling) --------------------------------------

// Halton point k in base b (the radical inverse), double.
static double radical_inverse(uint32_t k, uint32_t b)
{
    double f = 1.0, r = 0.0;
    for (; k; k /= b) f /= b, r += f * (double)(k % b);
    return r;
}

void rsm_lowres_offset(uint32_t F, uint32_t k, uint32_t o[2])
{
    uint32_t F2 = F ? F : 1, d[2] = {0, 0};
    if ((F2 & (F2 - 1)) == 0) {
        // The inverse of the recursive Bayer matrix M_2n = (4 M_n, 4 M_n + 2; 4 M_n + 3, 4 M_n + 1): the lowest two bits of
        // k pick the quarter of the cell (0 top left, 2 top right, 3 bottom left, 1 bottom right), the next two the
        // quarter within it, ... (for F = 4 the positions of 0..15 in rsm_bayer16's matrix).
        uint32_t r = k % (F2 * F2);
        for (uint32_t n = F2 / 2; n >= 1; n /= 2, r >>= 2) {
            uint32_t q = r & 3u;
            d[0] += (q == 1 || q == 2) ? n : 0;
            d[1] += (q == 1 || q == 3) ? n : 0;
        }
    } else {
        d[0] = (uint32_t)floor(F2 * radical_inverse(k, 2)), d[1] = (uint32_t)floor(F2 * radical_inverse(k, 3));
    }
    for (int a = 0; a < 2; a++) o[a] = (F2 / 2 + d[a]) % F2;
}

static float dotf3(const float *a, const float *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

int rsm_upsample_cpu(const rsm_gather_params *p, const rsm_lowres_sample *lowres, const float *gb_position, const float *gb_normal,
                     const float *gb_albedo, uint32_t x, uint32_t y, float E[3])
{
    size_t i = 4 * ((size_t)y * p->size.x + x);
    const float *pos = &gb_position[i], *al = &gb_albedo[i], *g = &gb_normal[i];
    E[0] = E[1] = E[2] = 0;
    if (pos[3] == 0 || al[3] == 0) return 0;
    float len = sqrtf(dotf3(g, g)), n[3] = {g[0] / len, g[1] / len, g[2] / len};
    float F = (float)p->lowres.x;
    float dc[3] = {pos[0] - p->camera.x, pos[1] - p->camera.y, pos[2] - p->camera.z};
    float fp = (p->camera_ortho.x > 0.5f ? p->camera_ortho.y : p->camera.w * sqrtf(dotf3(dc, dc))) * F;
    float tp = p->upsample.y * fp, td2 = p->upsample.z * p->upsample.z * fp * fp;
    float gx = ((float)x - (float)p->grid.x) / F, gy = ((float)y - (float)p->grid.y) / F;
    int i0x = (int)floorf(gx), i0y = (int)floorf(gy);
    float fx = gx - (float)i0x, fy = gy - (float)i0y;
    float wq[4] = {(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy};
    float Es[3] = {0, 0, 0}, wsum = 0, suitable = 0, needed = 0;
    int lw = (int)p->lowres.y, lh = (int)p->lowres.z;
    for (int k = 0; k < 4; k++) {
        int cx = i0x + (k & 1), cy = i0y + (k >> 1);
        cx = cx < 0 ? 0 : cx > lw - 1 ? lw - 1 : cx;
        cy = cy < 0 ? 0 : cy > lh - 1 ? lh - 1 : cy;
        const rsm_lowres_sample *c = &lowres[cy * lw + cx];
        float w = wq[k], dd[3] = {c->position.x - pos[0], c->position.y - pos[1], c->position.z - pos[2]};
        bool ok = w > 0 && c->irradiance.w != 0 && dotf3(n, &c->normal.x) >= p->upsample.x && fabsf(dotf3(n, dd)) <= tp && dotf3(dd, dd) <= td2;
        float m = ok ? 1.0f : 0.0f;
        needed += w > 0 ? 1.0f : 0.0f;
        suitable += m;
        wsum += m * w;
        for (int a = 0; a < 3; a++) Es[a] += (m * w) * (&c->irradiance.x)[a];
    }
    if (suitable >= fminf(p->upsample.w, needed) && wsum > 0) {
        for (int a = 0; a < 3; a++) E[a] = Es[a] / wsum;
        return 1;
    }
    return 2;
}
