// Progressive Monte Carlo path tracing (docs/path.md has the estimator, every pdf and the conventions): one
// invocation per pixel of a band of rows adds one sample to the pixel's running mean and sum of squared
// deviations. The body of path_trace.comp (double-precision edge re-evaluation in the traversal) and
// path_trace_f.comp (RT_NO_FP64). Bindings and structs: section "rt", path tracer part, of shared.h.
#include "shared.h"
#include "common.glsl"
#include "lights.glsl"
#include "brdf.glsl"
#include "brdf_gltf.h"
#include "material_gltf.h"
#define RT_NODES_BINDING PATH_BIND_NODES
#define RT_TRIS_BINDING PATH_BIND_TRIS
#include "rt_bvh.glsl"

layout(local_size_x = PATH_LOCAL, local_size_y = PATH_LOCAL) in;
layout(std430, binding = PATH_BIND_FRAME) readonly buffer frame_block { path_frame frame; };
layout(std430, binding = PATH_BIND_PRIMS) readonly buffer prims_buffer { path_prim prims[]; };
layout(std430, binding = PATH_BIND_VERTICES) readonly buffer vertices_buffer { path_vertex vertices[]; };
layout(std430, binding = PATH_BIND_MATERIALS) readonly buffer materials_buffer { path_material materials[]; };
layout(std430, binding = PATH_BIND_TEXTURES) readonly buffer textures_buffer { uint tex_data[]; };
layout(std430, binding = PATH_BIND_LIGHTS) readonly buffer lights_buffer { gpu_light lights[]; };
layout(std430, binding = PATH_BIND_TABLE) readonly buffer table_buffer { path_emitter table[]; };
layout(binding = PATH_BIND_ENV) uniform sampler2D env_map;
layout(std430, binding = PATH_BIND_ENV_TABLES) readonly buffer env_tables_buffer { float env_tables[]; };
layout(std430, binding = PATH_BIND_ACCUM) buffer accum_buffer { vec4 accum[]; };
layout(std430, binding = PATH_BIND_DISPATCH) readonly buffer dispatch_buffer { path_dispatch dispatch; };

#include "path_common.glsl"

bool has_flag(uint f) { return (frame.size.w & f) != 0u; }

// ---- textures (sRGB RGBA8 texels in a storage buffer: lavapipe has no descriptor indexing) -------------------------
int wrap_texel(int i, int n, uint mode)
{
    if (mode == 1u) return clamp(i, 0, n - 1);
    if (mode == 2u) {
        int k = i % (2 * n);
        if (k < 0) k += 2 * n;
        return k < n ? k : 2 * n - 1 - k;
    }
    int k = i % n;
    return k < 0 ? k + n : k;
}
vec4 texel(uint offset, int w, int x, int y, bool srgb)
{
    vec4 c = unpackUnorm4x8(tex_data[offset + uint(y * w + x)]);
    return srgb ? vec4(srgb_decode(c.rgb), c.a) : c; // decoded before filtering, as an sRGB sampler does
}
// texture t (0-based) at glTF uv ((0, 0) = the image's top-left texel corner): bilinear, or nearest when the
// sampler says so; no mipmaps (the raster passes sample level 0 as well). Colour textures (base colour,
// emissive) are sRGB-decoded, data textures (metallic-roughness, normal, anisotropy) read linear.
vec4 tex_sample(uint t, vec2 uv, bool srgb)
{
    uint offset = tex_data[4u * t], flags = tex_data[4u * t + 3u];
    int w = int(tex_data[4u * t + 1u]), h = int(tex_data[4u * t + 2u]);
    uint ms = (flags >> PATH_TEX_WRAP_S_SHIFT) & 3u, mt = (flags >> PATH_TEX_WRAP_T_SHIFT) & 3u;
    vec2 p = uv * vec2(w, h);
    if ((flags & PATH_TEX_NEAREST) != 0u) {
        ivec2 i = ivec2(floor(p));
        return texel(offset, w, wrap_texel(i.x, w, ms), wrap_texel(i.y, h, mt), srgb);
    }
    p -= 0.5;
    vec2 f = p - floor(p);
    ivec2 i = ivec2(floor(p));
    int x0 = wrap_texel(i.x, w, ms), x1 = wrap_texel(i.x + 1, w, ms);
    int y0 = wrap_texel(i.y, h, mt), y1 = wrap_texel(i.y + 1, h, mt);
    return mix(mix(texel(offset, w, x0, y0, srgb), texel(offset, w, x1, y0, srgb), f.x),
               mix(texel(offset, w, x0, y1, srgb), texel(offset, w, x1, y1, srgb), f.x), f.y);
}
// The UV texture slot k (PATH_SLOT_*) of material m samples: its TEXCOORD set through its transform rows.
vec2 slot_uv(path_material m, uint k, vec2 uv0, vec2 uv1)
{
    vec4 r0 = m.uv[2u * k], r1 = m.uv[2u * k + 1u];
    vec2 uv = r0.w != 0.0 ? uv1 : uv0;
    return mg_uv(r0.xyz, r1.xyz, uv.x, uv.y).xy;
}

