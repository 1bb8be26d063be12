// Scene files: a hand-made .glb container (with an unknown chunk), URI confinement and size limits, and control
// characters from files escaped before they reach the terminal.
#include <stdbool.h>
#include <stdint.h>
#include <string.h>
#include <unistd.h>

#include "check.h"
#include "core/log.h"
#include "scene/scene.h"

#define TMP BOUNCE_TEST_TMP "/test_scene_files"
#include "support/scene_bed.h"


// A .glb made by hand: JSON chunk, BIN chunk (the triangle), then a chunk of an unknown type, which readers must
// skip (tinygltf 2.7 alone refuses such files; the loader hands it the first two chunks). Renamed .gltf it still
// loads (binary by its magic number).
static void test_glb_container(void)
{
    const char *json = "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]," TRI_COMMON
                       "\"buffers\":[{\"byteLength\":78}]}";
    size_t jl = (strlen(json) + 3) / 4 * 4;
    uint8_t glb[4096] = {0}, bin[80] = {0};
    memcpy(bin, TRI_P, 36), memcpy(bin + 36, TRI_N, 36);
    uint16_t idx[3] = {0, 1, 2};
    memcpy(bin + 72, idx, 6);
    uint32_t total = (uint32_t)(12 + 8 + jl + 8 + 80 + 8 + 4), h[3] = {0x46546C67u, 2, total};
    memcpy(glb, h, 12);
    uint32_t c0[2] = {(uint32_t)jl, 0x4E4F534Au}, c1[2] = {80, 0x004E4942u}, c2[2] = {4, 0x12345678u};
    memcpy(glb + 12, c0, 8);
    memset(glb + 20, ' ', jl);
    memcpy(glb + 20, json, strlen(json));
    memcpy(glb + 20 + jl, c1, 8);
    memcpy(glb + 28 + jl, bin, 80);
    memcpy(glb + 108 + jl, c2, 8);
    const char *names[] = {TMP "/tri.glb", TMP "/glb_renamed.gltf"};
    for (int i = 0; i < 2; i++) {
        FILE *f = fopen(names[i], "wb");
        CHECK(f);
        if (!f) return;
        fwrite(glb, 1, total, f);
        fclose(f);
        scene s;
        CHECK(scene_load(names[i], NULL, &s) == BN_OK, "%s", names[i]);
        if (s.vertex_count) {
            CHECK(s.vertex_count == 3 && s.index_count == 3 && s.positions[3] == 1 && s.normals[2] == 1);
            scene_free(&s);
        }
    }
}

// --- URIs and limits --------------------------------------------------------------------------------------------------


