// Structs and binding indices shared by C and GLSL: declared once here, never mirrored.
// C sees plain structs with _Static_assert on sizes/offsets; GLSL sees the same fields in std430/std140 layout.
// Rules that keep the two identical: only 4-byte scalars, vec4/uvec4/ivec4 and mat4 (no vec3 members, which
// std430 aligns to 16 bytes); pad every struct to a multiple of 16 bytes by hand.
#ifndef BOUNCE_SHARED_H
#define BOUNCE_SHARED_H

#if defined(__STDC__) || defined(__cplusplus)
#include <assert.h>
#include <stddef.h>
#include <stdint.h>
typedef struct { float x, y, z, w; } gvec4;
typedef struct { uint32_t x, y, z, w; } guvec4;
typedef struct { int32_t x, y, z, w; } givec4;
typedef struct { float m[16]; } gmat4;
typedef uint32_t guint;
#define vec4 gvec4
#define uvec4 guvec4
#define ivec4 givec4
#define mat4 gmat4
#define uint guint
#define SHARED_STRUCT(name) typedef struct name name; struct name
#define SHARED_SIZE(name, size) _Static_assert(sizeof(name) == (size), #name " size must match GLSL")
#define SHARED_OFFSET(name, field, off) _Static_assert(offsetof(name, field) == (off), #name "." #field " offset")
#else
#define SHARED_STRUCT(name) struct name
// GLSL: a constant that swallows the statement's semicolon (the size check itself is the C side's).
#define SHARED_SIZE(name, size) const uint SHARED_SIZEOF_##name = size
#define SHARED_OFFSET(name, field, off) const uint SHARED_OFFSETOF_##name##_##field = off
#endif

// ---- section: common --------------------------------------------------------------------------------------
#define SHARED_PI 3.14159265358979323846

// ---- section: renderer (foundation: shadow maps, G-buffer, lighting) ---------------------------------------
// Binding indices of the raster passes.
#define BIND_FRAME 0        // gpu_frame (uniform)
#define BIND_MATERIALS 1    // gpu_material[] (storage)
#define BIND_BASE_TEX 2     // base colour texture of the draw (sampler2D, sRGB)
#define BIND_EMISSIVE_TEX 3 // emissive texture of the draw
#define BIND_NORMAL_TEX 10  // normal texture of the draw (G-buffer pass; linear UNORM)
#define BIND_OCCLUSION_TEX 11 // occlusion texture of the draw (G-buffer pass; R, linear UNORM)
#define BIND_LIGHTS 1       // gpu_light[] (lighting pass)
#define BIND_SHADOW_VIEWS 2 // gpu_shadow_view[]
#define BIND_SHADOW_MAP 3   // sampler2DArrayShadow
#define BIND_GB_ALBEDO 4
#define BIND_GB_NORMAL 5
#define BIND_GB_POSITION 6
#define BIND_GB_EMISSIVE 7
#define BIND_ENV 8          // lat-long environment (sampler2D)
#define BIND_OUT 9          // rgba32f storage image
#define BIND_MR_TEX 12      // metallic-roughness texture of the draw (G-buffer pass; G roughness, B metallic, linear)
#define BIND_IBL_SPECULAR 10 // lighting pass, FRAME_GLTF: the prefiltered environment (sampler2DArray, passes/ibl.h)
#define BIND_IBL_DFG 11     // lighting pass, FRAME_GLTF: the split-sum DFG table (sampler2D, image/ibl.h)
#define BIND_ANISO_TEX 13   // KHR_materials_anisotropy texture of the draw (G-buffer pass; RG direction, B strength, linear)
#define BIND_GB_ANISO 12    // lighting pass: the G-buffer's anisotropy target (world direction, strength)

#define LIGHT_DIRECTIONAL 0
#define LIGHT_POINT 1
#define LIGHT_SPOT 2
#define MATERIAL_UNLIT 1u
#define MATERIAL_ALPHA_MASK 2u
#define MATERIAL_DOUBLE_SIDED 4u
#define MATERIAL_OCCLUSION 8u // has an occlusion texture
#define MATERIAL_MR 16u       // has a metallic-roughness texture
#define MATERIAL_ANISO 32u    // has a KHR_materials_anisotropy texture
#define FRAME_HAS_ENV 1u
#define FRAME_NO_SHADOWS 2u
#define FRAME_NO_DIRECT 4u
#define FRAME_SH_AMBIENT 8u  // add unshadowed environment light from sh_irradiance (Ramamoorthi-Hanrahan)
#define FRAME_GLTF 16u       // the glTF BRDF (brdf_gltf.h) for the lights, split-sum environment light (docs/raster.md)

// Per frame (uniform buffer, std140).
SHARED_STRUCT(gpu_frame) {
    mat4 view_proj;         // world -> Vulkan clip
    mat4 inv_view_proj;
    vec4 camera_pos;        // xyz world
    uvec4 size;             // x width, y height, z light count, w FRAME_* flags
    vec4 env;               // x radiance scale of the environment, y shadow filter radius (texels), z normal-offset scale,
                            // w FRAME_GLTF: the prefiltered layers (IBL_LAYERS; layer k - 1 holds roughness k / w)
    vec4 sh_irradiance[9];  // order-3 SH of the environment's irradiance (rgb; scale and rotation applied), FRAME_SH_AMBIENT
    mat4 env_from_world;    // direction in the map = env_from_world * world direction (the inverse of the env rotation)
};
SHARED_SIZE(gpu_frame, 384);

// A punctual light (KHR_lights_punctual units: candela for point/spot, lux for directional).
SHARED_STRUCT(gpu_light) {
    vec4 position_range;    // xyz world position, w range (0 = infinite)
    vec4 direction_type;    // xyz direction the light travels (unit), w LIGHT_* type
    vec4 color;             // rgb = colour * intensity, w unused
    vec4 spot;              // x, y: glTF cone scale and offset; z first shadow view (-1 = none); w shadow view count
};
SHARED_SIZE(gpu_light, 64);

// One shadow map layer: a directional/spot light has one, a point light six (cube faces +X,-X,+Y,-Y,+Z,-Z).
SHARED_STRUCT(gpu_shadow_view) {
    mat4 view_proj;         // world -> the layer's clip space
    vec4 params;            // x texel size at unit distance (perspective) or texel size (ortho), y 1 = ortho, z layer, w unused
};
SHARED_SIZE(gpu_shadow_view, 80);

// uv_*: the texture's UV (KHR_texture_transform, scene_uv_apply) as two rows of an affine map,
// u' = dot(r0.xyz, (u, v, 1)), v' = dot(r1.xyz, (u, v, 1)); r0.w = the TEXCOORD set (0 or 1).
SHARED_STRUCT(gpu_material) {
    vec4 base_color;        // linear RGBA factor
    vec4 emissive;          // rgb linear (emissive strength applied), w unused
    vec4 params;            // x metallic, y roughness, z alpha cutoff, w normal scale
    uvec4 flags;            // x MATERIAL_* bits, y has base texture, z has emissive texture, w has normal texture
    vec4 uv_base[2];
    vec4 uv_emissive[2];
    vec4 uv_normal[2];
    vec4 uv_occlusion[2];
    vec4 params2;           // x occlusion strength, yzw unused
    vec4 uv_mr[2];          // the metallic-roughness texture's UV rows
    vec4 aniso;             // KHR_materials_anisotropy: x strength, y rotation (radians), zw unused
    vec4 uv_aniso[2];       // the anisotropy texture's UV rows
};
SHARED_SIZE(gpu_material, 288);

// Push constants of the G-buffer and shadow draws.
SHARED_STRUCT(gpu_draw_push) {
    uint material;
    uint shadow_view;
    uint pad0, pad1;
};
SHARED_SIZE(gpu_draw_push, 16);

