#include "app/options.h"

#include <stdio.h>
#include <string.h>

#include "core/log.h"
#include "core/util.h"

cli_globals g_cli;

static const cli_option global_options[] = {
    {"verbose", NULL, "print the device, driver, timings and what was skipped", OPT_FLAG, &g_cli.verbose},
    {"validate", NULL, "enable the Vulkan validation layer (also BOUNCE_VALIDATE=1; =sync adds synchronization validation)", OPT_FLAG, &g_cli.validate},
    {"device", "N|NAME", "use device N (see bounce devices) or the first whose name contains NAME", OPT_STRING, &g_cli.device},
    {"force", NULL, "overwrite existing output files", OPT_FLAG, &g_cli.force},
    {"help", NULL, "show this help", OPT_FLAG, &g_cli.help},
    {NULL},
};

// The options the last cli_parse saw, by target.
#define MAX_GIVEN 64
static const void *given[MAX_GIVEN];
static int given_count;

bool cli_given(const void *target)
{
    for (int i = 0; i < given_count; i++)
        if (given[i] == target) return true;
    return false;
}

bool cli_word_in(const char *list, const char *w)
{
    size_t n = strlen(w);
    for (const char *p = list; p && *p;) {
        while (*p == ' ') p++;
        size_t k = strcspn(p, " ");
        if (k == n && !strncmp(p, w, n)) return true;
        p += k;
    }
    return false;
}

// "raster and rsm" from "raster rsm" (and "a, b and c" for three).
static void scope_words(const char *scope, char *out, size_t cap)
{
    int words = 0, at = 0;
    for (const char *p = scope; *p;) {
        while (*p == ' ') p++;
        if (!*p) break;
        words++;
        p += strcspn(p, " ");
    }
    out[0] = 0;
    for (const char *p = scope; *p && (size_t)at < cap;) {
        while (*p == ' ') p++;
        if (!*p) break;
        size_t k = strcspn(p, " ");
        const char *sep = !at ? "" : at + 1 == words ? " and " : ", ";
        size_t len = strlen(out);
        snprintf(out + len, cap - len, "%s%.*s", sep, (int)k, p);
        at++;
        p += k;
    }
}

static void print_option(const cli_option *o, const cli_option *variant, bool in_group)
{
    char left[64];
    snprintf(left, sizeof left, "--%s%s%s", o->name, o->arg ? " " : "", o->arg ? o->arg : "");
    printf("  %-26s %s", left, o->help);
    if (o->kind == OPT_CHOICE && o->choices) {
        printf(" (");
        for (int i = 0; o->choices[i]; i++) printf("%s%s", i ? "|" : "", o->choices[i]);
        printf(")");
    }
    // Under a heading ("--method path") the scope is the heading unless it names more.
    if (o->scope && variant && (!in_group || strchr(o->scope, ' '))) {
        char w[128];
        scope_words(o->scope, w, sizeof w);
        printf(" [--%s %s]", variant->name, w);
    }
    printf("\n");
}

void cli_print_help(const cli_command *cmd)
{
    printf("usage: bounce %s [options] %s\n  %s\n", cmd->name, cmd->usage ? cmd->usage : "", cmd->summary);
    if (cmd->details) printf("\n%s\n", cmd->details);
    printf("\noptions:\n");
    for (const cli_option *o = cmd->options; o && o->name; o++) print_option(o, cmd->variant, false);
    for (int g = 0; cmd->more_options && cmd->more_options[g]; g++) {
        printf("\n%s:\n", cmd->more_titles && cmd->more_titles[g] ? cmd->more_titles[g] : "more options");
        for (const cli_option *o = cmd->more_options[g]; o->name; o++) print_option(o, cmd->variant, true);
    }
    printf("\ncommon options:\n");
    for (const cli_option *o = global_options; o->name; o++) print_option(o, NULL, false);
}

static const cli_option *find(const cli_option *list, const char *name, size_t n)
{
    for (const cli_option *o = list; o && o->name; o++)
        if (strlen(o->name) == n && !strncmp(o->name, name, n)) return o;
    return NULL;
}

