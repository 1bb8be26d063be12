// SVG charts of a benchmark run (chart.h). Log-log axes from the 1-2-5 step below the data to the one above, grid
// lines at 1, 2 and 5 times each power of ten, one colour per series (the Okabe-Ito palette, readable by colour-blind
// readers), a legend below the plot.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "chart.h"
#include "core/log.h"
#include "core/util.h"
#include "harness.h"

#define MAX_SERIES 24 // the roofline chart has a series per kernel (19 with its roofs); past the 12 colours, hollow and dashed
#define MAX_POINTS 64

typedef struct series {
    char name[96];
    int n;
    double x[MAX_POINTS], y[MAX_POINTS];
    char label[MAX_POINTS][16];
} series;

typedef struct chart {
    int count;
    series s[MAX_SERIES];
} chart;

struct bench_chart_set {
    chart c[BENCH_CHART_COUNT];
};

static const struct {
    const char *file, *title, *x_label, *y_label;
} chart_info[] = {
#define X_INFO(id, file, title, xl, yl) {file, title, xl, yl},
    BENCH_CHARTS(X_INFO)
#undef X_INFO
};

void bench_chart_point(bench *b, bench_chart_id id, const char *name, const char *label, double x, double y)
{
    BN_CHECK(id < BENCH_CHART_COUNT);
    if (!(x > 0) || !(y > 0) || !isfinite(x) || !isfinite(y)) return;
    if (!b->charts) b->charts = bn_xcalloc(1, sizeof *b->charts);
    chart *c = &b->charts->c[id];
    series *s = NULL;
    for (int i = 0; i < c->count && !s; i++)
        if (!strcmp(c->s[i].name, name)) s = &c->s[i];
    if (!s) {
        if (c->count == MAX_SERIES) return;
        s = &c->s[c->count++];
        snprintf(s->name, sizeof s->name, "%s", name);
    }
    if (s->n == MAX_POINTS) return;
    snprintf(s->label[s->n], sizeof s->label[0], "%s", label ? label : "");
    s->x[s->n] = x, s->y[s->n] = y, s->n++;
}

static void text(FILE *f, const char *t)
{
    for (; *t; t++) {
        if (*t == '<') fputs("&lt;", f);
        else if (*t == '>') fputs("&gt;", f);
        else if (*t == '&') fputs("&amp;", f);
        else fputc(*t, f);
    }
}

// The axis range [lo, hi] in log10: the nearest 1, 2 or 5 times a power of ten below the smallest value and above
// the largest.
static void axis_range(const chart *c, bool want_x, double *lo, double *hi)
{
    double mn = INFINITY, mx = -INFINITY;
    for (int i = 0; i < c->count; i++)
        for (int k = 0; k < c->s[i].n; k++) {
            double v = want_x ? c->s[i].x[k] : c->s[i].y[k];
            mn = fmin(mn, v), mx = fmax(mx, v);
        }
    double d = floor(log10(mn)), u = floor(log10(mx));
    double a = mn >= 5 * pow(10, d) ? 5 : mn >= 2 * pow(10, d) ? 2 : 1;
    double b = mx <= pow(10, u) ? 1 : mx <= 2 * pow(10, u) ? 2 : mx <= 5 * pow(10, u) ? 5 : 10;
    *lo = log10(a) + d, *hi = log10(b) + u;
    if (*hi <= *lo) *hi = *lo + 1;
}

static void tick_label(char *buf, size_t n, double v)
{
    if (v >= 1e4 || v < 1e-3) snprintf(buf, n, "%g", v);
    else snprintf(buf, n, "%.*f", v >= 1 ? 0 : (int)ceil(-log10(v) - 1e-9), v);
}

// Text extents estimated from the font size: sans-serif glyphs average under 0.62 em (DejaVu Sans digits: 0.64),
// the box reaching 0.8 em above the baseline and 0.25 em below.
#define CHAR_EM 0.62
typedef struct box {
    double x0, y0, x1, y1;
} box;

static box text_box(double x, double baseline, double size, const char *t)
{
    return (box){x, baseline - 0.8 * size, x + CHAR_EM * size * (double)strlen(t), baseline + 0.25 * size};
}

static bool boxes_overlap(box a, box b) { return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1; }

