// Scenes: the builder's shapes against closed forms, the loader's transform, winding, normal, triangulation and
// light conventions on small hand-made glTF files, content_hash and bounds, scene_open, and the committed
// scenes/*.gltf against the built-ins they were exported from. (Containers, URIs and escaping: test_scene_files.c.)
//
// `test_scene --export DIR` writes every built-in scene to DIR/<name>.gltf (overwriting): how scenes/ is made.
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "core/util.h"
#include "image/envmap.h"
#include "scene/build.h"
#include "scene/scene.h"

#define TMP BOUNCE_TEST_TMP "/test_scene"
#include "support/scene_bed.h"

// --- helpers -------------------------------------------------------------------------------------------------------


static vec3 pos(const scene *s, uint32_t v) { return v3_load(s->positions + 3 * (size_t)v); }
static vec3 nrm(const scene *s, uint32_t v) { return v3_load(s->normals + 3 * (size_t)v); }

static double surface_area(const scene *s, const scene_surface *f)
{
    double a = 0;
    for (uint32_t t = 0; t < f->index_count; t += 3) {
        const uint32_t *i = s->indices + f->first_index + t;
        vec3 p0 = pos(s, i[0]), p1 = pos(s, i[1]), p2 = pos(s, i[2]);
        double u[3] = {(double)p1.x - p0.x, (double)p1.y - p0.y, (double)p1.z - p0.z};
        double v[3] = {(double)p2.x - p0.x, (double)p2.y - p0.y, (double)p2.z - p0.z};
        double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        a += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    }
    return a;
}

// Fraction of a surface's triangles whose counter-clockwise face normal agrees with the sum of its vertex normals.
static double winding_agreement(const scene *s, const scene_surface *f)
{
    uint32_t agree = 0, n = 0;
    for (uint32_t t = 0; t < f->index_count; t += 3) {
        const uint32_t *i = s->indices + f->first_index + t;
        vec3 fn = v3_cross(v3_sub(pos(s, i[1]), pos(s, i[0])), v3_sub(pos(s, i[2]), pos(s, i[0])));
        if (v3_len(fn) == 0) continue;
        agree += v3_dot(fn, v3_add(v3_add(nrm(s, i[0]), nrm(s, i[1])), nrm(s, i[2]))) > 0;
        n++;
    }
    return n ? (double)agree / n : 0;
}


