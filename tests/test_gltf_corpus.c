// The glTF loader against the glTF-Validator's test corpus (../shared/data/bad_gltf, 372 files, most of them
// invalid on purpose) and the Khronos sample models (../shared/data/gltf).
//
// Every corpus file must either load into a scene that is safe to render (check_scene_safe) or be refused with
// exactly one error line. The validator's report beside each file says which errors it contains: files with
// errors that would make the scene unsafe as written (out-of-range indices, node loops, views past their buffer,
// zfar <= znear, ...) must be refused; files the validator finds no error in must load unless they need
// something this loader does not do (an unsupported required extension, or nothing to draw).
// The sample models are checked for what each exercises. Built a second time with ASan + UBSan
// (test_gltf_corpus_asan, tests/CMakeLists.txt).
#include <dirent.h>
#include <stdint.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "core/util.h"
#include "image/image.h"
#include "scene/scene.h"

// The invariants a renderer relies on: scene_check() (scene.h).
static void check_scene_safe(const scene *s, const char *path)
{
    char why[256] = "";
    CHECK(scene_check(s, why, sizeof why), "%s: unsafe scene: %s", path, why);
}

// --- the corpus -------------------------------------------------------------------------------------------------

typedef struct file_list {
    char **paths;
    int count, cap;
} file_list;

static void list_files(const char *dir, file_list *out)
{
    DIR *d = opendir(dir);
    if (!d) return;
    struct dirent *e;
    while ((e = readdir(d))) {
        if (e->d_name[0] == '.') continue;
        char p[4096];
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        struct stat st;
        if (stat(p, &st) != 0) continue;
        if (S_ISDIR(st.st_mode)) list_files(p, out);
        else if (path_has_extension(p, ".gltf") || path_has_extension(p, ".glb")) {
            if (out->count == out->cap) out->cap = out->cap * 2 + 64, out->paths = realloc(out->paths, (size_t)out->cap * sizeof *out->paths);
            out->paths[out->count++] = strdup(p);
        }
    }
    closedir(d);
}

static int cmp_str(const void *a, const void *b) { return strcmp(*(char *const *)a, *(char *const *)b); }

// Error codes (severity 0) of the validator's report, as one string " CODE@pointer CODE@pointer ".
static char *report_errors(const char *path, int *num_errors)
{
    char rp[4200];
    snprintf(rp, sizeof rp, "%s.report.json", path);
    uint8_t *data;
    size_t size;
    *num_errors = -1;
    if (file_read_all(rp, 1 << 24, &data, &size)) return NULL;
    const char *p = strstr((char *)data, "\"numErrors\":");
    if (p) *num_errors = atoi(p + 12);
    size_t cap = size + 2, n = 0;
    char *out = calloc(cap, 1);
    out[n++] = ' ';
    // Messages are objects with "code", "message", "severity", "pointer" (in that order in these reports).
    for (const char *c = strstr((char *)data, "\"code\":"); c; c = strstr(c + 1, "\"code\":")) {
        const char *q = strchr(c + 7, '"');
        const char *qe = q ? strchr(q + 1, '"') : NULL;
        const char *sev = strstr(c, "\"severity\":");
        const char *next = strstr(c + 1, "\"code\":");
        if (!q || !qe || !sev || (next && sev > next) || atoi(sev + 11) != 0) continue;
        const char *ptr = strstr(c, "\"pointer\":");
        char pointer[256] = "";
        if (ptr && (!next || ptr < next)) {
            const char *a = strchr(ptr + 10, '"'), *b = a ? strchr(a + 1, '"') : NULL;
            if (a && b && b - a - 1 < (long)sizeof pointer) memcpy(pointer, a + 1, (size_t)(b - a - 1)), pointer[b - a - 1] = 0;
        }
        n += (size_t)snprintf(out + n, cap - n, "%.*s@%s ", (int)(qe - q - 1), q + 1, pointer);
    }
    free(data);
    return out;
}