// ---- surfaces -----------------------------------------------------------------------------------------------------
struct surface {
    vec3 p;           // hit point (barycentric, from the BVH's vertices)
    vec3 ng;          // unit geometric normal on the side the ray came from
    vec3 ns;          // unit shading normal (interpolated) on that side, never below ng's plane
    vec3 albedo;      // base colour factor x texture x COLOR_0
    float alpha;
    vec3 emission;    // emitted radiance towards the ray's origin (0 for the unlit side)
    uint material;
    uint mflags;
    brdf_params brdf; // PATH_FLAG_GLOSSY: the glossy BRDF's parameters at the point
    bg_material gm;   // PATH_FLAG_GLTF: the glTF material at the point (brdf_gltf.h)
    vec3 t, b;        // PATH_FLAG_GLTF: the local frame (t, b, ns) the glTF BRDF works in
    bool reflects;    // false for the back of a single-sided material and for unlit materials
};

vec3 material_emission(path_material m, vec2 uv0, vec2 uv1)
{
    vec3 e = m.emissive.rgb;
    if (m.flags.z != 0u && any(greaterThan(e, vec3(0.0))))
        e *= tex_sample(m.flags.z - 1u, slot_uv(m, PATH_SLOT_EMISSIVE, uv0, uv1), true).rgb;
    return e;
}

// The glTF material at the point (material_gltf.h has the definitions; test_path_gltf.c runs the same text in C):
// the normal map tilts s.ns, the metallic-roughness and anisotropy textures scale their factors, and the
// frame (s.t, s.b, s.ns) follows the vertex tangent with its handedness.
void surface_gltf(inout surface s, path_material m, vec4 tangent, vec2 uv0, vec2 uv1)
{
    vec3 ft, fb;
    frame_of(s.ns, ft, fb); // where the tangent is missing or along the normal
    float w = tangent.w < 0.0 ? -1.0 : 1.0;
    if (m.tex.y != 0u) {
        vec3 rgb = tex_sample(m.tex.y - 1u, slot_uv(m, PATH_SLOT_NORMAL, uv0, uv1), false).rgb;
        vec3 n = mg_normal_map(s.ns, tangent.xyz, w, rgb, m.params.w, ft);
        if (dot(n, s.ng) > 0.0) s.ns = n; // a mapped normal below the true surface: keep the interpolated one
        frame_of(s.ns, ft, fb);
    }
    vec3 mr = m.tex.x != 0u ? tex_sample(m.tex.x - 1u, slot_uv(m, PATH_SLOT_MR, uv0, uv1), false).rgb : vec3(1.0);
    vec3 an = m.tex.z != 0u ? tex_sample(m.tex.z - 1u, slot_uv(m, PATH_SLOT_ANISO, uv0, uv1), false).rgb : vec3(1.0, 0.5, 1.0);
    s.gm = mg_material(s.albedo, m.params.x, m.params.y, mr, m.aniso.x, m.aniso.y, an);
    s.t = mg_tangent(s.ns, tangent.xyz, ft);
    s.b = w * cross(s.ns, s.t);
}