// ---- section: sh (environment projection) -----------------------------------------------------------------
// GPU SH projection (src/passes/sh_project.h, docs/sh.md "GPU projection"): sh_project_{latlong,cube}[_f].comp
// write one partial sum per workgroup, sh_project_reduce[_f].comp adds them in a fixed order. The _f shaders are
// the float path for devices without shaderFloat64; the others work in double. Buffers hold plain scalars of the
// path's precision ("reals"), indexed as stated.
#define SH_GPU_LANES 8u            // invocations per projection workgroup (lavapipe's SIMD width): one row each
#define SH_GPU_REDUCE_LOCAL 128u   // the reduction is one workgroup, one invocation per coefficient (<= 100)
#define SH_GPU_GEO_COLUMNS 4u      // lat-long geometry: [0..1] cos, sin of the column step of phi', then from
                                   // here per column i, cos and sin of n phi'_i for n = 1 .. 9 (COLUMN_STRIDE
                                   // reals), then at row_offset per row
#define SH_GPU_COLUMN_STRIDE 18u
#define SH_GPU_BIND_SOURCE 0       // sampler2D lat-long, or sampler2DArray cube (layer = cube_face), RGBA32F
#define SH_GPU_BIND_GEOMETRY 1     // lat-long: step, columns, then at row_offset (cos th, sin th, Omega, 0) per row;
                                   // cube: solid angles of one quadrant of a face, [min(y,N-1-y)][min(x,N-1-x)]
#define SH_GPU_BIND_CONSTS 2       // recurrence constants then the band rotation (offsets below)
#define SH_GPU_BIND_PARTIALS 3     // [group][coefficient][channel]
#define SH_GPU_BIND_RESULT 4       // [coefficient][channel]
#define SH_GPU_CONST_A 0u          // a_lm at A + 10 l + m (sh_recurrence_table)
#define SH_GPU_CONST_B 100u        // b_lm at B + 10 l + m
#define SH_GPU_CONST_NMM 200u      // N_m^m at NMM + m
#define SH_GPU_CONST_ROT 210u      // band l of the rotation at ROT + l(4l^2-1)/3, (2l+1)^2 row-major (sh_rotation)
#define SH_GPU_CONST_COUNT 1540u
SHARED_STRUCT(sh_gpu_params) {
    uint width, height;            // lat-long W x H; cube N x N
    uint rows_per_invocation;      // lat-long: consecutive rows per invocation
    uint row_offset;               // lat-long: index of the row table in the geometry buffer
    uint group_count;              // reduce: partial sums to add
    uint rotate;                   // reduce: 1 = apply the band rotation (lat-long frame -> world frame)
    uint quadrant;                 // cube: (N + 1) / 2, the row length of the solid-angle table
    uint pad0;
};
SHARED_SIZE(sh_gpu_params, 32);

// Lat-long -> cube conversion (src/passes/cube_convert.h): cube_from_latlong.comp, one invocation per cube texel.
#define CUBE_CONVERT_LOCAL 8u      // 8 x 8 texels per workgroup, z = face
#define CUBE_CONVERT_BIND_SOURCE 0 // sampler2D lat-long RGBA32F (texelFetch: the filter is the shader's own)
#define CUBE_CONVERT_BIND_OUT 1    // image2DArray rgba32f, 6 layers in cube_face order
SHARED_STRUCT(cube_convert_params) {
    uint size;                     // N
    uint src_width, src_height;
    uint samples;                  // k: k x k supersamples per cube texel
    vec4 to_map[3];                // rows of the 3x3 matrix taking a cube (world) direction to the map's frame
                                   // (the transpose of the environment's rotation; identity when not rotated)
    uint kernel;                   // CUBE_KERNEL_BOX: the mean over the texel; CUBE_KERNEL_TENT: a tent 2 texels wide
    uint pad0, pad1, pad2;
};
SHARED_SIZE(cube_convert_params, 80);
#define CUBE_KERNEL_BOX 0u
#define CUBE_KERNEL_TENT 1u

// ---- section: ibl (split-sum environment light of the raster renderer, docs/raster.md) -----------------------
// ibl_prefilter.comp (src/passes/ibl.h; C twin ibl_prefilter_d in src/image/ibl.c): per texel of a lat-long layer
// the GGX-weighted mean of the environment around its direction (n = v = r), `samples` Hammersley points.
#define IBL_LOCAL 8u               // 8 x 8 texels per workgroup
#define IBL_BIND_SOURCE 0          // sampler2D lat-long RGBA32F (texelFetch: bilinear with pole reflection, latlong_sample_d)
#define IBL_BIND_OUT 1             // image2DArray rgba32f, one layer per roughness
#define IBL_LAYERS 6u              // raster: roughness k / 6, k = 1..6 (roughness 0 is the environment itself)
#define IBL_DFG_SIZE 32u           // the DFG table: IBL_DFG_SIZE^2 nodes over n.v x roughness, both 0..1
SHARED_STRUCT(ibl_prefilter_params) {
    uint width, height;            // of the output layer
    uint samples;                  // Hammersley points per texel
    uint layer;
    float roughness;               // perceptual; alpha = max(roughness^2, BG_ALPHA_MIN)
    uint pad0, pad1, pad2;
};
SHARED_SIZE(ibl_prefilter_params, 32);

// ---- section: rt (BVH traversal, path tracer) -------------------------------------------------------------
// Flattened BVH (docs/rt.md): a binary BVH whose child bounds live in the parent ("Aila-Laine" layout), so one
// node fetch gives both child boxes. Node 0 is the root and is always an inner node (an empty scene or a single
// leaf gets a root whose second child is an empty leaf). A child reference is either an inner node index or a
// leaf (RT_LEAF_BIT set) packing the first triangle (in leaf order) and the triangle count.
#define RT_STACK_SIZE 32u          // traversal stack entries; the builder keeps every leaf at depth <= this
#define RT_MAX_LEAF 8u             // most triangles in one leaf the builder makes
#define RT_LEAF_BIT 0x80000000u
#define RT_LEAF_COUNT_SHIFT 27u    // bits 27..30: triangle count 0..15 (0 = empty leaf)
#define RT_LEAF_COUNT_MASK 15u
#define RT_LEAF_FIRST_MASK 0x07FFFFFFu // bits 0..26: first triangle; so at most 2^27 triangles
#define RT_NO_HIT 0xFFFFFFFFu      // rt_hit.prim of a miss
SHARED_STRUCT(rt_node) {
    vec4 c0_xy;   // child 0 box: lo.x, hi.x, lo.y, hi.y
    vec4 c1_xy;   // child 1 box: lo.x, hi.x, lo.y, hi.y
    vec4 c01_z;   // child 0 lo.z, hi.z; child 1 lo.z, hi.z
    uvec4 child;  // x: child 0 reference, y: child 1 reference, z, w: 0
};
SHARED_SIZE(rt_node, 64);
// One triangle in leaf order: the three vertices as given (the watertight test needs the vertices themselves,
// not v0 + edges, so that shared vertices transform to bit-identical values in every triangle that uses them).
SHARED_STRUCT(rt_tri) {
    vec4 v0;      // xyz: vertex 0, w: 0
    vec4 v1;      // xyz: vertex 1, w: 0
    float v2x, v2y, v2z;
    uint prim;    // index of the triangle in the input (scene triangle = indices[3*prim .. 3*prim+2])
};
SHARED_SIZE(rt_tri, 48);
SHARED_OFFSET(rt_tri, prim, 44);
// A ray for rt_trace.comp: hits have tmin <= t < tmax, t in units of |dir| (dir need not be unit length).
SHARED_STRUCT(rt_ray) {
    vec4 org_tmin; // xyz: origin, w: tmin (>= 0)
    vec4 dir_tmax; // xyz: direction (nonzero), w: tmax (may be +inf)
};
SHARED_SIZE(rt_ray, 32);
// Hit record: hit point = (1 - u - v) v0 + u v1 + v v2 of triangle `prim`; prim = RT_NO_HIT for a miss
// (t, u, v then 0). Any-hit queries report the first hit the traversal found (not necessarily the closest).
SHARED_STRUCT(rt_hit) {
    float t, u, v;
    uint prim;
};
SHARED_SIZE(rt_hit, 16);
// rt_trace.comp: bindings in set 0 and its push constants.
#define RT_TRACE_BINDING_NODES 0
#define RT_TRACE_BINDING_TRIS 1
#define RT_TRACE_BINDING_RAYS 2
#define RT_TRACE_BINDING_HITS 3
#define RT_TRACE_LOCAL_SIZE 64
#define RT_TRACE_ANY_HIT 1u        // rt_trace_params.flags: occlusion query instead of closest hit
SHARED_STRUCT(rt_trace_params) {
    uint ray_count;
    uint flags;
    uint pad0, pad1;
};
SHARED_SIZE(rt_trace_params, 16);

