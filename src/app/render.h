// `bounce render`: offscreen rendering to EXR (+ PNG preview) with one of the methods. Each method is one
// function in its own file (render_<method>.c) that fills job->out with linear HDR radiance.
#pragma once
#include "app/app.h"
#include "basis/approx.h"
#include "basis/basis.h"
#include "image/env_decompose.h"
#include "passes/camera.h"
#include "passes/environment.h"
#include "passes/gpu_scene.h"
#include "passes/prt_render.h"
#include "prt/prt_dense.h"
#include "prt/prt_haar.h"

typedef struct render_options {
    uint32_t size[2];
    const char *env;
    double env_scale;
    double rotate[3];            // yaw, pitch, roll of the environment in degrees (sh.h's Euler convention)
    long camera;
    long shadow_size;
    long pcf_radius;
    bool no_shadows;
    double exposure;
    bool half;
    int sun;                     // --sun: 0 off, 1 auto
    double target_error;         // --target-error: 0 = not given (docs/model-selection.md); prt's default: below
    bool target_default;         // target_error is RENDER_PRT_DEFAULT_TARGET, not given (render_prt_takes_default)
    int brdf;                    // --brdf: RENDER_BRDF_* (unless given: raster_scene_wants_gltf's rule in both path and raster)
    bool json;                   // --json: one JSON object on stdout (render_report.c)
    const char *reference;       // --reference REF.exr: the achieved error against it (docs/metrics.md)
    const char *out;
} render_options;

enum { RENDER_BRDF_LAMBERT, RENDER_BRDF_GLOSSY, RENDER_BRDF_GLTF };
extern const char *const render_brdf_names[]; // lambert, glossy, gltf

// --method prt without --order or --target-error (SH basis, a diffuse transport, a map): the selector's target, 2 %
// relative RMS (docs/model-selection.md "The default model" says why).
#define RENDER_PRT_DEFAULT_TARGET 0.02

// What a method chose and what it cost, for --verbose and --json (render_report.c). chosen false: the method
// chose nothing (fixed settings); the cost fields are filled whenever the method knows them.
typedef struct render_model {
    bool chosen;
    char basis[16];              // "sh"
    int order;                   // SH order rendered
    char window[48];             // "none", "sloan:0.0123", ...
    bool sun;                    // the map's compact sources were taken out (--sun auto, given or chosen)
    int sources;                 // how many
    double predicted;            // predicted error of the model (NaN: not predicted)
    bool met;                    // the prediction meets the target
    double window_error;         // prt: the selector's window's own predicted error (0: no window chosen)
    uint32_t vertices;           // bake vertices
    uint64_t bytes;              // transport bytes (vertices x bytes per vertex)
    uint32_t spp, rounds;        // path: samples per pixel and rounds
    uint32_t rays;               // prt: rays per vertex of the bake (0: not sh)
    bool rays_chosen;            // prt: picked from the ladder for --target-error (prt/prt_noise.h)
    double truncation, noise, noise_sd; // prt, chosen: the two parts of predicted (noise NaN: not estimated)
    uint32_t rsm_samples, rsm_lowres; // rsm, chosen: N (0: every texel), F, r_max, the filter, the pilot's wall time
    float rsm_r_max;
    bool rsm_filter;
    double rsm_pilot_ms, rsm_predicted_sd, rsm_draw_sd;
} render_model;

#define RENDER_MAX_AOVS 8
typedef struct render_job {
    gpu_context *ctx;
    const scene *scene;
    const image *env;            // lat-long, NULL = no environment
    const char *env_spec;
    // --sun auto: the map's compact sources and the map without them (render_sun.c); NULL otherwise. env stays the
    // whole map (the background); the methods light the scene with sun + env_remainder instead of env.
    const env_decomposition *sun;
    const image *env_remainder;
    // --target-error under --method prt without --sun: the decomposition was made for the selector, which uses it only
    // when no SH order below 10 is predicted to meet the target on the whole map (render_prt.c).
    bool sun_by_target;
    const render_options *opt;
    double env_rotation[3][3];   // from --rotate: world direction = env_rotation * map direction
    render_camera camera;
    image out;                   // the method allocates and fills it
    // Extra layers for the EXR (e.g. direct / indirect, variance): the method fills them (owned storage).
    exr_layer aovs[RENDER_MAX_AOVS];
    float *aov_storage[RENDER_MAX_AOVS];
    int aov_count;
    // Timings: named GPU scopes and the wall time of the submissions.
    const char *scope_names[32];
    double scope_ms[32];
    int scope_count;
    double wall_ms;
    render_model model;
} render_job;

