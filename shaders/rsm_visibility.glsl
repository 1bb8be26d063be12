// Indirect visibility for the RSM gather (--visibility, docs/rsm.md "Indirect visibility"): is the segment from the
// receiver x to the texel's surface point x_p free? src/passes/rsm_visibility.c is the C twin, operation for operation.
//
// RSM ignores occlusion between reflector and receiver by design (Dachsbacher & Stamminger 2005, section 3: "we
// ignore occlusion for the indirect light"), which overestimates the one-bounce light by 1 / V, V the region's
// visibility factor (docs/rsm.md: floor x1.39, walls x1.2 on the built-in box). The irradiance with visibility is
//
//   E(x) = sum_p E_p(x) V(x, x_p),   V = 1 when the open segment (x, x_p) meets no surface, else 0,
//
// so each gathered term is multiplied by an estimate of V: the segment is marched in K steps, at the points
// y_k = x + t_k (x_p - x), t_k = (k + h) / K, k = 0 .. K-1, with h in [0, 1) a per-sample offset (a Weyl sequence
// of the sample's index: the K steps of the N samples together cover the segment densely instead of at K fixed
// depths, which would show as contour bands), and V = 0 as soon as one y_k is inside the scene's solid.
//
// "Inside the solid" is judged from the two depth images the frame already has, each a height field seen from its
// own eye: the RSM (the first surfaces from the light, the same layer the texels come from) and the camera G-buffer.
// A point y is *hidden* in a view when it lies behind that view's first surface along its ray:
// |y - eye| > |p - eye| + b, p the surface point stored at y's texel (pixel), b a bias of kb footprints of that
// texel (pixel) at p, for the texel's quantisation (a surface seen at angle theta from its normal changes depth by
// a footprint times tan theta across one texel: the light's bias is scaled by it, from the texel's area; the
// camera's is not, the AND of mode both covering its grazing surfaces; kb is measured in docs/rsm.md). Screen-space tests of indirect samples against the camera depth
// are those of Ritschel, Grosch & Seidel 2009 ("Approximating dynamic global illumination in image space", I3D:
// SSDO's occlusion of the indirect bounce); marching the light's depth map is a shadow-map test (Williams 1978) at
// each step. One view alone takes the whole volume behind its surfaces for solid: the light's view blocks every
// segment through a box's shadow, the camera's every segment behind a box. Their intersection -- hidden in both --
// approximates the solid far better (it is the depth-map analogue of the visual hull, Laurentini 1994: space seen
// empty from any view is empty), which is the mode `both`:
//   rsm:    V = 0 when some y_k is hidden from the light (a y_k outside the map is not hidden);
//   screen: V = 0 when some y_k is hidden from the camera (outside the screen: not hidden);
//   both:   V = 0 when some y_k is hidden from both; a y_k outside one view is judged by the other alone, outside
//           both it is free.
// The ends of the segment are safe without special cases: points just off the receiver (toward x_p, on its front
// side, n.(x_p - x) > 0) are in front of the surface the camera sees at x, and points just off the texel are in front
// of the surface the light sees there. Cost: K steps, each two texel fetches at most (the clip-space positions of
// the ends are projected once per sample and interpolated: projection is linear in homogeneous coordinates).
#ifndef RSM_VISIBILITY_GLSL
#define RSM_VISIBILITY_GLSL
#include "rsm_common.glsl"

// The sample's offset h in [0, 1): the fractional part of k times the golden ratio, in 24-bit fixed point (exact in
// float, so the C twin computes the same value).
float rsm_vis_offset(uint k)
{
    return float((k * 2654435769u) >> 8u) * (1.0 / 16777216.0);
}