// The surface of scene triangle `prim` at barycentrics (u, v) (point p, unit geometric normal ng of the
// triangle's winding), seen from direction `dir` (the ray's direction towards it).
surface surface_build(uint prim, float u, float v, vec3 p, vec3 ng, vec3 dir)
{
    surface s;
    path_prim P = prims[prim];
    path_vertex a = vertices[P.i0], b = vertices[P.i1], c = vertices[P.i2];
    float w = 1.0 - u - v;
    s.p = p;
    vec3 ns = w * a.normal_v.xyz + u * b.normal_v.xyz + v * c.normal_v.xyz;
    vec2 uv = w * vec2(a.position_u.w, a.normal_v.w) + u * vec2(b.position_u.w, b.normal_v.w) + v * vec2(c.position_u.w, c.normal_v.w);
    vec2 uv1 = w * a.uv1.xy + u * b.uv1.xy + v * c.uv1.xy;
    vec4 col = w * a.color + u * b.color + v * c.color;
    path_material m = materials[P.material];
    s.material = P.material;
    s.mflags = m.flags.x;
    bool front = dot(ng, dir) < 0.0;
    bool two_sided = (m.flags.x & MATERIAL_DOUBLE_SIDED) != 0u;
    if (!front) ng = -ng, ns = -ns;
    ns = dot(ns, ns) > 0.0 ? normalize(ns) : ng;
    if (dot(ns, ng) <= 0.0) ns = ng; // a shading normal below the surface (bad input): use the true one
    s.ng = ng;
    s.ns = ns;
    vec4 base = m.base_color * col;
    if (m.flags.y != 0u) base *= tex_sample(m.flags.y - 1u, slot_uv(m, PATH_SLOT_BASE, uv, uv1), true);
    s.albedo = base.rgb;
    s.alpha = base.a;
    if (has_flag(PATH_FLAG_GLTF)) {
        vec4 t = w * a.tangent + u * b.tangent + v * c.tangent;
        t.w = a.tangent.w; // one handedness per vertex and, after the loader's split, per triangle
        if (!front) t.w = -t.w; // the back of a double-sided surface: the mirrored frame, as the G-buffer does
        surface_gltf(s, m, t, uv, uv1);
    } else if (has_flag(PATH_FLAG_GLOSSY)) {
        s.brdf = brdf_from_material(base.rgb, m.params.x, m.params.y);
    }
    bool lit_side = front || two_sided;
    s.emission = lit_side ? material_emission(m, uv, uv1) : vec3(0.0);
    s.reflects = lit_side && (m.flags.x & MATERIAL_UNLIT) == 0u;
    return s;
}

// The surface a ray with direction `dir` hits at (prim, u, v) of BVH triangle `tri`.
surface surface_at(uint prim, uint tri, float u, float v, vec3 dir)
{
    return surface_build(prim, u, v, rt_tri_point(tri, u, v), rt_tri_normal(tri), dir);
}

// Alpha mask (glTF MASK): a texel below the cutoff is not there; rays pass through it. With --brdf gltf, BLEND
// is stochastic transparency (docs/path.md): the surface is there with probability alpha, i.e. the cutoff is
// the uniform number xi, which gives alpha x the surface + (1 - alpha) x what is behind it in expectation.
bool masked_out(uint prim, float u, float v, float xi)
{
    path_prim P = prims[prim];
    path_material m = materials[P.material];
    bool blend = has_flag(PATH_FLAG_GLTF) && (m.flags.w & PATH_MATERIAL_BLEND) != 0u;
    if ((m.flags.x & MATERIAL_ALPHA_MASK) == 0u && !blend) return false;
    path_vertex a = vertices[P.i0], b = vertices[P.i1], c = vertices[P.i2];
    float w = 1.0 - u - v;
    float alpha = m.base_color.a * (w * a.color.a + u * b.color.a + v * c.color.a);
    if (m.flags.y != 0u) {
        vec2 uv = w * vec2(a.position_u.w, a.normal_v.w) + u * vec2(b.position_u.w, b.normal_v.w) + v * vec2(c.position_u.w, c.normal_v.w);
        vec2 uv1 = w * a.uv1.xy + u * b.uv1.xy + v * c.uv1.xy;
        alpha *= tex_sample(m.flags.y - 1u, slot_uv(m, PATH_SLOT_BASE, uv, uv1), true).a;
    }
    return alpha < (blend ? xi : m.params.z);
}

