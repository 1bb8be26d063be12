// The temporal pass's history at a surface point (docs/rsm-temporal.md): x projected by the history's view-projection
// to the pixel p' it is held at (pixel centres at integer + 1/2, as the rasteriser), the four history texels around p'
// weighted bilinearly, each tap kept only where its surface is x's: |n . (x_t - x)| <= tol (world units) and
// n . n_t >= cos_min. Returns the kept taps' normalised mean (rgb colour, w frames), all 0 where nothing is kept (a
// disoccluded or off-screen point). rsm_temporal.comp accumulates with it, rsm_filter.comp relaxes with its w. The
// includer defines RSM_HISTORY_TEXEL(i), the history's texel i (rsm_temporal_texel). C twin: rsm_history_cpu
// (src/passes/rsm_temporal.c), operation for operation.
#ifndef RSM_HISTORY_GLSL
#define RSM_HISTORY_GLSL
vec4 rsm_history_fetch(mat4 prev_view_proj, ivec2 size, vec3 x, vec3 n, float tol, float cos_min)
{
    vec4 c = prev_view_proj * vec4(x, 1.0);
    if (c.w <= 1e-6) return vec4(0.0);
    vec2 p = (c.xy / c.w * 0.5 + 0.5) * vec2(size) - 0.5;
    vec2 b = floor(p), f = p - b;
    vec4 sum = vec4(0.0);
    float wsum = 0.0;
    for (int k = 0; k < 4; k++) {
        int dx = k & 1, dy = k >> 1;
        ivec2 q = ivec2(b) + ivec2(dx, dy);
        if (q.x < 0 || q.y < 0 || q.x >= size.x || q.y >= size.y) continue;
        float w = (dx == 1 ? f.x : 1.0 - f.x) * (dy == 1 ? f.y : 1.0 - f.y);
        rsm_temporal_texel t = RSM_HISTORY_TEXEL(q.y * size.x + q.x);
        if (w <= 0.0 || t.indirect.w <= 0.0 || t.position.w == 0.0) continue;
        if (abs(dot(n, t.position.xyz - x)) > tol || dot(n, t.normal.xyz) < cos_min) continue;
        sum += w * t.indirect;
        wsum += w;
    }
    return wsum > 1e-4 ? sum / wsum : vec4(0.0);
}
#endif
