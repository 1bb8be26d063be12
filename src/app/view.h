// Viewer modes: each way of drawing the scene in `bounce view` (raster, and later PRT, RSM) is one file that
// fills a view_mode and is listed once in VIEW_MODES (view.c). Number keys 1..9 pick the mode; keys a mode
// does not handle go to the viewer (camera, exposure, environment rotation).
#pragma once
#include "app/app.h"
#include "passes/camera.h"
#include "passes/environment.h"
#include "passes/gpu_scene.h"

typedef struct view_shared {
    gpu_context *ctx;
    scene *scene;              // owned by the viewer; modes may move its lights (then set lights_changed)
    gpu_scene *gs;
    gpu_environment *env;      // rotation already applied (env->rotation, env->sh_irradiance)
    // The map that lights the scene, what the modes project for PRT: env, or under view --sun auto the remainder of
    // the decomposition (render_sun.c), turned with env. env stays the whole map (the background).
    gpu_environment *light_env;
    // view --sun auto: the map's compact sources are directional lights at the end of scene's lights (shadow-mapped by
    // the raster pass), env's SH irradiance is the remainder's, and the prt mode adds the sources' direct light.
    bool sun;
    const image *env_image;    // the lat-long map on the CPU, NULL when there is none
    uint32_t width, height;    // render size (the window's framebuffer)
    double env_yaw, env_pitch; // the environment's rotation in degrees (sh.h's Euler angles, render --rotate YAW,PITCH,0)
    bool env_changed;          // the environment's rotation changed since the last frame
    bool env_replaced;         // a different map since the last frame (env recreated): re-project its lighting
    bool lights_changed;       // a light moved since the last frame
    uint32_t frames_in_flight;
    uint32_t haar_cube_size;   // R of the prt mode's haar basis (view --cube-size)
    float haar_hysteresis;     // its selection's hysteresis h (view --hysteresis; haar_lighting.hysteresis), 0 = off
    int prt_order;             // view --order: the prt mode's first SH order; 0 = chosen (view_prt.c)
    double prt_target;         // view --target-error: the prt mode's target; 0 = the default target (view_prt.c)
    int haar_transport;        // view --transport: the prt mode's haar transport (a prt_transport), and its bounces
    int haar_bounces;          // (interreflected: -1 = the default, PRT_DEFAULT_BOUNCES)
    int prt_basis;             // view --basis: the prt mode's basis (a basis_kind; sg, pc: that basis only)
    uint32_t prt_terms;        // view --terms: haar K, zh / sg lobes, pc texels (0 = render's default)
    int prt_fit;               // view --fit: sg's lighting fit (a basis_fit)
    int brdf;                  // view --brdf: RENDER_BRDF_* (render.h), -1 = not given (each mode's default for the scene)
} view_shared;

// Whether a raster or rsm mode shades with the glTF BRDF: view --brdf lambert|gltf, else (not given, or glossy: the prt
// mode's) raster_scene_wants_gltf, render --method raster|rsm's default.
bool view_brdf_gltf(const view_shared *v);

// The prt mode's top diffuse order: the orders it offers (O / Shift+O), the bake's highest (PRT_MAX_ORDER), which its
// default model needs (view_prt.c).
#define VIEW_PRT_DIFFUSE_ORDER 10

#define VIEW_MAX_TIMINGS 16
// view --hysteresis H's top: at 10 a kept term is replaced only by one 11x its score, i.e. the selection all but
// frozen (docs/wavelets.md measured 0 .. 1).
#define VIEW_MAX_HYSTERESIS 10
typedef struct view_output {
    gpu_image *hdr;            // linear radiance to display (SHADER_READ_ONLY after the frame's commands)
    gpu_image *albedo, *normal, *emissive; // for the debug views (may be NULL)
    char status[256];          // the mode's settings for the title (e.g. PRT's transport and order), "" when none
    int timing_count;
    const char *timing_names[VIEW_MAX_TIMINGS];
    double timing_ms[VIEW_MAX_TIMINGS];
} view_output;

typedef struct view_mode {
    const char *name;
    const char *keys;          // help text of the mode's own keys ("" when none)
    bn_result (*create)(view_shared *v, void **state);
    void (*destroy)(view_shared *v, void *state);
    bn_result (*resize)(view_shared *v, void *state);
    // Records one frame. The mode's GPU timer (if any) gets gpu_timer_frame_begin here; out is filled.
    void (*record)(view_shared *v, void *state, VkCommandBuffer cmd, const render_camera *cam, view_output *out);
    bool (*key)(view_shared *v, void *state, int glfw_key, int mods); // true when the mode used the key
    // Settings the viewer toggles for every mode.
    void (*set_flags)(void *state, bool shadows, bool direct);
} view_mode;

extern const view_mode view_mode_raster;
extern const view_mode view_mode_rsm;
extern const view_mode view_mode_prt;
