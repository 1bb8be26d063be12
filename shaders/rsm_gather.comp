#version 450
#extension GL_GOOGLE_include_directive : require
// Indirect light from reflective shadow maps (Dachsbacher & Stamminger 2005): every RSM texel is a diffuse point
// emitter of its reflected flux; a pixel gathers N texels around its own projection (s, t) with the paper's
// pattern (s + r_max xi1 sin 2pi xi2, t + r_max xi1 cos 2pi xi2), or every texel (exhaustive). docs/rsm.md derives
// the two estimators (paper weights xi1^2, normalised weights xi1 with C = 2 pi r_max^2 S^2 / N) and the clamp.
// One shader, four passes (specialization constant MODE, shared.h): FULL, LOWRES, UPSAMPLE, LIST.
#include "common.glsl"
#include "rsm_common.glsl"
layout(constant_id = 0) const uint MODE = RSM_MODE_FULL;
layout(constant_id = 3) const bool STORE_INDIRECT = true; // also write out_indirect (AOVs, tests)
layout(local_size_x_id = 1, local_size_y_id = 2) in;
layout(std140, binding = RSM_BIND_PARAMS) uniform Params { rsm_gather_params P; };
layout(std430, binding = RSM_BIND_LIGHTS) readonly buffer Lights { rsm_light lights[]; };
// The sample table is uniform (every invocation reads the same entry at the same time): a uniform buffer, which
// llvmpipe reads about 20 % faster than a storage buffer in this loop.
layout(std140, binding = RSM_BIND_SAMPLES) uniform Samples { vec4 samples[RSM_MAX_SAMPLES]; };
layout(binding = RSM_BIND_POSITION) uniform sampler2DArray rsm_position;
layout(binding = RSM_BIND_NORMAL_FLUX) uniform usampler2DArray rsm_normal_flux;
layout(binding = RSM_BIND_GB_ALBEDO) uniform sampler2D gb_albedo;
layout(binding = RSM_BIND_GB_NORMAL) uniform sampler2D gb_normal;
layout(binding = RSM_BIND_GB_POSITION) uniform sampler2D gb_position;
layout(binding = RSM_BIND_DIRECT) uniform sampler2D direct_hdr;
layout(std430, binding = RSM_BIND_LOWRES) buffer Lowres { rsm_lowres_sample lowres[]; };
layout(binding = RSM_BIND_OUT, rgba32f) uniform writeonly image2D out_final;
layout(binding = RSM_BIND_OUT_INDIRECT, rgba32f) uniform writeonly image2D out_indirect;
layout(std430, binding = RSM_BIND_LIST) buffer List { rsm_list head; uint pixels[]; };
layout(std430, binding = RSM_BIND_FLUX) readonly buffer Flux { uvec4 flux_head; uvec4 flux_samples[]; };
layout(binding = RSM_BIND_GB_EMISSIVE) uniform sampler2D gb_emissive;
layout(binding = RSM_BIND_GB_ANISO) uniform sampler2D gb_aniso;
#include "rsm_visibility.glsl"
#include "brdf_gltf.h"

// Glossy receivers (RSM_FLAG_GLTF, docs/rsm.md "Glossy receivers"): the texels stay diffuse emitters (the paper's
// assumption), the receiver reflects their light through the glTF BRDF f(l, v) of brdf_gltf.h with l the direction
// to the texel: L_o = sum_texels f(l_i, v) T_i / pi, T_i = rsm_texel_term x light colour (so that T_i / pi is the
// texel's irradiance). The gather returns E' = sum_texels (pi f(l_i, v) / m) T_i / pi with m = max(base colour,
// RSM_GLTF_MIN_BASE) per channel, which write_pixel turns into L_o = K m / pi E' exactly as it turns a Lambertian
// receiver's irradiance E into K rho / pi E: the filter and the upsampling average E', a quantity as smooth as the
// irradiance where the receiver is Lambertian (f = base / pi gives E' = E where base >= m). The frame, the view
// direction and the normal bent to n.v >= 1e-3 are lighting.comp's shade_gltf, which lights the same pixel directly.
// The receiver's state is per invocation (set by receiver_gltf before gather; rg_on false: Lambert, bit for bit the
// gather of before).
bool rg_on = false;
bg_material rg_m;
vec3 rg_t, rg_b, rg_n, rg_v, rg_k;