// Validator errors that leave a scene unsafe or ambiguous as written; the loader checks each of them (on all
// objects of the kinds it reads), so a file that has one must be refused. Errors inside animations, skins and
// extensions the loader ignores are left out, and so is NODE_MATRIX_TRS: tinygltf 2.7 does not read a node's
// translation/rotation/scale when it has a matrix, so the matrix is used and the conflict cannot be seen.
static const char *const must_refuse[] = {
    "ACCESSOR_INDEX_OOB", "ACCESSOR_INDEX_PRIMITIVE_RESTART", "ACCESSOR_TOO_LONG", "ACCESSOR_TOTAL_OFFSET_ALIGNMENT",
    "ACCESSOR_OFFSET_ALIGNMENT", "ACCESSOR_SMALL_BYTESTRIDE", "ACCESSOR_INVALID_FLOAT", "ACCESSOR_SPARSE_COUNT_OUT_OF_RANGE",
    "ACCESSOR_NORMALIZED_INVALID", "BUFFER_VIEW_TOO_LONG", "BUFFER_VIEW_INVALID_BYTE_STRIDE", "CAMERA_ZFAR_LEQUAL_ZNEAR",
    "CAMERA_XMAG_YMAG_ZERO", "KHR_LIGHTS_PUNCTUAL_LIGHT_SPOT_ANGLES", "NODE_LOOP", "NODE_PARENT_OVERRIDE",
    "NODE_MATRIX_NON_TRS", "SCENE_NON_ROOT_NODE", "UNRESOLVED_REFERENCE", "INVALID_JSON",
    "GLB_INVALID_MAGIC", "GLB_INVALID_VERSION", "GLB_LENGTH_TOO_SMALL", "GLB_LENGTH_MISMATCH", "GLB_CHUNK_TOO_BIG",
    "GLB_CHUNK_LENGTH_UNALIGNED", "GLB_UNEXPECTED_END_OF_HEADER", "GLB_UNEXPECTED_END_OF_CHUNK_HEADER",
    "GLB_UNEXPECTED_END_OF_CHUNK_DATA", "GLB_UNEXPECTED_FIRST_CHUNK", "GLB_DUPLICATE_CHUNK", "GLB_UNEXPECTED_BIN_CHUNK",
    "GLB_EMPTY_CHUNK", "MESH_PRIMITIVE_UNEQUAL_ACCESSOR_COUNT", "MESH_PRIMITIVE_INDICES_ACCESSOR_WITH_BYTESTRIDE",
    "UNKNOWN_ASSET_MAJOR_VERSION", "ASSET_MIN_VERSION_GREATER_THAN_VERSION", NULL};

static const char *refusing_error(const char *errors)
{
    static char found[128];
    for (const char *const *c = must_refuse; *c; c++) {
        char key[96];
        snprintf(key, sizeof key, " %s@", *c);
        for (const char *p = strstr(errors, key); p; p = strstr(p + 1, key)) {
            const char *ptr = p + strlen(key);
            if (strncmp(ptr, "/animations", 11) == 0 || strncmp(ptr, "/skins", 6) == 0) continue;
            const char *ext = strstr(ptr, "/extensions/");
            if (ext && strncmp(ext + 12, "KHR_lights_punctual", 19) && strncmp(ext + 12, "KHR_materials_emissive_strength", 31) &&
                strncmp(ext + 12, "KHR_materials_unlit", 19))
                continue;
            snprintf(found, sizeof found, "%s", *c);
            return found;
        }
    }
    return NULL;
}

// Why a file was refused, from the loader's error line.
static const char *reason_of(const char *msg)
{
    static const struct { const char *needle, *reason; } reasons[] = {
        {"unsupported glTF extension", "unsupported required extension"},
        {"nothing to draw", "nothing to draw (no triangles)"},
        {"tinygltf", "tinygltf refused it (JSON syntax, missing required properties, buffer sizes, ...)"},
        {".glb", "malformed .glb container"},
        {"byte order mark", "malformed JSON (byte order mark)"},
        {"URI", "URI leaving the folder, unsupported or missing data"},
        {"has no uri", "URI leaving the folder, unsupported or missing data"},
        {"does not exist", "unresolved reference"},
        {"loop", "node hierarchy not a tree"},
        {"two parents", "node hierarchy not a tree"},
        {"not a root", "node hierarchy not a tree"},
        {"out of range", "index or byte range out of bounds"},
        {"run past", "index or byte range out of bounds"},
        {"do not fit", "index or byte range out of bounds"},
        {"restart", "index or byte range out of bounds"},
        {"version", "unsupported or malformed asset version"},
    };
    for (size_t i = 0; i < sizeof reasons / sizeof reasons[0]; i++)
        if (strstr(msg, reasons[i].needle)) return reasons[i].reason;
    return "invalid value (range, type, count, alignment)";
}