static void test_builder_shapes(void)
{
    scene_builder b;
    scene_builder_init(&b, "shapes");
    scene_material m = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    int mat = scene_builder_add_material(&b, &m);
    int quad = scene_builder_add_quad(&b, "quad", mat, v3(1, 2, 3), v3(2, 0, 0), v3(0, 0, -3), 3, 2);
    mat4 place = m4_mul(m4_translate(v3(5, 1, 0)), m4_rotate_axis(v3(1, 1, 0), 0.6f));
    int box = scene_builder_add_box(&b, "box", mat, place, v3(1, 2, 3));
    int mirrored = scene_builder_add_box(&b, "mirrored", mat, m4_mul(m4_translate(v3(-5, 0, 0)), m4_scale(v3(-1, 1, 1))), v3(1, 2, 3));
    int sphere = scene_builder_add_uv_sphere(&b, "sphere", mat, m4_translate(v3(0, 4, 0)), 0.7f, 48, 24);
    int torus = scene_builder_add_torus(&b, "torus", mat, m4_translate(v3(0, -4, 0)), 1.0f, 0.3f, 64, 32);
    int knot = scene_builder_add_torus_knot(&b, "knot", mat, m4_identity(), 2, 3, 0.25f, 0.1f, 256, 16);
    scene s;
    scene_builder_finish(&b, &s);
    check_safe(&s, "shapes");

    // Quad: area |u x v| = 6, every normal +Y, (3+1)(2+1) vertices, 2 x 3 x 2 triangles.
    const scene_surface *f = &s.surfaces[quad];
    CHECK_REL(surface_area(&s, f), 6.0, 1e-6, 0);
    CHECK(f->vertex_count == 12 && f->index_count == 36, "quad: %u vertices %u indices", f->vertex_count, f->index_count);
    bool up = true;
    for (uint32_t v = f->first_vertex; v < f->first_vertex + f->vertex_count; v++) up &= v3_dot(nrm(&s, v), v3(0, 1, 0)) > 0.999999f;
    CHECK(up, "quad normals");
    CHECK_NEAR(winding_agreement(&s, f), 1.0, 0);
    CHECK_NEAR(s.texcoords[2 * f->first_vertex + 1], 1.0, 0); // corner: s = 0, t = 0 -> v = 1 (glTF UV origin top-left)

    // Boxes: area 2 (ab + bc + ca) = 22; outward (face normals point away from the centre), also when mirrored.
    vec3 centres[2] = {v3(5, 1, 0), v3(-5, 0, 0)};
    int boxes[2] = {box, mirrored};
    for (int k = 0; k < 2; k++) {
        f = &s.surfaces[boxes[k]];
        CHECK_REL(surface_area(&s, f), 22.0, 1e-5, 0);
        CHECK_NEAR(winding_agreement(&s, f), 1.0, 0);
        bool out = true;
        for (uint32_t t = 0; t < f->index_count; t += 3) {
            const uint32_t *i = s.indices + f->first_index + t;
            vec3 c = v3_scale(v3_add(v3_add(pos(&s, i[0]), pos(&s, i[1])), pos(&s, i[2])), 1.0f / 3);
            vec3 fn = v3_cross(v3_sub(pos(&s, i[1]), pos(&s, i[0])), v3_sub(pos(&s, i[2]), pos(&s, i[0])));
            out &= v3_dot(fn, v3_sub(c, centres[k])) > 0;
        }
        CHECK(out, "box %d: a face points inwards", k);
    }

    // UV sphere: the polyhedron's exact area (scene_uv_sphere_area), within 1% of 4 pi r^2 at 48 x 24; normals are
    // (p - c) / r.
    f = &s.surfaces[sphere];
    double r = 0.7;
    CHECK_REL(surface_area(&s, f), scene_uv_sphere_area(r, 48, 24), 1e-5, 0);
    CHECK_REL(scene_uv_sphere_area(r, 48, 24), 4 * M_PI * r * r, 1e-2, 0);
    CHECK(fabs(scene_uv_sphere_area(r, 96, 48) - 4 * M_PI * r * r) < 0.3 * fabs(scene_uv_sphere_area(r, 48, 24) - 4 * M_PI * r * r),
          "sphere area converges like 1/n^2");
    CHECK(f->vertex_count == 49 * 25 && f->index_count == 3 * 2 * 48 * 23);
    double worst = 0;
    for (uint32_t v = f->first_vertex; v < f->first_vertex + f->vertex_count; v++)
        worst = fmax(worst, v3_len(v3_sub(nrm(&s, v), v3_scale(v3_sub(pos(&s, v), v3(0, 4, 0)), 1 / 0.7f))));
    CHECK(worst < 1e-5, "sphere normals off by %g", worst);
    CHECK_NEAR(winding_agreement(&s, f), 1.0, 0);

    // Torus: exact polyhedral area, within 1% of 4 pi^2 R r; normals point from the tube's centre circle.
    f = &s.surfaces[torus];
    CHECK_REL(surface_area(&s, f), scene_torus_area(1.0, 0.3, 64, 32), 1e-5, 0);
    CHECK_REL(scene_torus_area(1.0, 0.3, 64, 32), 4 * M_PI * M_PI * 0.3, 1e-2, 0);
    worst = 0;
    for (uint32_t v = f->first_vertex; v < f->first_vertex + f->vertex_count; v++) {
        vec3 p = v3_sub(pos(&s, v), v3(0, -4, 0));
        vec3 ring = v3_scale(v3_norm(v3(p.x, 0, p.z)), 1.0f);
        worst = fmax(worst, v3_len(v3_sub(nrm(&s, v), v3_scale(v3_sub(p, ring), 1 / 0.3f))));
    }
    CHECK(worst < 1e-5, "torus normals off by %g", worst);
    CHECK_NEAR(winding_agreement(&s, f), 1.0, 0);

    // Torus knot: a tube of radius rho around a curve of length L has area 2 pi rho L (the tube formula; the mesh
    // is within the polygon factor sin(pi/16)/(pi/16) = 0.9936 of it); the spine's length by fine sampling.
    f = &s.surfaces[knot];
    double len = 0;
    for (int i = 0; i < 100000; i++) {
        double t0 = 2 * M_PI * i / 100000, t1 = 2 * M_PI * (i + 1) / 100000;
        double a[3] = {0.25 * (2 + cos(3 * t0)) * cos(2 * t0), -0.25 * sin(3 * t0), 0.25 * (2 + cos(3 * t0)) * sin(2 * t0)};
        double c[3] = {0.25 * (2 + cos(3 * t1)) * cos(2 * t1), -0.25 * sin(3 * t1), 0.25 * (2 + cos(3 * t1)) * sin(2 * t1)};
        len += sqrt((a[0] - c[0]) * (a[0] - c[0]) + (a[1] - c[1]) * (a[1] - c[1]) + (a[2] - c[2]) * (a[2] - c[2]));
    }
    CHECK_REL(surface_area(&s, f), 2 * M_PI * 0.1 * len, 1.5e-2, 0);
    CHECK(f->vertex_count == 256 * 16 && f->index_count == 3 * 2 * 256 * 16);
    CHECK_NEAR(winding_agreement(&s, f), 1.0, 0);
    scene_free(&s);

    // A given normal under a non-uniform scale: the inverse transpose. Plane x + y = 0 has normal (1,1,0)/sqrt 2;
    // scaled by (2, 1, 1) it becomes the plane x/2 + y = 0, normal (1/2, 1, 0) normalised.
    scene_builder_init(&b, "normal");
    mat = scene_builder_add_material(&b, &m);
    float p[9] = {0, 0, 0, 1, -1, 0, 0, 0, 1}, n[9];
    for (int k = 0; k < 3; k++) n[3 * k] = n[3 * k + 1] = (float)M_SQRT1_2, n[3 * k + 2] = 0;
    uint32_t idx[3] = {0, 1, 2};
    scene_builder_add_mesh(&b, "plane", mat, p, n, NULL, 3, idx, 3, m4_scale(v3(2, 1, 1)));
    scene_builder_finish(&b, &s);
    vec3 want = v3_norm(v3(0.5f, 1, 0));
    CHECK(v3_len(v3_sub(nrm(&s, 0), want)) < 1e-6f, "inverse transpose: (%g %g %g)", s.normals[0], s.normals[1], s.normals[2]);
    scene_free(&s);
}

