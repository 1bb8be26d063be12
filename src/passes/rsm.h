// Reflective shadow maps (Dachsbacher & Stamminger 2005, "Reflective Shadow Maps", I3D): one bounce of diffuse
// indirect light from the scene's spot, directional and point lights, on top of the foundation renderer (raster.h:
// shadow maps, camera G-buffer, direct light with PCF, emission, background, SH environment light).
//
//   1. RSM pass: per spot or directional light one layer, per point light six (cube faces), at most RSM_MAX_LIGHTS
//      lights and RSM_MAX_LAYERS layers (docs/rsm.md); a layer holds depth, world position (+ texel area), world
//      normal, albedo and the light's flux through the texel (shared.h, section rsm), rendered with the light's
//      shadow-map frustum; the gather treats every layer as a light of its own (N samples per layer);
//   2. gather (rsm_gather.comp): per pixel, N texels around the pixel's projection with the paper's polar pattern
//      and either the paper's xi1^2 weights or the normalised estimator derived in docs/rsm.md, or every texel;
//   3. with lowres F > 1, the paper's speed-up: the gather runs on every F-th pixel in x and y, the other pixels
//      interpolate the nearest low-resolution samples whose normal and position are close enough, and the rest
//      (the "recomputed" pixels) are listed and gathered exactly in an indirect dispatch;
//   4. composite: final = direct + K rho/pi E_indirect.
// Units: irradiance in lux, radiance in the renderer's units (docs/conventions.md). Everything is timed in
// scopes (RSM_SCOPES), and the CPU mirror of every formula is in rsm_cpu.c.
#pragma once
#include "passes/raster.h"

#define RSM_SCOPES(X)                                                                                     \
    X(RSM_MAPS, "rsm.maps")                                                                               \
    X(RSM_GATHER, "rsm.gather")                                                                           \
    X(RSM_UPSAMPLE, "rsm.upsample")                                                                       \
    X(RSM_RECOMPUTE, "rsm.recompute")                                                                     \
    X(RSM_FILTER, "rsm.filter")                                                                           \
    X(RSM_FLUX, "rsm.flux")                                                                               \
    X(RSM_TEMPORAL, "rsm.temporal")
#define X_ENUM(id, name) id,
enum { RSM_SCOPES(X_ENUM) RSM_SCOPE_COUNT };
#undef X_ENUM
extern const char *const rsm_scope_names[RSM_SCOPE_COUNT];