// Most masked-out surfaces one ray passes through before the next is taken as opaque (docs/path.md).
#define PATH_MAX_PASS_THROUGH 64u

// ---- the environment ----------------------------------------------------------------------------------------------
// Piecewise constant over texels for lighting (what the importance sampling and the SH projection integrate);
// the background seen by camera rays is the bilinear lookup of the raster passes.
ivec2 env_texel_of(vec3 world_dir)
{
    vec2 uv = latlong_uv(mat3(frame.map_from_world) * world_dir);
    ivec2 size = ivec2(frame.env_size.xy);
    return clamp(ivec2(floor(uv * vec2(size))), ivec2(0), size - 1);
}
vec3 env_texel(ivec2 t) { return frame.env.x * texelFetch(env_map, t, 0).rgb; }
float env_pdf(ivec2 t) { return env_tables[frame.env_size.w + uint(t.y) * frame.env_size.x + uint(t.x)]; }
vec3 env_background(vec3 world_dir)
{
    return frame.env.x * textureLod(env_map, latlong_uv(mat3(frame.map_from_world) * world_dir), 0.0).rgb;
}
// First index k in [0, n) with table[base + k + 1] > u, i.e. the bin of u in a CDF of n bins stored with its
// leading 0 (n + 1 values).
uint cdf_search(uint base, uint n, float u)
{
    uint lo = 0u, hi = n;
    while (lo < hi) {
        uint mid = (lo + hi) >> 1u;
        if (env_tables[base + mid + 1u] > u) hi = mid;
        else lo = mid + 1u;
    }
    return min(lo, n - 1u);
}
// A direction by the map's 2D CDF (rows by their weight, then the column in the row), uniform in solid angle
// within the texel: phi uniform, cos(theta) uniform between the row's edges. pdf per sr = env_pdf(texel).
vec3 env_sample(vec4 u, out ivec2 t)
{
    uint W = frame.env_size.x, H = frame.env_size.y;
    uint row = cdf_search(0u, H, u.x);
    uint col = cdf_search(frame.env_size.z + row * (W + 1u), W, u.y);
    t = ivec2(col, row);
    float phi = 2.0 * PI * ((float(col) + u.z) / float(W) - 0.5);
    float c0 = cos(PI * float(row) / float(H)), c1 = cos(PI * float(row + 1u) / float(H));
    float ct = mix(c0, c1, u.w), st = sqrt(max(0.0, 1.0 - ct * ct));
    vec3 d = vec3(st * sin(phi), ct, -st * cos(phi)); // latlong_dir with cos(theta) given
    return normalize(mat3(frame.world_from_map) * d);
}

// ---- light sampling -------------------------------------------------------------------------------------------------
uint table_search(float u)
{
    uint lo = 0u, hi = frame.counts.y;
    while (lo < hi) {
        uint mid = (lo + hi) >> 1u;
        if (table[mid].cdf > u) hi = mid;
        else lo = mid + 1u;
    }
    return min(lo, frame.counts.y - 1u);
}
// A uniform point y of scene triangle `prim`: its barycentrics (of vertices 1 and 2) and unit geometric normal
// (the winding's side). pdf = 1 / area.
vec3 triangle_point(uint prim, vec2 u, out vec2 bc, out vec3 n)
{
    path_prim P = prims[prim];
    vec3 a = vertices[P.i0].position_u.xyz, b = vertices[P.i1].position_u.xyz, c = vertices[P.i2].position_u.xyz;
    bc = sample_triangle_uv(u);
    n = normalize(cross(b - a, c - a));
    return (1.0 - bc.x - bc.y) * a + bc.x * b + bc.y * c;
}

