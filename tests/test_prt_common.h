// Scenes with closed forms for the PRT tests (test_prt*.c).
#pragma once
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "prt/prt.h"
#include "scene/build.h"

// A spherical cavity of radius R centred at the origin with an opening around +Y: the sphere minus the cap of polar
// angle < theta_c (measured from +Y), normals pointing inwards, front faces inside. Every point of a sphere sees
// any patch of it with the form factor A_patch / (4 pi R^2) (the chord geometry makes cos cos / d^2 constant), so
// an interior point sees the opening with f = (1 - cos theta_c) / 2 and the walls with 1 - f. Under a constant
// environment of radiance L, with albedo rho, the radiance leaving the walls after B bounces is uniform:
//   L_B = rho L f sum_{b=0..B} (rho (1 - f))^b,   i.e.  T_00 = Y_00 f sum_b (rho (1 - f))^b.
// seg x rings cells (rings from theta_c to pi; the south pole is one vertex ring of duplicated vertices).
static inline void prt_test_add_cavity(scene_builder *b, int material, float radius, float theta_c, uint32_t seg, uint32_t rings)
{
    uint32_t nv = (seg + 1) * (rings + 1);
    float *pos = malloc(nv * 3 * sizeof(float)), *nrm = malloc(nv * 3 * sizeof(float));
    uint32_t *idx = malloc(seg * rings * 6 * sizeof(uint32_t)), ni = 0;
    for (uint32_t j = 0; j <= rings; j++)
        for (uint32_t i = 0; i <= seg; i++) {
            double th = theta_c + (M_PI - theta_c) * j / rings, ph = 2 * M_PI * i / seg;
            double d[3] = {sin(th) * cos(ph), cos(th), sin(th) * sin(ph)};
            uint32_t v = j * (seg + 1) + i;
            for (int k = 0; k < 3; k++) pos[3 * v + k] = (float)(radius * d[k]), nrm[3 * v + k] = (float)-d[k];
        }
    for (uint32_t j = 0; j < rings; j++)
        for (uint32_t i = 0; i < seg; i++) {
            uint32_t a = j * (seg + 1) + i, bb = a + 1, c = a + seg + 1, d = c + 1;
            // (a, b, c) and (b, d, c) wind counter-clockwise seen from outside ((b - a) x (c - a) = d_phi x d_theta
            // points outwards); the cavity's front faces are inside, so both are reversed.
            uint32_t q[6] = {a, c, bb, bb, c, d};
            for (int k = 0; k < 6; k++) idx[ni++] = q[k];
        }
    scene_builder_add_mesh(b, "cavity", material, pos, nrm, NULL, nv, idx, ni, m4_identity());
    free(pos), free(nrm), free(idx);
}

// The cavity of the tests: radius 1 m, albedo rho, 48 x 24 cells.
static inline void prt_test_cavity_scene(double rho, double theta_c, scene *out)
{
    scene_builder bd;
    scene_builder_init(&bd, "cavity");
    scene_material mt = scene_material_diffuse("m", (float)rho, (float)rho, (float)rho);
    prt_test_add_cavity(&bd, scene_builder_add_material(&bd, &mt), 1.0f, (float)theta_c, 48, 24);
    scene_builder_finish(&bd, out);
}

static inline double prt_test_cavity_t00(double rho, double theta_c, int bounces)
{
    double f = (1 - cos(theta_c)) / 2, s = 0, g = 1;
    for (int b = 0; b <= bounces; b++) s += g, g *= rho * (1 - f);
    return 0.5 / sqrt(M_PI) * f * s;
}

static uint64_t prt_test_rng = 0x9E3779B97F4A7C15ull;
static inline double prt_test_rand(void)
{
    uint64_t z = (prt_test_rng += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (double)((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
}

// A 4 x 4 m floor (8 x 8 cells) and a ball of radius 0.5 m resting 0.1 m above it: 406 vertices.
static inline void prt_test_sphere_on_plane(scene *out, float albedo)
{
    scene_builder bd;
    scene_builder_init(&bd, "sphere-on-plane");
    scene_material mt = scene_material_diffuse("m", albedo, albedo, albedo);
    int mat = scene_builder_add_material(&bd, &mt);
    scene_builder_add_quad(&bd, "floor", mat, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 8, 8);
    scene_builder_add_uv_sphere(&bd, "ball", mat, m4_translate(v3(0, 0.6f, 0)), 0.5f, 24, 12);
    scene_builder_finish(&bd, out);
}

// A 4 x 4 m floor at y = 0 (16 x 16 cells, a vertex at the origin) under a 1 x 0.5 x 1 m box whose bottom face is at
// y = 0.5: from the origin, every direction through the +Y cube face (|w.x|, |w.z| < w.y) hits that face, and every
// other upward direction passes below the box (it reaches |x| = 0.5 or |z| = 0.5 at a height < 0.5).
static inline void prt_test_floor_box(scene *out)
{
    scene_builder bd;
    scene_builder_init(&bd, "floor-box");
    scene_material mt = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&bd, &mt);
    scene_builder_add_quad(&bd, "floor", mat, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 16, 16);
    scene_builder_add_box(&bd, "box", mat, m4_translate(v3(0, 0.75f, 0)), v3(1, 0.5f, 1));
    scene_builder_finish(&bd, out);
}