// --- loader conventions on small files ---------------------------------------------------------------------------------

// T R S (glTF: M = T * R * S) from an axis-angle rotation by Rodrigues' formula, independent of the loader's
// quaternion code.
static void trs_expected(const double t[3], const double axis[3], double angle, const double sc[3], double m[16])
{
    double l = sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    double k[3] = {axis[0] / l, axis[1] / l, axis[2] / l}, c = cos(angle), s = sin(angle);
    double K[3][3] = {{0, -k[2], k[1]}, {k[2], 0, -k[0]}, {-k[1], k[0], 0}};
    memset(m, 0, 16 * sizeof *m);
    for (int r = 0; r < 3; r++)
        for (int col = 0; col < 3; col++) {
            double R = (r == col ? c : 0) + s * K[r][col] + (1 - c) * k[r] * k[col];
            m[col * 4 + r] = R * sc[col];
        }
    m[12] = t[0], m[13] = t[1], m[14] = t[2], m[15] = 1;
}

static void test_trs_and_matrix(void)
{
    const double t[3] = {1, 2, 3}, axis[3] = {1, 2, 3}, angle = 0.7, sc[3] = {2, 3, 4};
    double m[16];
    trs_expected(t, axis, angle, sc, m);
    double l = sqrt(14.0), h = sin(angle / 2);
    char body[2048], mat[512] = "";
    for (int i = 0; i < 16; i++) snprintf(mat + strlen(mat), sizeof mat - strlen(mat), "%s%.17g", i ? "," : "", m[i]);
    snprintf(body, sizeof body,
             "\"scene\":0,\"scenes\":[{\"nodes\":[0,1,2]}],\"nodes\":["
             "{\"name\":\"trs\",\"mesh\":0,\"translation\":[1,2,3],\"rotation\":[%.17g,%.17g,%.17g,%.17g],\"scale\":[2,3,4]},"
             "{\"name\":\"matrix\",\"mesh\":0,\"matrix\":[%s]},"
             "{\"name\":\"parent\",\"translation\":[0,1,0],\"children\":[3]},"
             "{\"name\":\"child\",\"mesh\":0,\"rotation\":[0,0,0.70710678118654752,0.70710678118654752]}]",
             h / l, 2 * h / l, 3 * h / l, cos(angle / 2), mat);
    scene s;
    CHECK(load_tri_file("trs.gltf", body, &s) == BN_OK);
    if (s.surface_count != 3) return;
    check_safe(&s, "trs.gltf");
    CHECK(!strcmp(s.surfaces[0].name, "trs/tri#0") && !strcmp(s.surfaces[2].name, "child/tri#0"), "%s %s", s.surfaces[0].name,
          s.surfaces[2].name);
    double worst = 0;
    for (int v = 0; v < 3; v++) {
        const float *x = TRI_P + 3 * v;
        for (int k = 0; k < 3; k++) {
            double e = m[k] * x[0] + m[4 + k] * x[1] + m[8 + k] * x[2] + m[12 + k];
            worst = fmax(worst, fabs(s.positions[3 * v + k] - e));           // TRS node
            worst = fmax(worst, fabs(s.positions[3 * (3 + v) + k] - e));     // matrix node
        }
    }
    CHECK(worst < 1e-5, "TRS / matrix differ from T R S by %g", worst);
    // Hierarchy: child rotated 90 degrees about Z, parent moved up 1: (1,0,0) -> (0,1,0) -> (0,2,0).
    CHECK(v3_len(v3_sub(pos(&s, 7), v3(0, 2, 0))) < 1e-6f, "child vertex 1 at (%g %g %g)", pos(&s, 7).x, pos(&s, 7).y, pos(&s, 7).z);
    // Normals of a rotated, non-uniformly scaled triangle: still perpendicular to it, and unit.
    vec3 fn = v3_norm(v3_cross(v3_sub(pos(&s, 1), pos(&s, 0)), v3_sub(pos(&s, 2), pos(&s, 0))));
    CHECK(v3_dot(fn, nrm(&s, 0)) > 0.99999f, "normal by inverse transpose: dot %g", v3_dot(fn, nrm(&s, 0)));
    scene_free(&s);
}

