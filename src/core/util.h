// Small platform helpers: clocks, whole-file reads, safe output files, strict number parsing.
#pragma once
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdint.h>

#include "core/log.h"

double time_now_s(void); // CLOCK_MONOTONIC seconds
// The process's peak resident memory in bytes: VmHWM of /proc/self/status (Linux), the high-water mark of this
// process image's own pages, which starts afresh at exec; else getrusage's ru_maxrss (which on Linux also counts
// the pre-exec image of a forked child); 0 when neither is available.
uint64_t process_peak_rss_bytes(void);

// Opens `path` for reading only when it is a regular file, without ever blocking: it is opened with O_NONBLOCK (a
// named pipe, device or socket would otherwise block in open() or read()) and checked with fstat on the descriptor
// itself, so nothing can be swapped in between the check and the read. On failure returns NULL with errno set
// (ENOENT for a missing file; EINVAL for something that is not a regular file) and the problem in why[cap]
// ("No such file or directory", "a named pipe, not a regular file"). Every reader of user files goes through it.
FILE *file_open_regular(const char *path, char *why, size_t cap);
// The same, logging "<path>: <problem>" once; returns BN_EINPUT on failure.
bn_result file_open_read(const char *path, FILE **f);
// Reads a whole file (through file_open_regular); refuses files larger than max_bytes. Logs "<path>: <problem>".
bn_result file_read_all(const char *path, size_t max_bytes, uint8_t **data, size_t *size);
bool file_exists(const char *path);

// Output files are written to a temporary file in the destination folder and renamed into place on success,
// so a failed or interrupted write never leaves a partial file under the final name. An existing file is
// only replaced when `overwrite` is set (the CLI's --force): nothing the user made is overwritten unasked.
typedef struct out_file {
    char path[4096];     // final name
    char tmp_path[4096]; // where the writer writes
    bool open;
    bool existed;        // the final name existed at out_file_begin (replaced with overwrite)
    bool overwrite;
} out_file;
// Checks the destination (exists, even as a dangling symbolic link, and !overwrite -> BN_EINPUT; folder missing or
// not writable, name over NAME_MAX -> BN_EINPUT) and reserves a temporary name next to it. The caller writes tmp_path (by name or via out_file_fopen) and then commits.
bn_result out_file_begin(out_file *o, const char *path, bool overwrite);
// fsync + rename; logs on failure and removes the temporary. Without overwrite the rename never replaces a file that
// appeared meanwhile (RENAME_NOREPLACE): a racing writer's output stays, and this one fails with BN_EINPUT.
bn_result out_file_commit(out_file *o);
// Commits n outputs written as one set (an EXR and its PNG preview): all of them or none. When one fails, those
// already renamed into place are removed again (unless they replaced an existing file, which cannot come back), and
// the rest are aborted. Write every temporary before calling it: a failed write then leaves nothing.
bn_result out_file_commit_set(out_file *set, int n);
// The same checks as out_file_begin without reserving anything (it does create and remove a probe file, to know
// that the folder takes files): lets a command refuse before long work.
bn_result out_file_check(const char *path, bool overwrite);
// Refuses (BN_EINPUT, one line) an output that is one of the command's inputs (the same file, by device and inode,
// whatever the names): `bake scene.gltf --out scene.gltf --force` would replace the scene by a cache.
bn_result out_file_not_input(const char *out, const char *input);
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
// The ETA is the remaining fraction at the rate since the first update (progress_eta_s), not elapsed * (1 - f) / f:
// the time before it (a pilot, a first dispatch's compile, a first small batch's fixed cost) is not the work's rate
// (docs/prt.md "ETA"). It holds as far as the fraction is proportional to the time spent from there on.
typedef struct progress {
    const char *what;
    uint64_t total;
    double start_s, last_print_s;
    bool tty, printed;
    // The clock, seconds (NULL: time_now_s). A plain hook so that a test can replay recorded times (tests/test_progress.c).
    double (*clock)(void *user);
    void *clock_user;
    double first_t, first_f; // the first update with a fraction above 0
    double now_t, now_f;     // the latest update
} progress;
void progress_begin(progress *p, const char *what, uint64_t total);
// The same with the clock given (clock NULL: time_now_s).
void progress_begin_clock(progress *p, const char *what, uint64_t total, double (*clock)(void *user), void *clock_user);
void progress_update(progress *p, uint64_t done);
// The same from a fraction of the work in [0, 1] (work measured in units of unequal cost, e.g. the PRT bake's passes,
// each weighed by its piloted cost per unit).
void progress_update_fraction(progress *p, double fraction);
// Seconds left at the latest update, as the progress line prints it; negative while unknown (nothing done yet).
double progress_eta_s(const progress *p);
void progress_end(progress *p);