// Files the validator finds no error in that the loader still refuses, each for a reason it names.
static const struct {
    const char *file, *message, *why;
} valid_but_refused[] = {
    {"accessor/unknown_type.gltf", "Unsupported `type`", "tinygltf 2.7 refuses accessors of unknown type (the validator only warns)"},
    {"accessor/valid.gltf", "has no uri", "a buffer without uri in a .gltf: its data is not in the file"},
    {"buffer/custom_property.gltf", "has no uri", "same"},
    {"json/integer_written_as_float.gltf", "has no uri", "same"},
    {"root/named_objects.gltf", "has no uri", "same"},
    {"root/unused_objects.gltf", "has no uri", "same"},
    {"buffer/valid_placeholder.glb", "byteLength", "buffer longer than the BIN chunk: tinygltf 2.7 refuses it"},
    {"buffer/data_uri.glb", "not a relative path", "a data: URI that is not base64"},
    {"buffer/non_relative_uri.gltf", "not a relative path", "an http: URI (nothing is downloaded)"},
    {"asset/min_version_valid.gltf", "minVersion 2.1", "the asset needs glTF 2.1 features; this is a 2.0 loader"},
    {"camera/perspective_yfov.gltf", "yfov 4", "a perspective yfov of 4 rad (> pi) is no projection"},
    {"mesh/valid.gltf", "invalid bufferView", "tinygltf 2.7 refuses an indices accessor without a bufferView (zeros)"},
};

static bool valid_refusal_allowed(const char *path, const char *msg)
{
    for (size_t i = 0; i < sizeof valid_but_refused / sizeof valid_but_refused[0]; i++) {
        size_t n = strlen(path), m = strlen(valid_but_refused[i].file);
        if (n >= m && !strcmp(path + n - m, valid_but_refused[i].file) && path[n - m - 1] == '/')
            return strstr(msg, valid_but_refused[i].message) != NULL;
    }
    return false;
}

typedef struct tally {
    const char *reason;
    int count;
} tally;

static void run_corpus(const char *root)
{
    file_list files = {0};
    list_files(root, &files);
    qsort(files.paths, (size_t)files.count, sizeof *files.paths, cmp_str);
    CHECK(files.count >= 300, "found only %d corpus files under %s", files.count, root);
    int loaded = 0, refused = 0, valid_refused = 0, with_errors = 0, must_total = 0;
    tally tallies[32] = {{0}};
    double t0 = time_now_s();
    for (int i = 0; i < files.count; i++) {
        const char *path = files.paths[i];
        char err[1024] = "";
        scene_load_opts opts = {.error = err, .error_cap = sizeof err};
        int before = log_error_count();
        scene s;
        bn_result r = scene_load(path, &opts, &s);
        int lines = log_error_count() - before;
        int num_errors;
        char *errors = report_errors(path, &num_errors);
        CHECK(errors, "%s: no validator report", path);
        const char *must = errors ? refusing_error(errors) : NULL;
        with_errors += num_errors > 0;
        must_total += must != NULL;
        if (r == BN_OK) {
            loaded++;
            CHECK(lines == 0, "%s: loaded but logged %d error lines", path, lines);
            check_scene_safe(&s, path);
            CHECK(!must, "%s: loaded although the validator reports %s", path, must);
            scene_free(&s);
        } else {
            refused++;
            CHECK(lines == 1, "%s: refused with %d error lines", path, lines);
            CHECK(r == BN_EINPUT, "%s: refused with result %d", path, r);
            CHECK(strstr(err, path) == err, "%s: the error line does not start with the file name: %s", path, err);
            const char *why = reason_of(err + strlen(path));
            // A file without validator errors may only be refused for what this loader does not support.
            CHECK(num_errors != 0 || !strcmp(why, "unsupported required extension") || !strcmp(why, "nothing to draw (no triangles)") ||
                      valid_refusal_allowed(path, err),
                  "%s: valid per the validator but refused: %s", path, err);
            // The documents checks come before "nothing to draw": an invalid file must be refused for its error.
            CHECK(!must || strcmp(why, "nothing to draw (no triangles)"), "%s: has %s but was refused only as empty", path, must);
            if (num_errors == 0) valid_refused++;
            int k = 0;
            while (tallies[k].reason && strcmp(tallies[k].reason, why)) k++;
            tallies[k].reason = why, tallies[k].count++;
            if (getenv("BOUNCE_CORPUS_VERBOSE")) printf("refused %s\n", err);
        }
        free(errors);
    }
    double dt = time_now_s() - t0;
    printf("bad_gltf corpus: %d files (%d with validator errors, %d of them with errors that must refuse), %d loaded, "
           "%d refused (%d of them valid per the validator), %.2f s\n",
           files.count, with_errors, must_total, loaded, refused, valid_refused, dt);
    for (int k = 0; tallies[k].reason; k++) printf("  refused: %3d  %s\n", tallies[k].count, tallies[k].reason);
    for (int i = 0; i < files.count; i++) free(files.paths[i]);
    free(files.paths);
}

// --- the sample models -------------------------------------------------------------------------------------------