static void test_negative_scale(void)
{
    scene s;
    CHECK(load_tri_file("mirror.gltf", "\"scene\":0,\"scenes\":[{\"nodes\":[0,1]}],\"nodes\":[{\"mesh\":0},"
                                       "{\"mesh\":0,\"scale\":[-1,1,1],\"translation\":[3,0,0]}]",
                        &s) == BN_OK);
    if (s.surface_count != 2) return;
    // Mirrored by x -> -x: the corners (1,0,0) and (0,1,0) would turn clockwise seen from +Z; two are swapped.
    CHECK(s.indices[0] == 0 && s.indices[1] == 1 && s.indices[2] == 2);
    CHECK(s.indices[3] == 3 && s.indices[4] == 5 && s.indices[5] == 4, "mirrored indices %u %u %u", s.indices[3], s.indices[4], s.indices[5]);
    CHECK_NEAR(winding_agreement(&s, &s.surfaces[1]), 1.0, 0);
    CHECK_NEAR(s.normals[3 * 3 + 2], 1.0, 1e-6); // inverse transpose of diag(-1,1,1) keeps +Z
    scene_free(&s);
}

// A file without normals: two triangles sharing the edge v0 v1. T1 = (v0, v1, v2) in the XY plane, |cross| = 1,
// normal +Z; T2 = (v0, v1, v3) with v3 = (0,0,-2), |cross| = 2, normal +Y. Area-weighted: v0 and v1 get
// (0, 2, 1)/sqrt 5, v2 +Z, v3 +Y.
static void test_normal_generation(void)
{
    float p[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, -2};
    uint16_t idx[6] = {0, 1, 2, 0, 1, 3};
    uint8_t buf[64] = {0};
    memcpy(buf, p, 48), memcpy(buf + 48, idx, 12);
    char *uri = base64_data_uri(buf, 60);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1}]}],"
             "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\",\"min\":[0,0,-2],\"max\":[1,1,0]},"
             "{\"bufferView\":1,\"componentType\":5123,\"count\":6,\"type\":\"SCALAR\"}],"
             "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48},{\"buffer\":0,\"byteOffset\":48,\"byteLength\":12}],"
             "\"buffers\":[{\"byteLength\":60,\"uri\":\"%s\"}]}",
             uri);
    free(uri);
    write_text(TMP "/tent.gltf", json);
    scene s;
    CHECK(scene_load(TMP "/tent.gltf", NULL, &s) == BN_OK);
    if (s.vertex_count != 4) return;
    vec3 e01 = v3_norm(v3(0, 2, 1));
    CHECK(v3_len(v3_sub(nrm(&s, 0), e01)) < 1e-6f && v3_len(v3_sub(nrm(&s, 1), e01)) < 1e-6f, "shared vertices (%g %g %g)",
          s.normals[0], s.normals[1], s.normals[2]);
    CHECK(v3_len(v3_sub(nrm(&s, 2), v3(0, 0, 1))) < 1e-6f && v3_len(v3_sub(nrm(&s, 3), v3(0, 1, 0))) < 1e-6f);
    scene_free(&s);

    // The same through the builder (normals = NULL) and scene_generate_normals on an existing surface.
    scene_builder b;
    scene_builder_init(&b, "tent");
    scene_material m = scene_material_diffuse("m", 1, 1, 1);
    int mat = scene_builder_add_material(&b, &m);
    uint32_t idx32[6] = {0, 1, 2, 0, 1, 3};
    scene_builder_add_mesh(&b, "tent", mat, p, NULL, NULL, 4, idx32, 6, m4_identity());
    scene_builder_finish(&b, &s);
    CHECK(v3_len(v3_sub(nrm(&s, 0), e01)) < 1e-6f);
    memset(s.normals, 0, 12 * sizeof(float));
    scene_generate_normals(&s, &s.surfaces[0]);
    CHECK(v3_len(v3_sub(nrm(&s, 1), e01)) < 1e-6f && v3_len(v3_sub(nrm(&s, 3), v3(0, 1, 0))) < 1e-6f);
    scene_free(&s);
}

// Strips and fans (glTF 2.0 spec 3.7.2.1): a strip 0 1 2 3 gives (0,1,2), (1,3,2); a fan 0 1 2 3 gives (1,2,0), (2,3,0).
static void test_strips_and_fans(void)
{
    float p[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0};
    uint8_t buf[48];
    memcpy(buf, p, 48);
    char *uri = base64_data_uri(buf, 48);
    char json[2048];
    snprintf(json, sizeof json,
             "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"mode\":5},{\"attributes\":{\"POSITION\":0},\"mode\":6},"
             "{\"attributes\":{\"POSITION\":0},\"mode\":1}]}],"
             "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":4,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0]}],"
             "\"bufferViews\":[{\"buffer\":0,\"byteLength\":48}],\"buffers\":[{\"byteLength\":48,\"uri\":\"%s\"}]}",
             uri);
    free(uri);
    write_text(TMP "/modes.gltf", json);
    scene s;
    CHECK(scene_load(TMP "/modes.gltf", NULL, &s) == BN_OK);
    if (s.surface_count != 2) return; // the lines primitive is skipped
    const uint32_t strip[6] = {0, 1, 2, 1, 3, 2}, fan[6] = {1, 2, 0, 2, 3, 0};
    bool ok = s.surfaces[0].index_count == 6 && s.surfaces[1].index_count == 6;
    for (int i = 0; i < 6 && ok; i++) ok &= s.indices[i] == strip[i] && s.indices[6 + i] == 4 + fan[i];
    CHECK(ok, "strip/fan triangulation");
    scene_free(&s);
}