// ---- the BSDF: Lambert with the base colour, the glossy BRDF (brdf.glsl) or the glTF BRDF (brdf_gltf.h) ------------
// wo points to the viewer.
vec3 to_local(surface s, vec3 w) { return vec3(dot(w, s.t), dot(w, s.b), dot(w, s.ns)); }
vec3 bsdf_f(surface s, vec3 wi, vec3 wo)
{
    if (has_flag(PATH_FLAG_GLTF)) return bg_eval(s.gm, to_local(s, wi), to_local(s, wo));
    if (has_flag(PATH_FLAG_GLOSSY)) return brdf_eval(s.brdf, s.ns, wi, wo);
    return dot(s.ns, wi) > 0.0 ? s.albedo / PI : vec3(0.0);
}
// The density (per sr) bsdf_sample draws wi from.
float bsdf_pdf(surface s, vec3 wi, vec3 wo)
{
    if (has_flag(PATH_FLAG_GLTF)) {
        if (has_flag(PATH_FLAG_UNIFORM_BSDF)) return dot(s.ns, wi) > 0.0 ? 1.0 / (2.0 * PI) : 0.0;
        return bg_pdf(s.gm, to_local(s, wi), to_local(s, wo));
    }
    if (has_flag(PATH_FLAG_GLOSSY)) return brdf_pdf(s.brdf, s.ns, wi, wo);
    return max(dot(s.ns, wi), 0.0) / PI;
}
// wi with its pdf and the path weight f cos / pdf; false when the sample carries nothing. Lambert: cosine-weighted,
// weight = albedo. Glossy: brdf_sample's lobe mixture. glTF: bg_sample's mixture of the visible-normal sampler and
// the cosine (or, for tests, uniform directions over the hemisphere). u.xyz used.
bool bsdf_sample(surface s, vec3 wo, vec3 u, out vec3 wi, out float pdf, out vec3 weight)
{
    if (has_flag(PATH_FLAG_GLTF)) {
        vec3 v = to_local(s, wo), l;
        if (!(v.z > 0.0)) return false; // a viewer below the shading normal's plane sees f = 0
        if (has_flag(PATH_FLAG_UNIFORM_BSDF)) {
            float r = sqrt(max(0.0, 1.0 - u.y * u.y)), phi = 2.0 * PI * u.z;
            l = vec3(r * cos(phi), r * sin(phi), u.y);
        } else {
            l = bg_sample(s.gm, v, u.x, u.y, u.z);
        }
        wi = normalize(s.t * l.x + s.b * l.y + s.ns * l.z);
        pdf = bsdf_pdf(s, wi, wo);
        float c = dot(s.ns, wi);
        if (!(c > 0.0) || !(pdf > 0.0)) return false; // below the horizon: f = 0
        weight = bsdf_f(s, wi, wo) * (c / pdf);
        return max(weight.r, max(weight.g, weight.b)) > 0.0;
    }
    if (has_flag(PATH_FLAG_GLOSSY)) {
        if (!brdf_sample(s.brdf, s.ns, wo, u.x, u.y, u.z, wi, pdf)) return false;
        wi = normalize(wi);
        float c = dot(s.ns, wi);
        weight = brdf_eval(s.brdf, s.ns, wi, wo) * (max(c, 0.0) / pdf);
        return c > 0.0 && max(weight.r, max(weight.g, weight.b)) > 0.0;
    }
    wi = sample_cosine(s.ns, u.xy);
    float c = dot(s.ns, wi);
    pdf = c / PI;
    weight = s.albedo;
    return c > 0.0;
}

