// `bounce view`: the interactive viewer, the only code that knows about windows (GLFW). The renderer draws into
// its own HDR image exactly as offscreen; the window is one more output: a display pass tone-maps that image
// into the swapchain.
#define GLFW_INCLUDE_VULKAN
#include <GLFW/glfw3.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "app/app.h"
#include "app/commands.h"
#include "core/util.h"
#include "passes/raster.h"
#include "shaders_gen.h"

typedef struct orbit {
    vec3 target;
    float distance, yaw, pitch, yfov; // yaw about +Y from +Z, pitch up from the horizon (radians)
} orbit;

typedef struct viewer {
    GLFWwindow *window;
    orbit cam, home;
    double last_x, last_y;
    bool dragging[3];
    int show;               // 0 final, 1 albedo, 2 normal, 3 emission
    float exposure;
    bool shadows, direct;
    bool dirty_settings;
    int camera_index;       // -1 = orbit camera
} viewer;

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
    switch (key) {
    case GLFW_KEY_ESCAPE:
    case GLFW_KEY_Q: glfwSetWindowShouldClose(w, 1); break;
    case GLFW_KEY_TAB: v->show = (v->show + 1) % 4; break;
    case GLFW_KEY_S: v->shadows = !v->shadows, v->dirty_settings = true; break;
    case GLFW_KEY_D: v->direct = !v->direct, v->dirty_settings = true; break;
    case GLFW_KEY_EQUAL:
    case GLFW_KEY_KP_ADD: v->exposure += 0.5f; break;
    case GLFW_KEY_MINUS:
    case GLFW_KEY_KP_SUBTRACT: v->exposure -= 0.5f; break;
    case GLFW_KEY_R: v->cam = v->home, v->camera_index = -1; break;
    case GLFW_KEY_C: v->camera_index++; break; // wraps in the loop, where the camera count is known
    default: break;
    }
}

static void on_mouse_button(GLFWwindow *w, int button, int action, int mods)
{
    viewer *v = glfwGetWindowUserPointer(w);
    if (button < 0 || button > 2) return;
    v->dragging[button] = action == GLFW_PRESS;
    glfwGetCursorPos(w, &v->last_x, &v->last_y);
}