// y (clip position c in the light's view, world position y) hidden from light L? *outside: the light's map does not
// cover y.
bool rsm_vis_hidden_light(rsm_light L, uint l, vec4 c, vec3 y, float kb, out bool outside)
{
    outside = true;
    if (c.w <= 1e-6) return false;
    vec2 uv = c.xy / c.w * 0.5 + 0.5;
    if (!(all(greaterThanEqual(uv, vec2(0.0))) && all(lessThan(uv, vec2(1.0))))) return false;
    outside = false;
    int S = int(L.params.w);
    vec4 ps = texelFetch(rsm_position, ivec3(min(ivec2(uv * float(S)), ivec2(S - 1)), int(l)), 0);
    if (ps.w == 0.0) return false; // the light's ray through this texel hits nothing
    // The bias is slope-scaled from what the fetch already holds: a texel of cross-section fp^2 (perpendicular to the
    // light) on a surface at angle theta to it has the area A_p = fp^2 / cos theta (ps.w = A_p / pi) and spans
    // fp tan theta ~ A_p / fp in depth; kb times the larger of fp and A_p / fp, the latter at most 16 fp (a_p is
    // large on silhouette texels, whose derivatives straddle two surfaces).
    if (int(L.position_type.w) == LIGHT_DIRECTIONAL) {
        float fp = sqrt(L.params.z);
        return dot(y - ps.xyz, L.direction_range.xyz) > kb * clamp(PI * ps.w / fp, fp, 16.0 * fp);
    }
    float ds = length(ps.xyz - L.position_type.xyz);
    float fp = (2.0 * L.params.z / L.params.w) * ds;
    return length(y - L.position_type.xyz) > ds + kb * clamp(PI * ps.w / fp, fp, 16.0 * fp);
}

// y (clip position c in the camera's view) hidden from the camera? *outside: off the screen or behind the camera.
bool rsm_vis_hidden_camera(vec4 c, vec3 y, float kb, out bool outside)
{
    outside = true;
    if (c.w <= 1e-6) return false;
    vec2 uv = c.xy / c.w * 0.5 + 0.5;
    if (!(all(greaterThanEqual(uv, vec2(0.0))) && all(lessThan(uv, vec2(1.0))))) return false;
    outside = false;
    vec4 p = texelFetch(gb_position, min(ivec2(uv * vec2(P.size.xy)), ivec2(P.size.xy) - 1), 0);
    if (p.w == 0.0) return false; // background: nothing in front
    if (P.camera_ortho.x > 0.5) return dot(y - p.xyz, P.camera_forward.xyz) > kb * P.camera_ortho.y;
    float ds = length(p.xyz - P.camera.xyz);
    return length(y - P.camera.xyz) > ds + kb * P.camera.w * ds;
}

// V(x, x_p) of the mode in P.lowres.w (RSM_FLAG_VIS_*) for light L (layer l): 1 or 0. lx, cx: x in the light's and
// the camera's clip space (once per pixel); k: the sample's index (its step offset).
float rsm_visibility(rsm_light L, uint l, vec3 x, vec4 lx, vec4 cx, vec3 xp, uint k)
{
    bool use_l = (P.lowres.w & RSM_FLAG_VIS_LIGHT) != 0u, use_c = (P.lowres.w & RSM_FLAG_VIS_SCREEN) != 0u;
    vec4 lp = L.view_proj * vec4(xp, 1.0), cp = P.camera_view_proj * vec4(xp, 1.0);
    float h = rsm_vis_offset(k), kb = P.visibility.y, inv_k = P.visibility.z;
    uint K = uint(P.visibility.x);
    for (uint s = 0u; s < K; s++) {
        float t = (float(s) + h) * inv_k;
        vec3 y = x + (xp - x) * t; // as the C twin (mix rounds differently)
        bool out_l = true, out_c = true;
        bool hl = use_l && rsm_vis_hidden_light(L, l, lx + (lp - lx) * t, y, kb, out_l);
        // In mode both a step the light sees is free whatever the camera says: its fetch is skipped (most steps).
        bool hc = use_c && (!use_l || hl || out_l) && rsm_vis_hidden_camera(cx + (cp - cx) * t, y, kb, out_c);
        bool blocked = use_l && use_c ? (hl || out_l) && (hc || out_c) && !(out_l && out_c) : hl || hc;
        if (blocked) return 0.0;
    }
    return 1.0;
}
#endif
