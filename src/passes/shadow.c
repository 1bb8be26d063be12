#include "passes/shadow.h"

#include <math.h>
#include <string.h>

#include "shaders_gen.h"

static void scene_sphere(const scene *s, vec3 *centre, float *radius)
{
    vec3 lo = v3_load(s->bounds_min), hi = v3_load(s->bounds_max);
    if (!(lo.x <= hi.x)) lo = hi = v3(0, 0, 0);
    *centre = v3_scale(v3_add(lo, hi), 0.5f);
    *radius = fmaxf(0.5f * v3_len(v3_sub(hi, lo)), 1e-3f);
}

static void store(gpu_shadow_view *v, mat4 vp, float texel, bool ortho, uint32_t layer)
{
    memcpy(v->view_proj.m, vp.m, sizeof vp.m);
    v->params = (gvec4){texel, ortho ? 1.0f : 0.0f, (float)layer, 0};
}

// Near/far planes of a perspective shadow view at `eye`: the scene's bounding sphere decides them.
static void depth_range(vec3 eye, vec3 centre, float radius, float *znear, float *zfar)
{
    float d = v3_len(v3_sub(centre, eye));
    *zfar = d + radius * 1.01f;
    *znear = fmaxf(*zfar * 1e-4f, fmaxf(d - radius, 0.0f) * 0.9f);
    if (*znear < 1e-3f * radius) *znear = 1e-3f * radius;
}

void shadow_light_views(const scene *s, const scene_light *l, uint32_t size, gpu_shadow_view *views, uint32_t *count)
{
    vec3 centre;
    float radius;
    scene_sphere(s, &centre, &radius);
    vec3 dir = v3_norm(v3_load(l->direction)), pos = v3_load(l->position);
    if (l->type == SCENE_LIGHT_DIRECTIONAL) {
        // An orthographic box around the scene's bounding sphere, looking along the light.
        vec3 eye = v3_madd(centre, dir, -2.0f * radius);
        vec3 up = fabsf(dir.y) > 0.99f ? v3(0, 0, 1) : v3(0, 1, 0);
        mat4 vp = m4_mul(m4_ortho(radius, radius, radius, 3.0f * radius), m4_look_at(eye, centre, up));
        store(&views[0], vp, 2.0f * radius / (float)size, true, 0);
        *count = 1;
    } else if (l->type == SCENE_LIGHT_SPOT) {
        float n, f;
        depth_range(pos, centre, radius, &n, &f);
        // The frustum covers the outer cone; wider than ~160 degrees a single perspective map stops working.
        float fov = fminf(2.0f * l->outer_cone * 1.05f + 0.02f, 160.0f * (float)M_PI / 180.0f);
        vec3 up = fabsf(dir.y) > 0.99f ? v3(0, 0, 1) : v3(0, 1, 0);
        mat4 vp = m4_mul(m4_perspective(fov, 1.0f, n, f), m4_look_at(pos, v3_add(pos, dir), up));
        store(&views[0], vp, 2.0f * tanf(0.5f * fov) / (float)size, false, 0);
        *count = 1;
    } else {
        // One texel of margin so PCF taps at face borders stay inside the face.
        shadow_cube_views(s, l, size, 1.0f, views);
        *count = 6;
    }
}

