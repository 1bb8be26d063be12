// The full glTF metallic-roughness material in the loader (issue 13): tangent generation against its closed form on
// synthetic quads (plain and mirrored UVs), the KHR_texture_transform closed form, scene_check on the new fields;
// and (test_gltf_pbr_shared) the Khronos PBR samples in ../shared/data/gltf-pbr: fields parsed as in the files,
// generated tangents against the files' own TANGENT, handedness on NormalTangentMirrorTest's mirrored UVs.
#include <stdint.h>
#include <string.h>

#include "check.h"
#include "scene/build.h"
#include "scene/scene.h"
#include "scene/tangent.h"

static void check_safe(const scene *s, const char *what)
{
    char why[256] = "";
    CHECK(scene_check(s, why, sizeof why), "%s: %s", what, why);
}

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static void cross3(const double a[3], const double b[3], double c[3])
{
    c[0] = a[1] * b[2] - a[2] * b[1], c[1] = a[2] * b[0] - a[0] * b[2], c[2] = a[0] * b[1] - a[1] * b[0];
}
static void normalize3(double a[3])
{
    double l = sqrt(dot3(a, a));
    for (int k = 0; k < 3; k++) a[k] /= l;
}

// A grid of (g+1)^2 vertices in the plane z = 0 whose UVs map affinely: P(u, v) = u A + v B, so that
// dP/du = A and dP/dv = B exactly, on every triangle (A x B along +z: counter-clockwise seen from +z when the
// UV orientation is positive). `mirror_right`: the right half's u runs backwards (u = 1 - u), as mirrored UVs do.
typedef struct grid {
    float pos[3 * 64], nrm[3 * 64], uv[2 * 64], tan[4 * 128];
    uint32_t idx[6 * 49];
    uint32_t n, index_count;
} grid;

static void make_grid(grid *g, const double A[3], const double B[3], int cells)
{
    memset(g, 0, sizeof *g);
    int side = cells + 1;
    for (int j = 0; j < side; j++)
        for (int i = 0; i < side; i++) {
            int v = j * side + i;
            double u = (double)i / cells, w = (double)j / cells;
            for (int k = 0; k < 3; k++) g->pos[3 * v + k] = (float)(u * A[k] + w * B[k]);
            g->nrm[3 * v + 2] = 1;
            g->uv[2 * v] = (float)u, g->uv[2 * v + 1] = (float)w;
        }
    g->n = (uint32_t)(side * side);
    for (int j = 0; j < cells; j++)
        for (int i = 0; i < cells; i++) {
            uint32_t a = (uint32_t)(j * side + i), b = a + 1, c = a + (uint32_t)side, d = c + 1;
            uint32_t *t = g->idx + g->index_count;
            t[0] = a, t[1] = b, t[2] = d, t[3] = a, t[4] = d, t[5] = c;
            g->index_count += 6;
        }
}

// glTF's frame: bitangent = w cross(N, T) must point along -dP/dv (tangent.h, step 4); T along dP/du projected.
static void check_frame(const float *t, const float *n, const double dpdu[3], const double dpdv[3], const char *what)
{
    double T[3] = {t[0], t[1], t[2]}, N[3] = {n[0], n[1], n[2]}, U[3] = {dpdu[0], dpdu[1], dpdu[2]}, V[3], Bt[3];
    double d = dot3(U, N);
    for (int k = 0; k < 3; k++) U[k] -= d * N[k];
    normalize3(U);
    cross3(N, T, Bt);
    for (int k = 0; k < 3; k++) Bt[k] *= t[3], V[k] = -dpdv[k];
    normalize3(V);
    // float storage of unit vectors: 1e-6 relative, so 1e-5 on the cosine is several ulps of margin.
    CHECK(dot3(T, U) > 1 - 1e-5, "%s: tangent . dP/du = %.7f", what, dot3(T, U));
    CHECK(dot3(Bt, V) > 0, "%s: bitangent points along +dP/dv (w = %g)", what, t[3]);
}