// Defaults of the render method and the viewer (docs/rsm.md, "Defaults", gives the measurements behind them).
#define RSM_DEFAULT_SIZE 256u
#define RSM_DEFAULT_SAMPLES 224u
#define RSM_DEFAULT_RMAX 0.85f
#define RSM_DEFAULT_LOWRES 4u
// Upsampling: a low-resolution sample serves a pixel when their normals are within acos(0.9) = 25.8 degrees,
// the sample lies within 1 footprint of the pixel's tangent plane and within 4 footprints of the pixel, where a
// footprint is the world size of F pixels at the pixel; at least 2 of the (non-zero weight) corners must serve (the
// paper asks for 3: docs/rsm.md measures both; 2 recomputes 1.4 % of the pixels instead of 3.5 % at 640x360, for
// an interpolation error of 0.4 % instead of 0.2 %).
#define RSM_DEFAULT_UP_COS 0.9f
#define RSM_DEFAULT_UP_PLANE 1.0f
#define RSM_DEFAULT_UP_DIST 4.0f
#define RSM_DEFAULT_UP_MIN 2u
// The sample pattern and the filter of the irradiance (docs/rsm.md, "Clean images"): interleaved sampling (16
// rotations of the pattern over each 4 x 4 tile of gathering cells) and the edge-stopping a-trous filter on the
// gathering grid, before the upsampling.
typedef enum rsm_pattern {
    RSM_PATTERN_DEFAULT,      // = RSM_DEFAULT_PATTERN
    RSM_PATTERN_FIXED,        // the same pattern everywhere (the paper; the default before 2026-12-24)
    RSM_PATTERN_HASH,         // rotated per pixel by a hash (white noise; same as rotate = true)
    RSM_PATTERN_INTERLEAVED,  // rotated by the 4 x 4 Bayer index of the gathering cell
} rsm_pattern;
typedef enum rsm_filter {
    RSM_FILTER_DEFAULT,       // RSM_DEFAULT_FILTER when sampling, none with every texel (nothing to denoise)
    RSM_FILTER_NONE,
    RSM_FILTER_ATROUS,        // filter_passes passes of rsm_filter.comp, steps 1, 2, 4, ...
} rsm_filter;
// How the gather chooses texels (docs/rsm.md, "Importance sampling"): the polar pattern around the pixel's projection
// alone, or half of N as the pattern and half as texels drawn in proportion to their flux (rsm_flux.comp), combined
// by the balance heuristic.
typedef enum rsm_sampling {
    RSM_SAMPLING_DEFAULT,     // = RSM_DEFAULT_SAMPLING
    RSM_SAMPLING_PATTERN,     // the pattern alone (the only method before 2026-12-25)
    RSM_SAMPLING_FLUX,        // pattern + flux importance sampling, multiple importance sampling
} rsm_sampling;
// Indirect visibility (docs/rsm.md "Indirect visibility", shaders/rsm_visibility.glsl): every gathered term times
// V(x, x_p), the segment from receiver to texel marched in K steps against the RSM depth, the camera depth, or both.
typedef enum rsm_visibility_mode {
    RSM_VISIBILITY_DEFAULT,   // = RSM_DEFAULT_VISIBILITY
    RSM_VISIBILITY_NONE,      // indirect visibility ignored (the paper; the only method before 2026-12-25)
    RSM_VISIBILITY_RSM,       // a step hidden behind the light's first surface (the RSM) blocks
    RSM_VISIBILITY_SCREEN,    // a step hidden behind the camera's first surface (the G-buffer) blocks
    RSM_VISIBILITY_BOTH,      // a step hidden in both views blocks
} rsm_visibility_mode;
#define RSM_DEFAULT_VISIBILITY RSM_VISIBILITY_NONE
#define RSM_DEFAULT_VIS_STEPS 3u          // K: measured in docs/rsm.md (4 costs 2.4x the gather, 2 is 8 % off on the walls)
#define RSM_MAX_VIS_STEPS 32u
#define RSM_DEFAULT_VIS_BIAS 1.5f          // kb: the depth bias in footprints of the texel (pixel) hit
#define RSM_DEFAULT_SAMPLING RSM_SAMPLING_PATTERN
#define RSM_DEFAULT_FLUX_SHARE 0.5f       // the share of N drawn by flux (the rest is the pattern)
#define RSM_DEFAULT_PATTERN RSM_PATTERN_INTERLEAVED
#define RSM_DEFAULT_FILTER RSM_FILTER_ATROUS
#define RSM_DEFAULT_FILTER_PASSES 2u
#define RSM_MAX_FILTER_PASSES 8u
#define RSM_DEFAULT_FILTER_NORMAL 32.0f   // normal exponent k of rsm_filter_edge
#define RSM_DEFAULT_FILTER_PLANE 0.5f     // plane tolerance, in footprints of step * F pixels

// The temporal pass's history as the filter's relaxation reads it (passes/rsm_temporal.h; docs/rsm-temporal.md,
// "The filter relaxes with the history"): buffer NULL (or m0 0) = the full filter at every sample.
typedef struct rsm_filter_history {
    const gpu_buffer *buffer;  // rsm_temporal_texel per pixel, the previous frame's (width x height of the settings)
    mat4 prev_view_proj;       // its camera's world -> clip
    float m0;                  // w = m0 / (m0 + n), n the frames of history at the sample's surface
    float plane, normal_cos;   // the temporal pass's acceptance (pixel footprints, cosine)
} rsm_filter_history;