static void test_lights_and_cameras(void)
{
    // A spot turned by -90 degrees about X points down (-Z -> -Y); a directional light under a parent turned by
    // +90 degrees about Y points along -X; a point light at its parent's translation plus its own.
    const char *body =
        "\"extensionsUsed\":[\"KHR_lights_punctual\"],"
        "\"extensions\":{\"KHR_lights_punctual\":{\"lights\":["
        "{\"name\":\"spot\",\"type\":\"spot\",\"color\":[1,0.5,0.25],\"intensity\":12.5,\"range\":7,"
        "\"spot\":{\"innerConeAngle\":0.25,\"outerConeAngle\":0.75}},"
        "{\"name\":\"sun\",\"type\":\"directional\",\"intensity\":3},"
        "{\"name\":\"bulb\",\"type\":\"point\",\"intensity\":40}]}},"
        "\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.5,\"znear\":0.1}}],"
        "\"scene\":0,\"scenes\":[{\"nodes\":[0,1,2,4]}],\"nodes\":["
        "{\"mesh\":0},"
        "{\"translation\":[1,2,3],\"rotation\":[-0.70710678118654752,0,0,0.70710678118654752],"
        "\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}},"
        "{\"rotation\":[0,0.70710678118654752,0,0.70710678118654752],\"translation\":[0,5,0],\"children\":[3]},"
        "{\"translation\":[1,0,0],\"extensions\":{\"KHR_lights_punctual\":{\"light\":1}},\"children\":[5]},"
        "{\"scale\":[2,2,2],\"translation\":[0,1,4],\"camera\":0},"
        "{\"translation\":[0,0,1],\"extensions\":{\"KHR_lights_punctual\":{\"light\":2}}}]";
    scene s;
    CHECK(load_tri_file("lights.gltf", body, &s) == BN_OK);
    if (s.light_count != 3 || s.camera_count != 1) return;
    check_safe(&s, "lights.gltf");
    const scene_light *spot = &s.lights[0], *sun = &s.lights[1], *bulb = &s.lights[2];
    CHECK(spot->type == SCENE_LIGHT_SPOT && !strcmp(spot->name, "spot"));
    CHECK(v3_len(v3_sub(v3_load(spot->direction), v3(0, -1, 0))) < 1e-6f, "spot direction (%g %g %g)", spot->direction[0],
          spot->direction[1], spot->direction[2]);
    CHECK(v3_len(v3_sub(v3_load(spot->position), v3(1, 2, 3))) < 1e-6f);
    CHECK_NEAR(spot->intensity, 12.5, 0);
    CHECK_NEAR(spot->range, 7, 0);
    CHECK_NEAR(spot->inner_cone, 0.25, 1e-7);
    CHECK_NEAR(spot->outer_cone, 0.75, 1e-7);
    CHECK_NEAR(spot->color[1], 0.5, 0);
    CHECK(sun->type == SCENE_LIGHT_DIRECTIONAL && sun->color[0] == 1 && sun->intensity == 3);
    CHECK(v3_len(v3_sub(v3_load(sun->direction), v3(-1, 0, 0))) < 1e-6f, "sun direction (%g %g %g)", sun->direction[0], sun->direction[1],
          sun->direction[2]);
    // Bulb: parent rotation R_y(90) maps the child offsets: (1,0,0) -> (0,0,-1), then (0,0,1) -> (1,0,0); plus (0,5,0).
    CHECK(bulb->type == SCENE_LIGHT_POINT && bulb->intensity == 40);
    CHECK(v3_len(v3_sub(v3_load(bulb->position), v3(1, 5, -1))) < 1e-6f, "bulb at (%g %g %g)", bulb->position[0], bulb->position[1],
          bulb->position[2]);
    // Camera: the node's scale removed, position kept, zfar 0 = infinite.
    const scene_camera *c = &s.cameras[0];
    CHECK(c->type == SCENE_CAMERA_PERSPECTIVE && c->yfov == 0.5f && c->zfar == 0);
    CHECK_NEAR(c->world_from_camera.m[0], 1, 1e-6);
    CHECK_NEAR(c->world_from_camera.m[10], 1, 1e-6);
    CHECK_NEAR(c->world_from_camera.m[13], 1, 1e-6);
    CHECK_NEAR(c->world_from_camera.m[14], 4, 1e-6);
    scene_free(&s);

    // Spot cones outside 0 <= inner < outer <= pi/2 and zfar <= znear are refused with one line.
    int before = log_error_count();
    CHECK(load_tri_file("badspot.gltf",
                        "\"extensions\":{\"KHR_lights_punctual\":{\"lights\":[{\"type\":\"spot\",\"spot\":{\"innerConeAngle\":0.5,"
                        "\"outerConeAngle\":0.4}}]}},\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]",
                        &s) == BN_EINPUT);
    CHECK(load_tri_file("badcam.gltf",
                        "\"cameras\":[{\"type\":\"perspective\",\"perspective\":{\"yfov\":0.5,\"znear\":1,\"zfar\":0.5}}],"
                        "\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]",
                        &s) == BN_EINPUT);
    CHECK(log_error_count() == before + 2);
}
static void test_hash_and_bounds(void)
{
    scene a, b;
    CHECK(scene_builtin("cornell", &a) == BN_OK && scene_builtin("cornell", &b) == BN_OK);
    CHECK(a.content_hash == b.content_hash, "the same scene built twice hashes alike");
    uint64_t h = a.content_hash;
    // The box is x in [-1, 1], y in [0, 2], z in [-1, 1].
    CHECK(a.bounds_min[0] == -1 && a.bounds_min[1] == 0 && a.bounds_min[2] == -1, "min %g %g %g", a.bounds_min[0], a.bounds_min[1],
          a.bounds_min[2]);
    CHECK(a.bounds_max[0] == 1 && a.bounds_max[1] == 2 && a.bounds_max[2] == 1);
    // Names, cameras and the environment do not change the hash; materials, geometry and lights do.
    snprintf(a.materials[0].name, sizeof a.materials[0].name, "renamed");
    snprintf(a.surfaces[0].name, sizeof a.surfaces[0].name, "renamed");
    a.cameras[0].yfov = 1.0f;
    snprintf(a.environment, sizeof a.environment, "white");
    scene_update_derived(&a);
    CHECK(a.content_hash == h, "names, cameras and environment must not change the hash");
    a.materials[1].base_color[0] = 0.5f;
    scene_update_derived(&a);
    CHECK(a.content_hash != h, "a material change must change the hash");
    a.materials[1].base_color[0] = b.materials[1].base_color[0];
    scene_update_derived(&a);
    CHECK(a.content_hash == h);
    a.materials[2].roughness = 0.5f;
    scene_update_derived(&a);
    CHECK(a.content_hash != h, "roughness");
    a.materials[2].roughness = 1;
    a.positions[4] += 1e-3f;
    scene_update_derived(&a);
    CHECK(a.content_hash != h, "geometry");
    a.positions[4] = b.positions[4];
    a.lights[0].intensity *= 2;
    scene_update_derived(&a);
    CHECK(a.content_hash != h, "lights");
    scene_free(&a), scene_free(&b);
}