// A rendering method: its own file defines `const render_method render_method_<name>` and is listed once in
// RENDER_METHODS (render.c). Its options (if any) appear under their own heading in `bounce render --help`;
// `reset` restores their defaults before parsing; `check` (may be NULL) refuses bad or inapplicable values once the
// scene and environment are loaded (job->scene, job->env), before any output is reserved or GPU work starts.
typedef struct render_method {
    const char *name;
    const char *summary;
    bn_result (*run)(render_job *job);
    bn_result (*check)(const render_job *job);
    const cli_option *options;
    void (*reset)(void);
} render_method;
extern const render_method render_method_raster;
extern const render_method render_method_rsm;
extern const render_method render_method_path;
extern const render_method render_method_prt;

// The PRT image of job's scene and camera under `env` with the options of --method prt (cache, bake, order, window),
// into *out (RGBA float at the camera's size); light_only: the environment's light alone (no background, no
// emission), what --method rsm adds to its image. Adds its GPU scopes and wall time to the job.
bn_result render_prt_image(render_job *job, const gpu_scene *gs, const gpu_environment *env, bool light_only, image *out);
// The same options checked without rendering (with the bake's vertex budget for job's scene): a method that adds
// PRT refuses bad values before its own work.
bn_result render_prt_check_options(const render_job *job);
// The first --method prt option given on the command line, NULL when none was.
const char *render_prt_given_option(void);
// Whether --method prt takes the default target: no --order, the SH basis and a diffuse transport (the options as
// parsed; call after the method's check).
bool render_prt_takes_default(void);

// --reference and --json (render_report.c). The reference (main channels) and its variance layer (3 floats per
// pixel: a `render --method path` EXR), which must have the render's size (one error line otherwise); the achieved
// error of job->out against it over the covered pixels (metrics_rel_rms_denoised: its noise removed; *sigma its
// standard error); the one JSON object of the render on stdout (achieved NaN without --reference).
bn_result render_reference_load(const char *path, uint32_t width, uint32_t height, image *ref, float **variance);
bn_result render_achieved_error(const render_job *job, const image *ref, const float *variance, double *achieved, double *sigma);
// Ringing shows as negative radiance: the pixels with a channel below -1e-4 x the mean |channel| of the image, the
// lowest channel value and that mean (non-finite values left out).
typedef struct render_negative {
    uint64_t pixels;
    double minimum, mean;
} render_negative;
void render_negative_stats(const image *img, render_negative *out);
void render_report_json(const render_job *job, const char *method, double total_ms, double achieved, double sigma);

// --method prt --basis haar (render_prt_haar.c): the Haar options of --method prt, parsed and range-checked.
typedef struct render_prt_haar_args {
    prt_transport transport;
    int bounces;                 // -1: the transport's default
    uint32_t cube_size, terms;   // terms 0: 1 % of 6 R^2
    basis_select_rule rule;
    float max_edge_m;            // prt_parse_edge's value (-1 = auto)
    uint32_t max_vertices;
    const char *cache;
    bool rebake;
    int bake_on;                 // a prt_bake_path (passes/prt_bake.h): where interreflected transport is baked
} render_prt_haar_args;
// The bake settings the arguments mean; one error line and BN_EINPUT for an unsupported transport or K past 6 R^2.
bn_result render_prt_haar_settings(const render_prt_haar_args *a, prt_haar_settings *s);
// "T" or "interreflected:B" (view --transport): the Haar transport and its bounces (-1: not given); one error line
// naming `what` and BN_EINPUT for anything else (glossy, a count on another transport, B past PRT_MAX_BOUNCES).
bn_result render_prt_haar_parse_transport(const char *text, const char *what, prt_transport *t, int *bounces);
// The transport of settings s from the cache (bounce's folder, or a->cache), else baked, and stored in bounce's folder
// (a named file that does not match is left as it is), with the SH cache's messages (prt_load_or_bake). Of a, only
// cache, rebake and bake_on are read. Also the viewer's prt mode (view_prt.c) on its first switch to the haar basis.
bn_result render_prt_haar_load_or_bake(gpu_context *ctx, const scene *sc, const prt_haar_settings *s, const render_prt_haar_args *a,
                                       prt_haar_data *out);
// As render_prt_image, with the Haar basis: transport from the cache or a bake, lighting per frame on the GPU.
bn_result render_prt_haar_image(render_job *job, const gpu_scene *gs, const gpu_environment *env, const render_prt_haar_args *a,
                                bool light_only, image *out);