typedef struct rsm_settings {
    uint32_t width, height;
    uint32_t rsm_size;        // texels per side of each RSM layer (0 = RSM_DEFAULT_SIZE), 16..RSM_MAX_SIZE
    uint32_t samples;         // N, texels gathered per pixel and light; 0 = every texel (exhaustive sum)
    float r_max;              // pattern radius in RSM uv units (the map is [0, 1]^2); 0 = RSM_DEFAULT_RMAX
    float indirect_scale;     // K, multiplies the indirect light (1 = physically scaled)
    uint32_t lowres;          // F: 1 = gather every pixel; 0 = RSM_DEFAULT_LOWRES
    bool paper_weights;       // the paper's xi1^2 weights instead of the normalised estimator
    bool rotate;              // rotate the pattern per pixel by a hash (= pattern RSM_PATTERN_HASH; the viewer's P key)
    uint32_t pattern;         // rsm_pattern (0 = RSM_DEFAULT_PATTERN)
    uint32_t filter;          // rsm_filter (0 = RSM_FILTER_DEFAULT)
    uint32_t filter_passes;   // a-trous passes, 1..RSM_MAX_FILTER_PASSES (0 = RSM_DEFAULT_FILTER_PASSES)
    float filter_normal, filter_plane; // edge-stopping parameters (0 = RSM_DEFAULT_FILTER_*)
    float rotation_turns;     // a global rotation of the pattern, in turns (tests draw it at random)
    uint32_t sampling;        // rsm_sampling (0 = RSM_DEFAULT_SAMPLING)
    float flux_share;         // --sampling flux: share of N drawn by flux, 0..1 (0 = RSM_DEFAULT_FLUX_SHARE; 1e-6: none)
    float jitter_turns;       // --sampling flux: the second random offset (the pattern's radius, the flux samples'
                              // row position); with rotation_turns drawn at random each sample is uniform in its stratum
    uint32_t lowres_jitter;   // frame k of the low-resolution grid's jitter (rsm_lowres_offset): sample (i, j) at pixel
                              // F (i, j) + o_k; 0 = the fixed grid (o_0 = F/2); the temporal pass sets k per frame
    uint32_t visibility;      // rsm_visibility_mode (0 = RSM_DEFAULT_VISIBILITY); not with --sampling flux
    uint32_t vis_steps;       // K, steps per segment, 1..RSM_MAX_VIS_STEPS (0 = RSM_DEFAULT_VIS_STEPS)
    float vis_bias;           // kb (0 = RSM_DEFAULT_VIS_BIAS)
    bool no_indirect;         // direct light only (the viewer's toggle)
    bool no_clamp;            // leave out the near-contact clamp (a_p = 0): only to measure what it prevents
    bool store_indirect;      // also write r->indirect (the AOV); costs a full-resolution store (~5 ms at 640x360)
    // Upsampling thresholds; 0 = the RSM_DEFAULT_UP_* values.
    float up_cos, up_plane, up_dist;
    uint32_t up_min;
    raster_settings direct;   // the foundation renderer (width, height and timer_slots are set from here)
    uint32_t timer_slots;     // frames in flight (viewer 2, offscreen 1)
} rsm_settings;