static void test_builtins_and_open(void)
{
    const char *const *names = scene_builtin_names();
    int n = 0;
    for (; names[n]; n++) {
        scene s;
        CHECK(scene_builtin(names[n], &s) == BN_OK, "%s", names[n]);
        check_safe(&s, names[n]);
        CHECK(scene_builtin_description(names[n]) != NULL);
        printf("  built-in %-13s %5u vertices %5u triangles %u surfaces %u lights %u cameras env '%s'\n", names[n], s.vertex_count,
               s.index_count / 3, s.surface_count, s.light_count, s.camera_count, s.environment);
        scene_free(&s);
    }
    CHECK(n == 3 && !strcmp(names[0], SCENE_DEFAULT));
    scene s;
    CHECK(scene_open(NULL, NULL, &s) == BN_OK && !strcmp(s.name, "cornell"));
    scene_free(&s);
    int before = log_error_count();
    CHECK(scene_open("no-such-scene", NULL, &s) == BN_EINPUT && log_error_count() == before + 1);
    CHECK(scene_open("missing.gltf", NULL, &s) == BN_EINPUT && log_error_count() == before + 2);

    // cornell: the spot 2 cm under the ceiling's centre, pointing down, 20 cd: E = I / d^2 = 5.10 lux on the floor.
    CHECK(scene_builtin("cornell", &s) == BN_OK && s.light_count == 1);
    const scene_light *l = &s.lights[0];
    CHECK(l->type == SCENE_LIGHT_SPOT && l->direction[1] == -1 && l->position[1] == 1.98f);
    CHECK_NEAR(l->intensity / (l->position[1] * l->position[1]), 5.10, 0.01);
    CHECK_NEAR(l->inner_cone, 30 * M_PI / 180, 1e-6);
    CHECK_NEAR(l->outer_cone, 55 * M_PI / 180, 1e-6);
    CHECK(s.camera_count == 1 && s.cameras[0].yfov == (float)(40 * M_PI / 180));
    CHECK(scene_find_surface(&s, "floor") >= 0 && scene_find_surface(&s, "tall_box") >= 0 && scene_find_surface(&s, "ceiling") >= 0);
    scene_free(&s);
    // cornell-open: no ceiling; its sun travels opposite to the sky's sun direction (image/envmap.h).
    CHECK(scene_builtin("cornell-open", &s) == BN_OK && s.light_count == 1 && scene_find_surface(&s, "ceiling") < 0);
    vec3 to_sun;
    CHECK(envmap_sky_sun_direction(s.environment, &to_sun), "environment '%s' is a sky", s.environment);
    CHECK(v3_len(v3_add(v3_load(s.lights[0].direction), to_sun)) < 1e-6f, "sun direction vs sky");
    CHECK(s.lights[0].type == SCENE_LIGHT_DIRECTIONAL);
    CHECK(s.lights[0].intensity == (float)envmap_sky_default.illum, "the sun's 10 lux are the sky's default sun");
    scene_free(&s);
    // prt-object: 2k-8k vertices, no punctual lights, the default sky.
    CHECK(scene_builtin("prt-object", &s) == BN_OK && s.light_count == 0 && !strcmp(s.environment, "sky"));
    CHECK(s.vertex_count >= 2000 && s.vertex_count <= 8000, "%u vertices", s.vertex_count);
    CHECK(s.bounds_min[1] == 0, "on the ground");
    int knot = scene_find_surface(&s, "knot");
    CHECK(knot >= 0 && s.bounds_max[1] > 1.5f);
    scene_free(&s);
}

