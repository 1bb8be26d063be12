// `bounce view`: the interactive viewer, the only code that knows about windows (GLFW). The modes (view.h) draw
// into their own HDR images exactly as offscreen; the window is one more output: a display pass tone-maps the
// chosen image into the swapchain.
#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "app/commands.h"
#include "app/render.h"
#include "app/view.h"
#include "basis/haar.h"
#include "core/util.h"
#include "prt/prt_haar.h"
#include "sh/sh.h"
#include "shaders_gen.h"

// Every viewer mode, listed once: number keys 1..9 select them in this order.
#define VIEW_MODES(X) X(raster) X(rsm) X(prt)
#define X_PTR(name) &view_mode_##name,
static const view_mode *const modes[] = {VIEW_MODES(X_PTR)};
#undef X_PTR
#define MODE_COUNT (int)(sizeof modes / sizeof *modes)

typedef struct orbit {
    vec3 target;
    float distance, yaw, pitch, yfov; // yaw about +Y from +Z, pitch up from the horizon (radians)
} orbit;

typedef struct viewer {
    GLFWwindow *window;
    view_shared shared;
    void *state[MODE_COUNT];
    int mode, next_mode;
    orbit cam, home;
    double last_x, last_y;
    bool dragging[3];
    bool shift_drag;       // shift + left drag turns the environment
    int show;              // the view asked for (Tab): 0 final, 1 albedo, 2 normal, 3 emission
    int shown;             // the view shown: show, or 0 when the mode has no such image
    float exposure;
    bool shadows, direct, flags_changed;
    int camera_index;      // -1 = orbit camera
    double env_yaw, env_pitch; // environment rotation in degrees
    // Environment maps the E key cycles through: the scene's or --env (index 0, may be none), then generated ones.
    const char *env_specs[8];
    int env_count, env_index;
    float env_scale;
    image env_img;             // the current map on the CPU (px NULL when none)
    // --sun auto: render's decomposition of the starting map (render_sun.c through a render_job that holds the
    // viewer's scene, map, --env-scale and the environment's rotation), the scene with the sources as lights (the
    // modes see it as shared.scene; the sources are its lights from sun_first on) and the remainder on the GPU.
    render_options sun_opt;
    render_job sun_job;
    env_decomposition sun_dec;
    image sun_remainder;
    scene sun_scene;
    scene_light *sun_lights;
    uint32_t sun_first;
    gpu_environment sun_env;
} viewer;

// The generated maps E cycles through after the scene's own (or --env's).
static const char *const extra_envs[] = {"sky", "sky:sun=0", "studio", "white"};
#define ENV_WIDTH 1024

static const char *const show_names[] = {"final", "albedo", "normal", "emission"};

static vec3 orbit_eye(const orbit *o)
{
    float cp = cosf(o->pitch);
    return v3_add(o->target, v3_scale(v3(cp * sinf(o->yaw), sinf(o->pitch), cp * cosf(o->yaw)), o->distance));
}

static void orbit_from_camera(orbit *o, const render_camera *c, const scene *s)
{
    vec3 centre = v3_scale(v3_add(v3_load(s->bounds_min), v3_load(s->bounds_max)), 0.5f);
    if (!(s->bounds_min[0] <= s->bounds_max[0])) centre = v3(0, 0, 0);
    // Orbit around the point of the view axis closest to the scene's centre.
    float t = fmaxf(v3_dot(v3_sub(centre, c->position), c->forward), 0.1f);
    o->target = v3_madd(c->position, c->forward, t);
    o->distance = t;
    vec3 back = v3_scale(c->forward, -1);
    o->pitch = asinf(fmaxf(-1, fminf(1, back.y)));
    o->yaw = atan2f(back.x, back.z);
    o->yfov = c->ortho || c->yfov <= 0 ? 45.0f * (float)M_PI / 180 : c->yfov;
}

static void turn_environment(viewer *v, double dyaw, double dpitch)
{
    v->env_yaw = fmod(v->env_yaw + dyaw, 360.0);
    v->env_pitch = fmax(-90.0, fmin(90.0, v->env_pitch + dpitch));
    double R[3][3];
    sh_rotation_matrix_euler_deg(v->env_yaw, v->env_pitch, 0, R);
    gpu_environment_rotate(v->shared.env, R);
    v->shared.env_changed = true;
    v->shared.env_yaw = v->env_yaw, v->shared.env_pitch = v->env_pitch;
    if (!v->shared.sun) return;
    gpu_environment_rotate(&v->sun_env, R);
    // The sources turn with the map: render_sun_scene's directions under the new rotation.
    memcpy(v->sun_job.env_rotation, R, sizeof R);
    scene turned;
    scene_light *lights;
    if (render_sun_scene(&v->sun_job, true, &turned, &lights)) return;
    for (uint32_t i = v->sun_first; i < turned.light_count; i++)
        memcpy(v->sun_lights[i].direction, lights[i].direction, sizeof lights[i].direction);
    free(lights);
    v->shared.lights_changed = true;
}