static bool load(const char *rel, scene *s, double *seconds)
{
    const char *p = test_shared(rel);
    CHECK(p, "missing %s", rel);
    if (!p) return false;
    int before = log_error_count();
    double t0 = time_now_s();
    bn_result r = scene_load(p, NULL, s);
    double dt = time_now_s() - t0;
    if (seconds) *seconds = dt;
    CHECK(r == BN_OK, "%s did not load", rel);
    CHECK(log_error_count() == before, "%s logged errors", rel);
    if (r) return false;
    check_scene_safe(s, rel);
    printf("  %-62s %7u vertices %8u triangles %3u materials  %7.1f ms\n", rel, s->vertex_count, s->index_count / 3,
           s->material_count, 1e3 * dt);
    return true;
}

// Fraction of triangles whose counter-clockwise face normal agrees with their vertex normals.
static double winding_agreement(const scene *s)
{
    uint32_t agree = 0, n = 0;
    for (uint32_t t = 0; t < s->index_count; t += 3) {
        const uint32_t *i = s->indices + t;
        vec3 a = v3_load(s->positions + 3 * i[0]), b = v3_load(s->positions + 3 * i[1]), c = v3_load(s->positions + 3 * i[2]);
        vec3 f = v3_cross(v3_sub(b, a), v3_sub(c, a));
        if (v3_len(f) < 1e-12f) continue;
        vec3 vn = v3_add(v3_add(v3_load(s->normals + 3 * i[0]), v3_load(s->normals + 3 * i[1])), v3_load(s->normals + 3 * i[2]));
        agree += v3_dot(f, vn) > 0;
        n++;
    }
    return n ? (double)agree / n : 0;
}

