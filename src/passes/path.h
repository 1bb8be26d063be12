// The reference renderer: progressive Monte Carlo path tracing in compute shaders (shaders/path_trace.glsl) over
// the BVH of src/rt, with the camera, pixel centres, units and environment mapping of the raster methods, so its
// images subtract from theirs pixel by pixel. docs/path.md has the estimator with every pdf, MIS, next-event
// estimation, Russian roulette, the RNG, the variance estimate, the RSM diagnostic and the measured speed.
//
// Surfaces: Lambertian (base colour factor x base colour texture x COLOR_0) or, on request, the glTF 2.0
// metallic-roughness BRDF (shaders/brdf_gltf.h, visible-normal sampling) or the glossy BRDF of
// scene/brdf.h (Lambert + normalised Phong from metallic/roughness, shared with PRT), emission (factor x strength
// x emissive texture) as radiance, alpha masks. Lights: the punctual lights (KHR_lights_punctual units and
// falloffs, lights.glsl) by next-event estimation with shadow rays; the environment map by importance sampling
// of its texels (luminance x exact solid angle) and emissive triangles by area x emitted luminance, each
// combined with BSDF sampling by the power heuristic. All triangles block light from both sides; a
// single-sided material reflects and emits from its front only (its back is black), a double-sided one from
// both sides; unlit materials show their colour to camera rays and reflect nothing.
//
// Work is split into bands of image rows (one dispatch = one sample for one band) and the dispatches into
// submissions of about `submit_target_ms`, so that no dispatch runs for seconds on lavapipe and none comes near
// a GPU watchdog.
#pragma once
#include "gpu/gpu.h"
#include "image/image.h"
#include "passes/camera.h"
#include "passes/environment.h"
#include "passes/rt_gpu.h"
#include "scene/scene.h"

#define PATH_SCOPES(X) X(PATH_SCOPE_TRACE, "path.trace")
#define X_ENUM(id, name) id,
enum { PATH_SCOPES(X_ENUM) PATH_SCOPE_COUNT };
#undef X_ENUM
extern const char *const path_scope_names[PATH_SCOPE_COUNT];

// How light sources other than the punctual lights are reached (punctual lights are always sampled).
typedef enum path_strategy {
    PATH_STRATEGY_MIS,   // light sampling and BSDF sampling, combined by the power heuristic (default)
    PATH_STRATEGY_LIGHT, // light sampling only (environment texels, emissive triangles); BSDF rays that reach a
                         // light add nothing beyond the camera's own view of it
    PATH_STRATEGY_BSDF,  // BSDF sampling only: lights are found by chance
} path_strategy;
extern const char *const path_strategy_names[]; // "mis", "light", "bsdf", NULL

typedef enum path_mode {
    PATH_MODE_FULL,           // the path tracer
    PATH_MODE_RSM_DIAGNOSTIC, // one bounce of the punctual lights, indirect visibility ignored (docs/path.md)
} path_mode;
extern const char *const path_mode_names[];     // "none", "rsm", NULL (the CLI's --diagnostic values)

#define PATH_BOUNCES_INFINITE (-1)
#define PATH_MAX_BOUNCES 1000      // largest finite --bounces
#define PATH_MAX_REFLECTIONS 1024u // safety cap on any path (docs/path.md: its bias bound)
#define PATH_DEFAULT_RR_START 3u   // reflections before Russian roulette starts (unlimited bounces)

typedef struct path_settings {
    int bounces;               // B >= 0: at most B indirect bounces (B + 1 reflections); PATH_BOUNCES_INFINITE
    uint64_t seed;
    bool jitter;               // uniform jitter over the pixel (a box filter) instead of its centre
    path_strategy strategy;
    path_mode mode;
    bool glossy;               // the glossy BRDF of scene/brdf.h from each material's metallic and roughness (what
                               // PRT's glossy transport uses); false: Lambert with the base colour (as the raster
                               // methods). The RSM diagnostic is always Lambertian.
    bool gltf;                 // the glTF 2.0 metallic-roughness BRDF (shaders/brdf_gltf.h: GGX, height-correlated
                               // Smith, Schlick, the metal/dielectric mix) with visible-normal sampling; over glossy
    bool uniform_bsdf;         // tests: with gltf, BSDF directions uniform over the hemisphere instead of the
                               // importance sampling (the same image, more noise)
    float env_scale;           // environment radiance multiplier
    double env_rotation[3][3]; // world direction = env_rotation * map direction (all zeros = identity)
    uint32_t rr_start;         // 0 = PATH_DEFAULT_RR_START
    uint32_t band_pixels;      // most pixels per dispatch; 0 = 16384 on CPU devices, 2^20 on GPUs
    double submit_target_ms;   // wall time to aim for per submission (0 = 250)
    bool progress;             // progress with ETA on a terminal (core/util.h)
} path_settings;

typedef struct path_tracer {
    path_settings set;
    uint32_t width, height, band_rows;
    uint32_t samples;          // per pixel so far
    // The scene and its sampling tables on the GPU.
    rt_gpu_bvh bvh;
    gpu_environment env;
    gpu_buffer frame, prims, vertices, materials, textures, lights, table, env_tables, accum, dispatch;
    gpu_pipeline pipeline;
    gpu_timer timer;
    uint32_t flags;            // PATH_FLAG_*
    uint32_t table_count;      // entries of the emitter (or reflector) table
    double emitter_power;      // sum of area x luminance(emission) over emissive triangles
    double reflector_area_m2;  // diagnostic: total area of the reflecting triangles
    // Work done (for --verbose and the benchmark).
    double wall_ms, gpu_ms;    // summed over submissions (gpu_ms: timestamps, NaN without them)
    uint32_t submits, dispatches;
    uint32_t dispatches_per_submit;
} path_tracer;

// Builds the BVH and every table, uploads them, makes the pipeline. env may be NULL (no environment).
// The camera fixes the image size. BN_EINPUT for a scene the GPU cannot hold (storage-buffer range), BN_EFAIL
// when memory runs out; logged once.
bn_result path_tracer_create(gpu_context *ctx, const scene *s, const image *env, const render_camera *cam,
                             const path_settings *set, path_tracer *out);
void path_tracer_destroy(gpu_context *ctx, path_tracer *pt);
// Adds spp samples to every pixel (progressively: the image so far is kept; sample indices go on counting).
bn_result path_tracer_add_samples(gpu_context *ctx, path_tracer *pt, uint32_t spp);
// The image so far: mean radiance (RGBA, A = 1) into `mean` (allocated here), and, when `variance` is not NULL,
// the estimated variance of each pixel mean per channel, s^2 / n with s^2 the unbiased sample variance
// (width*height*3 floats, allocated here; needs samples >= 2, else BN_EINPUT).
bn_result path_tracer_read(gpu_context *ctx, path_tracer *pt, image *mean, float **variance);

// The environment tables of a W x H lat-long map (shared.h PATH_BIND_ENV_TABLES), in double, for the tests:
// texel (i, j) is drawn with probability w_ij / sum w, w_ij = luminance(max(L_ij, 0)) * Omega_j (the exact
// solid angle of row j, envmap_texel_solid_angle_sr), and has the pdf per steradian p_ij = w_ij / (sum w Omega_j).
// Returns the number of floats written to *out (allocated here), 0 on failure (logged).
size_t path_env_tables(const image *env, float **out);