typedef struct rsm_renderer {
    rsm_settings settings;
    raster_renderer direct;            // shadow maps, G-buffer, direct lighting
    uint32_t light_count;              // RSM layers (1 per spot or directional light, 6 per point light)
    int light_index[RSM_MAX_LAYERS];   // the scene light of each layer
    rsm_light lights[RSM_MAX_LAYERS];
    uint32_t rsm_lights;               // lights that have RSM layers
    gpu_image depth, position, normal_flux; // RSM layers (2D arrays, light_count layers, at least 1)
    gpu_buffer lowres;                 // rsm_lowres_sample per low-resolution sample (per pixel at F = 1 with the filter)
    gpu_buffer lowres_filtered;        // the filter's ping-pong partner
    gpu_buffer filter_raw;             // vec4 per sample: the unfiltered irradiance, for the relaxation (16 bytes without the filter)
    rsm_filter_history filter_history; // the next gather's filter relaxes with this history (rsm_temporal_frame_begin sets it; one frame)
    bool filter_on;                    // the filter runs (settings resolved)
    gpu_image hdr, indirect;           // final radiance, indirect radiance (RGBA32F)
    uint32_t lowres_width, lowres_height;
    gpu_buffer lights_buffer, samples, params, list;
    gpu_buffer list_readback[GPU_TIMER_MAX_SLOTS];
    bool list_pending[GPU_TIMER_MAX_SLOTS];
    uint32_t slot, slots;
    gpu_pipeline raster, gather[4];    // gather[RSM_MODE_*]
    gpu_pipeline filter;               // rsm_filter.comp
    gpu_pipeline flux[3];              // rsm_flux.comp, RSM_FLUX_MODE_*
    gpu_buffer flux_cdf, flux_samples; // its prefix sums and drawn texels (RSM_BIND_FLUX; 16 bytes without --sampling flux)
    bool flux_on;                      // sampling resolved to RSM_SAMPLING_FLUX (and N > 0)
    uint32_t flux_np, flux_nf;         // pattern samples per light, flux samples per set (over all lights)
    VkSampler nearest;
    gpu_timer timer;
    bool maps_dirty;                   // lights moved: the RSM layers need re-rendering
    uint32_t sample_count;             // entries in the sample table
    double norm_paper, norm_normalized; // estimator constants C (docs/rsm.md)
    double recomputed_fraction;        // pixels gathered exactly by the LIST pass / all pixels (1 when F = 1; NaN: unknown)
    uint32_t recomputed_pixels;
} rsm_renderer;

// Lights that get no RSM (beyond RSM_MAX_LIGHTS lights or RSM_MAX_LAYERS layers) are reported with one log_warn line each.
bn_result rsm_create(gpu_context *ctx, const gpu_scene *g, const rsm_settings *s, rsm_renderer *out);
void rsm_destroy(gpu_context *ctx, rsm_renderer *r);
bn_result rsm_resize(gpu_context *ctx, rsm_renderer *r, uint32_t width, uint32_t height);
// Changes N, r_max, the weights or the RSM size (rebuilds what they need; waits for the device).
bn_result rsm_configure(gpu_context *ctx, rsm_renderer *r, uint32_t samples, float r_max, bool paper_weights,
                        uint32_t rsm_size, uint32_t lowres);
// Switches the texel choice (rsm_sampling: pattern or flux; remakes the sample table and the flux buffers; waits for
// the device). Flux with the paper's weights is refused (BN_EINPUT, one line) as rsm_create refuses it.
bn_result rsm_set_sampling(gpu_context *ctx, rsm_renderer *r, uint32_t sampling);
// Switches the filter of the irradiance (rsm_filter, 0 = the default rule; passes 0 = RSM_DEFAULT_FILTER_PASSES;
// remakes the gathering grid's buffers; waits for the device). Out of range: BN_EINPUT, one line.
bn_result rsm_set_filter(gpu_context *ctx, rsm_renderer *r, uint32_t filter, uint32_t passes);
// Switches indirect visibility (rsm_visibility_mode, 0 = RSM_DEFAULT_VISIBILITY; steps 0 = RSM_DEFAULT_VIS_STEPS):
// a gather parameter, nothing remade. With flux sampling (no visibility there) or out of range: BN_EINPUT, one line.
bn_result rsm_set_visibility(rsm_renderer *r, uint32_t mode, uint32_t steps);
// Call once per frame before rsm_record (starts both timers' slots, reads the recompute counter of the slot's
// previous frame).
void rsm_frame_begin(gpu_context *ctx, rsm_renderer *r, VkCommandBuffer cmd);
// Records one frame; the result is r->hdr (and r->indirect with store_indirect) in SHADER_READ_ONLY layout. The stages can also be
// recorded one by one (the benchmark submits each on its own to time it by wall clock):
void rsm_record(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, gpu_scene *g, const gpu_environment *env,
                const render_camera *cam);
void rsm_record_direct(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, gpu_scene *g, const gpu_environment *env,
                       const render_camera *cam);          // foundation renderer (+ scene light updates)