// -- rt: the path tracer (src/passes/path.h, shaders/path_*.glsl, docs/path.md) --
// path_trace.comp (and path_trace_f.comp without shaderFloat64) adds one sample to a band of image rows: one
// invocation per pixel, 8x8 groups; the accumulation buffer of the band holds per pixel the running mean and
// the sum of squared deviations (Welford), 2 vec4 per pixel, bound at the band's offset.
#define PATH_LOCAL 8u
#define PATH_BIND_FRAME 0          // path_frame (storage, readonly: lavapipe re-inlines uniform-buffer values into
                                   // the shader at every descriptor push, which costs ~15 ms per dispatch)
#define PATH_BIND_NODES 1          // rt_node[] (rt_bvh.glsl)
#define PATH_BIND_TRIS 2           // rt_tri[]
#define PATH_BIND_PRIMS 3          // path_prim[] per scene triangle (rt_hit.prim)
#define PATH_BIND_VERTICES 4       // path_vertex[]
#define PATH_BIND_MATERIALS 5      // path_material[]
#define PATH_BIND_TEXTURES 6       // uint[]: uvec4 header per texture (texel offset, width, height, PATH_TEX_*), then RGBA8 texels
#define PATH_BIND_LIGHTS 7         // gpu_light[] (renderer section; at least one entry)
#define PATH_BIND_TABLE 8          // path_emitter[]: emissive triangles (light sampling) or, in the RSM diagnostic,
                                   // reflecting triangles (area sampling); at least one entry
#define PATH_BIND_ENV 9            // sampler2D: lat-long RGBA32F (bilinear for the background, texelFetch for light)
#define PATH_BIND_ENV_TABLES 10    // float[]: marginal CDF (H+1), conditional CDFs (H rows of W+1), pdf (W x H, per sr)
#define PATH_BIND_ACCUM 11         // vec4[2 per pixel of the band]: mean, M2
#define PATH_BIND_DISPATCH 12      // path_dispatch of this dispatch, bound at its slot (PATH_DISPATCH_STRIDE bytes
                                   // apart). Not push constants: lavapipe inlines push-constant values that reach
                                   // control flow into the shader and recompiles it for every new value (docs/path.md)
#define PATH_DISPATCH_STRIDE 256u  // the largest minStorageBufferOffsetAlignment Vulkan allows
#define PATH_MAX_DISPATCHES 1024u  // per submission

#define PATH_FLAG_ENV 1u           // an environment map is bound
#define PATH_FLAG_ENV_NEE 2u       // next-event estimation of the environment (importance-sampled map)
#define PATH_FLAG_EMITTER_NEE 4u   // next-event estimation of emissive triangles
#define PATH_FLAG_BSDF_HITS 8u     // emission/environment reached by BSDF sampling counts (MIS-weighted when NEE also does)
#define PATH_FLAG_JITTER 16u       // uniform jitter over the pixel (else its centre)
#define PATH_FLAG_RSM_DIAGNOSTIC 32u // one bounce of the punctual lights, indirect visibility ignored
#define PATH_FLAG_ALPHA_MASK 64u   // some material is alpha-masked: rays pass through texels below the cutoff
#define PATH_FLAG_GLOSSY 128u      // the glossy BRDF of scene/brdf.h (brdf.glsl) instead of Lambert with the base colour
#define PATH_FLAG_GLTF 256u        // the glTF metallic-roughness BRDF (brdf_gltf.h), VNDF-sampled; over PATH_FLAG_GLOSSY
#define PATH_FLAG_UNIFORM_BSDF 512u // tests: with PATH_FLAG_GLTF, BSDF directions uniform over the hemisphere (pdf 1/2pi)
#define PATH_BOUNCES_UNLIMITED 0xFFFFFFFFu
#define PATH_TEX_WRAP_S_SHIFT 0u   // 2 bits each: 0 repeat, 1 clamp, 2 mirrored repeat (scene_wrap)
#define PATH_TEX_WRAP_T_SHIFT 2u
#define PATH_TEX_NEAREST 16u

SHARED_STRUCT(path_frame) {
    mat4 inv_view_proj;     // the camera (camera.h): ray through inv_view_proj * (ndc, 0) and (ndc, 0.5)
    mat4 map_from_world;    // environment direction in the map = map_from_world * world direction
    mat4 world_from_map;    // and back (the --rotate rotation)
    uvec4 size;             // x width, y height, z light count, w PATH_FLAG_*
    uvec4 counts;           // x bounces (PATH_BOUNCES_UNLIMITED), y table entries, z reflections before Russian
                            // roulette, w most reflections of a path (a safety cap, see docs/path.md)
    uvec4 seed;             // xyz: the seed's three 32-bit words, w: unused
    uvec4 env_size;         // x W, y H, z offset of the conditional CDFs, w offset of the pdf table (floats)
    vec4 env;               // x radiance scale, y (diagnostic) total reflecting area m^2, z, w unused
};
SHARED_SIZE(path_frame, 272);

// Per scene triangle: its three vertex indices and its material.
SHARED_STRUCT(path_prim) {
    uint i0, i1, i2, material;
};
SHARED_SIZE(path_prim, 16);

SHARED_STRUCT(path_vertex) {
    vec4 position_u;        // xyz world position, w texcoord u
    vec4 normal_v;          // xyz unit world normal, w texcoord v
    vec4 color;             // COLOR_0 (linear), multiplies the base colour
    vec4 tangent;           // xyz world tangent, w = +-1 handedness (scene.tangents; any frame when the scene has none)
    vec4 uv1;               // xy TEXCOORD_1 (zeros when absent), zw unused
};
SHARED_SIZE(path_vertex, 80);

// Texture slots of path_material.tex and .uv (shaders/material_gltf.h).
#define PATH_SLOT_BASE 0u
#define PATH_SLOT_MR 1u            // metallic-roughness (linear: G roughness, B metallic)
#define PATH_SLOT_NORMAL 2u        // tangent-space normal (linear)
#define PATH_SLOT_EMISSIVE 3u
#define PATH_SLOT_ANISO 4u         // KHR_materials_anisotropy (linear: RG direction, B strength)
#define PATH_SLOTS 5u
SHARED_STRUCT(path_material) {
    vec4 base_color;        // linear RGBA factor
    vec4 emissive;          // rgb emitted radiance factor (strength applied); w: light-sampling density per unit
                            // area, p_A = luminance(emissive) / sum over emitters of area * luminance (0 = none)
    vec4 params;            // x metallic, y roughness, z alpha cutoff, w normal scale
    uvec4 flags;            // x MATERIAL_* bits, y base colour texture + 1 (0 = none), z emissive texture + 1,
                            // w PATH_MATERIAL_BLEND when the alpha mode is BLEND
    uvec4 tex;              // metallic-roughness, normal, anisotropy texture + 1 (0 = none), w unused
    vec4 aniso;             // x anisotropy strength, y rotation (radians), z, w unused
    vec4 uv[2 * PATH_SLOTS]; // per slot two rows of its KHR_texture_transform, r0.w = its TEXCOORD set (shared.h gpu_material)
};
SHARED_SIZE(path_material, 256);
#define PATH_MATERIAL_BLEND 1u

// A triangle of the sampling table and the cumulative probability up to and including it.
SHARED_STRUCT(path_emitter) {
    uint prim;
    float cdf;
    uint pad0, pad1;
};
SHARED_SIZE(path_emitter, 16);