static void test_tangents_closed_form(void)
{
    // A skewed, scaled UV map: dP/du = A = (2, 0.5, 0), dP/dv = B = (0.3, -1.5, 0); A x B = (0, 0, -3.15): the
    // mapping is mirrored with respect to +z. Orthonormal-UV case too.
    const double As[2][3] = {{2, 0.5, 0}, {1, 0, 0}}, Bs[2][3] = {{0.3, -1.5, 0}, {0, 1, 0}};
    for (int c = 0; c < 2; c++) {
        grid g;
        make_grid(&g, As[c], Bs[c], 3);
        uint32_t *dup = NULL;
        uint32_t extra = scene_tangent_split(g.uv, g.idx, g.index_count, 0, g.n, &dup);
        CHECK(extra == 0 && !dup, "one orientation: no split (%u)", extra);
        CHECK(scene_tangents_generate(g.pos, g.nrm, g.uv, g.idx, g.index_count, 0, g.n, g.tan));
        for (uint32_t v = 0; v < g.n; v++) check_frame(g.tan + 4 * v, g.nrm + 3 * v, As[c], Bs[c], c ? "unit quad" : "skewed quad");
        // Closed form of the handedness: w = -sign((A x B) . N) (bitangent along -B).
        double AB[3], N[3] = {0, 0, 1};
        cross3(As[c], Bs[c], AB);
        float w = dot3(AB, N) > 0 ? -1.0f : 1.0f;
        bool all = true;
        for (uint32_t v = 0; v < g.n; v++) all = all && g.tan[4 * v + 3] == w;
        CHECK(all, "handedness is -sign((dP/du x dP/dv) . N) = %g everywhere", w);
    }
}

// Mirrored UVs: a 2-cell-wide strip whose right column has u mirrored (u = 2 - x), so the middle column of vertices
// is shared by triangles of both orientations: it must be split, and each side gets its own handedness.
static void test_tangents_mirrored(void)
{
    grid g;
    const double A[3] = {1, 0, 0}, B[3] = {0, 1, 0};
    make_grid(&g, A, B, 2); // 3 x 3 vertices, x = u in [0, 1]
    for (uint32_t v = 0; v < g.n; v++) {
        double x = g.pos[3 * v];
        g.uv[2 * v] = (float)(x <= 0.5 ? x : 1.0 - x); // mirrored about x = 0.5
    }
    uint32_t *dup = NULL;
    uint32_t extra = scene_tangent_split(g.uv, g.idx, g.index_count, 0, g.n, &dup);
    CHECK(extra == 3, "the 3 vertices on the mirror line are split (%u)", extra);
    for (uint32_t k = 0; k < extra && dup; k++) {
        uint32_t v = g.n + k, s = dup[k];
        memcpy(g.pos + 3 * v, g.pos + 3 * s, 12), memcpy(g.nrm + 3 * v, g.nrm + 3 * s, 12), memcpy(g.uv + 2 * v, g.uv + 2 * s, 8);
        CHECK(fabsf(g.pos[3 * s] - 0.5f) < 1e-6f, "split vertex %u lies on the mirror line", s);
    }
    free(dup);
    uint32_t n = g.n + extra;
    CHECK(scene_tangents_generate(g.pos, g.nrm, g.uv, g.idx, g.index_count, 0, n, g.tan));
    // Every triangle's corners carry that triangle's frame: dP/du = +x on the left, -x on the right.
    for (uint32_t t = 0; t < g.index_count; t += 3) {
        const uint32_t *tri = g.idx + t;
        int o = scene_uv_orientation(g.uv + 2 * tri[0], g.uv + 2 * tri[1], g.uv + 2 * tri[2]);
        double cx = (g.pos[3 * tri[0]] + g.pos[3 * tri[1]] + g.pos[3 * tri[2]]) / 3;
        CHECK(o == (cx < 0.5 ? 1 : -1), "triangle %u orientation %d", t / 3, o);
        const double U[3] = {cx < 0.5 ? 1 : -1, 0, 0};
        for (int c = 0; c < 3; c++) check_frame(g.tan + 4 * tri[c], g.nrm + 3 * tri[c], U, B, cx < 0.5 ? "left" : "mirrored right");
    }
}