// A place for the label of the point at (px, py): the first candidate, nearest first, in 8 directions, that stays
// inside `area` and overlaps none of the `n` boxes in `taken` (labels placed before, every point's marker). Returns
// false when there is none.
static bool place_label(double px, double py, const char *t, double size, box area, const box *taken, int n, double *x, double *y)
{
    static const double dist[] = {4, 9, 16, 26, 40, 60};
    static const int dir[8][2] = {{1, -1}, {1, 1}, {-1, -1}, {-1, 1}, {1, 0}, {-1, 0}, {0, -1}, {0, 1}};
    double w = CHAR_EM * size * (double)strlen(t), asc = 0.8 * size, desc = 0.25 * size;
    for (int d = 0; d < (int)(sizeof dist / sizeof *dist); d++)
        for (int k = 0; k < 8; k++) {
            double r = dist[d], bx, base;
            bx = dir[k][0] > 0 ? px + r : dir[k][0] < 0 ? px - r - w : px - w / 2;
            base = dir[k][1] < 0 ? py - r - desc : dir[k][1] > 0 ? py + r + asc : py + (asc - desc) / 2;
            box bb = text_box(bx, base, size, t);
            if (bb.x0 < area.x0 || bb.x1 > area.x1 || bb.y0 < area.y0 || bb.y1 > area.y1) continue;
            bool free_here = true;
            for (int i = 0; i < n && free_here; i++) free_here = !boxes_overlap(bb, taken[i]);
            if (free_here) {
                *x = bx, *y = base;
                return true;
            }
        }
    return false;
}