SHARED_STRUCT(path_dispatch) {
    uint row0;              // first image row of the band
    uint rows;              // rows in the band
    uint sample_index;      // the sample this dispatch adds (0 = the first; the accumulation starts zeroed)
    uint pad0;
};
SHARED_SIZE(path_dispatch, 16);


// ---- section: prt (transport bake, relighting) ------------------------------------------------------------
// The bake (src/passes/prt_bake.h, shaders/prt_bake*.comp, docs/prt.md): one workgroup per vertex, each invocation
// taking every n-th of the S stratified directions (neighbouring strata in neighbouring lanes: coherent rays).
// Specialization constants: 0 order L, 1 channels (1 or 3), 2 PRT_BAKE_TRACE_*, 3 (diffuse) the workgroup size.
// Transport arrays are plain floats: diffuse [vertex][k][channel], glossy [vertex][j][i][channel].
#define PRT_BAKE_LOCAL 64u             // glossy bake: invocations per vertex
#define PRT_MAX_RAYS 65536u          // S per vertex at most (src/prt/prt.h)
#define PRT_BAKE_MAX_SUBGROUPS 4u      // diffuse bake: one workgroup of subgroupSize invocations (at most 4 subgroups)
#define PRT_BAKE_CHUNKS 8u             // the previous pass's transport is bound as up to 8 ranges of chunk_vertices
#define PRT_BAKE_TRACE_NONE 0u         // unshadowed: no rays
#define PRT_BAKE_TRACE_ANY 1u          // shadowed direct pass: any-hit rays, R = V Y
#define PRT_BAKE_TRACE_GATHER 2u       // closest hit: R = V Y + (1 - V) front a_h prev(h)
#define PRT_BAKE_BIND_NODES 0          // rt_node[] (BVH over the bake mesh, prim = triangle)
#define PRT_BAKE_BIND_TRIS 1           // rt_tri[]
#define PRT_BAKE_BIND_VERTICES 2       // prt_bake_vertex[]
#define PRT_BAKE_BIND_INDICES 3        // uint[]: the bake mesh's triangles
#define PRT_BAKE_BIND_SH 4             // float[PRT_SH_TABLE_FLOATS]: sh_recurrence_table a_f, b_f, nmm_f (offsets below)
#define PRT_BAKE_BIND_OUT 5            // float[]: diffuse transport of the dispatch's vertices
#define PRT_BAKE_BIND_OUT_GLOSSY 6     // float[]: glossy matrices of the dispatch's vertices (glossy shader)
#define PRT_BAKE_BIND_PREV 7           // 7 .. 7 + PRT_BAKE_CHUNKS - 1: previous transport, chunk c = vertices from c C
#define PRT_BAKE_BIND_GLTF_LOBES 15    // glTF glossy bake (prt_bake_gltf.comp): float[PRT_GLTF_ROUGH_STEPS + 1][4][MU][NKMAX]
#define PRT_BAKE_GLTF_MU 64u           // = PRT_GLTF_MU (prt/prt_glossy_gltf.h)
#define PRT_BAKE_GLTF_NKMAX 25u        // = PRT_GLTF_MAX_NK
#define PRT_BAKE_BIND_GLTF_ALOBES 16   // anisotropic tables: float[ASLOT_FLOATS] slot of grid table k_r (ASTEPS + 1) + k_s,
                                       // then float[slot][4][MU][PHI][NKMAX] (prt_gltf_alobe as floats)
#define PRT_BAKE_GLTF_ASLOT_FLOATS 300u // >= PRT_GLTF_ATABLES = 33 x 9
#define PRT_BAKE_GLTF_PHI 8u           // = PRT_GLTF_PHI
#define PRT_BAKE_GLTF_ASTEPS 8u        // = PRT_GLTF_ANISO_STEPS
#define PRT_SH_A 0u                    // a_lm at PRT_SH_A + 10 l + m
#define PRT_SH_B 100u                  // b_lm at PRT_SH_B + 10 l + m
#define PRT_SH_NMM 200u                // N_m^m at PRT_SH_NMM + m
#define PRT_SH_TABLE_FLOATS 210u
SHARED_STRUCT(prt_bake_vertex) {
    vec4 position;         // xyz world
    vec4 normal;           // xyz unit shading normal
    vec4 albedo_exponent;  // rgb albedo gathered at hits, w Phong exponent (brdf.h)
};
SHARED_SIZE(prt_bake_vertex, 48);
SHARED_STRUCT(prt_bake_push) {
    uint first_vertex;     // of this dispatch (workgroup x = first_vertex + gl_WorkGroupID.x)
    uint rays, sx, sy;     // S = sx * sy strata
    uint seed;             // low ^ high word of the 64-bit seed
    uint chunk_vertices;   // C, vertices per PREV binding
    uint pad0, pad1;
};
SHARED_SIZE(prt_bake_push, 32);

// Haar transport bake (src/passes/prt_haar_bake.h, shaders/prt_haar_bake.comp): invocation (texel t, vertex v of the
// batch) writes V(w_t) max(0, n.w_t) Omega_t to out[v 6R^2 + t]; workgroups of PRT_HAAR_BAKE_LOCAL texels (x) of one
// vertex (y). Specialization constant 0: PRT_BAKE_TRACE_NONE (unshadowed) or PRT_BAKE_TRACE_ANY (shadowed).
#define PRT_HAAR_BAKE_LOCAL 64u
#define PRT_HAAR_BIND_NODES 0          // rt_node[]
#define PRT_HAAR_BIND_TRIS 1           // rt_tri[]
#define PRT_HAAR_BIND_VERTICES 2       // prt_bake_vertex[] (position, normal)
#define PRT_HAAR_BIND_TEXELS 3         // vec4[6 R^2]: (w_t, Omega_t), prt_haar_texel_table
#define PRT_HAAR_BIND_OUT 4            // float[]: the batch's Omega-weighted transport, 6 R^2 per vertex
SHARED_STRUCT(prt_haar_bake_push) {
    uint first_vertex;     // of this dispatch (vertex = first_vertex + gl_WorkGroupID.y)
    uint texels;           // 6 R^2
    uint pad0, pad1;
};
SHARED_SIZE(prt_haar_bake_push, 16);
// Interreflected Haar bake on the GPU (src/passes/prt_haar_bounce_gpu.h; C twin src/prt/prt_haar_bounce.c).
// prt_haar_hits.comp: the bake's bindings 0..3, PRT_HAAR_BIND_OUT as rt_hit[] (one per texel and vertex of the batch),
// a ray where the float n.w_t > -PRT_HAAR_TRACE_SLACK (prt_haar.h: a superset of the C twin's double n.w_t > 0).
// prt_haar_gather.comp: one bounce over a chunk of W texels, invocation (texel t < W of the chunk, vertex v):
// cur[(v 3 + c) W + t] = g0[v W + t] + sum_e w[3 e + c] prev[(u_e 3 + c) W + t]; push prt_haar_bake_push
// (first_vertex, texels = W); workgroups of PRT_HAAR_BAKE_LOCAL texels of one vertex.
#define PRT_HAAR_TRACE_SLACK 1e-5
#define PRT_HAAR_GATHER_BIND_START 0   // uint[V + 1]: G's row offsets
#define PRT_HAAR_GATHER_BIND_U 1       // uint[entries]: the mesh vertex of an entry
#define PRT_HAAR_GATHER_BIND_W 2       // float[3 entries]: its RGB weight
#define PRT_HAAR_GATHER_BIND_G0 3      // float[V W]: g_0 of the chunk
#define PRT_HAAR_GATHER_BIND_PREV 4    // float[V 3 W]: the previous bounce's field of the chunk
#define PRT_HAAR_GATHER_BIND_CUR 5     // float[V 3 W]: this bounce's
// The transport rows' Haar transform on the GPU (src/passes/prt_haar_transform.h, shaders/prt_haar_transform.comp; C
// twin haar_face_forward in src/basis/haar.c): haar_transform.comp's tiled non-standard decomposition on one float
// channel, for every face of every vertex of a batch: face F = 6 v + f of the batch at [F R^2 + y R + x] in the field
// (the bake's PRT_HAAR_BIND_OUT) and in the coefficients (the Mallat layout of basis/haar.h). One dispatch per factor
// T <= PRT_HAAR_TRANSFORM_MAX_TILE of R; workgroup (x: a group of tiles of one vertex's 6 faces, y: the vertex).
#define PRT_HAAR_TRANSFORM_LOCAL 256u
#define PRT_HAAR_TRANSFORM_MAX_TILE 32u // a group's T x T texels (1.25 x 1024 floats of shared memory)
#define PRT_HAAR_TRANSFORM_BIND_IN 0    // float[]: the field (first dispatch) or the averages [F][y][x] of the last
#define PRT_HAAR_TRANSFORM_BIND_COEFFS 1 // float[]: the coefficients, 6 R^2 per vertex
#define PRT_HAAR_TRANSFORM_BIND_OUT 2   // float[]: the averages this dispatch leaves, [F][n/T][n/T]
SHARED_STRUCT(prt_haar_transform_push) {
    uint size;             // R
    uint n;                // side of the per-face grid this dispatch starts from (R, R/T, ...)
    uint tile;             // T of this dispatch (<= n)
    uint tiles_per_group;  // max(1, 1024 / T^2), tiles of one vertex per workgroup
};
SHARED_SIZE(prt_haar_transform_push, 16);