// Replaces the environment by map `index` of env_specs (loaded or generated; a map that fails to load leaves the
// old one, with its one error line). Modes see shared.env_replaced and re-project their lighting.
static void switch_environment(viewer *v, int index)
{
    index = (index % v->env_count + v->env_count) % v->env_count;
    if (v->shared.sun) { // the sources are lights with shadow maps made for the starting map
        log_info("view: --sun auto: the map stays the one decomposed (E switches maps under --sun off)");
        return;
    }
    image img;
    if (app_open_env(v->shared.scene, v->env_specs[index], ENV_WIDTH, &img, NULL, 0)) return;
    gpu_environment env;
    gpu_wait_idle(v->shared.ctx); // frames in flight still read the old map
    if (gpu_environment_create(v->shared.ctx, img.px ? &img : NULL, v->env_scale, &env)) {
        image_free(&img);
        return;
    }
    gpu_environment_destroy(v->shared.ctx, v->shared.env);
    *v->shared.env = env;
    image_free(&v->env_img);
    v->env_img = img;
    v->shared.env_image = img.px ? &v->env_img : NULL;
    v->env_index = index;
    v->shared.env_replaced = true;
    turn_environment(v, 0, 0); // the current rotation, and env_changed
    log_info("view: environment %s", v->env_specs[index] ? v->env_specs[index] : img.px ? "of the scene" : "none");
}

static void on_scroll(GLFWwindow *w, double dx, double dy)
{
    viewer *v = glfwGetWindowUserPointer(w);
    v->cam.distance *= powf(0.9f, (float)dy);
    v->camera_index = -1;
}

static void on_key(GLFWwindow *w, int key, int scancode, int action, int mods)
{
    viewer *v = glfwGetWindowUserPointer(w);
    if (action != GLFW_PRESS && action != GLFW_REPEAT) return;
    if (key >= GLFW_KEY_1 && key < GLFW_KEY_1 + MODE_COUNT) {
        v->next_mode = key - GLFW_KEY_1;
        return;
    }
    const view_mode *m = modes[v->mode];
    if (m->key && m->key(&v->shared, v->state[v->mode], key, mods)) return;
    switch (key) {
    case GLFW_KEY_ESCAPE:
    case GLFW_KEY_Q: glfwSetWindowShouldClose(w, 1); break;
    case GLFW_KEY_TAB: v->show = (v->show + 1) % 4; break;
    case GLFW_KEY_S: v->shadows = !v->shadows, v->flags_changed = true; break;
    case GLFW_KEY_D: v->direct = !v->direct, v->flags_changed = true; break;
    case GLFW_KEY_EQUAL:
    case GLFW_KEY_KP_ADD: v->exposure += 0.5f; break;
    case GLFW_KEY_MINUS:
    case GLFW_KEY_KP_SUBTRACT: v->exposure -= 0.5f; break;
    case GLFW_KEY_R: v->cam = v->home, v->camera_index = -1; break;
    case GLFW_KEY_C: v->camera_index++; break; // wraps in the loop, where the camera count is known
    case GLFW_KEY_LEFT: turn_environment(v, -15, 0); break;
    case GLFW_KEY_RIGHT: turn_environment(v, 15, 0); break;
    case GLFW_KEY_UP: turn_environment(v, 0, 15); break;
    case GLFW_KEY_DOWN: turn_environment(v, 0, -15); break;
    case GLFW_KEY_E: switch_environment(v, v->env_index + ((mods & GLFW_MOD_SHIFT) ? -1 : 1)); break;
    default: break;
    }
}

static void on_mouse_button(GLFWwindow *w, int button, int action, int mods)
{
    viewer *v = glfwGetWindowUserPointer(w);
    if (button < 0 || button > 2) return;
    v->dragging[button] = action == GLFW_PRESS;
    if (button == GLFW_MOUSE_BUTTON_LEFT) v->shift_drag = action == GLFW_PRESS && (mods & GLFW_MOD_SHIFT);
    glfwGetCursorPos(w, &v->last_x, &v->last_y);
}

static void on_cursor(GLFWwindow *w, double x, double y)
{
    viewer *v = glfwGetWindowUserPointer(w);
    float dx = (float)(x - v->last_x), dy = (float)(y - v->last_y);
    v->last_x = x, v->last_y = y;
    if (v->dragging[GLFW_MOUSE_BUTTON_LEFT] && v->shift_drag) { // turn the lighting
        turn_environment(v, 0.4 * dx, -0.4 * dy);
    } else if (v->dragging[GLFW_MOUSE_BUTTON_LEFT]) { // orbit
        v->cam.yaw -= 0.008f * dx;
        v->cam.pitch = fmaxf(-1.55f, fminf(1.55f, v->cam.pitch + 0.008f * dy));
        v->camera_index = -1;
    } else if (v->dragging[GLFW_MOUSE_BUTTON_RIGHT] || v->dragging[GLFW_MOUSE_BUTTON_MIDDLE]) { // pan
        vec3 eye = orbit_eye(&v->cam), f = v3_norm(v3_sub(v->cam.target, eye));
        vec3 r = v3_norm(v3_cross(f, v3(0, 1, 0))), u = v3_cross(r, f);
        float k = 0.0015f * v->cam.distance;
        v->cam.target = v3_add(v->cam.target, v3_add(v3_scale(r, -dx * k), v3_scale(u, dy * k)));
        v->camera_index = -1;
    }
}

static bn_result resize_modes(viewer *v)
{
    for (int i = 0; i < MODE_COUNT; i++) {
        if (!v->state[i]) continue;
        bn_result r = modes[i]->resize(&v->shared, v->state[i]);
        if (r) return r;
    }
    return BN_OK;
}