vec3 receiver_base(vec3 base) { return max(base, vec3(RSM_GLTF_MIN_BASE)); }

// Sets the receiver at pixel px (world position x, G-buffer normal n, base colour) and returns the normal the gather
// uses (n, bent towards the viewer where n.v < 1e-3).
vec3 receiver_gltf(ivec2 px, vec3 x, vec3 n, vec3 base)
{
    vec3 v = P.camera_ortho.x > 0.5 ? -P.camera_forward.xyz : normalize(P.camera.xyz - x);
    float nv = dot(n, v);
    if (nv < 1e-3) n = normalize(n + v * (1e-3 - nv));
    nv = max(dot(n, v), 1e-3);
    vec4 aniso = texelFetch(gb_aniso, px, 0);
    rg_m.base = base, rg_m.metallic = texelFetch(gb_emissive, px, 0).w, rg_m.roughness = texelFetch(gb_normal, px, 0).w;
    rg_m.anisotropy = 0.0, rg_m.aniso_cos = 1.0, rg_m.aniso_sin = 0.0;
    vec3 t = abs(n.x) > 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 ta = aniso.xyz - n * dot(n, aniso.xyz);
    if (aniso.w > 0.0 && dot(ta, ta) > 1e-12) t = ta, rg_m.anisotropy = clamp(aniso.w, 0.0, 1.0);
    t = normalize(t - n * dot(n, t));
    rg_t = t, rg_b = cross(n, t), rg_n = n;
    rg_v = vec3(dot(v, rg_t), dot(v, rg_b), nv);
    rg_k = PI / receiver_base(base);
    rg_on = true;
    return n;
}

// One texel's term (rsm_texel_term), times pi f(l, v) / m at a glossy receiver.
vec3 texel_term(vec4 pos_a, uvec4 nf, vec3 x, vec3 n, float w)
{
    vec3 t = rsm_texel_term(pos_a, nf, x, n, w);
    if (!rg_on) return t;
    vec3 d = pos_a.xyz - x;
    float d2 = dot(d, d);
    if (!(d2 > 0.0)) return vec3(0.0);
    vec3 l = d * inversesqrt(d2);
    return t * bg_eval(rg_m, vec3(dot(l, rg_t), dot(l, rg_b), dot(l, rg_n)), rg_v) * rg_k;
}

// --sampling flux (docs/rsm.md, "Importance sampling"): two techniques over the map's uv square of every layer,
// combined by the balance heuristic: N_p pattern samples per light (the polar pattern, its radius stratified and
// jittered: density N_p / (2 pi r r_max) in the disc around the pixel's projection; b, the cell's index in the 4 x 4
// tile, offsets the jitter as the rotation) and the frame's N_f texels drawn in proportion to their flux luminance over
// all layers, the same for every pixel (density N_f S^2 lum / total, uniform inside the texel). A
// sample at u of layer l adds S^2 T(u) colour / (N_p p_pat(u) + N_f p_flux(u)): unbiased for the sum over all texels
// of all layers, with no truncation at r_max (the flux technique covers the whole map).
vec3 gather_flux(vec3 x, vec3 n, float turns, uint b)
{
    if (P.size.z == 0u) return vec3(0.0); // no RSM light (the flux passes did not run)
    float ck = P.camera_ortho.z, rmax = P.pattern.x, Np = float(P.size.w), Nf = P.flux.x;
    float total = uintBitsToFloat(flux_head.x);
    float kf = Nf / max(total, 1e-30);
    vec2 cs = vec2(cos(2.0 * PI * turns), sin(2.0 * PI * turns));
    float jr = fract(P.flux.y + (float(b) + 0.5) * (1.0 / 16.0));
    vec2 st[RSM_MAX_LAYERS];
    vec3 E = vec3(0.0);
    for (uint l = 0u; l < P.size.z; l++) {
        rsm_light L = lights[l];
        int S = int(L.params.w);
        float fs = float(S), S2 = fs * fs;
        st[l] = rsm_project(L, x);
        vec3 El = vec3(0.0);
        for (uint k = 0u; k < P.size.w; k++) {
            vec4 t = samples[k];
            float xi1 = max((float(k) + jr) / Np, 1e-7);
            vec2 dir = t.xy / t.w;
            vec2 uv = st[l] + (rmax * xi1) * vec2(cs.x * dir.x - cs.y * dir.y, cs.y * dir.x + cs.x * dir.y);
            bool inside = all(greaterThanEqual(uv, vec2(0.0))) && all(lessThan(uv, vec2(1.0)));
            ivec3 tc = ivec3(clamp(ivec2(floor(uv * fs)), ivec2(0), ivec2(S - 1)), int(l));
            vec4 pa = texelFetch(rsm_position, tc, 0);
            uvec4 nf = texelFetch(rsm_normal_flux, tc, 0);
            float dens = Np / (2.0 * PI * rmax * rmax * xi1) + kf * S2 * rsm_texel_lum(nf, L.color.rgb);
            El += texel_term(vec4(pa.xyz, pa.w * ck), nf, x, n, inside ? S2 / dens : 0.0);
        }
        E += El * L.color.rgb;
    }
    if (!(total > 0.0)) return E * (1.0 / PI);
    for (uint k = 0u; k < uint(Nf); k++) {
        uvec4 e = flux_samples[k];
        uint l = e.y;
        rsm_light L = lights[l];
        int S = int(L.params.w);
        float fs = float(S), S2 = fs * fs;
        ivec3 tc = ivec3(int(e.x & 0xffffu), int(e.x >> 16u), int(l));
        vec2 uv = (vec2(tc.xy) + vec2(uintBitsToFloat(e.z), uintBitsToFloat(e.w))) / fs;
        float r = length(uv - st[l]);
        vec4 pa = texelFetch(rsm_position, tc, 0);
        uvec4 nf = texelFetch(rsm_normal_flux, tc, 0);
        float pp = r < rmax && r > 0.0 ? Np / (2.0 * PI * r * rmax) : 0.0;
        float dens = pp + kf * S2 * rsm_texel_lum(nf, L.color.rgb);
        E += texel_term(vec4(pa.xyz, pa.w * ck), nf, x, n, dens > 0.0 ? S2 / dens : 0.0) * L.color.rgb;
    }
    return E * (1.0 / PI);
}