// Relighting (src/passes/prt_render.h, shaders/prt_shade.comp, prt_vertex.*, prt_pixel.*, prt_background.frag). The
// raster bindings BIND_FRAME (gpu_frame), BIND_MATERIALS, BIND_BASE_TEX, BIND_EMISSIVE_TEX and BIND_ENV are reused.
// Specialization constants: 0 order L, 1 channels of the transport, 2 glossy (0/1).
#define PRT_SHADE_LOCAL 64u
#define PRT_BIND_PARAMS 4              // prt_render_params (uniform)
#define PRT_BIND_TRANSPORT 5           // float[]: diffuse transport [v][k][c]
#define PRT_BIND_GLOSSY 6              // float[]: glossy matrices [v][j][i][c]
#define PRT_BIND_SHADED 7              // vec4[]: per vertex PRT_SHADED_STRIDE entries (below)
#define PRT_BIND_INDICES 9             // uint[]: triangles (per-pixel shading pulls its vertices)
#define PRT_BIND_VERTICES 10           // float[]: positions (3), texcoords (2), colours (4) per vertex, at the offsets in params
#define PRT_BIND_SH 11                 // float[PRT_SH_TABLE_FLOATS]: the SH recurrence constants
// Per vertex, written by prt_shade.comp: [0] = D, the diffuse radiance per unit albedo (sum_k l_k T_k), rgb;
// [1] = S, the glossy radiance per unit rho_s towards the camera (vertex shading); glossy only: [2 .. 2 + L^2) = the
// transferred coefficients c_j = sum_i M_ji l_i (per-pixel shading evaluates sum_j c_j Y_j(o) per pixel).
#define PRT_SHADED_STRIDE(glossy, order) ((glossy) ? 2u + (order) * (order) : 2u)
#define PRT_FLAG_PIXEL 1u              // prt_render_params.counts.w
SHARED_STRUCT(prt_render_params) {
    vec4 light[100];       // l_k rgb: the environment's radiance coefficients, world frame (rotated, windowed, scaled)
    uvec4 counts;          // x vertex count, y offset of texcoords, z offset of colours in PRT_BIND_VERTICES, w flags
    vec4 camera;           // the eye, homogeneous: xyz position, w 1; orthographic: xyz the unit direction towards it, w 0 (glossy view directions: normalize(xyz - p w))
};
SHARED_SIZE(prt_render_params, 1632);

// ---- section: rsm (reflective shadow maps, gather) ---------------------------------------------------------
// docs/rsm.md derives every quantity here. One RSM layer per spot or directional light and six per point light (the
// cube faces of its shadow views, shadow_cube_views, at exactly 90 degrees so that they tile the sphere once), each
// rendered with the frustum of the light's shadow view (shadow_light_views). Targets of layer l:
//   depth        D32
//   position     RGBA32F: xyz world position of the texel's surface point, w = a_p = A_p / pi, with A_p the
//                texel's world area (|dFdx(x) x dFdy(x)|): the near-contact clamp (w = 0: no geometry)
//   normal_flux  RGBA32UI: x = packHalf2x16(n.x, n.y), y = packHalf2x16(n.z, rho.r), z = packHalf2x16(rho.g, rho.b),
//                w = floatBitsToUint(q), with q the light's flux through the texel per unit colour*intensity
//                (spot: cone falloff * range window * texel solid angle [sr]; point: range window * texel solid
//                angle; directional: texel area [m^2]),
//                so the reflected flux is  Phi_p = rho * (light colour * intensity) * q  [lm].
#define RSM_MAX_LIGHTS 16u      // lights with an RSM (spot, directional or point)
#define RSM_MAX_LAYERS 24u      // RSM layers over all of them: 1 per spot or directional light, 6 per point light
#define RSM_MAX_SAMPLES 4096u   // the sample table is a 64 KiB uniform buffer
#define RSM_MAX_SIZE 4096u
// Raster pass bindings (BIND_MATERIALS and BIND_BASE_TEX of the renderer section are reused).
#define RSM_BIND_LIGHTS 0          // rsm_light[] (storage)
// Gather pass bindings.
#define RSM_BIND_PARAMS 1          // rsm_gather_params (uniform)
#define RSM_BIND_SAMPLES 2         // vec4[RSM_MAX_SAMPLES] sample table (uniform): (xi1 sin 2pi xi2, xi1 cos 2pi xi2, xi1^2, xi1)
#define RSM_BIND_POSITION 3        // sampler2DArray: RSM position + a_p
#define RSM_BIND_NORMAL_FLUX 4     // usampler2DArray: RSM normal, albedo, q
#define RSM_BIND_GB_ALBEDO 5       // camera G-buffer (sampler2D)
#define RSM_BIND_GB_NORMAL 6
#define RSM_BIND_GB_POSITION 7
#define RSM_BIND_DIRECT 8          // the foundation renderer's HDR output (sampler2D)
#define RSM_BIND_LOWRES 9          // rsm_lowres_sample[] (storage): the low-resolution samples
#define RSM_BIND_OUT 10            // rgba32f storage image: final radiance = direct + indirect
#define RSM_BIND_OUT_INDIRECT 11   // rgba32f storage image: indirect radiance K rho/pi E, w = 1 where gathered exactly
#define RSM_BIND_LIST 12           // rsm_list header + pixel indices (storage): pixels the upsampling could not serve
#define RSM_BIND_FLUX 13           // the flux-sampled texels (storage, written by rsm_flux.comp): uvec4 head (x = float bits of
                                   // the total flux luminance), then N_f uvec4 (x i | j << 16, y layer,
                                   // z, w float bits of the position inside the texel); --sampling flux only
#define RSM_BIND_GB_EMISSIVE 14    // camera G-buffer emission, w = metallic (sampler2D; RSM_FLAG_GLTF reads w)
#define RSM_BIND_GB_ANISO 15       // camera G-buffer anisotropy: world direction, w strength (sampler2D; RSM_FLAG_GLTF)

// Gather modes (specialization constant 0 of rsm_gather.comp).
#define RSM_MODE_FULL 0u           // every pixel gathers (lowres factor 1), writes the outputs
#define RSM_MODE_LOWRES 1u         // every low-resolution sample gathers, writes RSM_BIND_LOWRES
#define RSM_MODE_UPSAMPLE 2u       // every pixel interpolates the low-resolution samples or joins the list
#define RSM_MODE_LIST 3u           // the listed pixels gather exactly (indirect dispatch)
#define RSM_GATHER_LOCAL 8u        // 8x8 groups (FULL, LOWRES, UPSAMPLE); LIST uses 64x1
// rsm_gather_params.flags
#define RSM_FLAG_ROTATE 1u         // rotate the pattern per pixel by a PCG hash of the pixel (rsm_pixel_turns)
#define RSM_FLAG_EXHAUSTIVE 2u     // sum every texel of the map instead of sampling (N = all texels)
#define RSM_FLAG_PAPER 4u          // the paper's xi1^2 weights (else the normalised xi1 estimator)
#define RSM_FLAG_INTERLEAVE 8u     // interleaved sampling: the pattern turns by (b + 1/2) / 16 with b the 4 x 4 Bayer index
                                   // of the gathering cell (low-resolution sample or pixel), rsm_interleave_turns
