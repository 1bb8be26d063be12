// Small platform helpers: clocks, whole-file reads, safe output files, strict number parsing.
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "core/log.h"

double time_now_s(void); // CLOCK_MONOTONIC seconds

// Reads a whole file; refuses files larger than max_bytes. Logs "<path>: <problem>" on failure.
bn_result file_read_all(const char *path, size_t max_bytes, uint8_t **data, size_t *size);
bool file_exists(const char *path);

// Output files are written to a temporary file in the destination folder and renamed into place on success,
// so a failed or interrupted write never leaves a partial file under the final name. An existing file is
// only replaced when `overwrite` is set (the CLI's --force): nothing the user made is overwritten unasked.
typedef struct out_file {
    char path[4096];     // final name
    char tmp_path[4096]; // where the writer writes
    bool open;
} out_file;
// Checks the destination (exists and !overwrite -> BN_EINPUT; folder missing -> BN_EINPUT) and reserves a
// temporary name next to it. The caller writes tmp_path (by name or via out_file_fopen) and then commits.
bn_result out_file_begin(out_file *o, const char *path, bool overwrite);
bn_result out_file_commit(out_file *o); // fsync + rename; logs on failure and removes the temporary
// The same checks as out_file_begin without reserving anything: lets a command refuse before long work.
bn_result out_file_check(const char *path, bool overwrite);
void out_file_abort(out_file *o);       // removes the temporary (safe to call twice)
// Convenience: writes `size` bytes atomically.
bn_result file_write_atomic(const char *path, const void *data, size_t size, bool overwrite);

// "dir/name.ext" helpers. Results are written into caller storage of `cap` bytes.
void path_dirname(const char *path, char *out, size_t cap);  // "." when there is no folder
const char *path_basename(const char *path);
const char *path_extension(const char *path);               // ".gltf" (with dot) or "" ; not lower-cased
bool path_has_extension(const char *path, const char *ext); // case-insensitive, ext with dot
void path_replace_extension(const char *path, const char *ext, char *out, size_t cap);

// Strict parsing: the whole string must be a number in [lo, hi]. No logging (callers know the context).
bool parse_int(const char *s, long lo, long hi, long *out);
bool parse_float(const char *s, double lo, double hi, double *out);
// "a,b,c" with exactly n numbers.
bool parse_floats(const char *s, int n, double *out);

// Progress with ETA on a terminal (stderr is a tty); silent otherwise unless verbose.
typedef struct progress {
    const char *what;
    uint64_t total;
    double start_s, last_print_s;
    bool tty, printed;
} progress;
void progress_begin(progress *p, const char *what, uint64_t total);
void progress_update(progress *p, uint64_t done);
void progress_end(progress *p);