static bn_result enter_mode(viewer *v, int i)
{
    if (!v->state[i]) { // created on first use, kept afterwards so switching back is instant
        gpu_wait_idle(v->shared.ctx);
        bn_result r = modes[i]->create(&v->shared, &v->state[i]);
        if (r) return r;
    }
    v->mode = i;
    if (modes[i]->set_flags) modes[i]->set_flags(v->state[i], v->shadows, v->direct);
    return BN_OK;
}

static const char view_details_head[] =
    "mouse: left drag orbits, right or middle drag pans, wheel zooms, shift + left drag turns the environment\n"
    "keys:  number keys pick the mode, Tab cycles final/albedo/normal/emission, S shadows on/off,\n"
    "       D direct light on/off, arrows turn the environment, E / Shift+E next / previous environment map\n"
    "       (the scene's or --env, then sky, sky:sun=0, studio, white), +/- exposure, C next scene camera,\n"
    "       R resets the view, Q or Esc quits\n"
    "The title bar shows the mode, the view (and when the mode has no such view), the mode's settings (PRT in SH:\n"
    "transport, order, shading, window, the target the model was chosen for (again when a turned map is at rest);\n"
    "PRT in haar: R, K and its share of 6 R^2, selection rule; RSM: N, F, rotation, temporal, sampling, filter,\n"
    "visibility, receivers; raster: brdf), the map, the frame time and the GPU time of every pass.\nmodes:";

// The help text: the fixed part, then every mode with its number and its own keys (from the mode table).
static const char *view_details(void)
{
    static char buf[4096];
    int n = snprintf(buf, sizeof buf, "%s", view_details_head);
    for (int i = 0; i < MODE_COUNT && n < (int)sizeof buf; i++)
        n += snprintf(buf + n, sizeof buf - (size_t)n, "\n  %d %-8s %s", i + 1, modes[i]->name, modes[i]->keys);
    return buf;
}

// The command line of `bounce view`.
typedef struct view_args {
    uint32_t size[2];
    const char *scene, *env_spec;
    int start_mode;
    double env_scale, exposure;
    long camera, frames, cube_size, order;
    double target_error;       // --target-error E: the prt mode's selector target (0: not given)
    double hysteresis;         // --hysteresis H: the haar selection's temporal coherence (0: off)
    const char *keys;
    bool exercise;
    int sun;                   // --sun: 0 off, 1 auto
    const char *dump;          // --dump FILE.exr: the last frame's HDR image
    const char *transport;     // --transport T[:B]: the prt mode's haar transport
    prt_transport haar_transport;
    int haar_bounces;
    int basis, fit;            // --basis, --fit: the prt mode's basis (a basis_kind) and SG's lighting fit
    long terms;                // --terms K: haar K, zh lobes, sg lobes, pc texels (0: render's default)
    int brdf;                  // --brdf: RENDER_BRDF_*, -1 not given (each mode's default for the scene)
} view_args;

// --target-error applies to the prt mode (its SH basis): refused (one line) when --mode names another, the prt mode
// to start in without --mode; with --order it is told that --order wins (as render says). A map: cmd_view.
static bool target_ok(view_args *o, const char *mode_name)
{
    int prt = 0;
    for (int i = 0; i < MODE_COUNT; i++)
        if (modes[i] == &view_mode_prt) prt = i;
    if (mode_name && o->start_mode != prt) {
        log_error("view: --target-error applies to --mode prt only (this view starts in --mode %s)", mode_name);
        return false;
    }
    o->start_mode = prt;
    if (o->order) log_info("view: --order %ld given: it wins over --target-error %g (no order is chosen)", o->order, o->target_error);
    return true;
}

// --target-error needs a map: the prt mode relights the map only, so without one there is nothing to choose.
static bn_result target_map_ok(const view_args *a, const image *env)
{
    if (!(a->target_error > 0) || env->px) return BN_OK;
    log_error("view: --target-error needs an environment map (--env MAP, or a scene with one): the prt mode relights the map only");
    return BN_EINPUT;
}

// --basis B: which of --order, --cube-size, --terms, --fit and --target-error (the SH selector's) apply, as render
// --method prt's rules; one error line and false for the first that does not. B's own values (K, R, transport) are
// render's checks (one line each).
static bool view_basis_options_ok(const view_args *a)
{
    static const char *const names[] = {"sh", "haar", "zh", "sg", "pc"};
    static const char *const not_for[] = {[BASIS_SH] = "terms fit", [BASIS_HAAR] = "order fit target-error",
                                          [BASIS_ZH] = "cube-size fit target-error hysteresis", [BASIS_SG] = "order target-error hysteresis",
                                          [BASIS_PC] = "order fit target-error hysteresis"};
    const struct { const char *name; const void *target; } given[] = {{"order", &a->order},     {"cube-size", &a->cube_size},
                                                                      {"terms", &a->terms},     {"fit", &a->fit},
                                                                      {"target-error", &a->target_error},
                                                                      {"hysteresis", &a->hysteresis}};
    for (size_t i = 0; i < sizeof given / sizeof *given; i++)
        if (cli_given(given[i].target) && cli_word_in(not_for[a->basis], given[i].name)) {
            log_error("view: --%s does not apply to --basis %s", given[i].name, names[a->basis]);
            return false;
        }
    if (a->basis == BASIS_SG || a->basis == BASIS_PC) {
        render_prt_dense_args d = {.haar = {.transport = a->haar_transport, .bounces = a->haar_bounces, .cube_size = (uint32_t)a->cube_size},
                                   .spec = {.kind = (basis_kind)a->basis, .terms = a->terms ? (uint32_t)a->terms : 24u,
                                            .fit = (basis_fit)a->fit}};
        return render_prt_dense_check(&d, "view") == BN_OK;
    }
    if (a->basis == BASIS_ZH && (a->terms > (long)BASIS_ZH_MAX_LOBES || cli_given(&a->transport))) {
        if (cli_given(&a->transport)) log_error("view: --transport does not apply to --basis zh (T cycles the SH transport it fits)");
        else log_error("view: --terms %ld: zh takes 1..%u lobes", a->terms, BASIS_ZH_MAX_LOBES);
        return false;
    }
    if (a->basis == BASIS_HAAR && a->terms && (a->terms < 6 || a->terms > 6 * a->cube_size * a->cube_size)) {
        log_error("view: --terms %ld: the haar basis at --cube-size %ld keeps 6 .. %ld terms", a->terms, a->cube_size,
                  6 * a->cube_size * a->cube_size);
        return false;
    }
    return true;
}