static void test_uv_transform(void)
{
    // KHR_texture_transform's closed form (tangent.h's matrix, evaluated by hand): offset (0.5, 0), rotation pi/2,
    // scale (2, 3) at uv (0.25, 0.5): u' = cos*2*0.25 + sin*3*0.5 + 0.5 = 2.0, v' = -sin*2*0.25 + cos*3*0.5 = -0.5.
    scene_uv_transform t = {.texcoord = 0, .offset = {0.5f, 0}, .rotation = (float)(M_PI / 2), .scale = {2, 3}};
    float uv0[2] = {0.25f, 0.5f}, uv1[2] = {0.75f, 0.125f}, out[2];
    scene_uv_apply(&t, uv0, uv1, out);
    CHECK_NEAR(out[0], 2.0, 1e-6);
    CHECK_NEAR(out[1], -0.5, 1e-6);
    t.texcoord = 1; // the second set: (0.75, 0.125) -> u' = 0.375 + 0.5, v' = -1.5
    scene_uv_apply(&t, uv0, uv1, out);
    CHECK_NEAR(out[0], 0.875, 1e-6);
    CHECK_NEAR(out[1], -1.5, 1e-6);
    scene_uv_transform id = scene_uv_identity();
    CHECK(scene_uv_is_identity(&id) && !scene_uv_is_identity(&t));
    scene_uv_apply(&id, uv0, uv1, out);
    CHECK(out[0] == uv0[0] && out[1] == uv0[1], "identity");
}

// scene_check refuses what a renderer could not rely on.
static void test_scene_check(void)
{
    scene_builder b;
    scene_builder_init(&b, "check");
    scene_material m = scene_material_diffuse("m", 0.5f, 0.5f, 0.5f);
    int mi = scene_builder_add_material(&b, &m);
    scene_builder_add_quad(&b, "q", mi, v3(0, 0, 0), v3(1, 0, 0), v3(0, 1, 0), 1, 1);
    scene s;
    scene_builder_finish(&b, &s);
    check_safe(&s, "built quad");
    scene_material keep = s.materials[0];
    s.materials[0].uv[SCENE_TEX_OCCLUSION].texcoord = 2;
    CHECK(!scene_check(&s, NULL, 0), "TEXCOORD_2 refused");
    s.materials[0] = keep;
    s.materials[0].occlusion_strength = 1.5f;
    CHECK(!scene_check(&s, NULL, 0), "occlusion strength > 1 refused");
    s.materials[0] = keep;
    s.materials[0].anisotropy_strength = 0.5f;
    CHECK(!scene_check(&s, NULL, 0), "anisotropy without tangents refused");
    s.materials[0] = keep;
    s.materials[0].uv[SCENE_TEX_BASE_COLOR].rotation = NAN;
    CHECK(!scene_check(&s, NULL, 0), "non-finite transform refused");
    s.materials[0] = keep;
    s.tangents = calloc(4 * (size_t)s.vertex_count, sizeof *s.tangents);
    for (uint32_t v = 0; v < s.vertex_count; v++) s.tangents[4 * v] = 1, s.tangents[4 * v + 3] = 1;
    check_safe(&s, "quad with +x tangents");
    s.tangents[3] = 0;
    CHECK(!scene_check(&s, NULL, 0), "handedness 0 refused");
    s.tangents[3] = -1, s.tangents[0] = 0, s.tangents[2] = 1; // along the normal
    CHECK(!scene_check(&s, NULL, 0), "tangent along the normal refused");
    scene_free(&s);
}

// ---- the shared PBR samples -----------------------------------------------------------------------------------

static bool load(const char *rel, scene *s)
{
    const char *path = test_shared_or_skip(rel);
    char err[512] = "";
    scene_load_opts o = {.error = err, .error_cap = sizeof err};
    bn_result r = scene_load(path, &o, s);
    CHECK(r == BN_OK, "%s: %s", rel, err);
    if (r) return false;
    check_safe(s, rel);
    CHECK(s->tangents && s->texcoords1, "%s: a loaded scene has tangents and a second UV set", rel);
    return true;
}