#define RSM_FLAG_FLUX 16u          // --sampling flux: N_p pattern samples per light (jittered radius) and N_f texels drawn in
                                   // proportion to their flux, combined by the balance heuristic (docs/rsm.md, "Importance sampling")
#define RSM_FLAG_VIS_LIGHT 32u     // --visibility rsm/both: march each sample's segment against the RSM depth (rsm_visibility.glsl)
#define RSM_FLAG_VIS_SCREEN 64u    // --visibility screen/both: ... against the camera G-buffer's depth; both flags: hidden in both views
#define RSM_FLAG_GLTF 128u         // glossy receivers: every texel lights the pixel through the glTF BRDF (brdf_gltf.h) with the
                                   // G-buffer's base colour, metallic, roughness and anisotropy (docs/rsm.md "Glossy receivers")
#define RSM_GLTF_MIN_BASE 0.02f    // RSM_FLAG_GLTF: the gathered radiance is stored divided by max(base colour, this) per channel
#define RSM_GLTF_LIST_CELLS 4u     // RSM_FLAG_GLTF, interleaved pattern: a list pixel averages the gathers of the 2 x 2 cells from it

SHARED_STRUCT(rsm_light) {
    mat4 view_proj;        // world -> the RSM layer's clip space (= the light's shadow view)
    vec4 position_type;    // xyz world position (spot, point), w LIGHT_SPOT, LIGHT_POINT or LIGHT_DIRECTIONAL
    vec4 direction_range;  // xyz unit direction the light travels (point: the cube face's axis), w range (0 = infinite)
    vec4 color;            // rgb = colour * intensity (cd for spot and point, lux for directional), w unused
    vec4 params;           // x, y: glTF cone scale/offset (point: 0, 1: no cone); z: tan(fov/2) (spot; point: 1) or
                           // texel area m^2 (directional); w: size S
};
SHARED_SIZE(rsm_light, 128);

SHARED_STRUCT(rsm_gather_params) {
    uvec4 size;            // x width, y height, z RSM light count, w samples per light N
    uvec4 lowres;          // x factor F, y low-res width, z low-res height, w RSM_FLAG_* bits
    vec4 pattern;          // x r_max (RSM uv units), y estimator normalisation C (E = C/pi * sum w_i ...), z indirect scale K, w rotation offset (turns)
    vec4 upsample;         // x min cos between normals, y plane tolerance and z distance tolerance (in F pixel footprints), w min suitable samples
    vec4 camera;           // xyz camera position, w world size of a pixel at unit distance (perspective) ...
    vec4 camera_ortho;     // x 1 = orthographic camera, y world pixel size (orthographic), z clamp factor on a_p (1; 0 = none), w unused
    vec4 flux;             // --sampling flux: x N_f (flux samples per set), y the radius jitter's offset (turns), z, w unused
    mat4 camera_view_proj; // --visibility: world -> the camera's clip space (the G-buffer's pixels)
    vec4 camera_forward;   // xyz the camera's unit forward direction (orthographic depth), w unused
    vec4 visibility;       // x steps K per segment, y bias kb (footprints), z 1 / K, w unused
    uvec4 grid;            // xy the low-resolution grid's offset o in pixels, 0..F-1 (sample (i, j) is pixel F (i, j) + o;
                           // F/2 = the fixed grid, per-frame jitter: rsm_lowres_offset), z, w unused
};
SHARED_SIZE(rsm_gather_params, 224);

// A low-resolution sample (pixel F i + o_x, F j + o_y, o = rsm_gather_params.grid; F/2 without jitter), written by the LOWRES pass with what the upsampling needs.
SHARED_STRUCT(rsm_lowres_sample) {
    vec4 irradiance;       // rgb E (lux), w = 1 where the pixel had a lit surface and was gathered
    vec4 position;         // xyz world position of the sample's pixel
    vec4 normal;           // xyz unit normal
};
SHARED_SIZE(rsm_lowres_sample, 48);

// Head of the RSM_BIND_LIST buffer; uint pixel indices (y * width + x) follow it. dispatch_x counts groups of 64
// (the upsampling pass bumps it when it appends the first pixel of a group), so the header doubles as the
// VkDispatchIndirectCommand of the LIST pass (at byte offset 4).
SHARED_STRUCT(rsm_list) {
    uint count;
    uint dispatch_x, dispatch_y, dispatch_z;
};
SHARED_SIZE(rsm_list, 16);

// The edge-stopping a-trous filter of the indirect light (rsm_filter.comp, docs/rsm.md "Clean images"): one pass
// reads rsm_lowres_sample[] at RSM_FILTER_BIND_SRC and writes the filtered copy to RSM_FILTER_BIND_DST; the passes
// ping-pong between the two buffers with step 1, 2, 4, ... samples.
// With the temporal pass's history (docs/rsm-temporal.md, "The filter relaxes with the history"): the last pass
// returns U + w (A U - U), U the unfiltered sample (kept at RSM_FILTER_BIND_RAW by the first pass), A U the passes'
// result and w = m0 / (m0 + n), n the frames of history at the sample's surface (read at RSM_FILTER_BIND_HISTORY as
// the temporal pass reads it: reprojected, bilinear, kept only where the surface agrees). n = 0 (the first frame,
// a disoccluded surface) and m0 = 0 (no history) give A U unchanged.
#define RSM_FILTER_BIND_SRC 0
#define RSM_FILTER_BIND_DST 1
#define RSM_FILTER_BIND_RAW 2      // vec4[] (storage) per sample: the unfiltered irradiance (first pass -> last pass)
#define RSM_FILTER_BIND_HISTORY 3  // rsm_temporal_texel[] (storage, read): the previous frame's history (any buffer when m0 = 0)
#define RSM_FILTER_LOCAL 8u
SHARED_STRUCT(rsm_filter_push) {
    uvec4 size;            // x, y the sample grid (low-resolution width, height), z step (samples), w F (pixels per sample)
    vec4 camera;           // xyz camera position, w > 0 world size of a pixel at unit distance (perspective), w < 0 minus the world pixel size (orthographic)
    vec4 sigma;            // x normal exponent, y plane tolerance (in footprints of step * F pixels), z m0 (0: the full filter everywhere, no history read), w 1 = the last pass
    vec4 history;          // xy the history's width, height (pixels; floats, exact below 2^24), z its plane tolerance (pixel footprints), w its normal cosine
    mat4 prev_view_proj;   // the history's world -> clip
};
SHARED_SIZE(rsm_filter_push, 128);
SHARED_OFFSET(rsm_filter_push, prev_view_proj, 64);

// Flux importance sampling of the RSM texels (rsm_flux.comp, docs/rsm.md "Importance sampling"): per frame, ROWS
// writes the inclusive prefix sums of every texel row's flux luminance (cdf[(l S + j) S + i]), MARGINAL the inclusive
// prefix over all rows of all layers (cdf[L S S + l S + j]), DRAW the RSM_FLUX_SETS x N_f texels of RSM_BIND_FLUX by
// inverting the two (sample k: u = (k + fract(offset)) / N_f, stratified; the same texels for every pixel).
#define RSM_FLUX_BIND_NORMAL_FLUX 0 // usampler2DArray: the RSM layers' normal, albedo, q
#define RSM_FLUX_BIND_LIGHTS 1      // rsm_light[] (storage)
#define RSM_FLUX_BIND_CDF 2         // float[] (storage): L S S row prefixes, then L S row-marginal prefixes
#define RSM_FLUX_BIND_SAMPLES 3     // = the gather's RSM_BIND_FLUX
#define RSM_FLUX_MODE_ROWS 0u
#define RSM_FLUX_MODE_MARGINAL 1u
#define RSM_FLUX_MODE_DRAW 2u
#define RSM_FLUX_LOCAL 64u
#define RSM_FLUX_SETS 1u           // one set for every pixel (16 interleaved sets showed as stripes: docs/rsm.md)
SHARED_STRUCT(rsm_flux_push) {
    uvec4 size;            // x S, y layers L, z N_f (samples per set), w unused
    vec4 offset;           // x the strata's offset (turns), y the offset of the position across rows inside a texel (turns), z, w unused
};
SHARED_SIZE(rsm_flux_push, 32);