static bool set_value(const cli_command *cmd, const cli_option *o, const char *v)
{
    switch (o->kind) {
    case OPT_FLAG: *(bool *)o->target = true; return true;
    case OPT_STRING:
        if (!*v) break;
        *(const char **)o->target = v;
        return true;
    case OPT_INT: {
        long x;
        if (!parse_int(v, (long)o->lo, (long)o->hi, &x)) {
            log_error("%s: --%s: expected an integer in %.0f..%.0f, got '%s'", cmd->name, o->name, o->lo, o->hi, v);
            return false;
        }
        *(long *)o->target = x;
        return true;
    }
    case OPT_FLOAT: {
        double x;
        if (!parse_float(v, o->lo, o->hi, &x)) {
            log_error("%s: --%s: expected a number in %g..%g, got '%s'", cmd->name, o->name, o->lo, o->hi, v);
            return false;
        }
        *(double *)o->target = x;
        return true;
    }
    case OPT_SIZE: {
        const char *x = strchr(v, 'x');
        char a[32];
        long w, h;
        if (x && (size_t)(x - v) < sizeof a) {
            snprintf(a, sizeof a, "%.*s", (int)(x - v), v);
            if (parse_int(a, (long)o->lo, (long)o->hi, &w) && parse_int(x + 1, (long)o->lo, (long)o->hi, &h)) {
                ((uint32_t *)o->target)[0] = (uint32_t)w;
                ((uint32_t *)o->target)[1] = (uint32_t)h;
                return true;
            }
        }
        log_error("%s: --%s: expected WxH with sides in %.0f..%.0f, got '%s'", cmd->name, o->name, o->lo, o->hi, v);
        return false;
    }
    case OPT_CHOICE:
        for (int i = 0; o->choices[i]; i++)
            if (!strcmp(o->choices[i], v)) {
                *(int *)o->target = i;
                return true;
            }
        {
            char list[256] = "";
            for (int i = 0; o->choices[i]; i++) {
                if (i) strncat(list, "|", sizeof list - strlen(list) - 1);
                strncat(list, o->choices[i], sizeof list - strlen(list) - 1);
            }
            log_error("%s: --%s: expected one of %s, got '%s'", cmd->name, o->name, list, v);
        }
        return false;
    case OPT_FLOAT3: {
        double *d = o->target;
        if (parse_floats(v, 3, d)) return true;
        log_error("%s: --%s: expected three numbers a,b,c, got '%s'", cmd->name, o->name, v);
        return false;
    }
    }
    log_error("%s: --%s: empty value", cmd->name, o->name);
    return false;
}

// Refuses an option given under a variant it does not apply to (one line, naming both).
static bool check_scopes(const cli_command *cmd, const cli_option *const *seen, int nseen)
{
    if (!cmd->variant) return true;
    const char *active = cmd->variant->choices[*(const int *)cmd->variant->target];
    for (int i = 0; i < nseen; i++) {
        const cli_option *o = seen[i];
        if (!o->scope || cli_word_in(o->scope, active)) continue;
        char w[128];
        scope_words(o->scope, w, sizeof w);
        log_error("%s: --%s applies to --%s %s only (this %s uses --%s %s)", cmd->name, o->name, cmd->variant->name, w,
                  cmd->name, cmd->variant->name, active);
        return false;
    }
    return true;
}

int cli_parse(const cli_command *cmd, int argc, char **argv, const char **pos, int *npos)
{
    *npos = 0;
    given_count = 0;
    const cli_option *seen[MAX_GIVEN];
    int nseen = 0;
    bool only_positional = false;
    for (int i = 0; i < argc; i++) {
        const char *a = argv[i];
        if (only_positional || a[0] != '-' || !a[1]) {
            if (!*a) { // `render ''` is a mistake, not the default scene
                log_error("%s: empty argument '' (see bounce %s --help)", cmd->name, cmd->name);
                return 2;
            }
            if (*npos >= cmd->max_positional) {
                log_error("%s: unexpected argument '%s' (see bounce %s --help)", cmd->name, a, cmd->name);
                return 2;
            }
            pos[(*npos)++] = a;
            continue;
        }
        if (!strcmp(a, "--")) {
            only_positional = true;
            continue;
        }
        if (!strcmp(a, "-h")) a = "--help";
        if (!strcmp(a, "-v")) a = "--verbose";
        if (!strcmp(a, "-f")) a = "--force";
        if (a[1] != '-') {
            log_error("%s: unknown option '%s' (see bounce %s --help)", cmd->name, a, cmd->name);
            return 2;
        }
        const char *name = a + 2, *eq = strchr(name, '=');
        size_t n = eq ? (size_t)(eq - name) : strlen(name);
        const cli_option *o = find(cmd->options, name, n);
        for (int g = 0; !o && cmd->more_options && cmd->more_options[g]; g++) o = find(cmd->more_options[g], name, n);
        if (!o) o = find(global_options, name, n);
        if (!o) {
            log_error("%s: unknown option '--%.*s' (see bounce %s --help)", cmd->name, (int)n, name, cmd->name);
            return 2;
        }
        const char *v = NULL;
        if (o->kind == OPT_FLAG) {
            if (eq) {
                log_error("%s: --%s takes no value", cmd->name, o->name);
                return 2;
            }
        } else if (eq) {
            v = eq + 1;
        } else if (i + 1 < argc) {
            v = argv[++i];
        } else {
            log_error("%s: --%s needs a value (%s)", cmd->name, o->name, o->arg ? o->arg : "");
            return 2;
        }
        if (!set_value(cmd, o, v)) return 2;
        if (o->was_set) *o->was_set = true;
        if (nseen < MAX_GIVEN) seen[nseen++] = o;
        if (given_count < MAX_GIVEN) given[given_count++] = o->target;
    }
    if (g_cli.help) {
        cli_print_help(cmd);
        return 1;
    }
    if (*npos < cmd->min_positional) {
        log_error("%s: missing argument %s (see bounce %s --help)", cmd->name, cmd->usage ? cmd->usage : "", cmd->name);
        return 2;
    }
    if (!check_scopes(cmd, seen, nseen)) return 2;
    log_set_verbose(g_cli.verbose);
    return 0;
}