static const scene_material *material(const scene *s, const char *name)
{
    for (uint32_t i = 0; i < s->material_count; i++)
        if (!strcmp(s->materials[i].name, name)) return &s->materials[i];
    CHECK(false, "no material '%s'", name);
    return &s->materials[0];
}

static void helmet(void)
{
    scene s;
    if (!load("gltf-pbr/DamagedHelmet/glTF-Binary/DamagedHelmet.glb", &s)) return;
    CHECK(s.material_count == 1);
    const scene_material *m = &s.materials[0];
    for (int k = 0; k < SCENE_TEX_COUNT; k++) {
        int t = scene_material_texture(m, (scene_texture_slot)k);
        if (k == SCENE_TEX_ANISOTROPY) CHECK(t == -1, "no anisotropy texture");
        else CHECK(t >= 0 && m->uv[k].texcoord == 0 && scene_uv_is_identity(&m->uv[k]), "%s texture %d", scene_texture_slot_name(k), t);
    }
    CHECK(m->normal_scale == 1 && m->occlusion_strength == 1 && !m->ignored[0]);
    CHECK(!scene_has_own_light(&s), "the helmet's textured emission does not light the scene");
    scene_free(&s);
}

// Generated tangents against the file's own (NormalTangentMirrorTest ships TANGENT, written by Blender's MikkTSpace
// exporter): the loaded scene carries the file's; the generator runs on the same vertices (without splitting, so
// vertices where mirrored UVs meet, whose file tangents belong to one side only, are left out of the comparison).
static void tangents_against_file(void)
{
    scene s;
    if (!load("gltf-pbr/NormalTangentMirrorTest/glTF/NormalTangentMirrorTest.gltf", &s)) return;
    const scene_surface *f = &s.surfaces[0];
    uint32_t *idx = malloc((size_t)f->index_count * sizeof *idx), *dup = NULL;
    float *gen = malloc((size_t)f->vertex_count * 4 * sizeof *gen);
    uint8_t *mixed = calloc(f->vertex_count, 1);
    memcpy(idx, s.indices + f->first_index, (size_t)f->index_count * sizeof *idx);
    uint32_t extra = scene_tangent_split(s.texcoords, idx, f->index_count, f->first_vertex, f->vertex_count, &dup);
    for (uint32_t k = 0; k < extra; k++) mixed[dup[k] - f->first_vertex] = 1;
    CHECK(scene_tangents_generate(s.positions, s.normals, s.texcoords, s.indices + f->first_index, f->index_count, f->first_vertex,
                                  f->vertex_count, gen));
    uint32_t compared = 0, same_w = 0, within_10deg = 0, within_1deg = 0;
    for (uint32_t v = 0; v < f->vertex_count; v++) {
        if (mixed[v]) continue;
        const float *a = s.tangents + 4 * (size_t)(f->first_vertex + v), *b = gen + 4 * (size_t)v;
        double c = (double)a[0] * b[0] + (double)a[1] * b[1] + (double)a[2] * b[2];
        compared++;
        same_w += a[3] == b[3];
        within_10deg += c > cos(10 * M_PI / 180);
        within_1deg += c > cos(1 * M_PI / 180);
    }
    printf("NormalTangentMirrorTest: %u vertices compared (%u on mirror seams left out): handedness equal at %.2f %%, "
           "tangent within 1 deg at %.2f %%, within 10 deg at %.2f %%\n",
           compared, extra, 100.0 * same_w / compared, 100.0 * within_1deg / compared, 100.0 * within_10deg / compared);
    // The handedness is a sign: it must agree everywhere. The direction may differ where an exporter welded
    // vertices that the file stores apart (tangent.h: corners are grouped by index); on this file none are (all
    // 2770 measured within 1 degree), and 99 % within 1 degree leaves room for a re-export, not for a wrong frame.
    CHECK(same_w == compared, "handedness differs at %u of %u vertices", compared - same_w, compared);
    CHECK(within_1deg >= 0.99 * compared, "only %u of %u tangents within 1 degree", within_1deg, compared);
    uint32_t mirrored = 0;
    for (uint32_t v = 0; v < f->vertex_count; v++) mirrored += s.tangents[4 * (size_t)(f->first_vertex + v) + 3] > 0;
    CHECK(mirrored > 0 && mirrored < f->vertex_count, "both handednesses present (%u of %u with w = +1)", mirrored, f->vertex_count);
    free(idx), free(dup), free(gen), free(mixed);
    scene_free(&s);
}

