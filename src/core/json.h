// A streaming JSON writer (no parser): --json outputs and benchmark results.
// Commas and nesting are tracked; numbers are written exactly (they read back as the same double) and those
// that are not finite as null.
#pragma once
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

typedef struct json_writer {
    FILE *f;
    int depth;
    bool need_comma[32];
    bool pretty;
    bool after_key;
} json_writer;

void json_begin(json_writer *j, FILE *f, bool pretty);
void json_end(json_writer *j); // writes the final newline
void json_key(json_writer *j, const char *key);
void json_object_begin(json_writer *j);
void json_object_end(json_writer *j);
void json_array_begin(json_writer *j);
void json_array_end(json_writer *j);
void json_string(json_writer *j, const char *s);
void json_number(json_writer *j, double v);
void json_int(json_writer *j, int64_t v);
void json_bool(json_writer *j, bool v);
void json_null(json_writer *j);
// key + value shorthands
void json_kstring(json_writer *j, const char *key, const char *s);
void json_knumber(json_writer *j, const char *key, double v);
void json_kint(json_writer *j, const char *key, int64_t v);
void json_kbool(json_writer *j, const char *key, bool v);