void shadow_cube_views(const scene *s, const scene_light *l, uint32_t size, float margin_texels, gpu_shadow_view views[6])
{
    vec3 centre;
    float radius;
    scene_sphere(s, &centre, &radius);
    vec3 pos = v3_load(l->position);
    float n, f;
    depth_range(pos, centre, radius, &n, &f);
    n = fminf(n, 1e-2f * radius); // the cube sees everything around the light, near geometry included
    static const float axes[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
    // 90 degrees plus margin_texels texels on each side.
    float fov = 2.0f * atanf(1.0f + 2.0f * margin_texels / (float)size);
    for (int i = 0; i < 6; i++) {
        vec3 a = v3_load(axes[i]);
        vec3 up = i == 2 ? v3(0, 0, -1) : i == 3 ? v3(0, 0, 1) : v3(0, -1, 0);
        mat4 vp = m4_mul(m4_perspective(fov, 1.0f, n, f), m4_look_at(pos, v3_add(pos, a), up));
        store(&views[i], vp, 2.0f * tanf(0.5f * fov) / (float)size, false, 0);
    }
}

static void compute_views(shadow_maps *sm, const scene *s)
{
    sm->view_count = 0;
    for (uint32_t i = 0; i < SHADOW_MAX_LIGHTS; i++) sm->first_view[i] = -1;
    for (uint32_t i = 0; i < s->light_count && i < SHADOW_MAX_LIGHTS; i++) {
        uint32_t need = s->lights[i].type == SCENE_LIGHT_POINT ? 6 : 1, got;
        if (sm->view_count + need > SHADOW_MAX_VIEWS) break;
        shadow_light_views(s, &s->lights[i], sm->size, sm->views + sm->view_count, &got);
        for (uint32_t k = 0; k < got; k++) sm->views[sm->view_count + k].params.z = (float)(sm->view_count + k);
        sm->first_view[i] = (int)sm->view_count;
        sm->view_count += got;
    }
}

static uint32_t count_views(const scene *s, uint32_t *shadowed)
{
    uint32_t n = 0;
    *shadowed = 0;
    for (uint32_t i = 0; i < s->light_count && i < SHADOW_MAX_LIGHTS; i++) {
        uint32_t need = s->lights[i].type == SCENE_LIGHT_POINT ? 6 : 1;
        if (n + need > SHADOW_MAX_VIEWS) break;
        n += need;
        (*shadowed)++;
    }
    return n;
}

bn_result shadow_maps_create(gpu_context *ctx, const scene *s, uint32_t size, shadow_maps *sm)
{
    memset(sm, 0, sizeof *sm);
    sm->size = size;
    uint32_t shadowed;
    uint32_t layers = count_views(s, &shadowed);
    if (shadowed < s->light_count)
        log_warn("%s: only the first %u of %u lights cast shadows", s->name, shadowed, s->light_count);
    bn_result r;
    compute_views(sm, s);
    if ((r = gpu_image_create(ctx, &(gpu_image_desc){.name = "shadow.depth", .format = VK_FORMAT_D32_SFLOAT, .width = size, .height = size,
                                                     .layers = layers ? layers : 1, .array = true,
                                                     .usage = VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_SAMPLED_BIT}, &sm->depth)) ||
        (r = gpu_buffer_create(ctx, &(gpu_buffer_desc){.name = "shadow.views", .size = sizeof sm->views, .usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT,
                                                       .data = sm->views}, &sm->views_buffer)) ||
        (r = gpu_sampler_create(ctx, &(gpu_sampler_desc){.name = "shadow.compare", .filter = VK_FILTER_NEAREST,
                                                         .address = VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE, .compare = true}, &sm->compare_sampler)))
        goto fail;
    gpu_binding b[] = {{BIND_SHADOW_VIEWS, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER}};
    const shader_blob *vs = &shader_blobs[SHADER_shadow_vert];
    r = gpu_graphics_pipeline_create(ctx, &(gpu_graphics_desc){
        .name = "shadow", .vert = {vs->name, vs->code, vs->size}, .bindings = b, .binding_count = 1,
        .push_size = sizeof(gpu_draw_push), .attrs = gpu_scene_vertex_attrs, .attr_count = 1,
        .depth_format = VK_FORMAT_D32_SFLOAT, .cull = VK_CULL_MODE_NONE, .depth_test = true, .depth_write = true,
        .depth_bias = true, .depth_clamp = true}, &sm->pipeline);
    if (r) goto fail;
    // Slope-scaled bias on the caster side; the receiver adds a normal offset (lighting.comp).
    sm->depth_bias_constant = 1.0f;
    sm->depth_bias_slope = 1.5f;
    // Transition once so an empty shadow map (no lights) is still a valid sampled image.
    VkCommandBuffer cmd = gpu_cmd_begin(ctx, "shadow.init");
    gpu_image_to_sampled(ctx, cmd, &sm->depth);
    return gpu_cmd_submit_wait(ctx, cmd, NULL);
fail:
    shadow_maps_destroy(ctx, sm);
    return r;
}

void shadow_maps_destroy(gpu_context *ctx, shadow_maps *sm)
{
    gpu_image_destroy(ctx, &sm->depth);
    gpu_buffer_destroy(ctx, &sm->views_buffer);
    gpu_pipeline_destroy(ctx, &sm->pipeline);
    gpu_sampler_destroy(ctx, sm->compare_sampler);
    memset(sm, 0, sizeof *sm);
}

void shadow_maps_update(const gpu_context *ctx, VkCommandBuffer cmd, shadow_maps *sm, const scene *s)
{
    (void)ctx;
    compute_views(sm, s);
    // Read by the shadow draws (vertex shader) and the raster lighting dispatch.
    gpu_cmd_update_buffer(cmd, &sm->views_buffer, sm->views, sizeof(gpu_shadow_view) * (sm->view_count ? sm->view_count : 1),
                          VK_PIPELINE_STAGE_2_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_2_COMPUTE_SHADER_BIT, VK_ACCESS_2_SHADER_STORAGE_READ_BIT);
}

void shadow_maps_record(const gpu_context *ctx, VkCommandBuffer cmd, shadow_maps *sm, const gpu_scene *g)
{
    const scene *s = g->src;
    for (uint32_t v = 0; v < sm->view_count; v++) {
        gpu_render_begin(ctx, cmd, &(gpu_render_desc){.depth = &sm->depth, .layer = v, .clear = true});
        gpu_bind(ctx, cmd, &sm->pipeline, (gpu_descriptor[]){{.binding = BIND_SHADOW_VIEWS, .buffer = &sm->views_buffer}}, 1);
        vkCmdSetDepthBias(cmd, sm->depth_bias_constant, 0.0f, sm->depth_bias_slope);
        gpu_draw_push push = {.shadow_view = v};
        gpu_push_constants(cmd, &sm->pipeline, &push, sizeof push);
        VkDeviceSize off = 0;
        vkCmdBindVertexBuffers(cmd, 0, 1, &g->positions.buffer, &off);
        vkCmdBindIndexBuffer(cmd, g->indices.buffer, 0, VK_INDEX_TYPE_UINT32);
        if (s->index_count) vkCmdDrawIndexed(cmd, s->index_count, 1, 0, 0, 0);
        gpu_render_end(cmd);
    }
    gpu_image_to_sampled(ctx, cmd, &sm->depth);
}