// Each tile of TextureTransformTest: the parsed transform, and the transformed UV at every vertex of the tile
// equal to the extension's matrix product T * R * S evaluated as 3x3 matrices (not scene_uv_apply's expanded form).
static void texture_transform(void)
{
    scene s;
    if (!load("gltf-pbr/TextureTransformTest/glTF/TextureTransformTest.gltf", &s)) return;
    static const struct { const char *name; float ox, oy, r, sx, sy; } tiles[] = {
        {"Offset U", 0.5f, 0, 0, 1, 1},      {"Offset V", 0, 0.5f, 0, 1, 1},    {"Offset UV", 0.5f, 0.5f, 0, 1, 1},
        {"Rotation", 0, 0, 0.39269908f, 1, 1}, {"Scale", 0, 0, 0, 1.5f, 1.5f}, {"All", -0.2f, -0.1f, 0.3f, 1.5f, 1.5f},
    };
    for (size_t i = 0; i < sizeof tiles / sizeof *tiles; i++) {
        const scene_material *m = material(&s, tiles[i].name);
        const scene_uv_transform *u = &m->uv[SCENE_TEX_BASE_COLOR];
        CHECK(u->offset[0] == tiles[i].ox && u->offset[1] == tiles[i].oy && fabsf(u->rotation - tiles[i].r) < 1e-7f &&
                  u->scale[0] == tiles[i].sx && u->scale[1] == tiles[i].sy && u->texcoord == 0,
              "%s: transform as in the file", tiles[i].name);
        double c = cos(tiles[i].r), sn = sin(tiles[i].r);
        double T[9] = {1, 0, tiles[i].ox, 0, 1, tiles[i].oy, 0, 0, 1}, R[9] = {c, sn, 0, -sn, c, 0, 0, 0, 1},
               S[9] = {tiles[i].sx, 0, 0, 0, tiles[i].sy, 0, 0, 0, 1}, TR[9], M[9];
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++) {
                TR[3 * r + k] = T[3 * r] * R[k] + T[3 * r + 1] * R[3 + k] + T[3 * r + 2] * R[6 + k];
            }
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++) M[3 * r + k] = TR[3 * r] * S[k] + TR[3 * r + 1] * S[3 + k] + TR[3 * r + 2] * S[6 + k];
        uint32_t checked = 0;
        double worst = 0;
        for (uint32_t f = 0; f < s.surface_count; f++) {
            if (&s.materials[s.surfaces[f].material] != m) continue;
            for (uint32_t v = s.surfaces[f].first_vertex; v < s.surfaces[f].first_vertex + s.surfaces[f].vertex_count; v++) {
                const float *uv = s.texcoords + 2 * (size_t)v;
                float out[2];
                scene_uv_apply(u, uv, s.texcoords1 + 2 * (size_t)v, out);
                double eu = M[0] * uv[0] + M[1] * uv[1] + M[2], ev = M[3] * uv[0] + M[4] * uv[1] + M[5];
                worst = fmax(worst, fmax(fabs(out[0] - eu), fabs(out[1] - ev)));
                checked++;
            }
        }
        // float evaluation of UVs of magnitude <= ~3: a few ulps (1e-6) of error.
        CHECK(checked >= 4 && worst < 2e-6, "%s: %u vertices, worst |uv' - closed form| = %.3g", tiles[i].name, checked, worst);
    }
    CHECK(!s.ignored_extensions[0], "KHR_texture_transform is not ignored: '%s'", s.ignored_extensions);
    scene_free(&s);
}