// --brdf B: render's meaning in every mode that takes B (raster, rsm: lambert or gltf receivers, as render --method
// raster|rsm --brdf; prt: lambert its diffuse transports, glossy the Phong glossy transport, gltf the glTF BRDF's glossy
// transport, as render --method prt --brdf B --transport glossy). Refused (one line, render's words) when the start mode
// does not take B or B does not go with the prt options given; a mode entered later that does not take B keeps its
// default for the scene (view_brdf).
static bool brdf_ok(const view_args *o)
{
    if (!cli_given(&o->brdf) || o->brdf == RENDER_BRDF_LAMBERT) return true;
    const char *b = render_brdf_names[o->brdf];
    if (modes[o->start_mode] != &view_mode_prt) {
        if (o->brdf == RENDER_BRDF_GLOSSY)
            log_error("view: --brdf glossy applies to --mode prt only (its glossy transport; --mode %s: lambert or gltf)",
                      modes[o->start_mode]->name);
        return o->brdf != RENDER_BRDF_GLOSSY;
    }
    const char *bad = o->basis != BASIS_SH ? "--basis other than sh" : o->target_error > 0 ? "--target-error (it chooses the SH "
                      "order of a diffuse transport only)" : NULL;
    if (bad) log_error("view: --brdf %s with --mode prt does not support %s", b, bad);
    return !bad;
}

