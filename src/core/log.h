// Logging and error conventions.
//
// Two kinds of failure:
//  - the impossible (a programming error, a Vulkan call that cannot fail on valid use): BN_CHECK / VK_CHECK
//    print the expression, file:line and abort, in every build type;
//  - the possible (bad files, bad flags, missing device, out of memory): the function that detects it logs one
//    line with log_error() naming the file and the problem, and returns a bn_result; callers pass it up
//    without logging again.
#pragma once
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>

typedef enum bn_result {
    BN_OK = 0,
    BN_EFAIL = 1,  // runtime failure: device, I/O, out of memory
    BN_EINPUT = 2, // bad input: malformed file, bad flag or value (exit code 2)
} bn_result;

void log_set_verbose(bool verbose);
bool log_is_verbose(void);
// Errors: "bounce: error: <message>" on stderr, one line. Every message passes through log_escape(), so strings
// from files (URIs, names, version strings) cannot reach the terminal raw; a trailing newline is dropped.
void log_error(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void log_warn(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void log_info(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
void log_verbose(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
// Where log lines go: NULL (the default) = stderr. For tests that read the lines back and for fuzz targets.
void log_set_output(FILE *f);
// Copies `in` into out (cap bytes, always terminated, truncated at a whole character or escape) with what a
// terminal would act on written as \xNN per byte: C0 controls (newline, carriage return, tab and escape
// included), DEL, and the UTF-8 encodings of the C1 controls U+0080..U+009F (e.g. CSI U+009B). Other bytes,
// UTF-8 included, are kept. Returns the length written.
size_t log_escape(const char *in, char *out, size_t cap);
// Counts of messages logged so far (tests assert "exactly one error line").
int log_error_count(void);
int log_warn_count(void);

_Noreturn void bn_abort(const char *expr, const char *file, int line, const char *fmt, ...);

#define BN_CHECK(cond)                                                   \
    do {                                                                 \
        if (!(cond)) bn_abort(#cond, __FILE__, __LINE__, NULL);          \
    } while (0)
#define BN_CHECKF(cond, ...)                                             \
    do {                                                                 \
        if (!(cond)) bn_abort(#cond, __FILE__, __LINE__, __VA_ARGS__);   \
    } while (0)

// Allocation that aborts on failure: for small, bounded allocations only. Allocations whose size comes from
// input go through bn_try_alloc(), which logs and returns NULL so the caller can report BN_EFAIL.
void *bn_xmalloc(size_t size);
void *bn_xcalloc(size_t count, size_t size);
void *bn_xrealloc(void *p, size_t size);
char *bn_xstrdup(const char *s);
void *bn_try_alloc(size_t count, size_t size, const char *what);
