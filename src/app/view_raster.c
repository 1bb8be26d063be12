// Viewer mode "raster": the foundation renderer (passes/raster.h).
#include <stdlib.h>

#include "app/render.h"
#include "app/view.h"
#include "core/log.h"
#include "passes/raster.h"

bool view_brdf_gltf(const view_shared *v)
{
    return v->brdf == RENDER_BRDF_GLTF || (v->brdf != RENDER_BRDF_LAMBERT && raster_scene_wants_gltf(v->gs->src));
}

static bn_result create(view_shared *v, void **state)
{
    raster_renderer *rr = bn_xcalloc(1, sizeof *rr);
    raster_settings rs = {.width = v->width, .height = v->height, .shadow_size = 1024, .pcf_radius = 1,
                          .timer_slots = v->frames_in_flight, .gltf = view_brdf_gltf(v)};
    // The glTF BRDF as render --method raster --brdf picks it (by default: docs/raster.md), lit by the map that lights.
    bn_result r = raster_create(v->ctx, v->gs, &rs, rr);
    if (!r) r = raster_prepare_ibl(v->ctx, rr, v->light_env);
    if (r) {
        raster_destroy(v->ctx, rr);
        free(rr);
        return r;
    }
    *state = rr;
    return BN_OK;
}

static void destroy(view_shared *v, void *state)
{
    raster_destroy(v->ctx, state);
    free(state);
}

static bn_result resize(view_shared *v, void *state) { return raster_resize(v->ctx, state, v->width, v->height); }

static void record(view_shared *v, void *state, VkCommandBuffer cmd, const render_camera *cam, view_output *out)
{
    raster_renderer *rr = state;
    if (v->lights_changed) rr->shadows_dirty = true;
    // A new map: prefilter it (waits for the frames in flight first); an error keeps the previous one.
    if (v->env_replaced && raster_prepare_ibl(v->ctx, rr, v->light_env)) log_warn("view: the new map could not be prefiltered");
    gpu_timer_frame_begin(v->ctx, &rr->timer, cmd);
    raster_record(v->ctx, cmd, rr, v->gs, v->env, cam);
    out->hdr = &rr->hdr;
    out->albedo = &rr->gb.albedo;
    out->normal = &rr->gb.normal;
    out->emissive = &rr->gb.emissive;
    snprintf(out->status, sizeof out->status, "brdf %s", rr->settings.gltf ? "gltf" : "lambert");
    out->timing_count = RASTER_SCOPE_COUNT;
    for (int i = 0; i < RASTER_SCOPE_COUNT; i++) {
        out->timing_names[i] = raster_scope_names[i];
        out->timing_ms[i] = gpu_timer_ms(&rr->timer, i);
    }
}

static void set_flags(void *state, bool shadows, bool direct)
{
    raster_renderer *rr = state;
    rr->settings.no_shadows = !shadows;
    rr->settings.no_direct = !direct;
    rr->shadows_dirty = true;
}

const view_mode view_mode_raster = {
    .name = "raster",
    .keys = "",
    .create = create,
    .destroy = destroy,
    .resize = resize,
    .record = record,
    .set_flags = set_flags,
};
