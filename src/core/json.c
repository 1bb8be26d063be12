#include "core/json.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

static void indent(json_writer *j)
{
    if (!j->pretty) return;
    fputc('\n', j->f);
    for (int i = 0; i < j->depth; i++) fputs("  ", j->f);
}

static void value_prefix(json_writer *j)
{
    if (j->depth > 0 && j->need_comma[j->depth]) fputc(',', j->f);
    if (j->depth > 0) {
        j->need_comma[j->depth] = true;
        indent(j);
    }
}

void json_begin(json_writer *j, FILE *f, bool pretty)
{
    j->f = f;
    j->depth = 0;
    j->pretty = pretty;
    j->need_comma[0] = false;
    j->after_key = false;
}

void json_end(json_writer *j) { fputc('\n', j->f); }

void json_key(json_writer *j, const char *key)
{
    value_prefix(j);
    fputc('"', j->f);
    for (const char *p = key; *p; p++) {
        if (*p == '"' || *p == '\\') fputc('\\', j->f);
        fputc(*p, j->f);
    }
    fputs(j->pretty ? "\": " : "\":", j->f);
    j->after_key = true; // the value that follows adds no comma or indentation
}

static void begin_value(json_writer *j)
{
    if (j->after_key) j->after_key = false;
    else value_prefix(j);
}

void json_object_begin(json_writer *j)
{
    begin_value(j);
    fputc('{', j->f);
    j->need_comma[++j->depth] = false;
}

void json_object_end(json_writer *j)
{
    bool any = j->need_comma[j->depth];
    j->depth--;
    if (any) indent(j);
    fputc('}', j->f);
}

void json_array_begin(json_writer *j)
{
    begin_value(j);
    fputc('[', j->f);
    j->need_comma[++j->depth] = false;
}

void json_array_end(json_writer *j)
{
    bool any = j->need_comma[j->depth];
    j->depth--;
    if (any) indent(j);
    fputc(']', j->f);
}

void json_string(json_writer *j, const char *s)
{
    begin_value(j);
    fputc('"', j->f);
    for (const unsigned char *p = (const unsigned char *)(s ? s : ""); *p; p++) {
        switch (*p) {
        case '"': fputs("\\\"", j->f); break;
        case '\\': fputs("\\\\", j->f); break;
        case '\n': fputs("\\n", j->f); break;
        case '\t': fputs("\\t", j->f); break;
        case '\r': fputs("\\r", j->f); break;
        default:
            if (*p < 0x20) fprintf(j->f, "\\u%04x", *p);
            else fputc(*p, j->f);
        }
    }
    fputc('"', j->f);
}

void json_number(json_writer *j, double v)
{
    begin_value(j);
    if (!isfinite(v)) {
        fputs("null", j->f);
        return;
    }
    // The shortest of %.9g .. %.17g that reads back as the same double: short when it can be, exact always.
    char buf[40];
    for (int prec = 9; prec <= 17; prec++) {
        snprintf(buf, sizeof buf, "%.*g", prec, v);
        if (strtod(buf, NULL) == v) break;
    }
    fputs(buf, j->f);
}

void json_int(json_writer *j, int64_t v)
{
    begin_value(j);
    fprintf(j->f, "%lld", (long long)v);
}

void json_bool(json_writer *j, bool v)
{
    begin_value(j);
    fputs(v ? "true" : "false", j->f);
}

void json_null(json_writer *j)
{
    begin_value(j);
    fputs("null", j->f);
}

void json_kstring(json_writer *j, const char *key, const char *s) { json_key(j, key), json_string(j, s); }
void json_knumber(json_writer *j, const char *key, double v) { json_key(j, key), json_number(j, v); }
void json_kint(json_writer *j, const char *key, int64_t v) { json_key(j, key), json_int(j, v); }
void json_kbool(json_writer *j, const char *key, bool v) { json_key(j, key), json_bool(j, v); }