// --- the committed scenes/ against the built-ins --------------------------------------------------------------------------

static bool near_all(const float *a, const float *b, size_t n, double tol)
{
    for (size_t i = 0; i < n; i++)
        if (!(fabs((double)a[i] - b[i]) <= tol)) return false;
    return true;
}

static void compare_scenes(const scene *a, const scene *b, const char *what)
{
    CHECK(a->vertex_count == b->vertex_count && a->index_count == b->index_count && a->surface_count == b->surface_count &&
              a->material_count == b->material_count && a->light_count == b->light_count && a->camera_count == b->camera_count &&
              a->texture_count == b->texture_count,
          "%s: counts differ", what);
    if (a->vertex_count != b->vertex_count || a->index_count != b->index_count || a->surface_count != b->surface_count ||
        a->material_count != b->material_count || a->light_count != b->light_count || a->camera_count != b->camera_count)
        return;
    size_t nv = a->vertex_count;
    CHECK(near_all(a->positions, b->positions, 3 * nv, 1e-6) && near_all(a->normals, b->normals, 3 * nv, 1e-6) &&
              near_all(a->texcoords, b->texcoords, 2 * nv, 1e-6) && near_all(a->colors, b->colors, 4 * nv, 1e-6),
          "%s: vertex data differ", what);
    CHECK(!memcmp(a->indices, b->indices, a->index_count * sizeof *a->indices), "%s: indices differ", what);
    bool surf = true;
    for (uint32_t i = 0; i < a->surface_count; i++) {
        const scene_surface *x = &a->surfaces[i], *y = &b->surfaces[i];
        surf &= x->first_index == y->first_index && x->index_count == y->index_count && x->first_vertex == y->first_vertex &&
                x->vertex_count == y->vertex_count && x->material == y->material;
        surf &= scene_find_surface(b, x->name) == (int)i;
    }
    CHECK(surf, "%s: surfaces differ", what);
    bool mat = true;
    for (uint32_t i = 0; i < a->material_count; i++) {
        const scene_material *x = &a->materials[i], *y = &b->materials[i];
        mat &= !strcmp(x->name, y->name) && near_all(x->base_color, y->base_color, 4, 1e-6) && x->metallic == y->metallic &&
               x->roughness == y->roughness && near_all(x->emissive, y->emissive, 3, 1e-6 * fmax(1, x->emissive[0])) &&
               x->double_sided == y->double_sided && x->unlit == y->unlit && x->alpha_mode == y->alpha_mode &&
               x->base_color_texture == y->base_color_texture && x->emissive_texture == y->emissive_texture;
    }
    CHECK(mat, "%s: materials differ", what);
    bool lights = true;
    for (uint32_t i = 0; i < a->light_count; i++) {
        const scene_light *x = &a->lights[i], *y = &b->lights[i];
        lights &= !strcmp(x->name, y->name) && x->type == y->type && near_all(x->color, y->color, 3, 0) && x->intensity == y->intensity &&
                  near_all(x->position, y->position, 3, 1e-6) && near_all(x->direction, y->direction, 3, 1e-6) && x->range == y->range &&
                  fabsf(x->inner_cone - y->inner_cone) <= 1e-7f && fabsf(x->outer_cone - y->outer_cone) <= 1e-7f;
    }
    CHECK(lights, "%s: lights differ", what);
    bool cams = true;
    for (uint32_t i = 0; i < a->camera_count; i++) {
        const scene_camera *x = &a->cameras[i], *y = &b->cameras[i];
        cams &= !strcmp(x->name, y->name) && x->type == y->type && x->yfov == y->yfov && x->znear == y->znear && x->zfar == y->zfar &&
                x->aspect == y->aspect && near_all(x->world_from_camera.m, y->world_from_camera.m, 16, 1e-6);
    }
    CHECK(cams, "%s: cameras differ", what);
    CHECK(!strcmp(a->environment, b->environment), "%s: environment '%s' vs '%s'", what, a->environment, b->environment);
}

static void scenes_dir(char *out, size_t cap)
{
    // This file is <repo>/tests/test_scene.c (CMake compiles it by absolute path).
    char here[4096];
    path_dirname(__FILE__, here, sizeof here);
    snprintf(out, cap, "%s/../scenes", here);
}

