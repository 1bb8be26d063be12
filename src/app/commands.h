// Commands implemented in their own files.
#pragma once
int cmd_view(int argc, char **argv);
int cmd_diff(int argc, char **argv);
int cmd_sh(int argc, char **argv);
int cmd_project(int argc, char **argv);
int cmd_bake(int argc, char **argv);
// bounce env MAP --decompose (cmd_env_decompose.c): the map's compact sources (image/env_decompose.h) as text or one
// JSON object on stdout; out (may be NULL): where to write the remainder map.
#include "image/image.h"
bn_result cmd_env_decompose(const image *map, bool json, const char *out, bool force);
// bake --basis haar (cmd_bake_haar.c), after cmd_bake has parsed the options into s.
#include <stdbool.h>
#include "prt/prt_haar.h"
// bake_on: a prt_bake_path (passes/prt_bake.h): where interreflected transport is baked.
int cmd_bake_haar(const char *scene_path, const prt_haar_settings *s, int bake_on, const char *out, bool json);