static void run_models(void)
{
    scene s;
    double dt;
    printf("sample models:\n");
    // Every variant of every model (glTF, glTF-Embedded, glTF-Binary) but Draco loads safely.
    file_list files = {0};
    const char *root = test_shared("gltf");
    size_t root_len = root ? strlen(root) : 0; // the part after it is the model's path (the checkout's own path
                                               // may hold "gltf/", e.g. a worktree named wt-gltf)
    list_files(root, &files);
    qsort(files.paths, (size_t)files.count, sizeof *files.paths, cmp_str);
    CHECK(files.count >= 30, "%d sample files", files.count);
    for (int i = 0; i < files.count; i++) {
        const char *rel = files.paths[i] + root_len + 1;
        char relp[4096];
        snprintf(relp, sizeof relp, "gltf/%s", rel);
        if (strstr(rel, "Draco") || strstr(rel, "MetalRoughSpheres")) { // Draco: refused below; the big one: timed below
            free(files.paths[i]);
            continue;
        }
        if (load(relp, &s, &dt)) {
            // Closed or consistently wound models: face normals agree with the authored vertex normals.
            if (!strstr(rel, "MeshPrimitiveModes") && !strstr(rel, "Triangle") && !strstr(rel, "Cameras") && !strstr(rel, "MultipleScenes") &&
                !strstr(rel, "SimpleSparse") && !strstr(rel, "SimpleMeshes"))
                CHECK(winding_agreement(&s) > 0.97, "%s: winding agrees with normals on %.3f of the triangles", relp, winding_agreement(&s));
            scene_free(&s);
        }
        free(files.paths[i]);
    }
    free(files.paths);

    // Draco: refused, naming the extension.
    char err[1024];
    scene_load_opts opts = {.error = err, .error_cap = sizeof err};
    int before = log_error_count();
    CHECK(scene_load(test_shared("gltf/Box/glTF-Draco/Box.gltf"), &opts, &s) == BN_EINPUT);
    CHECK(log_error_count() == before + 1 && strstr(err, "KHR_draco_mesh_compression"), "Draco: %s", err);

    // MeshPrimitiveModes: triangles (18 indices), a strip (6) and a fan (8): 6 + 4 + 6 = 16 triangles; points and
    // lines skipped.
    if (load("gltf/MeshPrimitiveModes/glTF/MeshPrimitiveModes.gltf", &s, NULL)) {
        CHECK(s.index_count == 3 * 16, "MeshPrimitiveModes: %u triangles", s.index_count / 3);
        CHECK(s.surface_count == 3, "MeshPrimitiveModes: %u surfaces", s.surface_count);
        // All of them face +Z (the file's quads are in the XY plane, seen from +Z).
        bool front = true;
        for (uint32_t t = 0; t < s.index_count; t += 3) {
            const uint32_t *i = s.indices + t;
            vec3 a = v3_load(s.positions + 3 * i[0]), b = v3_load(s.positions + 3 * i[1]), c = v3_load(s.positions + 3 * i[2]);
            front &= v3_cross(v3_sub(b, a), v3_sub(c, a)).z > 0;
        }
        CHECK(front, "MeshPrimitiveModes: a triangulated strip or fan faces away from +Z");
        scene_free(&s);
    }
    // NegativeScaleTest: mirrored nodes keep their front faces outward.
    if (load("gltf/NegativeScaleTest/glTF/NegativeScaleTest.gltf", &s, NULL)) {
        CHECK(winding_agreement(&s) > 0.999, "NegativeScaleTest winding %.4f", winding_agreement(&s));
        scene_free(&s);
    }
    // Cameras: one perspective (yfov 0.7, znear 0.01, zfar 100, aspect 1), one orthographic (xmag = ymag = 1).
    if (load("gltf/Cameras/glTF/Cameras.gltf", &s, NULL)) {
        CHECK(s.camera_count == 2, "Cameras: %u", s.camera_count);
        if (s.camera_count == 2) {
            const scene_camera *p = &s.cameras[0], *o = &s.cameras[1];
            CHECK(p->type == SCENE_CAMERA_PERSPECTIVE && o->type == SCENE_CAMERA_ORTHOGRAPHIC);
            CHECK_NEAR(p->yfov, 0.7, 1e-6);
            CHECK_NEAR(p->znear, 0.01, 1e-7);
            CHECK_NEAR(p->zfar, 100, 1e-4);
            CHECK_NEAR(p->aspect, 1.0, 1e-6);
            CHECK_NEAR(o->xmag, 1.0, 1e-6);
            CHECK_NEAR(o->ymag, 1.0, 1e-6);
            // Both nodes at (0.5, 0.5, 3.0), not rotated: looking down -Z.
            CHECK_NEAR(p->world_from_camera.m[12], 0.5, 1e-6);
            CHECK_NEAR(p->world_from_camera.m[14], 3.0, 1e-6);
            CHECK_NEAR(o->world_from_camera.m[13], 0.5, 1e-6);
            CHECK_NEAR(o->world_from_camera.m[10], 1.0, 1e-6);
        }
        scene_free(&s);
    }
    // EmissiveStrengthTest: emissive factors times strengths up to 16 (> 1).
    if (load("gltf/EmissiveStrengthTest/glTF/EmissiveStrengthTest.gltf", &s, NULL)) {
        float emax = 0;
        for (uint32_t i = 0; i < s.material_count; i++)
            for (int k = 0; k < 3; k++) emax = fmaxf(emax, s.materials[i].emissive[k]);
        CHECK(emax > 1, "EmissiveStrengthTest: largest emission %g", emax);
        scene_free(&s);
    }
    // SimpleSparseAccessor: 14 positions on two rows (y = 0, 1); the sparse accessor moves vertices 8, 10, 12 to
    // y = 2, 3, 4.
    if (load("gltf/SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf", &s, NULL)) {
        CHECK(s.vertex_count == 14 && s.index_count == 36, "SimpleSparseAccessor: %u vertices %u indices", s.vertex_count, s.index_count);
        if (s.vertex_count == 14) {
            CHECK_NEAR(s.positions[3 * 8 + 1], 2.0, 1e-6);
            CHECK_NEAR(s.positions[3 * 10 + 1], 3.0, 1e-6);
            CHECK_NEAR(s.positions[3 * 12 + 1], 4.0, 1e-6);
            CHECK_NEAR(s.positions[3 * 9 + 1], 1.0, 1e-6);
            CHECK_NEAR(s.bounds_max[1], 4.0, 1e-6);
        }
        scene_free(&s);
    }
    // TriangleWithoutIndices: 3 vertices, indices generated, normals generated (+Z for the XY triangle).
    if (load("gltf/TriangleWithoutIndices/glTF/TriangleWithoutIndices.gltf", &s, NULL)) {
        CHECK(s.vertex_count == 3 && s.index_count == 3);
        CHECK(s.indices[0] == 0 && s.indices[1] == 1 && s.indices[2] == 2);
        CHECK_NEAR(s.normals[2], 1.0, 1e-6);
        scene_free(&s);
    }
    // MultipleScenes: the default scene is scene 1, which holds only the square (4 vertices; scene 0 the triangle).
    if (load("gltf/MultipleScenes/glTF/MultipleScenes.gltf", &s, NULL)) {
        CHECK(s.surface_count == 1 && s.vertex_count == 4 && s.index_count == 6, "MultipleScenes: %u surfaces %u vertices",
              s.surface_count, s.vertex_count);
        scene_free(&s);
    }
    // UnlitTest: both materials are unlit.
    if (load("gltf/UnlitTest/glTF/UnlitTest.gltf", &s, NULL)) {
        CHECK(s.material_count == 2 && s.materials[0].unlit && s.materials[1].unlit);
        scene_free(&s);
    }
    // Suzanne: one primitive of 11,808 vertices (3,936 triangles), its base colour texture decoded.
    if (load("gltf/Suzanne/glTF/Suzanne.gltf", &s, NULL)) {
        CHECK(s.vertex_count == 11808 && s.index_count == 3 * 3936, "Suzanne: %u vertices, %u triangles", s.vertex_count, s.index_count / 3);
        CHECK(s.texture_count == 2 && s.materials[0].base_color_texture == 0 && s.materials[0].metallic_roughness_texture == 1,
              "Suzanne: base colour and metallic-roughness textures decoded");
        scene_free(&s);
    }
    // Box With Spaces: percent-encoded URIs of the buffer and the images.
    if (load("gltf/Box With Spaces/glTF/Box With Spaces.gltf", &s, NULL)) {
        CHECK(s.texture_count >= 1, "Box With Spaces: %u textures", s.texture_count);
        scene_free(&s);
    }
    // BoxVertexColors: COLOR_0 read (not all white).
    if (load("gltf/BoxVertexColors/glTF/BoxVertexColors.gltf", &s, NULL)) {
        bool colored = false;
        for (uint32_t i = 0; i < 4 * s.vertex_count; i++) colored |= s.colors[i] < 0.99f;
        CHECK(colored);
        scene_free(&s);
    }
    // The big one: ~1M triangles, 98 materials.
    if (load("gltf/MetalRoughSpheresNoTextures/glTF-Binary/MetalRoughSpheresNoTextures.glb", &s, &dt)) {
        printf("MetalRoughSpheresNoTextures: %u vertices, %u triangles, %u materials, loaded in %.0f ms\n", s.vertex_count,
               s.index_count / 3, s.material_count, 1e3 * dt);
        CHECK(s.index_count / 3 > 500000);
        scene_free(&s);
    }
}