void rsm_record_maps(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, const gpu_scene *g); // when dirty
void rsm_record_gather(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, const render_camera *cam);
// One filter pass from src to dst (rsm_lowres_sample[] of w x h) with the given step: what rsm_record_gather
// records per pass, exposed for the test against the C twin (rsm_filter_cpu); it relaxes with r->filter_history
// (binds r->filter_raw and the history). Orders itself after earlier compute work; the caller orders what reads dst.
void rsm_record_filter_pass(gpu_context *ctx, VkCommandBuffer cmd, rsm_renderer *r, const render_camera *cam, gpu_buffer *src,
                            gpu_buffer *dst, uint32_t w, uint32_t h, uint32_t step);
// After the frame's submission completed (offscreen): timer results and the recomputed fraction.
void rsm_collect(gpu_context *ctx, rsm_renderer *r);
// Turns a spot or directional light: yaw about world +Y, then pitch about the horizontal axis across its direction
// (+X for a light pointing straight up or down), in radians (the viewer's light keys; the tests' light sweeps).
void rsm_turn_light(scene_light *l, float yaw, float pitch);

// ---- CPU side (rsm_cpu.c): the mirror of rsm_common.glsl and the setup the shaders rely on -----------------

// The RSM layers of one light: its shadow view (shadow_light_views) and parameters; a point light has six, the
// cube faces of shadow_cube_views at exactly 90 degrees. Returns the layer count (1 or 6; out has room for it).
#define RSM_LIGHT_MAX_FACES 6u
uint32_t rsm_light_setup(const scene *s, const scene_light *l, uint32_t size, rsm_light *out);
// Solid angle of texel (i, j) of a perspective map of size S, frustum half-angle atan(t): the 2x2 Gauss rule of
// the shader (float), and the exact closed form in double.
float rsm_texel_solid_angle(float i, float j, float S, float t);
double rsm_texel_solid_angle_exact(uint32_t i, uint32_t j, uint32_t S, double t);
// The solid angle of the whole square frustum, 4 asin(sin^2 a) with tan a = t.
double rsm_frustum_solid_angle(double t);
// Flux factor q of a texel (shader: rsm_texel_flux_factor).
float rsm_texel_flux_factor(const rsm_light *L, float i, float j, vec3 to_surface, float dist);
// The sample table: entry k = (xi1 sin 2pi xi2, xi1 cos 2pi xi2, xi1^2, xi1) with (xi1, xi2) = ((k + 1/2) / N,
// radical inverse of k in base 2): a Hammersley set, stratified in both xi1 and xi2 (docs/rsm.md). out has n
// entries.
void rsm_sample_table(uint32_t n, float (*out)[4]);
// Estimator constants C for N samples, radius r_max, map size S: normalised 2 pi r_max^2 S^2 / N; paper
// pi r_max^2 S^2 / sum xi1^2 (exact for a constant integrand over the disc).
double rsm_norm_normalized(uint32_t n, double r_max, uint32_t S);
double rsm_norm_paper(const float (*table)[4], uint32_t n, double r_max, uint32_t S);
// Rotation of the pattern at a pixel, in turns (shader: rsm_pixel_turns).
float rsm_pixel_turns(uint32_t x, uint32_t y, float offset);
// Interleaved rotation of gathering cell (x, y), in turns (shader: rsm_interleave_turns).
float rsm_interleave_turns(uint32_t x, uint32_t y, float offset);
// The push constants of one filter pass of r's settings for camera cam (what rsm_record_filter_pass pushes); hist
// NULL (or its buffer NULL) = no relaxation. The pass of step 2^(filter_passes - 1) is the last.
rsm_filter_push rsm_filter_params(const rsm_settings *s, const render_camera *cam, uint32_t w, uint32_t h, uint32_t step,
                                  const rsm_filter_history *hist);