// Irradiance (lux) at x with normal n from one bounce off every RSM, indirect visibility ignored unless --visibility
// asks for it (RSM_FLAG_VIS_*: every term times rsm_visibility's V; not with --sampling flux). px: the pixel
// (the hashed rotation), cell: the gathering cell (the interleaved rotation; the low-resolution sample at F > 1).
vec3 gather(vec3 x, vec3 n, uvec2 px, uvec2 cell)
{
    bool exhaustive = (P.lowres.w & RSM_FLAG_EXHAUSTIVE) != 0u;
    if (!exhaustive && (P.lowres.w & RSM_FLAG_FLUX) != 0u) {
        // The cell's offset of the radius jitter: its Bayer index (interleaved), a hash of the pixel (rotated) or 0.
        uint b = (P.lowres.w & RSM_FLAG_ROTATE) != 0u       ? min(uint(rsm_pixel_turns(px, 0.0) * 16.0), 15u)
                 : (P.lowres.w & RSM_FLAG_INTERLEAVE) != 0u ? rsm_bayer16(cell)
                                                            : 0u;
        float turns = (P.lowres.w & RSM_FLAG_ROTATE) != 0u       ? rsm_pixel_turns(px, P.pattern.w)
                      : (P.lowres.w & RSM_FLAG_INTERLEAVE) != 0u ? rsm_interleave_turns(cell, P.pattern.w)
                                                                 : P.pattern.w;
        return gather_flux(x, n, turns, b);
    }
    bool paper = (P.lowres.w & RSM_FLAG_PAPER) != 0u;
    float turns = (P.lowres.w & RSM_FLAG_ROTATE) != 0u       ? rsm_pixel_turns(px, P.pattern.w)
                  : (P.lowres.w & RSM_FLAG_INTERLEAVE) != 0u ? rsm_interleave_turns(cell, P.pattern.w)
                                                             : P.pattern.w;
    vec2 cs = vec2(cos(2.0 * PI * turns), sin(2.0 * PI * turns));
    float ck = P.camera_ortho.z; // the near-contact clamp (1), or none (0: measurements only)
    // --visibility (rsm_visibility.glsl): each term times V(x, x_p), x projected into both views once per pixel.
    bool vis = (P.lowres.w & (RSM_FLAG_VIS_LIGHT | RSM_FLAG_VIS_SCREEN)) != 0u;
    vec4 cx = P.camera_view_proj * vec4(x, 1.0);
    vec3 E = vec3(0.0);
    for (uint l = 0u; l < P.size.z; l++) {
        rsm_light L = lights[l];
        int S = int(L.params.w);
        vec4 lx = L.view_proj * vec4(x, 1.0);
        vec3 El = vec3(0.0);
        // Two copies of the exhaustive loop: llvmpipe runs at most 65535 loop iterations per invocation in all (gallivm's
        // loop limiter, which counts the march's loop once per texel even where no lane enters it), so the march
        // must not sit in the plain sum's loop (S = 256: 65536 texels). With the march, S^2 (K + 1) < 65536 there.
        if (exhaustive && !vis) {
            for (int j = 0; j < S; j++)
                for (int i = 0; i < S; i++) {
                    ivec3 tc = ivec3(i, j, int(l));
                    vec4 pa = texelFetch(rsm_position, tc, 0);
                    El += texel_term(vec4(pa.xyz, pa.w * ck), texelFetch(rsm_normal_flux, tc, 0), x, n, 1.0);
                }
        } else if (exhaustive) {
            for (int j = 0; j < S; j++)
                for (int i = 0; i < S; i++) {
                    ivec3 tc = ivec3(i, j, int(l));
                    vec4 pa = texelFetch(rsm_position, tc, 0);
                    float v = pa.w != 0.0 && dot(n, pa.xyz - x) > 0.0 ? rsm_visibility(L, l, x, lx, cx, pa.xyz, uint(j * S + i)) : 1.0;
                    El += texel_term(vec4(pa.xyz, pa.w * ck), texelFetch(rsm_normal_flux, tc, 0), x, n, v);
                }
        } else {
            vec2 st = rsm_project(L, x);
            float rmax = P.pattern.x, fs = float(S);
            for (uint k = 0u; k < P.size.w; k++) {
                vec4 t = samples[k];
                vec2 uv = st + rmax * vec2(cs.x * t.x - cs.y * t.y, cs.y * t.x + cs.x * t.y);
                float w = paper ? t.z : t.w;
                // Samples outside the map land on no texel: zero weight (branch-free, the fetch is clamped).
                bool inside = all(greaterThanEqual(uv, vec2(0.0))) && all(lessThan(uv, vec2(1.0)));
                ivec3 tc = ivec3(clamp(ivec2(floor(uv * fs)), ivec2(0), ivec2(S - 1)), int(l));
                vec4 pa = texelFetch(rsm_position, tc, 0);
                // Only where the term can be non-zero (a texel with geometry, on the receiver's front side, in front
                // of the texel): the march costs K steps, the test a few operations.
                vec3 d = pa.xyz - x;
                if (vis && inside && pa.w != 0.0 && dot(n, d) > 0.0) w *= rsm_visibility(L, l, x, lx, cx, pa.xyz, k);
                El += texel_term(vec4(pa.xyz, pa.w * ck), texelFetch(rsm_normal_flux, tc, 0), x, n, inside ? w : 0.0);
            }
            El *= P.pattern.y;
        }
        E += El * L.color.rgb;
    }
    return E * (1.0 / PI);
}

