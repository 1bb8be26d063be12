// Helpers shared by the scene-loader tests (test_scene.c, test_scene_files.c): a triangle glTF written to TMP
// (the includer defines TMP, a folder under BOUNCE_TEST_TMP), base64 data URIs, text files, scene_check. Header-only:
// every function is static inline, so a test that does not use one does not warn.
#pragma once
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "check.h"
#include "scene/scene.h"

#ifndef TMP
#error "define TMP (the test's scratch folder) before including support/scene_bed.h"
#endif

static inline void mkdirs(const char *p) { mkdir(p, 0755); }

static inline void check_safe(const scene *s, const char *what)
{
    char why[256] = "";
    CHECK(scene_check(s, why, sizeof why), "%s: %s", what, why);
}

static inline char *base64_data_uri(const void *data, size_t n)
{
    static const char t[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const uint8_t *p = data;
    const char *prefix = "data:application/octet-stream;base64,";
    char *out = malloc(strlen(prefix) + 4 * (n / 3 + 1) + 1), *o = out + strlen(prefix);
    strcpy(out, prefix);
    for (size_t i = 0; i < n; i += 3) {
        uint32_t v = (uint32_t)p[i] << 16 | (i + 1 < n ? (uint32_t)p[i + 1] << 8 : 0) | (i + 2 < n ? p[i + 2] : 0);
        *o++ = t[v >> 18 & 63], *o++ = t[v >> 12 & 63];
        *o++ = i + 1 < n ? t[v >> 6 & 63] : '=', *o++ = i + 2 < n ? t[v & 63] : '=';
    }
    *o = 0;
    return out;
}

static inline void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    CHECK(f, "cannot write %s", path);
    if (!f) return;
    fputs(text, f);
    fclose(f);
}

// A triangle (0,0,0), (1,0,0), (0,1,0) with normals +Z and u16 indices 0 1 2: the buffer of most test files.
// Views: 0 positions, 1 normals, 2 indices. Accessors: 0 POSITION, 1 NORMAL, 2 indices.
static const float TRI_P[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0}, TRI_N[9] = {0, 0, 1, 0, 0, 1, 0, 0, 1};
#define TRI_COMMON                                                                                                   \
    "\"meshes\":[{\"name\":\"tri\",\"primitives\":[{\"attributes\":{\"POSITION\":0,\"NORMAL\":1},\"indices\":2}]}],"   \
    "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0]}," \
    "{\"bufferView\":1,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\"},"                                    \
    "{\"bufferView\":2,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}],"                                 \
    "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36},{\"buffer\":0,\"byteOffset\":36,\"byteLength\":36}," \
    "{\"buffer\":0,\"byteOffset\":72,\"byteLength\":6}],"

static inline char *tri_buffer_uri(void)
{
    uint8_t b[80] = {0};
    memcpy(b, TRI_P, 36), memcpy(b + 36, TRI_N, 36);
    uint16_t idx[3] = {0, 1, 2};
    memcpy(b + 72, idx, 6);
    return base64_data_uri(b, sizeof b);
}

// Writes {asset, <body>, TRI_COMMON, buffers:[the triangle]} to TMP/<name> and loads it.
static inline bn_result load_tri_file(const char *name, const char *body, scene *s)
{
    char *uri = tri_buffer_uri();
    size_t cap = strlen(body) + strlen(uri) + 4096;
    char *json = malloc(cap), path[512];
    snprintf(json, cap, "{\"asset\":{\"version\":\"2.0\"},%s," TRI_COMMON "\"buffers\":[{\"byteLength\":80,\"uri\":\"%s\"}]}", body, uri);
    snprintf(path, sizeof path, "%s/%s", TMP, name);
    write_text(path, json);
    free(json), free(uri);
    return scene_load(path, NULL, s);
}

// --- builder shapes ---------------------------------------------------------------------------------------------------
