// Declarative command-line options: each command lists its options once, and that list drives parsing,
// validation (ranges, choices, formats) and `bounce CMD --help`. A bad flag or value prints one error line
// naming the option and the value, and the command exits with 2.
#pragma once
#include <stdbool.h>
#include <stdint.h>

typedef enum opt_kind {
    OPT_FLAG,    // bool
    OPT_STRING,  // const char *
    OPT_INT,     // long, in [lo, hi]
    OPT_FLOAT,   // double, in [lo, hi]
    OPT_SIZE,    // uint32_t[2] "WxH", each in [lo, hi]
    OPT_CHOICE,  // int index into choices (NULL-terminated)
    OPT_FLOAT3,  // double[3] "a,b,c"
} opt_kind;

typedef struct cli_option {
    const char *name;              // long name without dashes
    const char *arg;               // metavariable for help ("WxH"); NULL for flags
    const char *help;
    opt_kind kind;
    void *target;
    double lo, hi;
    const char *const *choices;
    bool *was_set;                 // optional: set when the option appears
    // The variants of the command it applies to (values of the command's `variant` option, e.g. render's --method),
    // space-separated: "path", "raster rsm". NULL: every variant. Given under another variant, it is refused with
    // "--spp applies to --method path only (this render uses --method raster)" and exit code 2.
    const char *scope;
} cli_option;

// Options every command takes (filled by cli_parse).
typedef struct cli_globals {
    bool verbose, validate, force, help;
    const char *device;
} cli_globals;
extern cli_globals g_cli;

typedef struct cli_command {
    const char *name;
    const char *usage;             // positional part, e.g. "[SCENE]"
    const char *summary;           // one line
    const char *details;           // paragraph for --help (may be NULL)
    const cli_option *options;     // terminated by an entry with name == NULL
    int min_positional, max_positional;
    // More option lists (e.g. one per rendering method), NULL-terminated; each list ends with name == NULL.
    const cli_option *const *more_options;
    const char *const *more_titles; // help heading of each extra list
    const cli_option *variant;     // the OPT_CHOICE option whose value picks the variant the scopes name (may be NULL)
} cli_command;

// Parses argv (after the command name). Returns 0 to run, 1 after printing --help (exit 0), 2 on a usage
// error (one line printed). Positional arguments are returned in pos[0..*npos).
int cli_parse(const cli_command *cmd, int argc, char **argv, const char **pos, int *npos);
void cli_print_help(const cli_command *cmd);
// Whether the last cli_parse saw the option whose target is `target` on the command line.
bool cli_given(const void *target);
// Whether word `w` is one of the space-separated words of `list`.
bool cli_word_in(const char *list, const char *w);
