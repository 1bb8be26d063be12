// Minimal test harness: CHECK() counts, a failing check prints file:line and a message, check_report() prints
// "N passed, N failed" and gives the exit code. A test that cannot run (missing shared data, no Xvfb) calls
// test_skip(), which exits 77 (ctest's SKIP_RETURN_CODE) after saying why.
#pragma once
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int check_passed_, check_failed_;

static inline void check_fail_(const char *file, int line, const char *expr, const char *fmt, ...)
{
    check_failed_++;
    fprintf(stderr, "%s:%d: FAILED: %s", file, line, expr);
    if (fmt && *fmt) {
        va_list ap;
        va_start(ap, fmt);
        fputs(": ", stderr);
        vfprintf(stderr, fmt, ap);
        va_end(ap);
    }
    fputc('\n', stderr);
}

#define CHECK(cond, ...)                                                                   \
    do {                                                                                   \
        if (cond) check_passed_++;                                                         \
        else check_fail_(__FILE__, __LINE__, #cond, "" __VA_ARGS__);                       \
    } while (0)

// |a - b| <= tol
#define CHECK_NEAR(a, b, tol)                                                              \
    do {                                                                                   \
        double a_ = (a), b_ = (b), t_ = (tol);                                             \
        if (fabs(a_ - b_) <= t_) check_passed_++;                                          \
        else check_fail_(__FILE__, __LINE__, #a " ~ " #b, "%.9g vs %.9g (|d| = %.3g > %.3g)", a_, b_, fabs(a_ - b_), t_); \
    } while (0)

// |a - b| <= rel * max(|a|, |b|) + abs
#define CHECK_REL(a, b, rel, abs_)                                                         \
    do {                                                                                   \
        double a_ = (a), b_ = (b), t_ = (rel) * fmax(fabs(a_), fabs(b_)) + (abs_);        \
        if (fabs(a_ - b_) <= t_) check_passed_++;                                          \
        else check_fail_(__FILE__, __LINE__, #a " ~ " #b, "%.9g vs %.9g (|d| = %.3g > %.3g)", a_, b_, fabs(a_ - b_), t_); \
    } while (0)

static inline int check_report(void)
{
    printf("%d passed, %d failed\n", check_passed_, check_failed_);
    return check_failed_ ? 1 : 0;
}

static inline _Noreturn void test_skip(const char *why)
{
    printf("SKIPPED: %s\n", why);
    exit(77);
}

// Path of a file under the shared test data folder (../shared/data beside the checkout, or $BOUNCE_SHARED_DATA),
// or NULL when it is absent.
static inline const char *test_shared(const char *rel)
{
    static char buf[8][4096];
    static int slot;
    const char *root = getenv("BOUNCE_SHARED_DATA");
#ifdef BOUNCE_SHARED_DATA_DIR
    if (!root) root = BOUNCE_SHARED_DATA_DIR;
#endif
    if (!root) return NULL;
    char *out = buf[slot++ % 8];
    snprintf(out, 4096, "%s/%s", root, rel);
    struct stat st;
    return stat(out, &st) == 0 ? out : NULL;
}

// A test with a part that needs ../shared/data runs that part alone when started with the argument "shared": its
// second ctest entry, NAME_shared (tests/CMakeLists.txt), which then skips (77) as a whole when the data is absent.
static inline bool test_shared_part(int argc, char **argv) { return argc > 1 && !strcmp(argv[1], "shared"); }

// Like test_shared, but skips the whole test with a message when the file is missing.
static inline const char *test_shared_or_skip(const char *rel)
{
    const char *p = test_shared(rel);
    if (!p) {
        char why[4200];
        snprintf(why, sizeof why, "shared test data %s not found (../shared/data beside the checkout)", rel);
        test_skip(why);
    }
    return p;
}
