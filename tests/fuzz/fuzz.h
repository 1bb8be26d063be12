// Shared by the fuzz targets (tests/fuzz/README.md): each target is one LLVMFuzzerTestOneInput(). Built with
// clang -fsanitize=fuzzer,address,undefined (BOUNCE_FUZZ=ON, `make fuzz`) it is a libFuzzer binary; built
// normally it is linked with replay_main.c into a program that runs the files and folders it is given, which is
// how ctest replays tests/fuzz/regress/ in every build.
#pragma once
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/log.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

// Log lines go to /dev/null unless BOUNCE_FUZZ_LOG is set (each input logs its one error line; printing them
// slows the fuzzer down and buries its own report).
static inline void fuzz_quiet_log(void)
{
    static int done;
    if (done) return;
    done = 1;
    if (getenv("BOUNCE_FUZZ_LOG")) return;
    FILE *f = fopen("/dev/null", "w");
    if (f) log_set_output(f);
}

// The input as a file named <folder>/input<suffix>, in a folder of this process's own under $TMPDIR (the readers
// take paths). Returns the path (static storage), or NULL when it cannot be written.
static char fuzz_dir_[512], fuzz_path_[600];
static inline void fuzz_cleanup_(void)
{
    unlink(fuzz_path_);
    rmdir(fuzz_dir_);
}
static inline const char *fuzz_write_input(const uint8_t *data, size_t size, const char *suffix)
{
    char *dir = fuzz_dir_, *path = fuzz_path_;
    if (!*dir) {
        const char *t = getenv("TMPDIR");
        snprintf(dir, sizeof fuzz_dir_, "%s/bounce-fuzz-%ld", t && *t ? t : "/tmp", (long)getpid());
        if (mkdir(dir, 0700) != 0 && access(dir, W_OK) != 0) return NULL;
        atexit(fuzz_cleanup_);
    }
    if (*path) unlink(path); // the previous input (its suffix may differ)
    snprintf(path, sizeof fuzz_path_, "%s/input%s", dir, suffix);
    FILE *f = fopen(path, "wb");
    if (!f) return NULL;
    size_t w = size ? fwrite(data, 1, size, f) : 0;
    if (fclose(f) != 0 || w != size) return NULL;
    return path;
}