// A glossy receiver's pixel of the list (the upsampling could not serve it; docs/rsm.md "Glossy receivers", "The
// list pixels"): no filtered neighbour averages its pattern, and the peaked factor pi f / m makes one pattern's
// noise about twice a Lambertian receiver's, so with the interleaved pattern it averages the gathers of the
// RSM_GLTF_LIST_CELLS cells of the 2 x 2 block from px (4 of the tile's 16 rotations, evenly spread by the Bayer order).
// Other patterns, and every texel, gather once (averaging the same rotation would change nothing).
vec3 gather_list_gltf(vec3 x, vec3 n, ivec2 px)
{
    uint f = P.lowres.w;
    if ((f & RSM_FLAG_INTERLEAVE) == 0u || (f & (RSM_FLAG_ROTATE | RSM_FLAG_EXHAUSTIVE)) != 0u) return gather(x, n, uvec2(px), uvec2(px));
    vec3 E = vec3(0.0);
    for (uint k = 0u; k < RSM_GLTF_LIST_CELLS; k++) E += gather(x, n, uvec2(px), uvec2(px) + uvec2(k & 1u, k >> 1u));
    return E * (1.0 / float(RSM_GLTF_LIST_CELLS));
}

// Final radiance = direct (foundation renderer: direct light, emission, background, SH environment) + indirect
// K rho/pi E on lit (non-unlit) surfaces (glossy receivers: rho = m, E = E', above).
void write_pixel(ivec2 px, vec3 E, vec4 albedo, bool covered, bool exact)
{
    vec3 rho = (P.lowres.w & RSM_FLAG_GLTF) != 0u ? receiver_base(albedo.rgb) : albedo.rgb;
    vec3 ind = covered ? P.pattern.z * rho * (1.0 / PI) * E : vec3(0.0);
    imageStore(out_final, px, vec4(texelFetch(direct_hdr, px, 0).rgb + ind, 1.0));
    if (STORE_INDIRECT) imageStore(out_indirect, px, vec4(ind, exact ? 1.0 : 0.0));
}