// --- mutants of the sample models -----------------------------------------------------------------------------
// Deterministic corruptions of self-contained sample files (.glb and embedded .gltf): a digit of the JSON replaced
// by another (references, counts, offsets, strides, values change while the JSON stays well-formed) or, in a
// .glb, one byte of the binary chunk replaced (index values, floats). Each mutant must load safely or be refused
// with one error line, like the corpus.

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;
static uint32_t rng(void)
{
    rng_state ^= rng_state << 13, rng_state ^= rng_state >> 7, rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 11);
}

static void run_mutants(void)
{
    static const char *const sources[] = {
        "gltf/Box/glTF-Binary/Box.glb", "gltf/BoxTextured/glTF-Binary/BoxTextured.glb",
        "gltf/BoxInterleaved/glTF-Binary/BoxInterleaved.glb", "gltf/BoxVertexColors/glTF-Binary/BoxVertexColors.glb",
        "gltf/NegativeScaleTest/glTF-Binary/NegativeScaleTest.glb", "gltf/UnlitTest/glTF-Binary/UnlitTest.glb",
        "gltf/EmissiveStrengthTest/glTF-Binary/EmissiveStrengthTest.glb", "gltf/OrientationTest/glTF-Binary/OrientationTest.glb",
        "gltf/SimpleSparseAccessor/glTF-Embedded/SimpleSparseAccessor.gltf", "gltf/Cameras/glTF-Embedded/Cameras.gltf",
        "gltf/MeshPrimitiveModes/glTF-Embedded/MeshPrimitiveModes.gltf", "gltf/MultipleScenes/glTF-Embedded/MultipleScenes.gltf",
        "gltf/TriangleWithoutIndices/glTF-Embedded/TriangleWithoutIndices.gltf", "gltf/SimpleMeshes/glTF-Embedded/SimpleMeshes.gltf",
    };
    // BOUNCE_GLTF_MUTANTS=N[,seed] runs N per file (a longer fuzzing session); the default keeps the test short.
    int per_file = 120;
    const char *env = getenv("BOUNCE_GLTF_MUTANTS");
    if (env) {
        per_file = atoi(env);
        const char *comma = strchr(env, ',');
        if (comma) rng_state ^= strtoull(comma + 1, NULL, 10) * 0x2545F4914F6CDD1Dull;
    }
    int loaded = 0, refused = 0;
    for (size_t f = 0; f < sizeof sources / sizeof sources[0]; f++) {
        const char *src = test_shared(sources[f]);
        if (!src) continue;
        uint8_t *data;
        size_t size;
        if (file_read_all(src, 1 << 26, &data, &size)) continue;
        bool glb = path_has_extension(src, ".glb");
        size_t json_end = size;
        if (glb && size >= 20) {
            uint32_t jl;
            memcpy(&jl, data + 12, 4);
            json_end = 20 + (size_t)jl < size ? 20 + (size_t)jl : size;
        }
        size_t digits = 0;
        size_t *digit_at = malloc(size * sizeof *digit_at);
        for (size_t i = glb ? 20 : 0; i < json_end; i++)
            if (data[i] >= '0' && data[i] <= '9') digit_at[digits++] = i;
        char out[4200]; // per process: test_gltf_corpus and its ASan twin may run at the same time
        snprintf(out, sizeof out, "%s/mutant-%ld%s", BOUNCE_TEST_TMP, (long)getpid(), glb ? ".glb" : ".gltf");
        for (int m = 0; m < per_file; m++) {
            uint8_t *mut = malloc(size);
            memcpy(mut, data, size);
            int edits = 1 + (int)(rng() % 3);
            for (int e = 0; e < edits; e++) {
                if (glb && json_end + 8 < size && rng() % 2) {
                    size_t at = json_end + 8 + rng() % (size - json_end - 8);
                    mut[at] = (uint8_t)rng();
                } else if (digits) {
                    mut[digit_at[rng() % digits]] = (uint8_t)('0' + rng() % 10);
                }
            }
            FILE *fo = fopen(out, "wb");
            CHECK(fo, "cannot write %s", out);
            if (!fo) {
                free(mut);
                break;
            }
            fwrite(mut, 1, size, fo);
            fclose(fo);
            free(mut);
            char err[1024];
            scene_load_opts opts = {.error = err, .error_cap = sizeof err};
            int before = log_error_count();
            scene s;
            char what[4300];
            snprintf(what, sizeof what, "%s mutant %d", sources[f], m);
            if (scene_load(out, &opts, &s) == BN_OK) {
                loaded++;
                CHECK(log_error_count() == before, "%s: loaded with errors", what);
                check_scene_safe(&s, what);
                scene_free(&s);
            } else {
                refused++;
                CHECK(log_error_count() == before + 1, "%s: refused with %d error lines", what, log_error_count() - before);
            }
        }
        free(digit_at);
        free(data);
        remove(out);
    }
    printf("mutants: %d loaded safely, %d refused with one line\n", loaded, refused);
}

