// bounce bake --shard and --merge (docs/scale.md): a shard bakes a fixed vertex range of the bake into a part file,
// the merge joins the parts into the cache a one-machine bake writes, byte for byte.
#pragma once
#include <stdbool.h>

#include "app/options.h"
#include "passes/prt_bake.h"
#include "prt/prt.h"

// `bake SCENE --shard SPEC --out PART [--previous ROUND]` with the settings s (checked here), on how->path with
// how->threads (the rest of `how` is not read). Returns the exit code.
int bake_shard_main(const char *scene_arg, const prt_settings *s, const prt_bake_desc *how, const char *spec, const char *previous,
                    const char *out, bool json);
// `bake --merge PART... --out FILE`; refuses (exit 2, one line) every option of `opts` given besides --merge, --out
// and --json: the parts carry their settings.
int bake_merge_main(const cli_option *opts, const char *const *parts, int n, const char *out, bool json);
// Without --merge: one SCENE, and --previous only with --shard; one error line and false otherwise.
bool bake_shard_args_ok(int npos, const char *shard, const char *previous);
// Parses "i/n", "auto" or "auto/n" (index and count from the batch engine's environment; docs/scale.md) into
// 0 <= *index < *count; one error line and false otherwise.
bool bake_shard_parse(const char *spec, uint32_t *index, uint32_t *count);
