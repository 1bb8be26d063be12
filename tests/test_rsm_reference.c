// The CPU one-bounce reference (passes/rsm_reference.h) that the RSM tests measure against, checked against
// closed forms (CPU only, no GPU):
//  - the irradiance from a uniformly lit Lambertian quad equals Lambert's polygon formula, far away, 5 cm
//    away, and at near-contact on a perpendicular plane (the adaptive splitting's job);
//  - the direct light on the reflectors: a spot's glTF irradiance, and zero in a box's shadow;
//  - the total reflected flux of a floor under a spot: rho 2 pi I ((1 - cos inner) + (cos inner - cos outer) / 3);
//  - on the Cornell box, the quadrature at cell 4 cm against 2 cm (the reference's error as the tests use it).
#include <math.h>
#include <stdlib.h>

#include "check.h"
#include "support/rsm_reference.h"
#include "scene/build.h"

// Lambert (1760) / Arvo (1995): the irradiance at x (normal n) from a polygon of uniform radiance L lying in the
// hemisphere above n is E = L/2 |sum_i Theta_i n . gamma_i|, with a_i = v_i - x, Theta_i the angle between a_i and
// a_{i+1}, gamma_i = normalize(a_i x a_{i+1}).
static double polygon_irradiance(const double (*v)[3], int count, const double x[3], const double n[3], double L)
{
    double sum = 0;
    for (int i = 0; i < count; i++) {
        const double *p = v[i], *q = v[(i + 1) % count];
        double a[3] = {p[0] - x[0], p[1] - x[1], p[2] - x[2]}, b[3] = {q[0] - x[0], q[1] - x[1], q[2] - x[2]};
        double la = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]), lb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
        double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
        double lc = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
        if (lc == 0) continue;
        double theta = atan2(lc, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
        (void)la, (void)lb;
        sum += theta * (n[0] * c[0] + n[1] * c[1] + n[2] * c[2]) / lc;
    }
    return 0.5 * L * fabs(sum);
}

static void test_polygon(void)
{
    // A 1 x 1 m quad at y = 0 facing +Y, albedo 0.5, under 10 lux from straight above: L = 0.5 * 10 / pi.
    scene_builder b;
    scene_builder_init(&b, "quad");
    scene_material m = scene_material_diffuse("grey", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "quad", mat, v3(0, 0, 1), v3(1, 0, 0), v3(0, 0, -1), 1, 1);
    scene_light sun = scene_light_directional("sun", v3(0, -1, 0), 10.0f, v3(1, 1, 1));
    scene_builder_add_light(&b, &sun);
    scene s;
    scene_builder_finish(&b, &s);
    rt_bvh bvh;
    CHECK(rt_bvh_init_scene(&bvh, &s, NULL) == BN_OK);
    rsm_reference ref;
    CHECK(rsm_reference_init(&ref, &(rsm_reference_desc){.scene = &s, .bvh = &bvh, .cell_m = 0.05}) == BN_OK);
    const double L = 0.5 * 10.0 / M_PI;
    CHECK_REL(ref.reflected_flux[0], M_PI * L * 1.0, 1e-6, 0); // uniform exitance pi L over 1 m^2
    const double quad[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 0, 1}, {0, 0, 1}};
    const double cases[][6] = {
        {0.5, 1.0, 0.5, 0, -1, 0},          // far field, above the centre
        {0.3, 0.05, 0.4, 0, -1, 0},         // 5 cm above: a cell edge's distance
        {-0.02, 0.3, 0.5, 1, 0, 0},         // a perpendicular plane just off the quad's edge
        {0.0, 0.01, 0.5, 1, 0, 0},          // 1 cm above the edge: near contact
        {1.0, 0.002, 1.0, -0.57735026918962573, -0.57735026918962573, -0.57735026918962573}, // 2 mm over a corner
    };
    for (size_t i = 0; i < sizeof cases / sizeof *cases; i++) {
        double E[3];
        rsm_reference_irradiance(&ref, cases[i], cases[i] + 3, E);
        double want = polygon_irradiance(quad, 4, cases[i], cases[i] + 3, L);
        // The midpoint rule with cells split within 3 cell edges of x: measured errors 1e-5 .. 6e-4 here.
        printf("polygon case %zu: reference %.9g, closed form %.9g, relative error %.2e\n", i, E[0], want, fabs(E[0] - want) / want);
        CHECK_REL(E[0], want, 2e-3, 1e-9);
        CHECK(E[0] == E[1] && E[1] == E[2]);
    }
    // In the quad's own plane nothing arrives.
    double E[3];
    rsm_reference_irradiance(&ref, (double[3]){1.5, 0, 0.5}, (double[3]){0, 1, 0}, E);
    CHECK(E[0] == 0);
    rsm_reference_finish(&ref);
    rt_bvh_finish(&bvh);
    scene_free(&s);
}