// --- hostile files ------------------------------------------------------------------------------------------------------
// Crafted to exhaust the stack, the memory or the loops of a naive loader.

static char *tri_json(const char *nodes, const char *scene_nodes)
{
    // One triangle: positions (0,0,0) (1,0,0) (0,1,0), base64 of 36 bytes of little-endian floats.
    static const char *uri = "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA";
    size_t cap = strlen(nodes) + strlen(scene_nodes) + 4096;
    char *j = malloc(cap);
    snprintf(j, cap,
             "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[%s]}],\"nodes\":[%s],"
             "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}],"
             "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0]}],"
             "\"bufferViews\":[{\"buffer\":0,\"byteLength\":36}],\"buffers\":[{\"byteLength\":36,\"uri\":\"%s\"}]}",
             scene_nodes, nodes, uri);
    return j;
}

static char hostile_err[1024];
static bn_result load_text(const char *text, size_t n, const char *ext, uint64_t max_bytes, scene *s, int *lines)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/hostile-%ld%s", BOUNCE_TEST_TMP, (long)getpid(), ext);
    FILE *f = fopen(path, "wb");
    if (!f) return BN_EFAIL;
    fwrite(text, 1, n, f);
    fclose(f);
    scene_load_opts opts = {.max_bytes = max_bytes, .error = hostile_err, .error_cap = sizeof hostile_err};
    int before = log_error_count();
    bn_result r = scene_load(path, &opts, s);
    *lines = log_error_count() - before;
    remove(path);
    return r;
}

