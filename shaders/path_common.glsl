// The path tracer's building blocks (docs/path.md): the counter-based RNG, sampling routines with their pdfs,
// texture and environment lookups, the scene's per-triangle data. Include only; path_trace.glsl declares the
// buffers these functions read before including this file.
#ifndef PATH_COMMON_GLSL
#define PATH_COMMON_GLSL

// ---- random numbers ---------------------------------------------------------------------------------------------
// A counter-based generator: every random number is a hash of (pixel x, pixel y, sample index, dimension) mixed
// with the seed, so a sample never depends on how the work was split into dispatches, and the same seed gives
// the same image bit for bit. pcg4d (Jarzynski & Olano 2020, "Hash Functions for GPU Rendering", JCGT 9(3)):
// one call turns 4 words into 4 well-mixed words, i.e. 4 uniform numbers per dimension index.
uvec4 pcg4d(uvec4 v)
{
    v = v * 1664525u + 1013904223u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    v ^= v >> 16u;
    v.x += v.y * v.w;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v.w += v.y * v.z;
    return v;
}
// Uniform in [0, 1): the top 24 bits, exactly representable.
vec4 rng4(uvec2 px, uint sample_index, uint dim, uvec3 seed)
{
    uvec4 h = pcg4d(uvec4(px.x ^ seed.x, px.y ^ seed.y, sample_index, dim ^ seed.z));
    return vec4(h >> 8u) * (1.0 / 16777216.0);
}
// Dimensions: PATH_DIMS per path vertex, then a slot.
#define PATH_DIMS 8u
#define DIM_PIXEL 0u    // jitter (camera vertex only)
#define DIM_ENV 1u      // environment light sample: texel row, column, position in the texel (4 numbers)
#define DIM_EMITTER 2u  // emitter: triangle, 2 barycentric numbers
#define DIM_BSDF 3u     // BSDF lobe and direction (3 numbers), Russian roulette (1)
#define DIM_AREA 4u     // RSM diagnostic: reflecting triangle and point
#define DIM_ALPHA 5u    // --brdf gltf, alpha BLEND: the stochastic-transparency threshold of one surface a ray meets
                        // (the dimension's bits 20 and up tell the surfaces and rays of one vertex apart)

// ---- sampling -----------------------------------------------------------------------------------------------------
// Right-handed frame (t, b, n) around a unit n (Duff et al. 2017, as vmath.h v3_frame).
void frame_of(vec3 n, out vec3 t, out vec3 b)
{
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}
// Cosine-weighted direction about n (Malley's method: a uniform point of the unit disk lifted to the hemisphere):
// pdf = cos(theta) / pi per steradian.
vec3 sample_cosine(vec3 n, vec2 u)
{
    float r = sqrt(u.x), phi = 2.0 * PI * u.y;
    vec3 t, b;
    frame_of(n, t, b);
    return normalize(t * (r * cos(phi)) + b * (r * sin(phi)) + n * sqrt(max(0.0, 1.0 - u.x)));
}
// Uniform point of a triangle: barycentrics (1 - sqrt(u1), sqrt(u1)(1 - u2), sqrt(u1) u2) (Osada et al. 2002);
// pdf = 1 / area.
vec2 sample_triangle_uv(vec2 u)
{
    float a = sqrt(u.x);
    return vec2(a * (1.0 - u.y), a * u.y);
}
// Power heuristic with beta = 2 (Veach & Guibas 1995): weight of strategy a against b, pdfs per steradian;
// NaN-free for every input, and the light-sampling density path_light_pdf_sa (path_mis.h, shared with C).
#include "path_mis.h"
float mis_power(float pa, float pb) { return path_mis_power(pa, pb); }
float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

#endif