// Parses the arguments into *a. Returns -1 to go on, else the exit code.
static int parse_args(int argc, char **argv, view_args *a)
{
    static view_args o;
    static const char *mode_name;
    static const char *const sun_choices[] = {"off", "auto", NULL};
    static const char *const basis_choices[] = {"sh", "haar", "zh", "sg", "pc", NULL}; // basis_kind order
    static const char *const fit_choices[] = {"nnls", "ls", NULL};                    // basis_fit order
    static const char *const brdf_choices[] = {"lambert", "glossy", "gltf", NULL};    // RENDER_BRDF_* order
    static const cli_option opts[] = {
        {"size", "WxH", "window size (default 960x540)", OPT_SIZE, o.size, 16, 16384},
        {"mode", "NAME", "start in this mode (default raster; the modes are listed above)", OPT_STRING, &mode_name},
        {"env", "MAP", "environment (as for render)", OPT_STRING, &o.env_spec},
        {"env-scale", "K", "multiply the environment's radiance by K", OPT_FLOAT, &o.env_scale, 0, 1e9},
        {"camera", "N", "start from the scene's camera N", OPT_INT, &o.camera, 0, 1e6},
        {"exposure", "EV", "display exposure in stops", OPT_FLOAT, &o.exposure, -30, 30},
        {"frames", "N", "quit after N frames (0 = run until closed)", OPT_INT, &o.frames, 0, 1e9},
        {"cube-size", "R", "prt mode, haar basis: cube face size, a power of two 8..128 (default 32)", OPT_INT, &o.cube_size,
         HAAR_MIN_SIZE, HAAR_MAX_SIZE},
        {"order", "L", "prt mode: start at SH order L, 1..10 (default: chosen for render's default target 0.02 with a map, "
         "as render --method prt --sun off; else 3)", OPT_INT, &o.order, 1, PRT_MAX_ORDER},
        {"target-error", "E", "prt mode (SH basis, with a map): choose the order, window and rays per vertex for a relative RMS "
         "error of at most E, as render --method prt --target-error (default: 0.02, the rays from 1024 up); starts in the prt "
         "mode without --mode; --order wins", OPT_FLOAT, &o.target_error, 1e-4, 1},
        {"transport", "T[:B]", "prt mode, haar basis: unshadowed, shadowed (default) or interreflected[:B] (B bounces, 0 .. 8, "
         "default 2; baked on the CPU), as render --method prt --basis haar --transport; the start's transport, which T "
         "cycles (interreflected keeps B)", OPT_STRING, &o.transport},
        {"basis", "sh|haar|zh|sg|pc", "prt mode: the basis it starts in (default sh; B toggles sh / haar), as render --method "
         "prt --basis: zh fits --terms lobes (default 2) to the SH transport at --order; sg, pc show that basis only (K = --terms, "
         "default 24; R = --cube-size; --transport unshadowed or shadowed), cached as render's (docs/bases.md)", OPT_CHOICE,
         &o.basis, 0, 0, basis_choices},
        {"terms", "K", "prt mode: haar lighting terms, zh lobes, sg lobes or pc texels (6 n^2), as render --terms", OPT_INT, &o.terms, 1,
         6 * 128 * 128},
        {"fit", "nnls|ls", "prt mode, sg: the lighting's fit (default nnls)", OPT_CHOICE, &o.fit, 0, 0, fit_choices},
        {"hysteresis", "H", "prt mode, haar basis: temporal coherence of the K-term selection, 0..10 (default 0: off): a term "
         "the previous frame kept scores 1 + H times its own, so a new one replaces it only when that much larger "
         "(docs/wavelets.md \"Stability when the map turns\")", OPT_FLOAT, &o.hysteresis, 0, VIEW_MAX_HYSTERESIS},
        {"brdf", "B", "lambert, glossy or gltf, as render --brdf: raster and rsm: lambert or gltf (glossy receivers with the "
         "glTF BRDF); prt (SH basis): lambert its diffuse transports, glossy the Phong glossy transport, gltf the glTF BRDF's "
         "glossy transport (baked at the order shown, render --method prt --transport glossy --brdf gltf's cache); default: "
         "each mode's for the scene (gltf when a material is metallic or not fully rough); refused where the start mode does "
         "not take it", OPT_CHOICE, &o.brdf, 0, 0, brdf_choices},
        {"keys", "KEYS", "for tests: press one key per frame from the first: a letter or digit (upper case: with Shift), "
         "< > ^ v arrows, . none", OPT_STRING, &o.keys},
        {"sun", "auto|off", "auto: take the map's compact bright sources (sun, small lights) out as shadow-mapped directional "
         "lights and light the scene with the remainder, as render --sun auto (raster, rsm, prt's SH basis; default off; "
         "docs/prt.md)", OPT_CHOICE, &o.sun, 0, 0, sun_choices},
        {"dump", "FILE.exr", "for tests: write the last frame's image (the mode's linear HDR output, before the display's "
         "exposure) to FILE.exr and FILE.png", OPT_STRING, &o.dump},
        {"exercise", NULL, "for tests: cycle the modes, turn and switch the environment, resize and minimise/restore the window during --frames", OPT_FLAG, &o.exercise},
        {NULL},
    };
    static cli_command c = {.name = "view", .usage = "[SCENE]", .summary = "interactive viewer", .options = opts,
                            .max_positional = 1};
    c.details = view_details();
    o = (view_args){.size = {960, 540}, .env_scale = 1, .camera = -1, .cube_size = PRT_HAAR_DEFAULT_CUBE_SIZE};
    mode_name = NULL;
    const char *pos[1];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;
    o.scene = npos ? pos[0] : NULL;
    if (o.cube_size & (o.cube_size - 1)) {
        log_error("view: --cube-size %ld: must be a power of two", o.cube_size);
        return EXIT_USAGE;
    }
    o.haar_transport = PRT_SHADOWED, o.haar_bounces = -1;
    if (o.transport && render_prt_haar_parse_transport(o.transport, "view", &o.haar_transport, &o.haar_bounces)) return EXIT_USAGE;
    if (!view_basis_options_ok(&o)) return EXIT_USAGE;
    for (const char *k = o.keys; k && *k; k++)
        if (!isalnum((unsigned char)*k) && !strchr("<>^v.", *k)) {
            log_error("view: --keys %s: '%c' is not a letter, digit, arrow (< > ^ v) or . (none)", o.keys, *k);
            return EXIT_USAGE;
        }
    if (mode_name) {
        o.start_mode = -1;
        for (int i = 0; i < MODE_COUNT; i++)
            if (!strcmp(modes[i]->name, mode_name)) o.start_mode = i;
        if (o.start_mode < 0) {
            log_error("view: --mode %s: no such mode", mode_name);
            return EXIT_USAGE;
        }
    }
    if (o.target_error > 0 && !target_ok(&o, mode_name)) return EXIT_USAGE;
    if (!brdf_ok(&o)) return EXIT_USAGE;
    if (!cli_given(&o.brdf)) o.brdf = -1; // cli_given knows the option's own storage only: *a says it with -1
    *a = o;
    return -1;
}

// The window and its input callbacks. Returns false (one line logged) without a display or Vulkan support.
static bool open_window(viewer *v, const view_args *a, const scene *s)
{
    if (!glfwInit()) {
        log_error("view: cannot open a window (no display? set DISPLAY, or use bounce render)");
        return false;
    }
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    char title[768];
    snprintf(title, sizeof title, "bounce - %s", s->name);
    v->window = glfwCreateWindow((int)a->size[0], (int)a->size[1], title, NULL, NULL);
    if (!v->window || !glfwVulkanSupported()) {
        log_error("view: cannot create a Vulkan window (no display, or GLFW without Vulkan support)");
        if (v->window) glfwDestroyWindow(v->window);
        v->window = NULL;
        glfwTerminate();
        return false;
    }
    glfwSetWindowUserPointer(v->window, v);
    glfwSetScrollCallback(v->window, on_scroll);
    glfwSetKeyCallback(v->window, on_key);
    glfwSetMouseButtonCallback(v->window, on_mouse_button);
    glfwSetCursorPosCallback(v->window, on_cursor);
    return true;
}

// The GPU side of the window: surface, swapchain, scene, environment, the display pass and its sampler.
typedef struct view_gpu {
    gpu_context ctx;
    VkSurfaceKHR surface;
    gpu_swapchain sc;
    gpu_scene gs;
    gpu_environment env;
    gpu_pipeline display;
    VkSampler nearest;
    bool srgb_target;
} view_gpu;