// --sun auto (render_sun.c): the decomposition of job->env, reported with --verbose (direction, solid angle,
// illuminance); the scene the direct pass sees (job's scene with its own lights when `keep`, plus the sources as
// directional lights; *storage owns the array, the copy is not scene_free'd); the raster ambient term from the
// remainder's order-3 SH; and the sources' shadow-mapped direct light + emission + background (the raster pass
// without ambient) for --method prt.
bn_result render_sun_prepare(render_job *job, image *remainder, env_decomposition *dec);
bn_result render_sun_scene(const render_job *job, bool keep, scene *lit, scene_light **storage);
bn_result render_sun_ambient(const render_job *job, const image *remainder, gpu_environment *env);
bn_result render_sun_direct(render_job *job, gpu_scene *lit, const gpu_environment *env, image *out);
// --method prt --basis pc|sg (render_prt_dense.c; prt/prt_dense.h): the Haar bake's dense transport converted to
// K rows per vertex, relit against the basis's projection of the map (GPU, passes/basis_light.h) by the SH renderer's
// shading pass. The rows come from the basis cache (prt/prt_basis_cache.h) or are baked and stored there. render's
// --rotate and the viewer's turned map reach the lighting the same way (render_prt_dense_lighting: the GPU resamples
// the turned map into the basis's cube and projects again).
typedef struct render_prt_dense_args {
    render_prt_haar_args haar;   // transport, R, subdivision, cache file and rebake (terms and rule unused)
    basis_approx_spec spec;      // BASIS_PC or BASIS_SG, K, SG's fit
} render_prt_dense_args;
// One error line beginning with `what` (render, view) and BN_EINPUT for a bad K or transport.
bn_result render_prt_dense_check(const render_prt_dense_args *a, const char *what);
// The rows a asks for: from the cache (bounce's folder, or a->haar.cache), else baked on the GPU and stored (a named
// file that does not match is left as it is), with the SH cache's messages (prt_load_or_bake).
bn_result render_prt_dense_load_or_bake(gpu_context *ctx, const scene *sc, const render_prt_dense_args *a, prt_dense_data *out);
// The basis's lighting (K x 3 doubles) of env turned by rotation (NULL = identity), times env's scale; zero without a map.
bn_result render_prt_dense_lighting(gpu_context *ctx, const gpu_environment *env, const double rotation[3][3],
                                    const render_prt_dense_args *a, double *light);
// What render and the viewer share: the rows (render_prt_dense_load_or_bake), the lighting and a per-vertex renderer
// with rs's size, slots and light_only holding both. On failure nothing is left to free.
bn_result render_prt_dense_setup(gpu_context *ctx, const scene *sc, const gpu_environment *env, const double rotation[3][3],
                                 const render_prt_dense_args *a, const prt_render_settings *rs, prt_dense_data *d, prt_renderer *pr);
bn_result render_prt_dense_image(render_job *job, const gpu_scene *gs, const gpu_environment *env, const render_prt_dense_args *a,
                                 bool light_only, image *out);

// --method prt --compress cpca[:C,N] (render_prt_cpca.c; prt/prt_cpca.h): the SH transport (diffuse vector, or
// glossy vector and matrix) compressed by clustered PCA after the bake or the cache, relit from the compressed form
// on the GPU (passes/prt_cpca_render.h). The check runs before any work: one error line and BN_EINPUT for a bad
// spec, N above the transport's dimension, another basis or per-pixel shading; C above the bake's vertex count is
// refused (the same way) once the bake is known. The compression goes through its cache (prt/prt_cpca_cache.h);
// rebuild (--rebake) compresses again and replaces the file.
bn_result render_prt_cpca_check(const char *spec, const prt_settings *s, bool sh_basis, bool pixel);
bn_result render_prt_cpca_image(render_job *job, const gpu_environment *env, const gpu_scene *gs, const prt_data *d, int order,
                                const sh_coeffs *light, const char *spec, bool light_only, bool rebuild, image *out);

// --method prt --brdf B (render_prt_gltf.c): gltf is the glossy transport of the glTF BRDF (prt/prt_glossy_gltf.h),
// baked on the GPU or the CPU (--bake-on), cached in the cache folder (prt_settings.brdf_key in the key); glossy is the Phong glossy transport,
// lambert the diffuse ones. The check refuses other combinations (one error line, BN_EINPUT); render_prt_gltf_data
// builds the bake mesh, reads the cache (unless rebake) or bakes and stores it.
typedef struct render_prt_gltf_flags {
    bool sh_basis, compress, cache, compact;
} render_prt_gltf_flags;
bn_result render_prt_gltf_check(int brdf, const prt_settings *s, const render_prt_gltf_flags *f);
bn_result render_prt_gltf_data(const render_job *job, const prt_settings *s, uint32_t threads, bool rebake, int bake_on, prt_data *out);

// The end of a one-frame render: submits `cmd` (recorded, its timer's frame begun) and waits, adds the wall time
// and the timer's scopes (scope_names[0 .. scope_count), as many as the job has room for) to the job, and reads `hdr`
// back into *out (RGBA float at the camera's size).
bn_result render_frame_finish(render_job *job, VkCommandBuffer cmd, gpu_timer *timer, const char *const *scope_names,
                              int scope_count, gpu_image *hdr, image *out);

int cmd_render(int argc, char **argv);