// ---- section: haar (lighting in Haar wavelets on the cube, issue 10) -------------------------------------
// src/passes/haar_light.h, docs/wavelets.md "GPU lighting pass". haar_transform.comp: the non-standard 2D Haar
// transform of each cube face in tiles of T x T texels in shared memory (the levels inside a tile are local 2x2
// steps), one dispatch per factor T of the face size. haar_score.comp, haar_hist.comp, haar_pick.comp: the radix
// search of the K-th largest selection key; haar_compact.comp: the dense lighting vector and the kept list.
// Coefficient i is face texel (x, y) of face f in the Mallat layout of src/basis/haar.h: i = (f R + y) R + x.
#define HAAR_GPU_LOCAL 64u         // invocations per workgroup of every haar shader but pick
#define HAAR_GPU_MAX_TILE 32u      // a tile of T x T texels, T <= 32: 3 x 1.25 x 1024 floats of shared memory
#define HAAR_GPU_TILE_TEXELS 256u  // texels per workgroup at least: tiles of T < 16 are packed 256/T^2 per group
#define HAAR_GPU_HIST_ITEMS 1024u  // keys per histogram workgroup
#define HAAR_GPU_COMPACT_ITEMS 256u // coefficients per compaction workgroup
#define HAAR_GPU_PASSES 8u         // radix passes: 8-bit digits of the 64-bit key (score bits, ~rank)
#define HAAR_BIND_CUBE 0           // sampler2DArray RGBA32F, 6 layers in cube_face order (R x R)
#define HAAR_BIND_COEFFS 1         // vec4 per coefficient: rgb, w = 0 (the full transform)
#define HAAR_BIND_AVG_IN 2         // vec4 [face][y][x]: the averages a transform dispatch starts from (not the first)
#define HAAR_BIND_AVG_OUT 3        // vec4 [face][y][x]: the averages it leaves for the next dispatch
#define HAAR_BIND_RANK 4           // uint per coefficient: its position in basis.linear_order (coarse to fine)
#define HAAR_BIND_SUPPORT 5        // float per coefficient: solid angle of its support (basis.support_sr)
#define HAAR_BIND_WEIGHTS 6        // float per coefficient: transport summary (BASIS_SELECT_TRANSPORT)
#define HAAR_BIND_KEYS 7           // uvec2 per coefficient: (score bits, or ~0 when always kept; ~rank)
#define HAAR_BIND_HIST 8           // uint [pass][256]
#define HAAR_BIND_STATE 9          // haar_select_state
#define HAAR_BIND_GROUPS 10        // uint [group] kept counts, then [group] exclusive offsets
#define HAAR_BIND_LIGHT 11         // vec4 per coefficient: the coefficient where kept, else 0 (what relighting reads)
#define HAAR_BIND_KEPT 12          // haar_kept header, then a haar_term per kept coefficient, by index ascending
#define HAAR_RULE_LINEAR 0u        // = basis_select_rule
#define HAAR_RULE_MAGNITUDE 1u
#define HAAR_RULE_AREA 2u
#define HAAR_RULE_TRANSPORT 3u
#define HAAR_COMPACT_LIGHT 0u      // haar_compact.comp modes: light vector + per-group counts
#define HAAR_COMPACT_SCAN 1u       // one workgroup: exclusive offsets of the groups, total into the kept header
#define HAAR_COMPACT_WRITE 2u      // the kept (index, value) terms at their offsets, by index ascending
SHARED_STRUCT(haar_params) {
    uint size;                     // R
    uint n;                        // transform: side of the grid this dispatch starts from (R, R/T, ...)
    uint tile;                     // transform: T of this dispatch (<= n)
    uint from_image;               // transform: 1 = read HAAR_BIND_CUBE, 0 = HAAR_BIND_AVG_IN
    uint tiles;                    // transform: tiles in all (6 (n/T)^2)
    uint tiles_per_group;          // transform: max(1, 256 / T^2)
    uint count;                    // coefficients, 6 R^2
    uint rule;                     // score: HAAR_RULE_*
    uint always_kept;              // score: positions below this in linear order are always kept (6)
    uint pass;                     // hist, pick: 0 .. HAAR_GPU_PASSES - 1; compact: HAAR_COMPACT_*
    uint groups;                   // compact: workgroups of HAAR_GPU_COMPACT_ITEMS
    float hysteresis;              // score: h > 0 multiplies the scores of the terms kept last time (light.w = 1)
                                   // by 1 + h; 0 = off (haar_lighting.hysteresis)
};
SHARED_SIZE(haar_params, 48);
// The search: the K-th largest key so far (prefix of the digits found), and how many keys still to take among
// those that share the prefix. Initialised to (0, 0, K, K); after the last pass prefix = that key, need = 1.
SHARED_STRUCT(haar_select_state) {
    uint prefix_hi, prefix_lo;
    uint need;
    uint k;
};
SHARED_SIZE(haar_select_state, 16);
SHARED_STRUCT(haar_kept) {
    uint count;                    // K
    uint pad0, pad1, pad2;
};
SHARED_SIZE(haar_kept, 16);
// One kept term of the compact list: the coefficient index i = (f R + y) R + x and its RGB value.
SHARED_STRUCT(haar_term) {
    uint index;
    float r, g, b;
};
SHARED_SIZE(haar_term, 16);
SHARED_OFFSET(haar_term, r, 4);

// ---- section: prt_haar (Haar relighting, issue 10: src/passes/prt_haar_render.h) -------------------------------
// prt_haar_shade.comp: per vertex, D = scale * sum over the row's entries e of value_e * light[index_e].rgb (walking
// the row, or the kept terms found in it), into
// the SH renderer's PRT_BIND_SHADED (D at [v * stride], S = 0 at [v * stride + 1]); one invocation per vertex,
// PRT_SHADE_LOCAL per workgroup.
#define PRT_HAAR_BIND_ROWS 0           // uint[vertex_count + 1]: row_start (prt_haar.h), in entries
#define PRT_HAAR_BIND_INDEX 1          // uint[entries]: coefficient index, ascending within a row
#define PRT_HAAR_BIND_VALUE 2          // float[entries * channels]: the transport coefficient (dequantized)
#define PRT_HAAR_BIND_LIGHT 3          // vec4 per coefficient: haar_lighting.light (HAAR_BIND_LIGHT's buffer)
#define PRT_HAAR_BIND_KEPT 4           // haar_lighting.kept: the haar_kept header, then K haar_term by index ascending
#define PRT_HAAR_PRODUCT_ROWS 0u       // walk every entry of the row against the dense vector
#define PRT_HAAR_PRODUCT_KEPT 1u       // walk the K kept terms, each found in the row by binary search
SHARED_STRUCT(prt_haar_shade_params) {
    uint vertex_count;
    uint channels;                 // 1 or 3 values per entry
    uint stride;                   // vec4s per vertex in PRT_BIND_SHADED (PRT_SHADED_STRIDE)
    float scale;                   // the environment's scale / pi: D is radiance per unit albedo (prt_haar.h)
    uint product;                  // PRT_HAAR_PRODUCT_*
    uint pad0, pad1, pad2;
};
SHARED_SIZE(prt_haar_shade_params, 32);