static bn_result gpu_setup(view_gpu *g, viewer *v, const view_args *a, scene *s)
{
    if (glfwCreateWindowSurface(g->ctx.instance, v->window, NULL, &g->surface) != VK_SUCCESS) {
        log_error("view: cannot create a Vulkan surface for the window");
        return BN_EFAIL;
    }
    int fbw, fbh;
    glfwGetFramebufferSize(v->window, &fbw, &fbh);
    bn_result r = gpu_swapchain_create(&g->ctx, g->surface, (uint32_t)fbw, (uint32_t)fbh, &g->sc);
    if (r) return r;
    const uint32_t w = g->sc.extent.width ? g->sc.extent.width : 1, h = g->sc.extent.height ? g->sc.extent.height : 1;
    render_camera cam;
    if ((r = camera_from_scene(s, (int)a->camera, w, h, &cam))) return r;
    orbit_from_camera(&v->cam, &cam, s);
    v->home = v->cam;
    if ((r = gpu_scene_create(&g->ctx, s, &g->gs)) ||
        (r = gpu_environment_create(&g->ctx, v->env_img.px ? &v->env_img : NULL, (float)a->env_scale, &g->env)))
        return r;
    // --sun auto: the raster ambient term is the remainder's SH irradiance, the PRT lighting its projection.
    const bool sun = a->sun != 0;
    if (sun && ((r = render_sun_ambient(&v->sun_job, &v->sun_remainder, &g->env)) ||
                (r = gpu_environment_create(&g->ctx, &v->sun_remainder, (float)a->env_scale, &v->sun_env))))
        return r;
    v->shared = (view_shared){.ctx = &g->ctx, .scene = s, .gs = &g->gs, .env = &g->env, .light_env = sun ? &v->sun_env : &g->env,
                              .sun = sun, .env_image = v->env_img.px ? &v->env_img : NULL,
                              .width = w, .height = h, .frames_in_flight = GPU_FRAMES_IN_FLIGHT,
                              .haar_cube_size = (uint32_t)a->cube_size, .prt_order = (int)a->order, .prt_target = a->target_error,
                              .haar_transport = (int)a->haar_transport, .haar_bounces = a->haar_bounces,
                              .prt_basis = a->basis, .prt_terms = (uint32_t)a->terms, .prt_fit = a->fit,
                              .haar_hysteresis = (float)a->hysteresis, .brdf = a->brdf};
    if ((r = enter_mode(v, a->start_mode))) return r;
    v->next_mode = v->mode;
    if ((r = gpu_sampler_create(&g->ctx, &(gpu_sampler_desc){.name = "view.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE},
                                &g->nearest)))
        return r;
    gpu_binding b[] = {{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}};
    const shader_blob *vs = &shader_blobs[SHADER_fullscreen_vert], *fs = &shader_blobs[SHADER_tonemap_frag];
    g->srgb_target = g->sc.format == VK_FORMAT_B8G8R8A8_SRGB || g->sc.format == VK_FORMAT_R8G8B8A8_SRGB;
    return gpu_graphics_pipeline_create(&g->ctx, &(gpu_graphics_desc){.name = "view.display", .vert = {vs->name, vs->code, vs->size},
                                                                      .frag = {fs->name, fs->code, fs->size}, .bindings = b,
                                                                      .binding_count = 1, .push_size = 16,
                                                                      .color_formats = &g->sc.format, .color_count = 1},
                                        &g->display);
}

static void gpu_teardown(view_gpu *g, viewer *v)
{
    gpu_wait_idle(&g->ctx);
    for (int i = 0; i < MODE_COUNT; i++)
        if (v->state[i]) modes[i]->destroy(&v->shared, v->state[i]);
    gpu_pipeline_destroy(&g->ctx, &g->display);
    gpu_sampler_destroy(&g->ctx, g->nearest);
    gpu_environment_destroy(&g->ctx, &g->env);
    if (v->sun_env.latlong.image) gpu_environment_destroy(&g->ctx, &v->sun_env);
    gpu_scene_destroy(&g->ctx, &g->gs);
    if (g->sc.pool) gpu_swapchain_destroy(&g->ctx, &g->sc);
    if (g->surface) vkDestroySurfaceKHR(g->ctx.instance, g->surface, NULL);
}

// --exercise: every mode in turn, an environment turn and switch, a resize, a minimise and restore.
static void exercise_step(viewer *v, const view_args *a, long frame)
{
    if (frame % 4 == 3) v->next_mode = (v->mode + 1) % MODE_COUNT;
    if (frame == 1) turn_environment(v, 30, 10);
    if (frame == 2 || frame == 6) switch_environment(v, v->env_index + 1);
    if (frame == a->frames / 3) glfwSetWindowSize(v->window, (int)a->size[0] / 2 + 7, (int)a->size[1] / 2 + 3);
    if (frame == 2 * a->frames / 3) glfwIconifyWindow(v->window);
    if (frame == 2 * a->frames / 3 + 1) glfwRestoreWindow(v->window);
}

// --keys: the key of this frame, as if pressed (letters and digits as GLFW names them, upper case with Shift).
static void key_step(viewer *v, const view_args *a, long frame)
{
    if (!a->keys || frame >= (long)strlen(a->keys)) return;
    const char c = a->keys[frame];
    static const char arrows[] = "<>^v";
    static const int arrow_keys[] = {GLFW_KEY_LEFT, GLFW_KEY_RIGHT, GLFW_KEY_UP, GLFW_KEY_DOWN};
    if (c == '.') return;
    const char *arrow = strchr(arrows, c);
    int key = arrow ? arrow_keys[arrow - arrows] : isdigit((unsigned char)c) ? GLFW_KEY_0 + (c - '0') : GLFW_KEY_A + (toupper(c) - 'A');
    on_key(v->window, key, 0, GLFW_PRESS, !arrow && isupper((unsigned char)c) ? GLFW_MOD_SHIFT : 0);
}

// The camera of this frame: the scene's camera C picked, or the orbit.
static void frame_camera(viewer *v, const scene *s, uint32_t w, uint32_t h, render_camera *cam)
{
    if (v->camera_index >= (int)s->camera_count) v->camera_index = s->camera_count ? 0 : -1;
    if (v->camera_index >= 0) {
        camera_from_scene(s, v->camera_index, w, h, cam);
        return;
    }
    float radius = 0.5f * v3_len(v3_sub(v3_load(s->bounds_max), v3_load(s->bounds_min)));
    if (!(radius > 0)) radius = 1;
    float zn = fmaxf(1e-3f * v->cam.distance, 1e-4f * radius);
    camera_look_at(cam, orbit_eye(&v->cam), v->cam.target, v->cam.yfov, w, h, zn, v->cam.distance + 4 * radius);
}

// Records one frame of the current mode and the display pass into the swapchain; timings go to *out.
static void draw_frame(viewer *v, view_gpu *g, VkCommandBuffer cmd, const scene *s, view_output *out)
{
    const view_mode *m = modes[v->mode];
    if (v->flags_changed && m->set_flags) m->set_flags(v->state[v->mode], v->shadows, v->direct);
    v->flags_changed = false;
    render_camera cam;
    frame_camera(v, s, g->sc.extent.width, g->sc.extent.height, &cam);
    *out = (view_output){0};
    m->record(&v->shared, v->state[v->mode], cmd, &cam, out);
    v->shared.env_changed = v->shared.lights_changed = v->shared.env_replaced = false;
    gpu_image *aux[4] = {out->hdr, out->albedo, out->normal, out->emissive};
    v->shown = aux[v->show] ? v->show : 0; // a mode without the view asked for shows the final image (and says so)
    gpu_image *shown = aux[v->shown];
    gpu_render_begin(&g->ctx, cmd, &(gpu_render_desc){.color = {gpu_swapchain_image(&g->sc)}, .color_count = 1, .clear = true});
    gpu_bind(&g->ctx, cmd, &g->display, (gpu_descriptor[]){{.binding = 0, .image = shown, .sampler = g->nearest}}, 1);
    struct { float ev; uint32_t mode, srgb, pad; } push = {v->exposure, shown == out->albedo ? 1u : shown == out->normal ? 2u : 0u,
                                                           g->srgb_target, 0};
    gpu_push_constants(cmd, &g->display, &push, sizeof push);
    vkCmdDraw(cmd, 3, 1, 0, 0);
    gpu_render_end(cmd);
    gpu_swapchain_frame_end(&g->ctx, &g->sc, cmd);
}

// The title bar: mode, the view shown, the mode's settings, the map, frame time and the GPU time of every pass (at
// most twice a second; "-" for a pass whose first timestamps are not back yet).
static void update_title(viewer *v, const scene *s, const view_output *out, double frame_ms)
{
    char title[1024], missing[64] = "";
    if (v->shown != v->show) snprintf(missing, sizeof missing, " (no %s view in this mode)", show_names[v->show]);
    const char *map = v->env_specs[v->env_index] ? v->env_specs[v->env_index] : v->shared.env->present ? "of the scene" : "none";
    int n = snprintf(title, sizeof title, "bounce - %s - %s %s%s%s%s - map %s - %.1f ms", s->name, modes[v->mode]->name,
                     show_names[v->shown], missing, out->status[0] ? " - " : "", out->status, map, frame_ms);
    for (int i = 0; i < out->timing_count && n < (int)sizeof title; i++)
        n += isfinite(out->timing_ms[i])
                 ? snprintf(title + n, sizeof title - (size_t)n, " | %s %.2f", out->timing_names[i], out->timing_ms[i])
                 : snprintf(title + n, sizeof title - (size_t)n, " | %s -", out->timing_names[i]);
    glfwSetWindowTitle(v->window, title);
    log_verbose("%s", title);
}

// --dump: the last frame's image (RGBA float, the render size) read back and written as render writes its output.
static bn_result dump_frame(viewer *v, view_gpu *g, const view_args *a, gpu_image *hdr)
{
    if (!hdr) {
        log_error("view: --dump %s: no frame was drawn", a->dump);
        return BN_EFAIL;
    }
    gpu_wait_idle(&g->ctx);
    image img;
    bn_result r = image_alloc(&img, v->shared.width, v->shared.height, "view.dump");
    if (!r) r = gpu_image_readback(&g->ctx, hdr, 0, img.px, (size_t)img.width * img.height * 16);
    if (!r) r = app_write_outputs(a->dump, &img, NULL, 0, false, v->exposure);
    image_free(&img);
    return r;
}

// Runs until the window closes (or --frames). Handles mode switches, minimising and resizes.
static bn_result run_loop(viewer *v, view_gpu *g, const view_args *a, const scene *s)
{
    double last_title = 0, frame_start = time_now_s();
    char shown_status[sizeof ((view_output *)0)->status] = "";
    bn_result r;
    gpu_image *last = NULL; // the last frame's image, for --dump
    for (long frame = 0; !glfwWindowShouldClose(v->window);) {
        glfwPollEvents();
        if (a->exercise && a->frames) exercise_step(v, a, frame);
        key_step(v, a, frame);
        if (v->next_mode != v->mode && (r = enter_mode(v, v->next_mode))) return r;
        int fbw, fbh;
        glfwGetFramebufferSize(v->window, &fbw, &fbh);
        if (fbw == 0 || fbh == 0) { // minimised: wait for a size, render nothing
            if (a->frames && ++frame >= a->frames) break;
            glfwWaitEventsTimeout(0.05);
            continue;
        }
        if ((uint32_t)fbw != g->sc.extent.width || (uint32_t)fbh != g->sc.extent.height || !g->sc.swapchain) {
            if ((r = gpu_swapchain_resize(&g->ctx, &g->sc, (uint32_t)fbw, (uint32_t)fbh))) return r;
            if (g->sc.extent.width) {
                v->shared.width = g->sc.extent.width, v->shared.height = g->sc.extent.height;
                if ((r = resize_modes(v))) return r;
            }
            continue;
        }
        VkCommandBuffer cmd = gpu_swapchain_frame_begin(&g->ctx, &g->sc);
        if (!cmd) {
            if ((r = gpu_swapchain_resize(&g->ctx, &g->sc, (uint32_t)fbw, (uint32_t)fbh))) return r;
            continue;
        }
        view_output out;
        draw_frame(v, g, cmd, s, &out);
        last = out.hdr;
        double now = time_now_s(), frame_ms = 1e3 * (now - frame_start);
        frame_start = now;
        // Twice a second for the times; at once when the mode's settings change (a key, a model chosen again, a
        // turn waiting for rest), so that no state goes unshown however fast the frames are; and the last of --frames.
        if (now - last_title > 0.5 || strcmp(out.status, shown_status) != 0 || (a->frames && frame + 1 >= a->frames)) {
            update_title(v, s, &out, frame_ms);
            snprintf(shown_status, sizeof shown_status, "%s", out.status);
            last_title = now;
        }
        if (a->frames && ++frame >= a->frames) break;
    }
    return a->dump ? dump_frame(v, g, a, last) : BN_OK;
}

// --sun auto: render's decomposition of the starting map (reported with --verbose as render reports it) and the
// scene with the sources as directional lights after the scene's own. Exit code as render's: 2 without a map.
static bn_result sun_prepare(viewer *v, const view_args *a, scene *s, const char *spec)
{
    if (!v->env_img.px) {
        log_error("view: --sun auto takes its sources from an environment map (this view has none)");
        return BN_EINPUT;
    }
    v->sun_opt = (render_options){.env_scale = a->env_scale, .sun = 1};
    v->sun_job = (render_job){.scene = s, .env = &v->env_img, .env_spec = spec, .opt = &v->sun_opt};
    sh_rotation_matrix_euler_deg(0, 0, 0, v->sun_job.env_rotation);
    bn_result r = render_sun_prepare(&v->sun_job, &v->sun_remainder, &v->sun_dec);
    if (r) return r;
    v->sun_job.sun = &v->sun_dec;
    v->sun_job.env_remainder = &v->sun_remainder;
    v->sun_first = s->light_count;
    return render_sun_scene(&v->sun_job, true, &v->sun_scene, &v->sun_lights);
}

int cmd_view(int argc, char **argv)
{
    view_args a;
    int code = parse_args(argc, argv, &a);
    if (code >= 0) return code;
    scene s;
    bn_result r = app_open_scene(a.scene, &s);
    if (r) return exit_code(r);
    viewer v = {.exposure = (float)a.exposure, .shadows = true, .direct = true, .camera_index = -1, .env_scale = (float)a.env_scale};
    char spec[512];
    const char *inputs[] = {a.scene, spec};
    if ((r = app_open_env(&s, a.env_spec, ENV_WIDTH, &v.env_img, spec, sizeof spec)) || // the viewer owns the map from here
        (r = target_map_ok(&a, &v.env_img)) ||
        (a.sun && (r = sun_prepare(&v, &a, &s, spec))) || (a.dump && (r = app_check_outputs(a.dump, inputs, 2)))) {
        free(v.sun_lights);
        image_free(&v.sun_remainder);
        image_free(&v.env_img);
        scene_free(&s);
        return exit_code(r);
    }
    scene *shown = a.sun ? &v.sun_scene : &s; // a shallow copy of s with its own light array under --sun auto
    v.env_specs[v.env_count++] = a.env_spec; // NULL: the scene's own map (or none)
    for (size_t i = 0; i < sizeof extra_envs / sizeof *extra_envs; i++) v.env_specs[v.env_count++] = extra_envs[i];
    if (open_window(&v, &a, shown)) {
        uint32_t next;
        const char **exts = glfwGetRequiredInstanceExtensions(&next);
        view_gpu g = {0};
        if (!(r = app_gpu_init(&g.ctx, true, exts, next))) {
            if (!(r = gpu_setup(&g, &v, &a, shown))) r = run_loop(&v, &g, &a, shown);
            gpu_teardown(&g, &v);
            code = app_gpu_finish(&g.ctx, exit_code(r));
        } else {
            code = exit_code(r);
        }
        glfwDestroyWindow(v.window);
        glfwTerminate();
    } else {
        code = EXIT_FAIL;
    }
    free(v.sun_lights);
    image_free(&v.sun_remainder);
    image_free(&v.env_img);
    scene_free(&s);
    return code;
}