static void run_hostile(void)
{
    scene s;
    int lines;
    // 1. 100,000 nested arrays in extras (tinygltf's recursive conversion would overflow the stack).
    size_t n = 100000, cap = 2 * n + 256, k = 0;
    char *deep = malloc(cap);
    k += (size_t)snprintf(deep, cap, "{\"asset\":{\"version\":\"2.0\"},\"extras\":");
    for (size_t i = 0; i < n; i++) deep[k++] = '[';
    for (size_t i = 0; i < n; i++) deep[k++] = ']';
    deep[k++] = '}';
    CHECK(load_text(deep, k, ".gltf", 0, &s, &lines) == BN_EINPUT && lines == 1 && strstr(hostile_err, "nested"), "deep JSON: %s",
          hostile_err);
    free(deep);

    // 2. A chain of 20,000 nodes, each the child of the previous and 1 mm above it, the last with the triangle:
    //    the hierarchy is walked without recursion; the triangle ends up 20 m up.
    int chain = 20000;
    char *nodes = malloc((size_t)chain * 64), *p = nodes;
    for (int i = 0; i < chain; i++)
        p += i + 1 < chain ? sprintf(p, "%s{\"translation\":[0,0.001,0],\"children\":[%d]}", i ? "," : "", i + 1)
                           : sprintf(p, ",{\"translation\":[0,0.001,0],\"mesh\":0}");
    char *j = tri_json(nodes, "0");
    CHECK(load_text(j, strlen(j), ".gltf", 0, &s, &lines) == BN_OK, "node chain");
    if (!lines) {
        CHECK_NEAR(s.positions[1], 20.0, 1e-3);
        scene_free(&s);
    }
    free(j);

    // 3. The same triangle instanced by 50,000 nodes under a 1 MB limit (7.8 MB of scene): refused, not built.
    int inst = 50000;
    p = nodes = realloc(nodes, (size_t)inst * 16);
    char *roots = malloc((size_t)inst * 8), *q = roots;
    for (int i = 0; i < inst; i++) p += sprintf(p, "%s{\"mesh\":0}", i ? "," : ""), q += sprintf(q, "%s%d", i ? "," : "", i);
    j = tri_json(nodes, roots);
    CHECK(load_text(j, strlen(j), ".gltf", 1 << 20, &s, &lines) == BN_EINPUT && lines == 1 && strstr(hostile_err, "size limit"),
          "instancing bomb: %s", hostile_err);
    free(j), free(nodes), free(roots);

    // 4. 2^62 elements without a buffer view (zeros: nothing to read, everything to allocate).
    const char *zeros = "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}],"
                        "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0}}]}],"
                        "\"accessors\":[{\"componentType\":5126,\"count\":4611686018427387904,\"type\":\"VEC3\"}]}";
    CHECK(load_text(zeros, strlen(zeros), ".gltf", 0, &s, &lines) == BN_EINPUT && lines == 1, "2^62 zeros");

    // 5. A .glb whose BIN chunk claims 4 GiB - 16 bytes.
    uint8_t glb[64] = {'g', 'l', 'T', 'F', 2, 0, 0, 0, 64, 0, 0, 0, 28, 0, 0, 0, 'J', 'S', 'O', 'N'};
    memcpy(glb + 20, "{\"asset\":{\"version\":\"2.0\"}}", 28);
    uint32_t huge = 0xFFFFFFF0u, bin = 0x004E4942u;
    memcpy(glb + 48, &huge, 4), memcpy(glb + 52, &bin, 4);
    CHECK(load_text((const char *)glb, sizeof glb, ".glb", 0, &s, &lines) == BN_EINPUT && lines == 1, "huge BIN chunk");

    // 6. 3,000 float accessors over the same 1 MiB (a 1.5 MB file asking for 3 GB of checking): refused by the
    //    loader's check budget instead of hanging.
    size_t bytes = 1 << 20, acc = 3000;
    char *big = malloc(bytes * 4 / 3 + acc * 96 + 4096);
    p = big + sprintf(big, "{\"asset\":{\"version\":\"2.0\"},\"accessors\":[");
    for (size_t i = 0; i < acc; i++)
        p += sprintf(p, "%s{\"bufferView\":0,\"componentType\":5126,\"count\":%zu,\"type\":\"SCALAR\"}", i ? "," : "", bytes / 4);
    p += sprintf(p, "],\"bufferViews\":[{\"buffer\":0,\"byteLength\":%zu}],\"buffers\":[{\"byteLength\":%zu,"
                    "\"uri\":\"data:application/octet-stream;base64,", bytes, bytes);
    for (size_t i = 0; i < bytes / 3 * 4 + 4; i++) *p++ = 'A'; // base64 of zero bytes (one group more than needed)
    p -= 4;
    p += sprintf(p, "AA==\"}]}"); // 1 MiB = 3 x 349525 + 1 bytes: the last group holds one byte
    bn_result r = load_text(big, (size_t)(p - big), ".gltf", 0, &s, &lines);
    CHECK(r == BN_EINPUT && lines == 1 && strstr(hostile_err, "overlap"), "aliased accessors: %s", hostile_err);
    free(big);
}

int main(void)
{
    const char *corpus = test_shared_or_skip("bad_gltf/test");
    test_shared_or_skip("gltf");
    run_corpus(corpus);
    run_models();
    run_mutants();
    run_hostile();
    return check_report();
}