static void on_cursor(GLFWwindow *w, double x, double y)
{
    viewer *v = glfwGetWindowUserPointer(w);
    float dx = (float)(x - v->last_x), dy = (float)(y - v->last_y);
    v->last_x = x, v->last_y = y;
    if (v->dragging[GLFW_MOUSE_BUTTON_LEFT]) { // orbit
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

int cmd_view(int argc, char **argv)
{
    static uint32_t size[2];
    static const char *env_spec;
    static double env_scale, exposure;
    static long camera, frames, shadow_size;
    static bool exercise;
    static const cli_option opts[] = {
        {"size", "WxH", "window size (default 960x540)", OPT_SIZE, size, 16, 16384},
        {"env", "MAP", "environment (as for render)", OPT_STRING, &env_spec},
        {"env-scale", "K", "multiply the environment's radiance by K", OPT_FLOAT, &env_scale, 0, 1e9},
        {"camera", "N", "start from the scene's camera N", OPT_INT, &camera, 0, 1e6},
        {"exposure", "EV", "display exposure in stops", OPT_FLOAT, &exposure, -30, 30},
        {"shadow-size", "N", "shadow map texels per side", OPT_INT, &shadow_size, 16, 16384},
        {"frames", "N", "quit after N frames (0 = run until closed)", OPT_INT, &frames, 0, 1e9},
        {"exercise", NULL, "for tests: resize and minimise/restore the window while running --frames", OPT_FLAG, &exercise},
        {NULL},
    };
    static const cli_command c = {
        .name = "view", .usage = "[SCENE]", .summary = "interactive viewer",
        .details = "mouse: left drag orbits, right or middle drag pans, wheel zooms\n"
                   "keys: Tab cycles final/albedo/normal/emission, S shadows on/off, D direct light on/off,\n"
                   "      +/- exposure, C next scene camera, R reset the view, Q or Esc quit\n"
                   "The title bar shows the frame time and the GPU time of every pass.",
        .options = opts, .max_positional = 1};
    size[0] = 960, size[1] = 540;
    env_spec = NULL;
    env_scale = 1, exposure = 0;
    camera = -1, frames = 0, shadow_size = 1024;
    exercise = false;
    const char *pos[1];
    int npos, pr = cli_parse(&c, argc, argv, pos, &npos);
    if (pr) return pr == 1 ? EXIT_OK : EXIT_USAGE;

    scene s;
    bn_result r = app_open_scene(npos ? pos[0] : NULL, &s);
    if (r) return exit_code(r);
    image env_img;
    if ((r = app_open_env(&s, env_spec, 1024, &env_img, NULL, 0))) {
        scene_free(&s);
        return exit_code(r);
    }
    int code = EXIT_FAIL;
    if (!glfwInit()) {
        log_error("view: cannot open a window (no display? set DISPLAY, or use bounce render)");
        image_free(&env_img);
        scene_free(&s);
        return EXIT_FAIL;
    }
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    viewer v = {.exposure = (float)exposure, .shadows = true, .direct = true, .camera_index = -1};
    char title[512];
    snprintf(title, sizeof title, "bounce - %s", s.name);
    v.window = glfwCreateWindow((int)size[0], (int)size[1], title, NULL, NULL);
    if (!v.window || !glfwVulkanSupported()) {
        log_error("view: cannot create a Vulkan window (no display, or GLFW without Vulkan support)");
        if (v.window) glfwDestroyWindow(v.window);
        glfwTerminate();
        image_free(&env_img);
        scene_free(&s);
        return EXIT_FAIL;
    }
    glfwSetWindowUserPointer(v.window, &v);
    glfwSetScrollCallback(v.window, on_scroll);
    glfwSetKeyCallback(v.window, on_key);
    glfwSetMouseButtonCallback(v.window, on_mouse_button);
    glfwSetCursorPosCallback(v.window, on_cursor);

    uint32_t next;
    const char **exts = glfwGetRequiredInstanceExtensions(&next);
    gpu_context ctx;
    if ((r = app_gpu_init(&ctx, true, exts, next))) {
        glfwDestroyWindow(v.window);
        glfwTerminate();
        image_free(&env_img);
        scene_free(&s);
        return exit_code(r);
    }
    VkSurfaceKHR surface = VK_NULL_HANDLE;
    gpu_swapchain sc = {0};
    gpu_scene gs = {0};
    gpu_environment env = {0};
    raster_renderer rr = {0};
    gpu_pipeline display = {0};
    VkSampler nearest = VK_NULL_HANDLE;
    if (glfwCreateWindowSurface(ctx.instance, v.window, NULL, &surface) != VK_SUCCESS) {
        log_error("view: cannot create a Vulkan surface for the window");
        goto done;
    }
    int fbw, fbh;
    glfwGetFramebufferSize(v.window, &fbw, &fbh);
    if ((r = gpu_swapchain_create(&ctx, surface, (uint32_t)fbw, (uint32_t)fbh, &sc))) goto done;
    uint32_t rw = sc.extent.width ? sc.extent.width : 1, rh = sc.extent.height ? sc.extent.height : 1;
    render_camera cam;
    if ((r = camera_from_scene(&s, (int)camera, rw, rh, &cam))) goto done;
    orbit_from_camera(&v.cam, &cam, &s);
    v.home = v.cam;
    if ((r = gpu_scene_create(&ctx, &s, &gs)) || (r = gpu_environment_create(&ctx, env_img.px ? &env_img : NULL, (float)env_scale, &env)))
        goto done;
    raster_settings rs = {.width = rw, .height = rh, .shadow_size = (uint32_t)shadow_size, .pcf_radius = 1,
                          .timer_slots = GPU_FRAMES_IN_FLIGHT};
    if ((r = raster_create(&ctx, &gs, &rs, &rr))) goto done;
    if ((r = gpu_sampler_create(&ctx, &(gpu_sampler_desc){.name = "view.nearest", .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE}, &nearest)))
        goto done;
    gpu_binding b[] = {{0, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER}};
    const shader_blob *vs = &shader_blobs[SHADER_fullscreen_vert], *fs = &shader_blobs[SHADER_tonemap_frag];
    if ((r = gpu_graphics_pipeline_create(&ctx, &(gpu_graphics_desc){.name = "view.display", .vert = {vs->name, vs->code, vs->size},
                                                                      .frag = {fs->name, fs->code, fs->size}, .bindings = b, .binding_count = 1,
                                                                      .push_size = 16, .color_formats = &sc.format, .color_count = 1}, &display)))
        goto done;
    bool srgb_target = sc.format == VK_FORMAT_B8G8R8A8_SRGB || sc.format == VK_FORMAT_R8G8B8A8_SRGB;

    double last_title = 0, frame_start = time_now_s(), frame_ms = 0;
    long frame = 0;
    while (!glfwWindowShouldClose(v.window)) {
        glfwPollEvents();
        if (exercise && frames) { // resize at a third of the run, minimise and restore at two thirds
            if (frame == frames / 3) glfwSetWindowSize(v.window, (int)size[0] / 2 + 7, (int)size[1] / 2 + 3);
            if (frame == 2 * frames / 3) glfwIconifyWindow(v.window);
            if (frame == 2 * frames / 3 + 1) glfwRestoreWindow(v.window);
        }
        glfwGetFramebufferSize(v.window, &fbw, &fbh);
        if (fbw == 0 || fbh == 0) { // minimised: wait for a size, render nothing
            if (frames) frame++;
            if (frames && frame >= frames) break;
            glfwWaitEventsTimeout(0.05);
            continue;
        }
        if ((uint32_t)fbw != sc.extent.width || (uint32_t)fbh != sc.extent.height || !sc.swapchain) {
            if ((r = gpu_swapchain_resize(&ctx, &sc, (uint32_t)fbw, (uint32_t)fbh))) goto done;
            if (sc.extent.width && (r = raster_resize(&ctx, &rr, sc.extent.width, sc.extent.height))) goto done;
            continue;
        }
        VkCommandBuffer cmd = gpu_swapchain_frame_begin(&ctx, &sc);
        if (!cmd) {
            if ((r = gpu_swapchain_resize(&ctx, &sc, (uint32_t)fbw, (uint32_t)fbh))) goto done;
            continue;
        }
        if (v.dirty_settings) {
            rr.settings.no_shadows = !v.shadows;
            rr.settings.no_direct = !v.direct;
            rr.shadows_dirty = true;
            v.dirty_settings = false;
        }
        if (v.camera_index >= (int)s.camera_count) v.camera_index = s.camera_count ? 0 : -1;
        if (v.camera_index >= 0) {
            camera_from_scene(&s, v.camera_index, sc.extent.width, sc.extent.height, &cam);
        } else {
            float radius = 0.5f * v3_len(v3_sub(v3_load(s.bounds_max), v3_load(s.bounds_min)));
            if (!(radius > 0)) radius = 1;
            float zn = fmaxf(1e-3f * v.cam.distance, 1e-4f * radius);
            camera_look_at(&cam, orbit_eye(&v.cam), v.cam.target, v.cam.yfov, sc.extent.width, sc.extent.height, zn,
                           v.cam.distance + 4 * radius);
        }
        gpu_timer_frame_begin(&ctx, &rr.timer, cmd);
        raster_record(&ctx, cmd, &rr, &gs, &env, &cam);
        gpu_image *shown = v.show == 0 ? &rr.hdr : v.show == 1 ? &rr.gb.albedo : v.show == 2 ? &rr.gb.normal : &rr.gb.emissive;
        gpu_render_begin(&ctx, cmd, &(gpu_render_desc){.color = {gpu_swapchain_image(&sc)}, .color_count = 1, .clear = true});
        gpu_bind(&ctx, cmd, &display, (gpu_descriptor[]){{.binding = 0, .image = shown, .sampler = nearest}}, 1);
        struct { float ev; uint32_t mode, srgb, pad; } push = {v.exposure, v.show == 0 ? 0u : v.show == 1 ? 1u : v.show == 2 ? 2u : 0u,
                                                               srgb_target, 0};
        gpu_push_constants(cmd, &display, &push, sizeof push);
        vkCmdDraw(cmd, 3, 1, 0, 0);
        gpu_render_end(cmd);
        gpu_swapchain_frame_end(&ctx, &sc, cmd);
        double now = time_now_s();
        frame_ms = 1e3 * (now - frame_start);
        frame_start = now;
        if (now - last_title > 0.5) {
            int n = snprintf(title, sizeof title, "bounce - %s - %s - %.1f ms", s.name, show_names[v.show], frame_ms);
            for (int i = 0; i < RASTER_SCOPE_COUNT && n < (int)sizeof title; i++)
                n += snprintf(title + n, sizeof title - (size_t)n, " | %s %.2f", raster_scope_names[i] + 7, gpu_timer_ms(&rr.timer, i));
            glfwSetWindowTitle(v.window, title);
            log_verbose("%s", title);
            last_title = now;
        }
        frame++;
        if (frames && frame >= frames) break;
    }
    code = EXIT_OK;
done:
    if (r) code = exit_code(r);
    gpu_wait_idle(&ctx);
    gpu_pipeline_destroy(&ctx, &display);
    gpu_sampler_destroy(&ctx, nearest);
    raster_destroy(&ctx, &rr);
    gpu_environment_destroy(&ctx, &env);
    gpu_scene_destroy(&ctx, &gs);
    if (sc.pool) gpu_swapchain_destroy(&ctx, &sc);
    if (surface) vkDestroySurfaceKHR(ctx.instance, surface, NULL);
    code = app_gpu_finish(&ctx, code);
    glfwDestroyWindow(v.window);
    glfwTerminate();
    image_free(&env_img);
    scene_free(&s);
    return code;
}