static void test_direct_and_flux(void)
{
    // A spot 1 m over a 4 x 4 m floor (the cone reaches 1.43 m), and a box casting a shadow.
    const float inner = (float)(30 * M_PI / 180), outer = (float)(55 * M_PI / 180), I = 10.0f, rho = 0.6f;
    for (int with_box = 0; with_box < 2; with_box++) {
        scene_builder b;
        scene_builder_init(&b, "spot-floor");
        scene_material m = scene_material_diffuse("floor", rho, rho, rho);
        int mat = scene_builder_add_material(&b, &m);
        scene_builder_add_quad(&b, "floor", mat, v3(-2, 0, 2), v3(4, 0, 0), v3(0, 0, -4), 1, 1);
        if (with_box) scene_builder_add_box(&b, "box", mat, m4_translate(v3(0.5f, 0.3f, 0)), v3(0.2f, 0.2f, 0.2f));
        scene_light spot = scene_light_spot("spot", v3(0, 1, 0), v3(0, -1, 0), I, inner, outer, v3(1, 1, 1));
        scene_builder_add_light(&b, &spot);
        scene s;
        scene_builder_finish(&b, &s);
        rt_bvh bvh;
        CHECK(rt_bvh_init_scene(&bvh, &s, NULL) == BN_OK);
        rsm_reference ref;
        CHECK(rsm_reference_init(&ref, &(rsm_reference_desc){.scene = &s, .bvh = &bvh, .cell_m = 0.02}) == BN_OK);
        // glTF: E = I cos(theta) / d^2 * a^2, a = clamp((cos(angle) - cos outer) / (cos inner - cos outer), 0, 1).
        double y[3] = {0.9, 0, -0.2}, up[3] = {0, 1, 0}, E[3];
        rsm_reference_direct(&ref, y, up, E);
        double d2 = 0.81 + 0.04 + 1, c = 1 / sqrt(d2), a = fmin(fmax((c - cos(outer)) / (cos(inner) - cos(outer)), 0), 1);
        CHECK_REL(E[0], I * c / d2 * a * a, 1e-9, 0);
        // Under the box (its shadow on the floor around (0.64, 0, 0)), nothing; beside it, the closed form again.
        rsm_reference_direct(&ref, (double[3]){0.64, 0, 0}, up, E);
        if (with_box) CHECK(E[0] == 0);
        else CHECK(E[0] > 0);
        if (!with_box) {
            // Total flux the floor reflects: rho * integral of I a(theta)^2 over the cone = rho 2 pi I
            // ((1 - cos inner) + (cos inner - cos outer) / 3) (a is linear in cos; its square integrates to 1/3).
            double want = rho * 2 * M_PI * I * ((1 - cos(inner)) + (cos(inner) - cos(outer)) / 3);
            // Midpoint rule over 2 cm cells of a smooth (C1) irradiance: measured 2e-5.
            CHECK_REL(ref.reflected_flux[0], want, 5e-4, 0);
        }
        rsm_reference_finish(&ref);
        rt_bvh_finish(&bvh);
        scene_free(&s);
    }
}

static void test_cornell_convergence(void)
{
    scene s;
    CHECK(scene_builtin("cornell", &s) == BN_OK);
    rt_bvh bvh;
    CHECK(rt_bvh_init_scene(&bvh, &s, NULL) == BN_OK);
    rsm_reference coarse, fine;
    CHECK(rsm_reference_init(&coarse, &(rsm_reference_desc){.scene = &s, .bvh = &bvh, .cell_m = 0.04}) == BN_OK);
    CHECK(rsm_reference_init(&fine, &(rsm_reference_desc){.scene = &s, .bvh = &bvh, .cell_m = 0.02}) == BN_OK);
    // Receivers on every wall, the floor, the ceiling, a box top, and 1 cm from two corners.
    const double pts[][6] = {{0, 0, 0.2, 0, 1, 0},       {0.999, 0.5, 0, -1, 0, 0}, {0, 1.999, 0, 0, -1, 0},
                             {-0.5, 0.002, 0.5, 0, 1, 0}, {-0.99, 0.01, 0, 1, 0, 0}, {0, 1, -0.999, 0, 0, 1},
                             {-0.33, 0.999, -0.26, 0, 1, 0}};
    double worst = 0;
    for (size_t i = 0; i < sizeof pts / sizeof *pts; i++) {
        double a[3], b[3];
        rsm_reference_irradiance(&coarse, pts[i], pts[i] + 3, a);
        rsm_reference_irradiance(&fine, pts[i], pts[i] + 3, b);
        for (int c = 0; c < 3; c++) {
            CHECK(isfinite(a[c]) && a[c] > 0);
            worst = fmax(worst, fabs(a[c] - b[c]) / b[c]);
        }
    }
    // Halving the cell changes the reference by 0.35 % at most here (measured); the tests' 4 cm reference is
    // therefore good to well under 1 %, against RSM errors of several %.
    printf("cornell reference: cell 4 cm vs 2 cm differ by %.2e at most\n", worst);
    CHECK(worst < 1e-2, "%g", worst);
    // The flux the box's surfaces reflect is the same at both resolutions.
    CHECK_REL(coarse.reflected_flux[0], fine.reflected_flux[0], 2e-3, 0);
    rsm_reference_finish(&coarse);
    rsm_reference_finish(&fine);
    rt_bvh_finish(&bvh);
    scene_free(&s);
}

int main(void)
{
    test_polygon();
    test_direct_and_flux();
    test_cornell_convergence();
    return check_report();
}
