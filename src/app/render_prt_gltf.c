// --method prt --transport glossy --brdf gltf: the glossy transport of the glTF 2.0 BRDF (prt/prt_glossy_gltf.h),
// baked on the CPU for every render (no cache: the cache file does not record the BRDF), relit by the SH renderer
// with prt_render_settings.gltf (docs/prt.md "Glossy transport for the glTF BRDF").
#include "app/render.h"
#include "prt/prt_glossy_gltf.h"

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
                      : f->cache                 ? "--cache (the glTF transport is baked for every render, not cached)"
                      : f->compact               ? "--compact (nothing is cached)"
                      : f->gpu                   ? "--bake-on gpu (the glTF transport is baked on the CPU)"
                                                 : NULL;
    if (bad) {
        log_error("render: --brdf gltf with --method prt does not support %s", bad);
        return BN_EINPUT;
    }
    return BN_OK;
}

bn_result render_prt_gltf_data(const render_job *job, const prt_settings *s, uint32_t threads, prt_data *out)
{
    prt_mesh mesh = {0};
    bn_result r = prt_mesh_build(job->scene, prt_settings_edge_m(s, job->scene), s->max_vertices, &mesh);
    if (!r) r = prt_gltf_bake(job->scene, &mesh, s, threads, out);
    prt_mesh_free(&mesh);
    if (!r)
        log_info("prt: glTF glossy transport, order %d, %u rays, %u vertices baked in %.2f s on the CPU (not cached), %zu bytes per vertex",
                 s->order, s->rays, out->mesh.vertex_count, out->bake_s, prt_glossy_floats(s->order, 3) * sizeof(float));
    return r;
}