// ---- section: compose (adding one pass's light to another's image) ----------------------------------------
#define COMPOSE_LOCAL 8u           // 8 x 8 pixels per workgroup
#define COMPOSE_BIND_A 0           // sampler2D RGBA32F: the image
#define COMPOSE_BIND_B 1           // sampler2D RGBA32F: the light added to it (rgb)
#define COMPOSE_BIND_OUT 2         // image2D rgba32f: a + b (rgb), a's alpha

// ---- section: basis_light (lobe moments of the lighting for SG and PC, issue 11: src/passes/basis_light.h) ----
// SG: workgroup (x, y) = BASIS_MOM_LOCAL lobes x one chunk of BASIS_MOM_CHUNK texels (t = (f R + y) R + x); each
// invocation sums B_lobe(w_t) * rgb_t * Omega_t over the chunk in float; one partial per (chunk, lobe), added on the
// CPU in double. PC: one invocation per lobe sums its (R/n)^2 fine texels; one partial per lobe (one "chunk").
#define BASIS_MOM_LOCAL 64u
#define BASIS_MOM_CHUNK 256u       // texels per chunk
#define BASIS_MOM_SG 0u
#define BASIS_MOM_PC 1u
#define BASIS_MOM_BIND_CUBE 0      // sampler2DArray RGBA32F, 6 layers in cube_face order (R x R)
#define BASIS_MOM_BIND_TEXELS 1    // vec4 per texel: centre direction (xyz), exact solid angle (w)
#define BASIS_MOM_BIND_LOBES 2     // vec4 per lobe: SG (mu, lambda); PC unused (basis_lobe_table)
#define BASIS_MOM_BIND_PARTIALS 3  // vec4 [chunk][lobe]: rgb, w = 0
SHARED_STRUCT(basis_moments_params) {
    uint size;   // R
    uint kind;   // BASIS_MOM_SG / BASIS_MOM_PC
    uint lobes;  // K
    uint pc_n;   // PC: coarse texels per face side (R % n == 0)
};
SHARED_SIZE(basis_moments_params, 16);
// ---- section: prt_cpca (clustered PCA transport, issue 13: src/passes/prt_cpca_render.h, src/prt/prt_cpca.h) ------
// prt_cpca_project.comp: one invocation per (cluster c, vector j <= n', row r), proj[(c (1 + n') + j) rows + r] =
// row r of vector j (0: the mean, 1 + i: basis vector i) dotted with the lighting. prt_cpca_shade.comp: one per
// vertex, out_r = proj[c(p), 0, r] + sum_j w_pj proj[c(p), 1 + j, r] into PRT_BIND_SHADED (D at [v * stride], S
// at [v * stride + 1]; glossy: the transferred coefficients c_j = out_{1+j} at [v * stride + 2 + j], S from them
// towards the camera). PRT_SHADE_LOCAL invocations per workgroup.
#define PRT_CPCA_BIND_LIGHT 0          // vec4[terms]: the lighting l_k, rgb
#define PRT_CPCA_BIND_VECTORS 1        // float[clusters][1 + n'][dim]: each cluster's mean, then its n' basis vectors
#define PRT_CPCA_BIND_PROJ 2           // vec4[clusters][1 + n'][rows]: this frame's projections
#define PRT_CPCA_BIND_CLUSTER 3        // uint[vertex_count]
#define PRT_CPCA_BIND_WEIGHTS 4        // float[vertex_count][n']
#define PRT_CPCA_FLAG_PIXEL 1u         // prt_cpca_params.flags: per-pixel shading (no S towards the camera)
#define PRT_CPCA_FLAG_Q16 2u           // flags: the 16-bit form (prt_cpca_q16): CLUSTER holds the packed uint16 vertex
                                       // records [vertex][1 + n'], WEIGHTS the float scales [clusters][n']
SHARED_STRUCT(prt_cpca_params) {
    uint clusters, vectors, rows, terms; // C, n', R (1 or 1 + L^2), L^2
    uint channels, vertex_count, stride, flags; // 1 or 3; stride: vec4s per vertex in PRT_BIND_SHADED
    vec4 camera;                       // the eye as prt_params.camera (position w 1, orthographic: direction w 0)
};
SHARED_SIZE(prt_cpca_params, 48);

// ---- section: roofline (the benchmark's probes, bench/roofline_probe.c; docs/benchmarks.md "Roofline") ---------
// roofline_fma.comp: 8 independent vec4 fma chains per invocation; roofline_bandwidth.comp: a grid-stride float copy.
#define ROOFLINE_LOCAL 64u             // invocations per workgroup of both probes
#define ROOFLINE_FMA_CHAINS 8u         // independent vec4 fma chains per invocation (roofline_fma.comp)
SHARED_STRUCT(roofline_fma_params) {
    float m, c;                        // x <- x m + c
    uint iterations, pad;              // fma steps per chain
};
SHARED_SIZE(roofline_fma_params, 16);
#define ROOFLINE_COPY_INVOCATIONS 32768u // invocations of the bandwidth probe (a grid-stride loop) on a GPU
#define ROOFLINE_COPY_INVOCATIONS_CPU 1024u // on a CPU device: 16 workgroups (each costs lavapipe a fixed start)
SHARED_STRUCT(roofline_copy_params) {
    uint elements, pad0, pad1, pad2;   // 16-byte units in the bound range (4 x elements floats: a multiple of 4 x invocations)
};
SHARED_SIZE(roofline_copy_params, 16);

// ---- section: rsm_temporal (temporal accumulation of the RSM indirect light, docs/rsm.md "Temporal accumulation") --
// rsm_temporal.comp, per pixel: the history of the previous frame (rsm_temporal_texel[], one per pixel) is fetched
// at the pixel's world position projected with the previous frame's view-projection (bilinear, each tap kept only
// where its surface agrees: plane distance and normal), and the frame's indirect radiance is blended in by a running
// mean capped at N frames (alpha = 1 / min(n + 1, N)). src/passes/rsm_temporal.c (rsm_temporal_cpu) is the C twin.
#define RSM_TEMPORAL_BIND_INDIRECT 0   // sampler2D: this frame's indirect radiance (the gather's rsm.indirect)
#define RSM_TEMPORAL_BIND_DIRECT 1     // sampler2D: the foundation renderer's HDR output
#define RSM_TEMPORAL_BIND_GB_POSITION 2 // sampler2D: camera G-buffer position (w = 0: background)
#define RSM_TEMPORAL_BIND_GB_NORMAL 3  // sampler2D: camera G-buffer normal
#define RSM_TEMPORAL_BIND_HISTORY 4    // rsm_temporal_texel[] (storage, read): the previous frame's
#define RSM_TEMPORAL_BIND_OUT_HISTORY 5 // rsm_temporal_texel[] (storage, write): this frame's
#define RSM_TEMPORAL_BIND_OUT 6        // rgba32f storage image: direct + accumulated indirect
#define RSM_TEMPORAL_BIND_OUT_INDIRECT 7 // rgba32f storage image: accumulated indirect, w = frames n in the mean
#define RSM_TEMPORAL_LOCAL 8u
SHARED_STRUCT(rsm_temporal_texel) {
    vec4 indirect;         // rgb accumulated indirect radiance, w = n, the (fractional) number of frames in it (0: none)
    vec4 position;         // xyz world position of the pixel's surface, w = 1 where there is one
    vec4 normal;           // xyz unit normal
};
SHARED_SIZE(rsm_temporal_texel, 48);
SHARED_STRUCT(rsm_temporal_push) {
    mat4 prev_view_proj;   // the previous frame's world -> clip (the history's camera)
    uvec4 size;            // x width, y height, z 1 = reset (no history: the light moved, first frame), w 1 = orthographic
    vec4 camera;           // xyz this frame's camera position, w world size of a pixel at unit distance (perspective)
    vec4 accept;           // x N (frames the mean is capped at), y plane tolerance (pixel footprints), z normal cosine, w world pixel size (orthographic)
};
SHARED_SIZE(rsm_temporal_push, 112);
SHARED_OFFSET(rsm_temporal_push, size, 64);

#if defined(__STDC__) || defined(__cplusplus)
#undef vec4
#undef uvec4
#undef ivec4
#undef mat4
#undef uint
#endif
#endif
