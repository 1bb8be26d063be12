// Fuzz target: the glTF loader (scene_load) on one .gltf or .glb. Inputs that start like JSON ('{', '[' or white
// space) are written as .gltf, all others as .glb, so both the JSON path and the .glb container checks see
// arbitrary bytes. External URIs resolve in a folder of the target's own (nothing there): embedded data: URIs
// and GLB BIN chunks are what the fuzzer can reach. Besides the sanitizers, two properties abort: a scene that
// loads must pass scene_check(), and a refusal's error line must be one line with no raw control character.
#include <stdbool.h>

#include "fuzz.h"
#include "scene/scene.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_quiet_log();
    bool json = size > 0 && (data[0] == '{' || data[0] == '[' || data[0] == ' ' || data[0] == '\n' || data[0] == '\r' ||
                             data[0] == '\t');
    const char *path = fuzz_write_input(data, size, json ? ".gltf" : ".glb");
    if (!path) return 0;
    char err[1024] = "";
    // 64 MiB: the same checks as the default 2 GiB, without the fuzzer's memory limit standing in for them.
    scene_load_opts opts = {.max_bytes = 64u << 20, .error = err, .error_cap = sizeof err};
    scene s;
    bn_result r = scene_load(path, &opts, &s);
    if (r == BN_OK) {
        char why[256] = "";
        if (!scene_check(&s, why, sizeof why)) {
            fprintf(stderr, "fuzz_gltf: loaded an unsafe scene: %s\n", why);
            abort();
        }
        scene_free(&s);
    } else {
        for (const unsigned char *p = (const unsigned char *)err; *p; p++)
            if (*p < 0x20 || *p == 0x7f) {
                fprintf(stderr, "fuzz_gltf: raw control character 0x%02x in the error line\n", *p);
                abort();
            }
    }
    return 0;
}