// The low-resolution grid's offset o (pixels, 0..F-1 per axis) in frame k of its jitter (docs/rsm-temporal.md, "The
// jittered grid"): frame 0 is the fixed grid's F/2; for F a power of two, frames k = 1 .. F^2 - 1 move o through the
// F x F cell in the order of the F x F Bayer matrix (every 4 frames cover the cell's 2 x 2 quarters, every F^2 frames
// each offset once), other F by the Halton (2, 3) points; both taken from F/2 modulo F.
void rsm_lowres_offset(uint32_t F, uint32_t k, uint32_t o[2]);
// The gather's parameters for r's settings and camera cam (what rsm_record_gather writes to its uniform buffer).
rsm_gather_params rsm_gather_params_of(const rsm_renderer *r, const render_camera *cam);
// The upsampling of rsm_gather.comp (upsample_pixel) for pixel (x, y), in float and the shader's order: p the gather's
// parameters, lowres the p->lowres.y x p->lowres.z samples it reads (the filter's output with the filter), the camera
// G-buffer's position, normal and albedo (4 floats per pixel, row 0 at the top). Returns 0 where the pixel has no lit
// surface (E = 0), 1 where it interpolates (E the irradiance), 2 where it joins the list (gathered exactly; E = 0).
int rsm_upsample_cpu(const rsm_gather_params *p, const rsm_lowres_sample *lowres, const float *gb_position, const float *gb_normal,
                     const float *gb_albedo, uint32_t x, uint32_t y, float E[3]);
// The pattern / flux split of N for light_count lights (--sampling flux): *np pattern samples per light, *nf flux
// samples per set, nf = round(N share) light_count.
void rsm_flux_split(uint32_t n, float share, uint32_t light_count, uint32_t *np, uint32_t *nf);
// The plain C twin of one rsm_filter.comp pass (float, the shader's operations in its order): src -> dst, w x h;
// raw (a float4 per sample) and hist (rsm_temporal_texel per history pixel) as the shader's RSM_FILTER_BIND_RAW and
// _HISTORY: read and written only when p->sigma.z (m0) > 0, NULL allowed otherwise.
void rsm_filter_cpu(const rsm_lowres_sample *src, rsm_lowres_sample *dst, gvec4 *raw, const rsm_temporal_texel *hist, const rsm_filter_push *p);

// A read-back RSM layer (texels row by row, as in the images).
typedef struct rsm_layer_cpu {
    uint32_t size;
    const float *position;        // 4 floats per texel
    const uint32_t *normal_flux;  // 4 uints per texel
    rsm_light light;
} rsm_layer_cpu;
// Decodes one texel: normal, albedo, q (the flux factor); returns q.
float rsm_texel_decode(const rsm_layer_cpu *m, uint32_t i, uint32_t j, vec3 *normal, vec3 *albedo);
// The reflected flux of a texel, rho * colour * intensity * q (lm).
vec3 rsm_texel_flux(const rsm_layer_cpu *m, uint32_t i, uint32_t j);
// The gather of rsm_gather.comp for one receiver (x, n) at pixel px, in double: irradiance in lux. table/n as
// given to the GPU, flags RSM_FLAG_*, norm the C of the chosen weights.
void rsm_gather_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                    double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                    double E[3]);

// ---- indirect visibility (rsm_visibility.c): the C twin of rsm_visibility.glsl ---------------------------------------
// What the visibility march reads besides the RSM layers: the mode's RSM_FLAG_VIS_* bits, K and kb, the camera
// G-buffer's positions (4 floats per pixel, row 0 at the top) and the camera.
typedef struct rsm_vis_cpu {
    uint32_t flags;           // RSM_FLAG_VIS_LIGHT and/or RSM_FLAG_VIS_SCREEN (0: visibility ignored)
    uint32_t steps;
    float bias;
    const float *gb_position; // width x height x 4
    uint32_t width, height;
    mat4 view_proj;
    vec3 cam_position, cam_forward;
    bool ortho;
    float pix, ortho_pix;     // a pixel's world size at unit distance (perspective) or in world units (orthographic)
} rsm_vis_cpu;
// The flags of a mode (RSM_VISIBILITY_*; 0 for none).
uint32_t rsm_visibility_flags(uint32_t mode);
// The march's inputs from settings s (resolved), the camera and a read-back G-buffer position image.
rsm_vis_cpu rsm_vis_setup(const rsm_settings *s, const render_camera *cam, const float *gb_position);
// V(x, x_p) (shader: rsm_visibility) for layer l of maps, sample index k: 1 or 0.
float rsm_visibility_cpu(const rsm_layer_cpu *maps, uint32_t l, const rsm_vis_cpu *v, vec3 x, vec3 xp, uint32_t k);
// rsm_gather_cpu with every term times rsm_visibility_cpu (vis NULL or flags 0: rsm_gather_cpu).
void rsm_gather_vis_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                        double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                        const rsm_vis_cpu *vis, double E[3]);