// The pixel of low-resolution sample ij: F ij + o, o the grid's offset (F/2 for the fixed grid; per frame under
// temporal accumulation, rsm_lowres_offset), clamped to the image.
ivec2 sample_pixel(ivec2 ij)
{
    int F = int(P.lowres.x);
    return min(ij * F + ivec2(P.grid.xy), ivec2(P.size.xy) - 1);
}

// World size of F pixels at x (what "close" means for the upsampling).
float footprint(vec3 x)
{
    float pix = P.camera_ortho.x > 0.5 ? P.camera_ortho.y : P.camera.w * length(x - P.camera.xyz);
    return pix * float(P.lowres.x);
}

// The upsampling pass (the paper's section 4): each invocation serves a 2 x 2 quad of pixels. A pixel is
// interpolated bilinearly from the four nearest low-resolution samples, using only those whose normal and position
// are close to its own; with fewer suitable samples than min(upsample.w, corners of non-zero weight) it joins the
// list and is gathered exactly. For even F and an even grid offset the four pixels of a quad (at even coordinates)
// share their four corners, so these are fetched once per quad; a pixel whose corners differ fetches its own.
struct corners {
    vec4 E[4], pos[4], nrm[4];
};

corners load_corners(ivec2 i0)
{
    corners c;
    ivec2 last = ivec2(P.lowres.yz) - 1;
    for (int k = 0; k < 4; k++) {
        ivec2 ij = clamp(i0 + ivec2(k & 1, k >> 1), ivec2(0), last);
        rsm_lowres_sample ls = lowres[ij.y * int(P.lowres.y) + ij.x];
        c.E[k] = ls.irradiance;
        c.pos[k] = ls.position;
        c.nrm[k] = ls.normal;
    }
    return c;
}

void upsample_pixel(ivec2 id, ivec2 i0, vec2 f, corners c)
{
    vec4 pos = texelFetch(gb_position, id, 0), albedo = texelFetch(gb_albedo, id, 0);
    bool covered = pos.w != 0.0 && albedo.a != 0.0;
    if (!covered) {
        write_pixel(id, vec3(0.0), albedo, false, true);
        return;
    }
    vec3 n = normalize(texelFetch(gb_normal, id, 0).xyz);
    float fp = footprint(pos.xyz);
    float tp = P.upsample.y * fp, td2 = P.upsample.z * P.upsample.z * fp * fp;
    vec4 wq = vec4((1.0 - f.x) * (1.0 - f.y), f.x * (1.0 - f.y), (1.0 - f.x) * f.y, f.x * f.y);
    vec3 Esum = vec3(0.0);
    float wsum = 0.0, suitable = 0.0, needed = 0.0;
    // Branch-free (masks): llvmpipe runs this about 2x faster than with early continues.
    for (int k = 0; k < 4; k++) {
        float w = wq[k];
        vec3 dd = c.pos[k].xyz - pos.xyz;
        bool ok = w > 0.0 && c.E[k].w != 0.0 && dot(n, c.nrm[k].xyz) >= P.upsample.x && abs(dot(n, dd)) <= tp && dot(dd, dd) <= td2;
        float m = ok ? 1.0 : 0.0;
        needed += w > 0.0 ? 1.0 : 0.0;
        suitable += m;
        wsum += m * w;
        Esum += (m * w) * c.E[k].rgb;
    }
    if (suitable >= min(P.upsample.w, needed) && wsum > 0.0) {
        write_pixel(id, Esum / wsum, albedo, true, suitable == 1.0 && needed == 1.0 && sample_pixel(i0) == id);
        return;
    }
    uint slot = atomicAdd(head.count, 1u);
    pixels[slot] = uint(id.y) * P.size.x + uint(id.x);
    if ((slot & 63u) == 0u) atomicAdd(head.dispatch_x, 1u);
}

