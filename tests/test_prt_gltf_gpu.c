// The GPU bake of the glTF glossy transport (src/passes/prt_gltf_bake.h, shaders/prt_bake_gltf.comp) on lavapipe with
// validation, against its twin, the CPU bake (prt_gltf_bake: the same directions and tables, double sums), on a
// sphere over a floor (shadows) of two materials (roughness 0.45 half-metallic, 0.8 metal: interpolated roughness
// cells, both metallic ends); run to run bit for bit; AUTO's choice on a CPU device.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "check.h"
#include "gpu_test.h"
#include "passes/prt_gltf_bake.h"
#include "scene/build.h"

#define ORDER 5
#define RAYS 64u

static gpu_context ctx;

static void two_materials(scene *out)
{
    scene_builder bd;
    scene_builder_init(&bd, "gltf-sphere-on-plane");
    scene_material a = scene_material_diffuse("floor", 0.9f, 0.5f, 0.2f), b = scene_material_diffuse("ball", 0.7f, 0.7f, 0.8f);
    a.roughness = 0.45f, a.metallic = 0.3f, b.roughness = 0.8f, b.metallic = 1;
    int ma = scene_builder_add_material(&bd, &a), mb = scene_builder_add_material(&bd, &b);
    scene_builder_add_quad(&bd, "floor", ma, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 8, 8);
    scene_builder_add_uv_sphere(&bd, "ball", mb, m4_translate(v3(0, 0.6f, 0)), 0.5f, 24, 12);
    scene_builder_finish(&bd, out);
}

static bn_result bake(const scene *sc, const prt_settings *s, bool gpu, prt_data *out)
{
    prt_mesh m;
    bn_result r = prt_mesh_build(sc, 0, 0, &m);
    if (!r) r = gpu ? prt_gltf_gpu_bake(&ctx, sc, &m, s, 0, out) : prt_gltf_bake(sc, &m, s, 0, out);
    prt_mesh_free(&m);
    return r;
}

// The largest table entry |G| of the materials' roughnesses (the scale of every term of the sums).
static double table_max(void)
{
    prt_gltf_lobe *lobe = malloc(sizeof *lobe);
    BN_CHECK(lobe);
    static const float rough[2] = {0.45f, 0.8f};
    double g = 0;
    for (int k = 0; k < 2; k++) {
        prt_gltf_lobe_for(rough[k], ORDER, true, lobe);
        for (int c = 0; c < 4; c++)
            for (int i = 0; i < PRT_GLTF_MU; i++)
                for (int q = 0; q < PRT_GLTF_MAX_NK; q++) g = fmax(g, fabs(lobe->g[c][i][q]));
    }
    free(lobe);
    return g;
}

// GPU against the CPU twin. Tolerance per entry, from the effects that separate them (G = table_max, Y = 0.85, the
// largest |Y_lm| at order 5, sqrt(9 / 4 pi)); every term of a sum is at most G Y and the result is (pi / S) times the
// sum of S of them:
//   * float sums (the shader: batches of 64, then S / 64 batch sums; Higham's bound (n - 1) eps per level) and the
//     float tables and their interpolation (a few eps per term): pi (63 + S / 64 + 8) eps G Y;
//   * the directions (GPU transcendentals: w moves by ~1e-6, test_prt_bake.c): a term moves by (|dY| G + Y |dG|) d,
//     |dY| <= L Y, |dG/dmu| <= 2 G x 64 (the tables' node spacing 1/64): pi (5 + 128) 1e-6 G Y;
//   * (1 + base) <= 2 for the base colour's part, sqrt(2l + 1) <= 3 for the rotation to the world frame (a row of an
//     orthogonal band block has norm 1).
// A ray that grazes an edge may see another visibility: that moves a vertex's entries by up to 2 x 3 (pi / S) G Y,
// far above the bound, so such vertices are counted instead (at most 2 %, as test_prt_bake.c's twin check allows).
static void test_twin(void)
{
    scene sc;
    two_materials(&sc);
    prt_settings s;
    prt_settings_default(&s, PRT_GLOSSY);
    s.order = ORDER, s.rays = RAYS, s.max_edge_m = 0;
    prt_data g, c, g2;
    BN_CHECK(bake(&sc, &s, true, &g) == BN_OK && bake(&sc, &s, false, &c) == BN_OK);
    CHECK(strncmp(g.device, "GPU: ", 5) == 0 && strcmp(c.device, PRT_GLTF_CPU_DEVICE) == 0, "devices: %s / %s", g.device, c.device);
    CHECK(g.settings.brdf_key == c.settings.brdf_key && g.channels == 3, "the GPU bake keys the cache as the CPU bake does");
    double G = table_max(), Y = 0.85, eps = 0x1p-24;
    double tol = 2 * 3 * M_PI * G * Y * ((63 + RAYS / 64.0 + 8) * eps + 133 * 1e-6);
    size_t ng = prt_glossy_floats(ORDER, 3);
    uint32_t flips = 0;
    double worst = 0, largest = 0;
    for (uint32_t v = 0; v < g.mesh.vertex_count; v++) {
        double d = 0;
        for (size_t e = 0; e < ng; e++) {
            d = fmax(d, fabs((double)g.glossy[v * ng + e] - c.glossy[v * ng + e]));
            largest = fmax(largest, fabs(c.glossy[v * ng + e]));
        }
        if (d > tol) flips++;
        else worst = fmax(worst, d);
    }
    double frac = (double)flips / g.mesh.vertex_count;
    printf("glTF glossy order %d, %u rays, %u vertices: GPU vs CPU twin: %u vertices beyond %.2g (%.2f %%), the rest by <= %.2g "
           "(largest entry %.3f)\n", ORDER, RAYS, g.mesh.vertex_count, flips, tol, 100 * frac, worst, largest);
    CHECK(frac <= 0.02, "%u of %u vertices differ beyond the tolerance", flips, g.mesh.vertex_count);
    CHECK(largest > 100 * tol, "the transport is not trivial against the tolerance (largest %.3g)", largest);
    BN_CHECK(bake(&sc, &s, true, &g2) == BN_OK);
    CHECK(memcmp(g.glossy, g2.glossy, sizeof(float) * ng * g.mesh.vertex_count) == 0, "GPU bake run to run: bit for bit");
    prt_data_free(&g2);
    // AUTO: the CPU where the Vulkan device is the CPU (lavapipe), the GPU elsewhere (prt_bake_path_resolve).
    prt_mesh m;
    BN_CHECK(prt_mesh_build(&sc, 0, 0, &m) == BN_OK && prt_gltf_bake_on(&ctx, &sc, &m, &s, PRT_BAKE_AUTO, 0, &g2) == BN_OK);
    bool cpu_device = ctx.props.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU;
    CHECK(cpu_device ? strcmp(g2.device, PRT_GLTF_CPU_DEVICE) == 0 : strncmp(g2.device, "GPU: ", 5) == 0, "AUTO on %s took %s",
          ctx.props.deviceName, g2.device);
    prt_mesh_free(&m);
    prt_data_free(&g2);
    prt_data_free(&g);
    prt_data_free(&c);
    scene_free(&sc);
}

int main(void)
{
    gpu_test_init(&ctx, true);
    test_twin();
    gpu_test_finish(&ctx);
    return check_report();
}
