// --method prt --transport glossy --brdf gltf: the glossy transport of the glTF 2.0 BRDF (prt/prt_glossy_gltf.h),
// baked on the GPU or the CPU (--bake-on, passes/prt_gltf_bake.h) and kept in the PRT cache folder (prt_cache.c; prt_settings.brdf_key records the BRDF's tables,
// the order and the vertex materials), relit by the SH renderer with prt_render_settings.gltf (docs/prt.md "Glossy
// transport for the glTF BRDF").
#include "app/render.h"
#include "passes/prt_gltf_bake.h"

bn_result render_prt_gltf_check(int brdf, const prt_settings *s, const render_prt_gltf_flags *f)
{
    if (brdf == RENDER_BRDF_GLOSSY && s->transport != PRT_GLOSSY) {
        log_error("render: --brdf glossy (the Phong lobe) is PRT's --transport glossy; --transport %s is diffuse (--brdf lambert)",
                  prt_transport_name(s->transport));
        return BN_EINPUT;
    }
    if (brdf == RENDER_BRDF_LAMBERT && s->transport == PRT_GLOSSY) {
        log_error("render: --brdf lambert: --transport glossy is glossy (--brdf glossy or gltf)");
        return BN_EINPUT;
    }
    if (brdf != RENDER_BRDF_GLTF) return BN_OK;
    const char *bad = s->transport != PRT_GLOSSY ? "a diffuse --transport (gltf needs --transport glossy)"
                      : s->bounces != 0          ? "--transport glossy:B with B > 0 (gltf: shadowed glossy only, no bounces)"
                      : !f->sh_basis             ? "--basis other than sh"
                      : f->compress              ? "--compress"
                      : f->cache                 ? "--cache FILE (the glTF transport is cached in the cache folder only)"
                      : f->compact               ? "--compact (its cache holds f32)"
                                                 : NULL;
    if (bad) {
        log_error("render: --brdf gltf with --method prt does not support %s", bad);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result render_prt_gltf_data(const render_job *job, const prt_settings *s_in, uint32_t threads, bool rebake, int bake_on, prt_data *out)
{
    prt_settings s = *s_in;
    prt_mesh mesh = {0};
    bn_result r = prt_mesh_build(job->scene, prt_settings_edge_m(&s, job->scene), s.max_vertices, &mesh);
    if (!r) r = prt_gltf_brdf_key_of(job->scene, &mesh, s.order, &s.brdf_key);
    if (r) {
        prt_mesh_free(&mesh);
        return r;
    }
    char path[1024], why[512] = "";
    bool have_path = prt_cache_default_path(job->scene, &s, path, sizeof path);
    prt_cache_status st = have_path && !rebake ? prt_cache_read(path, job->scene, &s, out, why, sizeof why) : PRT_CACHE_MISSING;
    if (st == PRT_CACHE_OK) {
        prt_mesh_free(&mesh);
        log_info("prt: %s: glTF glossy transport, order %d, %u rays, %u vertices (baked in %.2f s on %s), %zu bytes per vertex", path,
                 out->settings.order, out->settings.rays, out->mesh.vertex_count, out->bake_s, out->device,
                 prt_glossy_floats(s.order, 3) * sizeof(float));
        return BN_OK;
    }
    if (!have_path) log_info("prt: no cache folder (set BOUNCE_CACHE_DIR or HOME): baking the glTF glossy transport");
    else if (st == PRT_CACHE_MISSING) log_info("prt: %s: %s, baking the glTF glossy transport", path, rebake ? "rebake asked" : "no cache yet");
    else log_info("prt: %s is %s (%s): rebaking the glTF glossy transport", path, st == PRT_CACHE_STALE ? "stale" : "corrupt", why);
    r = prt_gltf_bake_on(job->ctx, job->scene, &mesh, &s, (prt_bake_path)bake_on, threads, out);
    prt_mesh_free(&mesh);
    if (r) return r;
    log_info("prt: glTF glossy transport, order %d, %u rays, %u vertices baked in %.2f s on %s, %zu bytes per vertex", s.order, s.rays,
             out->mesh.vertex_count, out->bake_s, out->device, prt_glossy_floats(s.order, 3) * sizeof(float));
    // The bake's key is the one looked up (the same materials from the same mesh): the file is found next time.
    int errors = log_error_count();
    if (have_path && prt_cache_write(path, out, true) != BN_OK && log_error_count() > errors)
        log_warn("prt: the bake was not stored; the next run bakes again");
    return BN_OK;
}