void upsample()
{
    ivec2 q = ivec2(gl_GlobalInvocationID.xy) * 2;
    if (q.x >= int(P.size.x) || q.y >= int(P.size.y)) return;
    // Pixel p lies at (p - o) / F in the sample grid (o the grid's offset: sample_pixel).
    float F = float(P.lowres.x);
    vec2 h = vec2(P.grid.xy);
    ivec2 iq = ivec2(floor((vec2(q) - h) / F));
    corners cq = load_corners(iq);
    for (int k = 0; k < 4; k++) {
        ivec2 id = q + ivec2(k & 1, k >> 1);
        if (id.x >= int(P.size.x) || id.y >= int(P.size.y)) continue;
        vec2 g = (vec2(id) - h) / F;
        ivec2 i0 = ivec2(floor(g));
        upsample_pixel(id, i0, g - vec2(i0), i0 == iq ? cq : load_corners(i0));
    }
}

void main()
{
    if (MODE == RSM_MODE_UPSAMPLE) {
        upsample();
        return;
    }
    if (MODE == RSM_MODE_LIST) {
        uint i = gl_GlobalInvocationID.x;
        if (i >= head.count) return;
        ivec2 px = ivec2(pixels[i] % P.size.x, pixels[i] / P.size.x);
        vec3 x = texelFetch(gb_position, px, 0).xyz, n = normalize(texelFetch(gb_normal, px, 0).xyz);
        vec4 albedo = texelFetch(gb_albedo, px, 0);
        if ((P.lowres.w & RSM_FLAG_GLTF) != 0u) n = receiver_gltf(px, x, n, albedo.rgb);
        write_pixel(px, (P.lowres.w & RSM_FLAG_GLTF) != 0u ? gather_list_gltf(x, n, px) : gather(x, n, uvec2(px), uvec2(px)), albedo, true, true);
        return;
    }
    ivec2 id = ivec2(gl_GlobalInvocationID.xy);
    if (MODE == RSM_MODE_LOWRES) {
        if (id.x >= int(P.lowres.y) || id.y >= int(P.lowres.z)) return;
        ivec2 px = sample_pixel(id);
        vec4 pos = texelFetch(gb_position, px, 0);
        vec3 n = normalize(texelFetch(gb_normal, px, 0).xyz);
        vec4 albedo = texelFetch(gb_albedo, px, 0);
        bool covered = pos.w != 0.0 && albedo.a != 0.0;
        // The sample keeps the G-buffer's normal for the upsampling and the filter; the gather may bend it.
        vec3 ng = covered && (P.lowres.w & RSM_FLAG_GLTF) != 0u ? receiver_gltf(px, pos.xyz, n, albedo.rgb) : n;
        vec3 E = covered ? gather(pos.xyz, ng, uvec2(px), uvec2(id)) : vec3(0.0);
        // The upsampling reads the samples' geometry from here: one storage buffer load each instead of three
        // texture fetches (texel fetches from the G-buffer cost llvmpipe about 10 ns each in that pass).
        lowres[id.y * int(P.lowres.y) + id.x] = rsm_lowres_sample(vec4(E, covered ? 1.0 : 0.0), vec4(pos.xyz, 1.0), vec4(n, 0.0));
        return;
    }
    // FULL
    if (id.x >= int(P.size.x) || id.y >= int(P.size.y)) return;
    vec4 pos = texelFetch(gb_position, id, 0), albedo = texelFetch(gb_albedo, id, 0);
    bool covered = pos.w != 0.0 && albedo.a != 0.0;
    vec3 n = normalize(texelFetch(gb_normal, id, 0).xyz);
    if (covered && (P.lowres.w & RSM_FLAG_GLTF) != 0u) n = receiver_gltf(id, pos.xyz, n, albedo.rgb);
    vec3 E = covered ? gather(pos.xyz, n, uvec2(id), uvec2(id)) : vec3(0.0);
    write_pixel(id, E, albedo, covered, true);
}