static void test_uri_confinement(void)
{
    mkdirs(TMP "/uri");
    mkdirs(TMP "/uri/scene");
    mkdirs(TMP "/uri/scene/sub dir");
    uint8_t buf[4096] = {0};
    memcpy(buf, TRI_P, 36), memcpy(buf + 36, TRI_N, 36);
    uint16_t idx[3] = {0, 1, 2};
    memcpy(buf + 72, idx, 6);
    const char *files[] = {TMP "/uri/scene/sub dir/tri.bin", TMP "/uri/secret.bin"};
    for (int i = 0; i < 2; i++) {
        FILE *f = fopen(files[i], "wb");
        if (f) fwrite(buf, 1, sizeof buf, f), fclose(f);
    }
    unlink(TMP "/uri/scene/link.bin");
    CHECK(symlink("../secret.bin", TMP "/uri/scene/link.bin") == 0);
    char abs_uri[4096];
    CHECK(realpath(TMP "/uri/secret.bin", abs_uri) != NULL);
    static const struct {
        const char *file, *uri, *expect; // expect NULL = loads
    } cases[] = {
        {"ok.gltf", "sub%20dir/tri.bin", NULL},
        // "." and ".." resolve lexically inside the folder (RFC 3986 remove_dot_segments), even through a folder
        // that does not exist; only a ".." that climbs above the folder is refused.
        {"dotdot.gltf", "sub%20dir/../sub%20dir/tri.bin", NULL},
        {"ghost.gltf", "no-such-dir/../sub%20dir/./tri.bin", NULL},
        {"dot.gltf", "./sub%20dir//tri.bin", NULL},
        {"up.gltf", "../secret.bin", "leaves the scene's folder"},
        {"pct.gltf", "%2E%2E/secret.bin", "leaves the scene's folder"},
        {"deep.gltf", "sub%20dir/../../secret.bin", "leaves the scene's folder"},
        {"abs.gltf", "", "absolute path"},
        {"link.gltf", "link.bin", "outside the scene's folder"},
        {"http.gltf", "http://example.com/tri.bin", "not a relative path"},
        {"missing.gltf", "nothing.bin", "not_found"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char json[8192], path[512], err[1024] = "";
        snprintf(json, sizeof json,
                 "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]," TRI_COMMON
                 "\"buffers\":[{\"byteLength\":4096,\"uri\":\"%s\"}]}",
                 *cases[i].uri ? cases[i].uri : abs_uri);
        snprintf(path, sizeof path, "%s/uri/scene/%s", TMP, cases[i].file);
        write_text(path, json);
        scene_load_opts opts = {.error = err, .error_cap = sizeof err};
        int before = log_error_count();
        scene s;
        bn_result r = scene_load(path, &opts, &s);
        if (!cases[i].expect) {
            CHECK(r == BN_OK, "%s: %s", cases[i].file, err);
            if (!r) scene_free(&s);
        } else {
            CHECK(r == BN_EINPUT && log_error_count() == before + 1, "%s loaded or logged %d lines", cases[i].file, log_error_count() - before);
            if (strcmp(cases[i].expect, "not_found")) CHECK(strstr(err, cases[i].expect), "%s: %s", cases[i].file, err);
        }
    }
    // An image whose URI leaves the folder refuses the file even when no material uses the image.
    char json[8192];
    snprintf(json, sizeof json,
             "{\"asset\":{\"version\":\"2.0\"},\"scenes\":[{\"nodes\":[0]}],\"nodes\":[{\"mesh\":0}]," TRI_COMMON
             "\"images\":[{\"uri\":\"../secret.bin\"}],\"buffers\":[{\"byteLength\":4096,\"uri\":\"sub%%20dir/tri.bin\"}]}");
    write_text(TMP "/uri/scene/image.gltf", json);
    char err[1024] = "";
    scene_load_opts opts = {.error = err, .error_cap = sizeof err};
    scene s;
    CHECK(scene_load(TMP "/uri/scene/image.gltf", &opts, &s) == BN_EINPUT && strstr(err, "leaves"), "image escape: %s", err);
    // Size limits: the 4096-byte buffer is refused under max_bytes = 3000 (the .gltf itself is smaller).
    opts.max_bytes = 3000;
    CHECK(scene_load(TMP "/uri/scene/ok.gltf", &opts, &s) == BN_EINPUT && strstr(err, "too large"), "max_bytes: %s", err);
    opts.max_bytes = 100;
    CHECK(scene_load(TMP "/uri/scene/ok.gltf", &opts, &s) == BN_EINPUT, "max_bytes on the file itself");
}

// --- control characters from files never reach the terminal raw -----------------------------------------------------

static void test_escaping(void)
{
    char out[64];
    log_escape("a\nb\r\t\x1b[31m\x7f", out, sizeof out);
    CHECK(!strcmp(out, "a\\x0ab\\x0d\\x09\\x1b[31m\\x7f"), "C0/DEL: %s", out);
    log_escape("caf\xc3\xa9 \xc2\x9b" "2J \xc2\xa0", out, sizeof out); // é kept, CSI (U+009B) escaped, NBSP kept
    CHECK(!strcmp(out, "caf\xc3\xa9 \\xc2\\x9b" "2J \xc2\xa0"), "C1: %s", out);
    CHECK(log_escape("\n\n\n", out, 8) == 4 && !strcmp(out, "\\x0a"), "truncation keeps whole escapes: %s", out);

    // End to end: a version string, an attribute name and a URI with control characters, through the log.
    static const struct { const char *json, *expect; } cases[] = {
        {"{\"asset\":{\"version\":\"\\u001b]0;owned\\u0007\\n2.0\"}}", "asset.version '\\x1b]0;owned\\x07\\x0a2.0'"},
        {"{\"asset\":{\"version\":\"2.0\"},\"meshes\":[{\"primitives\":[{\"attributes\":{\"POS\\r\\u001b[2J\":7}}]}]}",
         "attribute POS\\x0d\\x1b[2J: accessor 7"},
        {"{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":4,\"uri\":\"\\u001b[1mx\\nhttp://y\"}]}", "\\x1b[1mx\\x0ahttp"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char path[512], err[1024] = "";
        snprintf(path, sizeof path, "%s/escape%zu.gltf", TMP, i);
        write_text(path, cases[i].json);
        FILE *logf = tmpfile();
        CHECK(logf != NULL);
        if (!logf) continue;
        log_set_output(logf);
        scene s;
        scene_load_opts opts = {.error = err, .error_cap = sizeof err};
        bn_result r = scene_load(path, &opts, &s);
        log_set_output(NULL);
        char line[2048] = "";
        rewind(logf);
        size_t got = fread(line, 1, sizeof line - 1, logf);
        fclose(logf);
        line[got] = 0;
        CHECK(r == BN_EINPUT && got > 0 && line[got - 1] == '\n', "case %zu: r = %d, log '%s'", i, r, line);
        bool raw = false;
        for (size_t k = 0; k + 1 < got; k++) raw |= (unsigned char)line[k] < 0x20 || line[k] == 0x7f;
        CHECK(!raw && strstr(line, cases[i].expect) && strstr(err, cases[i].expect), "case %zu: log '%s', error '%s'", i, line, err);
    }
}

// --- content hash, bounds, scene_open ----------------------------------------------------------------------------------


int main(void)
{
    mkdirs(BOUNCE_TEST_TMP);
    mkdirs(TMP);
    test_glb_container();
    test_uri_confinement();
    test_escaping();
    return check_report();
}