// Glossy receivers (RSM_FLAG_GLTF, docs/rsm.md "Glossy receivers"): the G-buffer's values at the receiver's pixel and
// the view direction (rsm_view_dir: the shader's, from the camera's position or, orthographic, its forward axis).
typedef struct rsm_receiver_cpu {
    vec3 base;                // base colour (G-buffer albedo rgb)
    float metallic, roughness; // G-buffer emissive w, normal w
    float aniso[4];           // G-buffer anisotropy: world direction, strength
    vec3 view;                // unit, from the receiver towards the viewer
} rsm_receiver_cpu;
vec3 rsm_view_dir(const render_camera *cam, vec3 x);
// rsm_gather_vis_cpu at a glossy receiver (rc NULL: the Lambertian one, = rsm_gather_vis_cpu): E', the sum of every
// texel's irradiance times pi f(l, v) / m (brdf_gltf.h's f, m = max(base, RSM_GLTF_MIN_BASE)), so that the indirect
// radiance is K m / pi E' as a Lambertian receiver's is K rho / pi E. vis may be NULL.
void rsm_gather_gltf_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                         double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                         const rsm_receiver_cpu *rc, const rsm_vis_cpu *vis, double E[3]);
// A pixel of the list pass (rsm_gather.comp's gather_list_gltf): with a glossy receiver (rc) and the interleaved pattern
// the mean of rsm_gather_gltf_cpu over the RSM_GLTF_LIST_CELLS cells (px + i, py + j), i, j in 0..1; otherwise one gather.
void rsm_gather_gltf_list_cpu(const rsm_layer_cpu *maps, uint32_t map_count, const float (*table)[4], uint32_t n, float r_max,
                              double norm, uint32_t flags, float rotation_turns, uint32_t px, uint32_t py, vec3 x, vec3 nrm,
                              const rsm_receiver_cpu *rc, const rsm_vis_cpu *vis, double E[3]);

// One texel's term (shader: rsm_texel_term) times w, added to acc (double); the receiver's RSM uv (rsm_project).
void rsm_texel_term_cpu(const rsm_layer_cpu *m, uint32_t i, uint32_t j, vec3 x, vec3 n, double w, double acc[3]);
void rsm_project_cpu(const rsm_light *L, vec3 x, float st[2]);

// ---- flux importance sampling (rsm_flux_cpu.c): the C twin of rsm_flux.comp and of the gather's flux branch -------
// Texel flux luminance (shader: rsm_texel_lum) of texel (i, j) of m.
float rsm_texel_lum_cpu(const rsm_layer_cpu *m, uint32_t i, uint32_t j);
// Floats in the prefix-sum buffer for L layers of size S: L S S + L S.
size_t rsm_flux_cdf_count(uint32_t S, uint32_t L);
// ROWS and MARGINAL of rsm_flux.comp, in float and in the shader's order: cdf has rsm_flux_cdf_count entries.
void rsm_flux_build_cpu(const rsm_layer_cpu *maps, uint32_t L, float *cdf);
// DRAW: RSM_FLUX_SETS * nf entries (the RSM_BIND_FLUX layout) and the total flux luminance.
void rsm_flux_draw_cpu(const float *cdf, uint32_t S, uint32_t L, uint32_t nf, float offset, float offset2, uint32_t (*out)[4],
                       float *total);
// The flux branch of the gather for one receiver, in double (sums) and float (texel selection, as the shader):
// np pattern samples per light (table of np entries), nf flux samples per set out of `drawn`, flags RSM_FLAG_*.
void rsm_gather_flux_cpu(const rsm_layer_cpu *maps, uint32_t L, const float (*table)[4], uint32_t np, uint32_t nf, float r_max,
                         const uint32_t (*drawn)[4], float total, uint32_t flags, float rotation_turns, float jitter_turns,
                         uint32_t px, uint32_t py, vec3 x, vec3 nrm, double E[3]);