static bn_result write_one(const chart *c, int id, const char *path)
{
    static const char *colours[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9",
                                    "#000000", "#F0E442", "#7f3c8d", "#11a579", "#3969ac", "#e73f74"};
    const double W = 760, L = 90, R = 56, T = 40, PH = 380; // R leaves room for the labels of the last points
    const double PW = W - L - R;
    // The legend in two columns when every name fits in half the plot's width, else in one.
    int columns = 2;
    for (int i = 0; i < c->count; i++)
        if (28 + CHAR_EM * 12 * (double)strlen(c->s[i].name) > PW / 2 - 8) columns = 1;
    int legend_rows = (c->count + columns - 1) / columns;
    double H = T + PH + 60 + 18 * legend_rows;
    double x0, x1, y0, y1;
    axis_range(c, true, &x0, &x1);
    axis_range(c, false, &y0, &y1);
    out_file of;
    if (out_file_begin(&of, path, false)) return BN_EFAIL;
    FILE *f = fopen(of.tmp_path, "w");
    if (!f) {
        log_error("%s: cannot write", of.tmp_path);
        out_file_abort(&of);
        return BN_EFAIL;
    }
#define PX(v) (L + PW * (log10(v) - x0) / (x1 - x0))
#define PY(v) (T + PH - PH * (log10(v) - y0) / (y1 - y0))
    fprintf(f, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%.0f\" height=\"%.0f\" font-family=\"sans-serif\" font-size=\"12\">\n", W, H);
    fprintf(f, "<rect width=\"100%%\" height=\"100%%\" fill=\"white\"/>\n<text x=\"%.0f\" y=\"22\" font-size=\"15\" text-anchor=\"middle\">", W / 2);
    text(f, chart_info[id].title);
    fputs("</text>\n", f);
    static const double mult[] = {1, 2, 5};
    char buf[32];
    for (double d = floor(x0); d <= x1; d++)
        for (int m = 0; m < 3; m++) {
            double v = mult[m] * pow(10, d), px = PX(v);
            if (log10(v) < x0 - 1e-9 || log10(v) > x1 + 1e-9) continue;
            fprintf(f, "<line x1=\"%.1f\" y1=\"%.0f\" x2=\"%.1f\" y2=\"%.0f\" stroke=\"%s\"/>\n", px, T, px, T + PH, m ? "#eee" : "#ccc");
            tick_label(buf, sizeof buf, v);
            fprintf(f, "<text x=\"%.1f\" y=\"%.0f\" text-anchor=\"middle\">%s</text>\n", px, T + PH + 16, buf);
        }
    for (double d = floor(y0); d <= y1; d++)
        for (int m = 0; m < 3; m++) {
            double v = mult[m] * pow(10, d), py = PY(v);
            if (log10(v) < y0 - 1e-9 || log10(v) > y1 + 1e-9) continue;
            fprintf(f, "<line x1=\"%.0f\" y1=\"%.1f\" x2=\"%.0f\" y2=\"%.1f\" stroke=\"%s\"/>\n", L, py, L + PW, py, m ? "#eee" : "#ccc");
            tick_label(buf, sizeof buf, v);
            fprintf(f, "<text x=\"%.0f\" y=\"%.1f\" text-anchor=\"end\">%s</text>\n", L - 6, py + 4, buf);
        }
    fprintf(f, "<rect x=\"%.0f\" y=\"%.0f\" width=\"%.0f\" height=\"%.0f\" fill=\"none\" stroke=\"#444\"/>\n", L, T, PW, PH);
    fprintf(f, "<text x=\"%.0f\" y=\"%.0f\" text-anchor=\"middle\">", L + PW / 2, T + PH + 36);
    text(f, chart_info[id].x_label);
    fprintf(f, "</text>\n<text transform=\"translate(18 %.0f) rotate(-90)\" text-anchor=\"middle\">", T + PH / 2);
    text(f, chart_info[id].y_label);
    fputs("</text>\n", f);
    // Every point's marker is taken first, then each label gets the nearest free place (a leader line when it is
    // more than a few pixels away); a label with no free place is left out (its value is in the JSON).
    int npoints = 0;
    for (int i = 0; i < c->count; i++) npoints += c->s[i].n;
    box *taken = bn_xcalloc((size_t)(2 * npoints + 1), sizeof *taken);
    int ntaken = 0;
    for (int i = 0; i < c->count; i++)
        for (int k = 0; k < c->s[i].n; k++) {
            double px = PX(c->s[i].x[k]), py = PY(c->s[i].y[k]);
            taken[ntaken++] = (box){px - 3.5, py - 3.5, px + 3.5, py + 3.5};
        }
    const box area = {L + 1, T + 1, W - 2, T + PH - 1};
    for (int i = 0; i < c->count; i++) {
        const series *s = &c->s[i];
        const char *col = colours[i % 12];
        const char *dash = i >= 12 ? " stroke-dasharray=\"5 3\"" : ""; // the second round of colours: dashed lines, hollow markers
        fprintf(f, "<polyline fill=\"none\" stroke=\"%s\" stroke-width=\"1.5\"%s points=\"", col, dash);
        for (int k = 0; k < s->n; k++) fprintf(f, "%.1f,%.1f ", PX(s->x[k]), PY(s->y[k]));
        fputs("\"/>\n", f);
        for (int k = 0; k < s->n; k++) {
            double px = PX(s->x[k]), py = PY(s->y[k]), tx, ty;
            fprintf(f, "<circle cx=\"%.1f\" cy=\"%.1f\" r=\"3\" fill=\"%s\" stroke=\"%s\"/>\n", px, py, i >= 12 ? "white" : col, col);
            if (!s->label[k][0]) continue;
            if (!place_label(px, py, s->label[k], 9, area, taken, ntaken, &tx, &ty)) {
                fputs("<!-- a label left out: no free place -->\n", f);
                continue;
            }
            box bb = text_box(tx, ty, 9, s->label[k]);
            taken[ntaken++] = bb;
            double cx = fmin(fmax(px, bb.x0), bb.x1), cy = fmin(fmax(py, bb.y0), bb.y1);
            if (hypot(cx - px, cy - py) > 8)
                fprintf(f, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"%s\" stroke-width=\"0.5\"/>\n", px, py, cx, cy, col);
            fprintf(f, "<text x=\"%.1f\" y=\"%.1f\" font-size=\"9\" fill=\"%s\">", tx, ty, col);
            text(f, s->label[k]);
            fputs("</text>\n", f);
        }
        double lx = L + (i % columns) * PW / 2, ly = T + PH + 58 + 18 * (i / columns);
        fprintf(f, "<line x1=\"%.0f\" y1=\"%.0f\" x2=\"%.0f\" y2=\"%.0f\" stroke=\"%s\" stroke-width=\"2\"%s/>", lx, ly - 4, lx + 22, ly - 4, col, dash);
        fprintf(f, "<text x=\"%.0f\" y=\"%.0f\">", lx + 28, ly);
        text(f, s->name);
        fputs("</text>\n", f);
    }
    fputs("</svg>\n", f);
    free(taken);
#undef PX
#undef PY
    if (fclose(f) != 0) {
        log_error("%s: cannot write", of.tmp_path);
        out_file_abort(&of);
        return BN_EFAIL;
    }
    return out_file_commit(&of);
}

void bench_charts_write(bench *b, const char *stem)
{
    if (!b->charts) return;
    for (int id = 0; id < BENCH_CHART_COUNT; id++) {
        const chart *c = &b->charts->c[id];
        if (!c->count) continue;
        char path[4400];
        snprintf(path, sizeof path, "%s-%s.svg", stem, chart_info[id].file);
        if (write_one(c, id, path) == BN_OK) printf("wrote %s\n", path);
    }
    free(b->charts);
    b->charts = NULL;
}