static void alpha_modes(void)
{
    scene s;
    if (!load("gltf-pbr/AlphaBlendModeTest/glTF/AlphaBlendModeTest.gltf", &s)) return;
    CHECK(material(&s, "MatBlend")->alpha_mode == SCENE_ALPHA_BLEND);
    CHECK(material(&s, "MatOpaque")->alpha_mode == SCENE_ALPHA_OPAQUE);
    const scene_material *c25 = material(&s, "MatCutoff25"), *c75 = material(&s, "MatCutoff75"), *cd = material(&s, "MatCutoffDefault");
    CHECK(c25->alpha_mode == SCENE_ALPHA_MASK && c25->alpha_cutoff == 0.25f);
    CHECK(c75->alpha_mode == SCENE_ALPHA_MASK && c75->alpha_cutoff == 0.75f);
    CHECK(cd->alpha_mode == SCENE_ALPHA_MASK && cd->alpha_cutoff == 0.5f, "default cutoff 0.5");
    const scene_material *bed = material(&s, "MatBed"); // one ORM image for occlusion and metallic-roughness
    CHECK(bed->normal_texture >= 0 && bed->occlusion_texture >= 0 && bed->occlusion_texture == bed->metallic_roughness_texture);
    scene_free(&s);
}

static void anisotropy(void)
{
    scene s;
    if (!load("gltf-pbr/AnisotropyRotationTest/glTF/AnisotropyRotationTest.gltf", &s)) return;
    const scene_material *a = material(&s, "Aniso Tangents"), *b = material(&s, "Aniso Tan + Rotation"),
                         *c = material(&s, "Aniso Tan + Texture"), *d = material(&s, "Aniso Tan + Rotation + Texture");
    CHECK(a->anisotropy_strength == 0.5f && a->anisotropy_rotation == 0 && a->anisotropy_texture == -1);
    CHECK(b->anisotropy_strength == 0.5f && b->anisotropy_rotation == (float)0.523598775598 && b->anisotropy_texture == -1);
    CHECK(c->anisotropy_texture >= 0 && c->anisotropy_rotation == 0);
    CHECK(d->anisotropy_texture >= 0 && d->anisotropy_rotation == (float)0.349065850398866);
    CHECK(strstr(a->extensions, "KHR_materials_anisotropy") != NULL, "extensions '%s'", a->extensions);
    CHECK(material(&s, "Label Mat")->anisotropy_strength == 0 && !s.ignored_extensions[0]);
    scene_free(&s);
}

static void environment_and_lamp(void)
{
    scene s;
    if (load("gltf-pbr/EnvironmentTest/glTF/EnvironmentTest.gltf", &s)) {
        CHECK(s.material_count == 3 && s.camera_count >= 1 && !scene_has_own_light(&s));
        scene_free(&s);
    }
    if (load("gltf-pbr/LightsPunctualLamp/glTF/LightsPunctualLamp.gltf", &s)) {
        CHECK(s.light_count == 5 && scene_has_own_light(&s));
        CHECK(!strcmp(s.ignored_extensions, "KHR_materials_transmission"), "ignored '%s'", s.ignored_extensions);
        bool named = false;
        for (uint32_t i = 0; i < s.material_count; i++) named = named || strstr(s.materials[i].ignored, "KHR_materials_transmission");
        CHECK(named, "the material with transmission names it as ignored");
        scene_free(&s);
    }
}

static void test_gltf_pbr_samples(void)
{
    test_shared_or_skip("gltf-pbr");
    helmet();
    tangents_against_file();
    texture_transform();
    alpha_modes();
    anisotropy();
    environment_and_lamp();
}

int main(int argc, char **argv)
{
    if (test_shared_part(argc, argv)) {
        test_gltf_pbr_samples();
        return check_report();
    }
    test_tangents_closed_form();
    test_tangents_mirrored();
    test_uv_transform();
    test_scene_check();
    return check_report();
}