// ---- estimators ---------------------------------------------------------------------------------------------------
vec3 camera_ray(uvec2 px, uint si, out vec3 org)
{
    vec2 off = has_flag(PATH_FLAG_JITTER) ? rng4(px, si, DIM_PIXEL, frame.seed.xyz).xy : vec2(0.5);
    vec2 ndc = (vec2(px) + off) / vec2(frame.size.xy) * 2.0 - 1.0;
    vec4 a = frame.inv_view_proj * vec4(ndc, 0.0, 1.0), b = frame.inv_view_proj * vec4(ndc, 0.5, 1.0);
    org = a.xyz / a.w;
    return normalize(b.xyz / b.w - org);
}

// What the ray being traced is for.
#define RAY_EXTEND 0u // closest hit: the path's next vertex
#define RAY_SHADOW 1u // any hit: a light sample; `pending` is added when nothing is in the way

// One sample of the radiance through pixel px (docs/path.md "Estimator"). A path vertex k (k = 0: what the camera
// ray hits) adds, by next-event estimation, light reflected k + 1 times; --bounces B allows k <= B.
// The loop traces exactly one ray per trip, from one call site: on a SIMD device (lavapipe runs 8 invocations in
// lock step) every lane then waits in the same traversal loop, whatever its ray is for; with separate call sites
// for camera, shadow and bounce rays the lanes would run each traversal in turn with few of them active.
// Per vertex the rays are: one shadow ray per punctual light, one for the environment sample, one for the
// emitter sample (each only when it can carry light), then the BSDF-sampled continuation.
//
// The RSM diagnostic uses the same machinery: the camera vertex x is replaced by an area sample y of the
// reflecting surfaces with throughput rho_x / pi * cos_x cos_y / |x - y|^2 * A (no ray between x and y), and
// y's shadow rays to the spot and directional lights end the sample.
vec3 trace_sample(uvec2 px, uint si)
{
    const uvec3 seed = frame.seed.xyz;
    const uint B = frame.counts.x, nlights = frame.size.z;
    const bool diagnostic = has_flag(PATH_FLAG_RSM_DIAGNOSTIC);
    vec3 org;
    vec3 dir = camera_ray(px, si, org);
    float tmax = 1.0 / 0.0;
    uint kind = RAY_EXTEND, passes = 0u;
    vec3 L = vec3(0.0), beta = vec3(1.0), pending = vec3(0.0);
    float pdf_bsdf = 0.0; // pdf (per sr) of the BSDF sample that made the current extension ray
    uint k = 0u;          // the current path vertex
    uint next = 0u;       // its next light sample: 0 .. nlights-1 punctual lights, nlights env, nlights+1 emitter, then BSDF
    surface s;
    vec3 wo = vec3(0.0); // towards the previous vertex (the viewer of s)
    for (;;) {
        rt_hit hit;
        uint tri;
        bool occlusion = kind == RAY_SHADOW && !has_flag(PATH_FLAG_ALPHA_MASK);
        bool found = rt_traverse(org, dir, 0.0, tmax, occlusion, hit, tri);
        float xi = has_flag(PATH_FLAG_GLTF) ? rng4(px, si, (PATH_DIMS * k + DIM_ALPHA) ^ (((passes << 4u) | (next & 15u)) << 20u), seed).x : 0.0;
        if (found && has_flag(PATH_FLAG_ALPHA_MASK) && passes < PATH_MAX_PASS_THROUGH && masked_out(hit.prim, hit.u, hit.v, xi)) {
            // The texel is not there: go on from just past it with what is left of the ray.
            vec3 ng = rt_tri_normal(tri);
            vec3 p = rt_offset_ray(rt_tri_point(tri, hit.u, hit.v), dot(ng, dir) < 0.0 ? -ng : ng);
            tmax -= dot(p - org, dir) / dot(dir, dir);
            org = p;
            passes++;
            if (tmax > 0.0) continue;
            found = false;
        }
        passes = 0u;
        if (kind == RAY_SHADOW) {
            if (!found) L += pending;
        } else {
            if (!found) {
                if (has_flag(PATH_FLAG_ENV) && !diagnostic) {
                    if (k == 0u) {
                        L += env_background(dir);
                    } else if (has_flag(PATH_FLAG_BSDF_HITS)) {
                        ivec2 t = env_texel_of(dir);
                        float w = has_flag(PATH_FLAG_ENV_NEE) ? mis_power(pdf_bsdf, env_pdf(t)) : 1.0;
                        L += beta * (w * env_texel(t));
                    }
                }
                break;
            }
            s = surface_at(hit.prim, tri, hit.u, hit.v, dir);
            wo = -dir;
            if (diagnostic) {
                if (!s.reflects || frame.counts.y == 0u) break;
                vec4 u = rng4(px, si, DIM_AREA, seed);
                uint prim = table[table_search(u.x)].prim;
                vec2 bc;
                vec3 ny, y = triangle_point(prim, u.yz, bc, ny);
                vec3 d = y - s.p;
                float d2 = dot(d, d);
                if (!(d2 > 0.0)) break;
                vec3 wi = d * inversesqrt(d2);
                float cx = dot(s.ns, wi);
                surface r = surface_build(prim, bc.x, bc.y, y, ny, wi);
                float cy = -dot(r.ns, wi);
                if (cx <= 0.0 || cy <= 0.0 || !r.reflects) break;
                beta = s.albedo / PI * (cx * cy / d2 * frame.env.y);
                s = r;
            } else {
                if (k == 0u && (s.mflags & MATERIAL_UNLIT) != 0u) { // shown as its colour, like the raster passes
                    L += s.albedo + s.emission;
                    break;
                }
                if (any(greaterThan(s.emission, vec3(0.0)))) {
                    if (k == 0u) {
                        L += s.emission;
                    } else if (has_flag(PATH_FLAG_BSDF_HITS)) {
                        float w = 1.0;
                        if (has_flag(PATH_FLAG_EMITTER_NEE)) {
                            // The pdf light sampling would have had for this point: p_A d^2 / cos (dir is unit),
                            // 0 where it skips the point (grazing), which leaves the whole weight here.
                            float pl = path_light_pdf_sa(materials[s.material].emissive.w, hit.t * hit.t, -dot(s.ng, dir));
                            w = mis_power(pdf_bsdf, pl);
                        }
                        L += beta * (w * s.emission);
                    }
                }
                if ((B != PATH_BOUNCES_UNLIMITED && k > B) || k >= frame.counts.w || !s.reflects) break;
            }
            next = 0u;
        }

        // The next ray from vertex s: a light sample that can carry light, or the continuation.
        bool have_ray = false;
        while (!have_ray) {
            uint n = next++;
            kind = RAY_SHADOW;
            org = rt_offset_ray(s.p, s.ng);
            if (n < nlights) { // punctual light: delta, so no MIS
                gpu_light l = lights[n];
                int type = int(l.direction_type.w);
                vec3 to_light;
                float dist;
                vec3 e = light_irradiance(l, s.p, s.ns, to_light, dist);
                if (max(e.r, max(e.g, e.b)) <= 0.0 || dot(s.ng, to_light) <= 0.0) continue;
                dir = to_light;
                tmax = type == LIGHT_DIRECTIONAL ? 1.0 / 0.0 : dist;
                pending = beta * bsdf_f(s, to_light, wo) * e;
                have_ray = max(pending.r, max(pending.g, pending.b)) > 0.0;
            } else if (diagnostic) {
                break;
            } else if (n == nlights) { // environment: a texel by the map's CDF
                if (!has_flag(PATH_FLAG_ENV_NEE)) continue;
                ivec2 t;
                vec3 wi = env_sample(rng4(px, si, PATH_DIMS * k + DIM_ENV, seed), t);
                float cs = dot(s.ns, wi), pl = path_pdf_clean(env_pdf(t)); // 0: skipped (path_mis.h)
                if (cs <= 0.0 || dot(s.ng, wi) <= 0.0 || !(pl > 0.0)) continue;
                float w = has_flag(PATH_FLAG_BSDF_HITS) ? mis_power(pl, bsdf_pdf(s, wi, wo)) : 1.0;
                dir = wi;
                tmax = 1.0 / 0.0;
                pending = beta * bsdf_f(s, wi, wo) * env_texel(t) * (cs * w / pl);
                have_ray = true;
            } else if (n == nlights + 1u) { // emissive triangle by area x luminance, a uniform point on it
                if (!has_flag(PATH_FLAG_EMITTER_NEE)) continue;
                vec4 u = rng4(px, si, PATH_DIMS * k + DIM_EMITTER, seed);
                uint prim = table[table_search(u.x)].prim;
                vec2 bc;
                vec3 ny, y = triangle_point(prim, u.yz, bc, ny);
                vec3 d = y - s.p;
                float d2 = dot(d, d);
                vec3 wi = d * inversesqrt(max(d2, 1e-30));
                surface e = surface_build(prim, bc.x, bc.y, y, ny, wi);
                float cs = dot(s.ns, wi), cl = -dot(e.ng, wi);
                float pl = path_light_pdf_sa(materials[e.material].emissive.w, d2, cl); // 0: skipped (path_mis.h)
                if (!(d2 > 0.0) || cs <= 0.0 || dot(s.ng, wi) <= 0.0 || cl <= 0.0 || !(pl > 0.0) ||
                    !any(greaterThan(e.emission, vec3(0.0))))
                    continue;
                float w = has_flag(PATH_FLAG_BSDF_HITS) ? mis_power(pl, bsdf_pdf(s, wi, wo)) : 1.0;
                dir = rt_offset_ray(y, e.ng) - org; // to just before the emitter (e.ng faces x): t < 1
                tmax = 1.0;
                pending = beta * bsdf_f(s, wi, wo) * e.emission * (cs * w / pl);
                have_ray = true;
            } else { // continue the path by sampling the BSDF
                // At the last vertex B allows, the continuation can only find emission or the environment.
                if (k == B && (!has_flag(PATH_FLAG_BSDF_HITS) || (!has_flag(PATH_FLAG_ENV) && frame.counts.y == 0u))) break;
                vec4 u = rng4(px, si, PATH_DIMS * k + DIM_BSDF, seed);
                vec3 wi, weight;
                float pdf;
                if (!bsdf_sample(s, wo, u.xyz, wi, pdf, weight) || dot(s.ng, wi) <= 0.0) break; // nothing, or below the true surface
                pdf_bsdf = pdf;
                beta *= weight;
                if (B == PATH_BOUNCES_UNLIMITED && k + 1u >= frame.counts.z) {
                    // Russian roulette (Arvo & Kirk 1990): survive with q = min(max(beta), 0.95), weight 1/q.
                    float q = min(max(beta.r, max(beta.g, beta.b)), 0.95);
                    if (u.w >= q) break;
                    beta /= q;
                }
                kind = RAY_EXTEND;
                dir = wi;
                tmax = 1.0 / 0.0;
                k++;
                have_ray = true;
            }
        }
        if (!have_ray) break;
    }
    return L;
}

void main()
{
    uvec2 gid = gl_GlobalInvocationID.xy;
    if (gid.x >= frame.size.x || gid.y >= dispatch.rows) return;
    uvec2 px = uvec2(gid.x, gid.y + dispatch.row0);
    uint i = 2u * (gid.y * frame.size.x + gid.x);
    // The buffer starts zeroed (path_tracer_add_samples clears it before sample 0), so sample 0 needs no branch.
    vec4 mean = accum[i], m2 = accum[i + 1u];
    uint si = dispatch.sample_index;
    vec4 x = vec4(trace_sample(px, si), 0.0);
    // Welford's running mean and sum of squared deviations (Welford 1962; Knuth TAOCP vol. 2, 4.2.2).
    vec4 delta = x - mean;
    mean += delta / float(si + 1u);
    m2 += delta * (x - mean);
    mean.w = float(si + 1u);
    accum[i] = mean;
    accum[i + 1u] = m2;
}