static void test_committed_scenes(void)
{
    char dir[4200];
    scenes_dir(dir, sizeof dir);
    for (const char *const *n = scene_builtin_names(); *n; n++) {
        char path[4400];
        snprintf(path, sizeof path, "%s/%s.gltf", dir, *n);
        scene built, loaded;
        CHECK(scene_builtin(*n, &built) == BN_OK);
        bn_result r = scene_load(path, NULL, &loaded);
        CHECK(r == BN_OK, "%s does not load (regenerate with test_scene --export scenes)", path);
        if (r) {
            scene_free(&built);
            continue;
        }
        check_safe(&loaded, path);
        compare_scenes(&built, &loaded, path);
        scene_free(&built), scene_free(&loaded);
    }
    // The writer round trip on a scene that uses what the built-ins do not: emission > 1, unlit, double-sided,
    // alpha modes, vertex colours, a texture, an orthographic camera.
    scene_builder b;
    scene_builder_init(&b, "roundtrip");
    scene_material m = scene_material_diffuse("glow", 0.2f, 0.3f, 0.4f);
    m.emissive[0] = 17, m.emissive[1] = 12, m.emissive[2] = 4;
    m.double_sided = true;
    m.alpha_mode = SCENE_ALPHA_MASK, m.alpha_cutoff = 0.25f;
    int g = scene_builder_add_material(&b, &m);
    scene_material u = scene_material_diffuse("flat", 1, 0.5f, 0);
    u.unlit = true, u.alpha_mode = SCENE_ALPHA_BLEND;
    int f = scene_builder_add_material(&b, &u);
    scene_builder_add_uv_sphere(&b, "ball", g, m4_identity(), 1, 12, 6);
    scene_builder_add_torus(&b, "ring", f, m4_translate(v3(3, 0, 0)), 1, 0.25f, 12, 6);
    scene_light pl = scene_light_point("p", v3(1, 2, 3), 7, v3(1, 0.9f, 0.8f));
    pl.range = 9;
    scene_builder_add_light(&b, &pl);
    scene_camera cam = scene_camera_look_at("ortho", v3(0, 5, 5), v3(0, 0, 0), v3(0, 1, 0), 0.5f, 0.1f, 30);
    cam.type = SCENE_CAMERA_ORTHOGRAPHIC, cam.xmag = 4, cam.ymag = 3, cam.yfov = 0;
    scene_builder_add_camera(&b, &cam);
    scene a;
    scene_builder_finish(&b, &a);
    a.colors[5] = 0.25f;
    a.texture_count = 1;
    a.textures = calloc(1, sizeof *a.textures);
    a.textures[0].width = 3, a.textures[0].height = 2, a.textures[0].rgba8 = malloc(24);
    for (int i = 0; i < 24; i++) a.textures[0].rgba8[i] = (uint8_t)(i * 10);
    a.textures[0].wrap_s = SCENE_WRAP_CLAMP, a.textures[0].nearest = true;
    a.materials[1].base_color_texture = 0;
    scene_update_derived(&a);
    CHECK(scene_write_gltf(&a, TMP "/roundtrip.gltf", true) == BN_OK);
    scene c;
    CHECK(scene_load(TMP "/roundtrip.gltf", NULL, &c) == BN_OK);
    if (c.vertex_count) {
        compare_scenes(&a, &c, "roundtrip");
        CHECK(c.texture_count == 1 && c.textures[0].width == 3 && !memcmp(c.textures[0].rgba8, a.textures[0].rgba8, 24) &&
                  c.textures[0].wrap_s == SCENE_WRAP_CLAMP && c.textures[0].nearest,
              "texture round trip");
        CHECK_NEAR(c.materials[0].alpha_cutoff, 0.25, 0);
        CHECK_NEAR(c.cameras[0].xmag, 4, 0);
        scene_free(&c);
    }
    // Existing files are not overwritten unless asked.
    int before = log_error_count();
    CHECK(scene_write_gltf(&a, TMP "/roundtrip.gltf", false) == BN_EINPUT && log_error_count() == before + 1);
    scene_free(&a);
}

static int export_scenes(const char *dir)
{
    for (const char *const *n = scene_builtin_names(); *n; n++) {
        char path[4096];
        snprintf(path, sizeof path, "%s/%s.gltf", dir, *n);
        scene s;
        if (scene_builtin(*n, &s) || scene_write_gltf(&s, path, true)) return 2;
        printf("wrote %s\n", path);
        scene_free(&s);
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 3 && !strcmp(argv[1], "--export")) return export_scenes(argv[2]);
    mkdirs(BOUNCE_TEST_TMP);
    mkdirs(TMP);
    test_builder_shapes();
    test_trs_and_matrix();
    test_negative_scale();
    test_normal_generation();
    test_strips_and_fans();
    test_lights_and_cameras();
    test_hash_and_bounds();
    test_builtins_and_open();
    test_committed_scenes();
    return check_report();
}
