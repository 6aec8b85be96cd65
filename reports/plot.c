/*
 * plot.c: SVG plots for reports (xy series, grouped/tornado bar charts, heatmaps, equal-
 * aspect line drawings), drawn with PLplot's "svg" device.
 *
 * PLplot keeps process-global state and is not thread-safe: every function here must be
 * called from one thread at a time (see pf_report.h). Each plot creates its own stream
 * (plmkstrm), routes PLplot's recoverable errors into a buffer (plsError) instead of
 * stderr, renders into memory (open_memstream handed to PLplot with plsfile: PLplot's
 * driver ignores failed writes, so a full disk or a file-size limit would leave a cut
 * SVG behind a successful report), ends the stream with plend1, restores the caller's
 * current stream and then writes the SVG into a temp file made by mkstemp in the report
 * directory, checking every write. Before a stream is made
 * the presence of the svg driver is checked (plgDevs), because PLplot exits the process
 * when plinit cannot find its device. Text given by callers has PLplot's escape character
 * '#' doubled so it prints literally. Markers are Unicode glyphs drawn with plstring.
 */
#include "report_priv.h"
#include "pf_file.h"

#include <errno.h>
#include <math.h>
#include <plplot.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define NPAL 10        /* palette colours 1..NPAL, cmap0 index = colour + 1 */
#define COL_BG 0       /* cmap0 index: white background */
#define COL_FG 1       /* black: axes, text */
#define COL_NAN 12     /* neutral grey for cells without a value */
#define COL_GRID 13    /* light grey grid */
#define COL_LEGBG 14   /* legend background */
#define COL_LIGHT 16   /* COL_LIGHT + i: colour i at 35 % opacity */
#define DENSE_PTS 500  /* point series longer than this are drawn small and translucent */
#define TXT 512        /* size of escaped text buffers (longer texts are cut) */
#define MARGIN 0.05    /* automatic ranges: 5 % of the data span on each side */

/* cmap0: background, foreground, the 10 palette colours (matplotlib "tab10", readable and
 * colour-blind-friendlier than PLplot's default), NaN grey, grid grey, legend background,
 * spare. */
static const PLINT pal_r[16] = {255, 0, 31, 255, 44, 214, 148, 140, 227, 127, 188, 23, 200, 225, 255, 90};
static const PLINT pal_g[16] = {255, 0, 119, 127, 160, 39, 103, 86, 119, 127, 189, 190, 200, 225, 255, 90};
static const PLINT pal_b[16] = {255, 0, 180, 14, 44, 40, 189, 75, 194, 127, 34, 207, 200, 225, 255, 90};

/* Marker glyphs by pf_marker_kind (UTF-8). */
static const char *const glyphs[] = {"\xe2\x97\x8f", /* ● dot */
                                     "\xe2\x98\x85", /* ★ star */
                                     "\xe2\x9c\x95", /* ✕ cross */
                                     "\xe2\x97\x8b", /* ○ circle */
                                     "\xe2\x96\xb3", /* △ triangle */
                                     "\xe2\x96\xa1", /* □ square */
                                     "\xe2\x97\x87", /* ◇ diamond */
                                     ""              /* PF_MARK_TEXT: the label alone */};
#define NGLYPH ((int)(sizeof glyphs / sizeof glyphs[0]))

typedef struct plot_ctx {
  pf_report *r;
  const pf_plot_spec *spec;
  char *final;     /* dir/name.svg */
  char *tmp;       /* temp path the SVG is written to */
  FILE *mem;       /* PLplot's output stream (open_memstream; PLplot closes it) */
  char *buf;       /* its buffer, valid once closed */
  size_t len;
  PLINT old_strm;  /* caller's current stream, restored at the end */
  int have_strm;   /* a stream was created and must be ended */
  PLINT errcode;   /* set by PLplot's plabort through plsError */
  char errmsg[1024];
  int w, h;        /* px */
} plot_ctx;

/* Copies src into dst (size n) doubling '#'; NULL -> "". Cuts at a UTF-8 boundary. */
static const char *pltxt(char *dst, size_t n, const char *src) {
  size_t k = 0;
  if (src) {
    for (const char *p = src; *p && k + 3 < n; p++) {
      if (*p == '#') dst[k++] = '#';
      dst[k++] = (*p == '\n' || *p == '\r' || *p == '\t') ? ' ' : *p;
    }
    if (*src && strlen(src) + 3 >= n)
      while (k > 0 && ((unsigned char)dst[k - 1] & 0xC0) == 0x80) k--;
    if (k > 0 && ((unsigned char)dst[k - 1] & 0xC0) == 0xC0) k--;
  }
  dst[k] = '\0';
  return dst;
}

/* Rough printed width of a string in character heights (PLplot's sans font: ~0.6). */
static double text_em(const char *s) {
  double n = 0;
  for (const unsigned char *p = (const unsigned char *)(s ? s : ""); *p; p++)
    if ((*p & 0xC0) != 0x80) n += 1;
  return 0.6 * n;
}

static int valid_color(int c) { return c >= 0 && c <= PF_COLOR_PALE; }
static PLINT cmap0_of(int color, int auto_index) {
  if (color == PF_COLOR_AUTO) return 2 + (PLINT)(auto_index % NPAL);
  if (color == PF_COLOR_BLACK) return COL_FG;
  if (color == PF_COLOR_PALE) return COL_NAN;
  return (PLINT)color + 1;
}

static int valid_name(const char *s) {
  size_t n = s ? strlen(s) : 0;
  if (n < 1 || n > 64 || s[0] == '.') return 0;
  for (size_t i = 0; i < n; i++) {
    char c = s[i];
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
          c == '_' || c == '-' || c == '.'))
      return 0;
  }
  return 1;
}

void pf_plot_spec_init(pf_plot_spec *spec, const char *name) {
  memset(spec, 0, sizeof *spec);
  spec->name = name;
  spec->xmin = spec->xmax = spec->ymin = spec->ymax = NAN;
  spec->zmin = spec->zmax = NAN;
}

/* Failure before or after PLplot: records in err and r. */
static int fail(pf_report *r, pf_error *err, int st, const char *fmt, const char *a, const char *b) {
  pf_error e;
  pf_seterr(&e, st, fmt, a ? a : "", b ? b : "");
  if (err) *err = e;
  if (r) pf_rep_fail(r, &e);
  return st;
}

/* 1 if PLplot knows the svg device (otherwise plinit would exit the process). plgDevs
 * fills caller-provided arrays of *ndev entries (it warns on stderr if they are too
 * small: 256 is far above the ~20 drivers PLplot has). */
static int have_svg(void) {
  enum { MAXDEV = 256 };
  const char *menu[MAXDEV], *names[MAXDEV];
  const char **pm = menu, **pn = names;
  int ndev = MAXDEV;
  plgDevs(&pm, &pn, &ndev);
  for (int i = 0; i < ndev && i < MAXDEV; i++)
    if (names[i] && strcmp(names[i], "svg") == 0) return 1;
  return 0;
}

/* Validates, creates the temp file and starts a PLplot stream on it. */
static int plot_begin(pf_report *r, const pf_plot_spec *spec, plot_ctx *c, const char *fn,
                      pf_error *err) {
  memset(c, 0, sizeof *c);
  c->r = r;
  c->spec = spec;
  if (!r) return pf_seterr(err, PF_ERR_INVALID, "%s: report is NULL", fn);
  int st = pf_report_status(r, NULL);
  if (st != PF_OK) {
    pf_report_status(r, err);
    return st;
  }
  if (!spec) return fail(r, err, PF_ERR_INVALID, "%s: plot spec is NULL%s", fn, "");
  if (!valid_name(spec->name))
    return fail(r, err, PF_ERR_INVALID,
                "plot name '%s' is invalid: expected 1-64 characters of [A-Za-z0-9_.-], not "
                "starting with '.'%s", spec->name ? spec->name : "(NULL)", "");
  c->w = spec->width_px > 0 ? spec->width_px : 800;
  c->h = spec->height_px > 0 ? spec->height_px : 500;
  if (c->w < 100 || c->w > 10000 || c->h < 100 || c->h > 10000)
    return fail(r, err, PF_ERR_INVALID, "plot '%s': size must be 100..10000 px per side%s",
                spec->name, "");
  char base[80];
  snprintf(base, sizeof base, "%s.svg", spec->name);
  c->final = pf_rep_join(pf_report_dir(r), base);
  if (!c->final) return fail(r, err, PF_ERR_NOMEM, "out of memory for plot '%s'%s", spec->name, "");
  if (pf_rep_has_file(r, c->final)) {
    free(c->final);
    c->final = NULL;
    return fail(r, err, PF_ERR_INVALID, "plot name '%s' is used twice in report '%s'",
                spec->name, pf_report_dir(r));
  }
  if (!have_svg()) {
    free(c->final);
    c->final = NULL;
    return fail(r, err, PF_ERR_INTERNAL,
                "PLplot has no 'svg' device (package libplplot17 / PLPLOT_DRV_DIR)%s%s", "", "");
  }
  pf_error e;
  pf_clearerr(&e);
  if ((st = pf_tempfile(c->final, &c->tmp, NULL, &e)) != PF_OK) {
    free(c->final);
    c->final = NULL;
    if (err) *err = e;
    return pf_rep_fail(r, &e);
  }
  plgstrm(&c->old_strm);
  PLINT s = -1;
  plmkstrm(&s);
  if (s < 0) {
    unlink(c->tmp);
    free(c->tmp);
    free(c->final);
    c->tmp = c->final = NULL;
    plsstrm(c->old_strm);
    return fail(r, err, PF_ERR_INTERNAL, "PLplot: cannot create a new stream for plot '%s'%s",
                spec->name, "");
  }
  c->have_strm = 1;
  plsError(&c->errcode, c->errmsg);
  plsdev("svg");
  if (!(c->mem = open_memstream(&c->buf, &c->len)))
    return fail(r, err, PF_ERR_NOMEM, "out of memory for plot '%s'%s", spec->name, "");
  plsfile(c->mem);
  plspage(0.0, 0.0, (PLINT)c->w, (PLINT)c->h, 0, 0);
  plscmap0(pal_r, pal_g, pal_b, 16);
  /* translucent copies of the 16 colours at COL_LIGHT + i, for dense point clouds */
  plscmap0n(32);
  for (int i = 0; i < 16; i++) plscol0a(COL_LIGHT + i, pal_r[i], pal_g[i], pal_b[i], 0.35);
  /* cmap1 for heatmaps: a viridis-like ramp (dark blue -> green -> yellow), perceptually
   * ordered and readable in grey-scale print. */
  static const PLFLT pos[5] = {0.0, 0.25, 0.5, 0.75, 1.0};
  static const PLFLT cr[5] = {0.267, 0.230, 0.128, 0.369, 0.993};
  static const PLFLT cg[5] = {0.005, 0.322, 0.567, 0.789, 0.906};
  static const PLFLT cb[5] = {0.329, 0.546, 0.551, 0.383, 0.144};
  plscmap1n(256);
  plscmap1l(1, 5, pos, cr, cg, cb, NULL);
  plinit();
  if (c->errcode) return PF_ERR_INTERNAL;
  pladv(0);
  plschr(0.0, 1.0);
  plwidth(1.0);
  return PF_OK;
}

/* Writes the rendered SVG (c->buf) into its temp file; a failed write (ENOSPC, EFBIG)
 * fails the report with the reason. */
static int plot_save(plot_ctx *c, pf_error *err) {
  pf_error e;
  pf_clearerr(&e);
  FILE *f = c->buf ? fopen(c->tmp, "w") : NULL;
  if (!f)
    return fail(c->r, err, c->buf ? PF_ERR_IO : PF_ERR_NOMEM, "%s: cannot write: %s", c->final,
                c->buf ? strerror(errno) : "out of memory");
  errno = 0;
  if (fwrite(c->buf, 1, c->len, f) != c->len) { /* the reason now: stdio keeps only the flag */
    const int we = errno ? errno : EIO;
    fclose(f);
    return fail(c->r, err, PF_ERR_IO, "%s: cannot write: %s", c->final, strerror(we));
  }
  if (pf_stream_close(f, c->final, &e) != PF_OK) {
    if (err) *err = e;
    return pf_rep_fail(c->r, &e);
  }
  return PF_OK;
}

/* Ends the stream; on success registers the SVG and links it from the Markdown. */
static int plot_end(plot_ctx *c, int st, pf_error *err) {
  if (c->have_strm) {
    PLINT level = 0;
    plglevel(&level); /* initialised: plend1 closes the output stream (PLplot's plCloseFile) */
    plend1();
    plsstrm(c->old_strm);
    c->have_strm = 0;
    if (level <= 0 && c->mem) fclose(c->mem);
    c->mem = NULL;
  }
  if (st == PF_OK && !c->errcode) st = plot_save(c, err);
  free(c->buf);
  c->buf = NULL;
  const pf_plot_spec *spec = c->spec;
  if (c->errcode) { /* PLplot reported an error (plabort) into our buffer */
    if (pf_report_status(c->r, NULL) == PF_OK)
      fail(c->r, err, PF_ERR_INTERNAL, "PLplot failed on plot '%s': %s", spec->name,
           c->errmsg[0] ? c->errmsg : "unknown error");
    if (st == PF_OK) st = PF_ERR_INTERNAL;
  }
  if (st != PF_OK && pf_report_status(c->r, NULL) == PF_OK)
    fail(c->r, err, st, "plot '%s' failed%s", spec->name, "");
  if (st == PF_OK) {
    char *tmp = c->tmp;
    c->tmp = NULL; /* ownership moves to the report, also on failure */
    if (pf_rep_add_file(c->r, tmp, c->final) != PF_OK) st = pf_report_status(c->r, err);
  }
  if (c->tmp) {
    unlink(c->tmp);
    free(c->tmp);
    c->tmp = NULL;
  }
  free(c->final);
  c->final = NULL;
  if (st != PF_OK) return st;
  pf_rep_block(c->r);
  FILE *f = pf_rep_stream(c->r);
  if (!f) return pf_report_status(c->r, err);
  const char *cap = spec->caption ? spec->caption : spec->title ? spec->title : spec->name;
  fputs("![", f);
  for (const char *p = cap; *p; p++) {
    if (*p == '[' || *p == ']' || *p == '\\') fputc('\\', f);
    fputc((*p == '\n' || *p == '\r') ? ' ' : *p, f);
  }
  fprintf(f, "](%s.svg)\n\n", spec->name);
  return PF_OK;
}

/* Range from finite data [dmin, dmax] (dmin > dmax: none) and fixed ends (NaN = auto). */
static int make_range(double dmin, double dmax, double fixlo, double fixhi, double *lo, double *hi) {
  if (!(dmin <= dmax)) {
    dmin = 0.0;
    dmax = 1.0;
  }
  double span = dmax - dmin, mag = fmax(fabs(dmin), fabs(dmax));
  if (!isfinite(span)) return PF_ERR_INVALID;
  if (span <= 1e-9 * mag || span == 0.0) { /* constant data (to ~9 digits) */
    double d = mag > 0 ? MARGIN * mag : 1.0;
    double mid = 0.5 * (dmin + dmax);
    dmin = mid - d;
    dmax = mid + d;
  } else {
    dmin -= MARGIN * span;
    dmax += MARGIN * span;
  }
  *lo = isfinite(fixlo) ? fixlo : dmin;
  *hi = isfinite(fixhi) ? fixhi : dmax;
  if (!(*lo < *hi)) {
    if (isfinite(fixlo) && isfinite(fixhi)) return PF_ERR_INVALID;
    double d = fabs(isfinite(fixlo) ? *lo : *hi);
    d = d > 0 ? 0.1 * d : 1.0;
    if (isfinite(fixlo)) *hi = *lo + d;
    else *lo = *hi - d;
  }
  return isfinite(*hi - *lo) ? PF_OK : PF_ERR_INVALID;
}

static void minmax(double v, double *mn, double *mx) {
  if (!isfinite(v)) return;
  if (v < *mn) *mn = v;
  if (v > *mx) *mx = v;
}

/* Grid, box, labels and title for the current viewport/window. */
static void draw_frame(const pf_plot_spec *spec, const char *xopt, const char *yopt, int grid) {
  char a[TXT], b[TXT], t[TXT];
  /* Up to 6 digits before PLplot switches to a separate "(x10^n)" axis exponent, which
   * reads badly and is easily clipped (e.g. for linkage coordinates in m, 0.01..0.06). */
  plsxax(6, 0);
  plsyax(6, 0);
  if (grid) {
    plcol0(COL_GRID);
    int ylog = strchr(yopt, 'l') != NULL; /* grid at decades on a log axis */
    plbox(grid & 1 ? "g" : "", 0.0, 0, grid & 2 ? (ylog ? "gl" : "g") : "", 0.0, 0);
  }
  plcol0(COL_FG);
  plbox(xopt, 0.0, 0, yopt, 0.0, 0);
  pllab(pltxt(a, TXT, spec->xlabel), pltxt(b, TXT, spec->ylabel), pltxt(t, TXT, spec->title));
}

/* ---------------------------------------------------------------- legends */

typedef struct legend {
  int n, cap;
  PLINT *opt, *tcol, *bcol, *bpat, *lcol, *lsty, *scol, *snum;
  PLFLT *bscale, *bwidth, *lwidth, *sscale;
  const char **text, **sym;
  char *store; /* escaped texts, TXT bytes each */
} legend;

static int legend_init(legend *L, int cap) {
  memset(L, 0, sizeof *L);
  if (cap < 1) cap = 1;
  L->cap = cap;
  size_t n = (size_t)cap;
  L->opt = calloc(8 * n, sizeof(PLINT));
  L->bscale = calloc(4 * n, sizeof(PLFLT));
  L->text = calloc(2 * n, sizeof(char *));
  L->store = calloc(n, TXT);
  if (!L->opt || !L->bscale || !L->text || !L->store) return PF_ERR_NOMEM;
  L->tcol = L->opt + n; L->bcol = L->opt + 2 * n; L->bpat = L->opt + 3 * n;
  L->lcol = L->opt + 4 * n; L->lsty = L->opt + 5 * n; L->scol = L->opt + 6 * n;
  L->snum = L->opt + 7 * n;
  L->bwidth = L->bscale + n; L->lwidth = L->bscale + 2 * n; L->sscale = L->bscale + 3 * n;
  L->sym = L->text + n;
  return PF_OK;
}

static void legend_free(legend *L) {
  free(L->opt);
  free(L->bscale);
  free(L->text);
  free(L->store);
}

/* Adds an entry: kind PL_LEGEND_LINE / SYMBOL / COLOR_BOX (may be or'ed LINE|SYMBOL). */
static void legend_add(legend *L, PLINT kind, const char *name, PLINT color, const char *glyph) {
  if (!name || L->n >= L->cap) return;
  int i = L->n++;
  L->opt[i] = kind;
  L->tcol[i] = COL_FG;
  L->text[i] = pltxt(L->store + (size_t)i * TXT, TXT, name);
  L->bcol[i] = color; L->bpat[i] = 0; L->bscale[i] = 0.8; L->bwidth[i] = 1.0;
  L->lcol[i] = color; L->lsty[i] = 1; L->lwidth[i] = 2.0;
  L->scol[i] = color; L->sscale[i] = 0.9; L->snum[i] = 1;
  L->sym[i] = glyph ? glyph : "";
}

static int legend_has(const legend *L, const char *name, PLINT kind, const char *glyph) {
  char buf[TXT];
  pltxt(buf, TXT, name);
  for (int i = 0; i < L->n; i++)
    if (L->opt[i] == kind && strcmp(L->text[i], buf) == 0 && (!glyph || strcmp(L->sym[i], glyph) == 0))
      return 1;
  return 0;
}

static void legend_draw(const legend *L, PLINT position, PLFLT x, PLFLT y, PLINT nrow, PLINT ncol) {
  if (L->n == 0) return;
  PLFLT lw, lh;
  plcol0(COL_FG);
  pllegend(&lw, &lh, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX, position, x, y, 0.06,
           COL_LEGBG, COL_FG, 1, nrow, ncol, L->n, L->opt, 1.0, 0.85, 2.0, 0.0, L->tcol,
           L->text, L->bcol, L->bpat, L->bscale, L->bwidth, L->lcol, L->lsty, L->lwidth,
           L->scol, L->sscale, L->snum, L->sym);
}

/* ---------------------------------------------------------------- legend placement
 * A legend must hide no data. The viewport is divided into OCC_NX x OCC_NY cells in
 * normalised coordinates (0..1 along each axis, independent of the viewport's size), the
 * cells that data touch are marked, and the legend goes into the first corner (top right,
 * top left, bottom right, bottom left) whose box touches no marked cell. When every corner
 * holds data, the viewport is narrowed and the legend goes outside the axes on the right. */

#define OCC_NX 80
#define OCC_NY 50

typedef struct occ {
  unsigned char c[OCC_NY][OCC_NX];
} occ;

static void occ_point(occ *o, double u, double v) {
  if (!(u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0)) return;
  int i = (int)(u * OCC_NX), j = (int)(v * OCC_NY);
  o->c[j < OCC_NY ? j : OCC_NY - 1][i < OCC_NX ? i : OCC_NX - 1] = 1;
}

/* Marks the cells along a segment (sampled at half a cell, so no cell is skipped). */
static void occ_segment(occ *o, double u0, double v0, double u1, double v1) {
  double d = fmax(fabs(u1 - u0) * OCC_NX, fabs(v1 - v0) * OCC_NY);
  if (!isfinite(d)) return;
  int n = (int)fmin(ceil(2.0 * d), 4.0 * (OCC_NX + OCC_NY));
  for (int k = 0; k <= n; k++) {
    double t = n ? (double)k / n : 0.0;
    occ_point(o, u0 + t * (u1 - u0), v0 + t * (v1 - v0));
  }
}

/* Marks every cell of a rectangle (clipped to the viewport). */
static void occ_rect(occ *o, double u0, double u1, double v0, double v1) {
  if (!(u0 <= u1) || !(v0 <= v1)) return;
  int i0 = (int)fmax(0.0, floor(u0 * OCC_NX)), i1 = (int)fmin(OCC_NX - 1.0, ceil(u1 * OCC_NX) - 1);
  int j0 = (int)fmax(0.0, floor(v0 * OCC_NY)), j1 = (int)fmin(OCC_NY - 1.0, ceil(v1 * OCC_NY) - 1);
  for (int j = j0; j <= j1; j++)
    for (int i = i0; i <= i1; i++) o->c[j][i] = 1;
}

static int occ_free(const occ *o, double u0, double u1, double v0, double v1) {
  int i0 = (int)fmax(0.0, floor(u0 * OCC_NX)), i1 = (int)fmin(OCC_NX - 1.0, ceil(u1 * OCC_NX) - 1);
  int j0 = (int)fmax(0.0, floor(v0 * OCC_NY)), j1 = (int)fmin(OCC_NY - 1.0, ceil(v1 * OCC_NY) - 1);
  for (int j = j0; j <= j1; j++)
    for (int i = i0; i <= i1; i++)
      if (o->c[j][i]) return 0;
  return 1;
}

/* World -> normalised viewport coordinates of the current window. */
typedef struct wmap {
  double x0, x1, y0, y1;
} wmap;
static double wu(const wmap *w, double x) { return (x - w->x0) / (w->x1 - w->x0); }
static double wv(const wmap *w, double y) { return (y - w->y0) / (w->y1 - w->y0); }

/* Where pllegend draws: position flags, offsets (normalised viewport units), rows and
 * columns (0 = one column). */
typedef struct legend_pos {
  PLINT pos;
  PLFLT x, y;
  PLINT nrow, ncol;
} legend_pos;

#define LEG_DX 0.02 /* legend offset from the axes, fraction of the viewport */
#define LEGEND_EM (0.86 / 0.6) /* PLplot's string length over text_em's estimate */
#define LEG_DY 0.03

/* Chooses the legend's place for the current viewport (set by the caller; raised here
 * when the legend must go outside). The box size is estimated from the entries: sample
 * line 0.06 of the viewport, texts at 0.85 of the character height, 2 heights per row.
 * Outside, the legend goes below the axes in as few rows as fit the width: that costs
 * far less of the plot than a column on the right. */
static legend_pos legend_place(const legend *L, const occ *o) {
  legend_pos lp = {PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE, LEG_DX, LEG_DY, 0, 0};
  if (L->n == 0) return lp;
  PLFLT def_mm, ht_mm, sx0, sx1, sy0, sy1, vx0, vx1, vy0, vy1;
  plgchr(&def_mm, &ht_mm);
  plgspa(&sx0, &sx1, &sy0, &sy1);
  plgvpd(&vx0, &vx1, &vy0, &vy1);
  double ph = sy1 - sy0, vw = (vx1 - vx0) * (sx1 - sx0), vh = (vy1 - vy0) * ph;
  double maxem = 0, ch = 0.85 * ht_mm;
  for (int i = 0; i < L->n; i++) maxem = fmax(maxem, text_em(L->text[i]));
  /* pllegend sizes its box with PLplot's own string length, about 0.86 character heights
   * per character (measured on the svg device), not text_em's 0.6: estimated with 0.6, a
   * two-column legend below the axes ran past the page's right edge and was cut */
  double w_mm = 0.06 * vw + (2.0 + LEGEND_EM * maxem) * ch + ch, h_mm = (2.0 * L->n + 0.5) * ch;
  double fw = w_mm / vw + LEG_DX, fh = h_mm / vh + LEG_DY;
  static const PLINT corner[4] = {PL_POSITION_TOP | PL_POSITION_RIGHT,
                                  PL_POSITION_TOP | PL_POSITION_LEFT,
                                  PL_POSITION_BOTTOM | PL_POSITION_RIGHT,
                                  PL_POSITION_BOTTOM | PL_POSITION_LEFT};
  for (int k = 0; k < 4 && fw < 0.6 && fh < 0.6; k++) {
    double u0 = (corner[k] & PL_POSITION_RIGHT) ? 1.0 - fw : 0.0;
    double v0 = (corner[k] & PL_POSITION_TOP) ? 1.0 - fh : 0.0;
    if (occ_free(o, u0, u0 + fw, v0, v0 + fh)) {
      lp.pos = corner[k] | PL_POSITION_INSIDE;
      return lp;
    }
  }
  /* below the axes the legend is centred on them and may be as wide as the page allows */
  const double pw = sx1 - sx0, mid = 0.5 * (vx0 + vx1) * pw;
  const double avail = 0.98 * 2.0 * fmin(mid, pw - mid);
  int nrow = 1, ncol = L->n;
  while (ncol > 1 && ncol * w_mm > avail) {
    nrow++;
    ncol = (L->n + nrow - 1) / nrow;
  }
  double bottom = vy0 + ((2.0 * nrow + 1.0) * ch + ht_mm) / ph; /* room below the x label */
  plvpor(vx0, vx1, bottom, vy1);
  lp.pos = PL_POSITION_BOTTOM | PL_POSITION_OUTSIDE;
  lp.x = 0.0;
  lp.y = 4.6 * ht_mm / ((vy1 - bottom) * ph); /* below the tick labels and the x label */
  lp.nrow = nrow;
  lp.ncol = ncol;
  return lp;
}

/* ---------------------------------------------------------------- xy plots */

/* Finite runs of one series in world coordinates (log10 y on a log axis), drawn (draw = 1)
 * or only marked in o (o may be NULL). mark_every > 0 adds a marker every mark_every
 * points (a series drawn over an identical one). */
static void draw_runs(const pf_series *S, int logy, PLFLT *bx, PLFLT *by, int draw,
                      size_t mark_every, occ *o, const wmap *w) {
  const size_t n = S->n;
  const int style = S->style;
  size_t k = 0;
  for (size_t i = 0; i <= n; i++) {
    int ok = i < n && isfinite(S->x[i]) && isfinite(S->y[i]) && (!logy || S->y[i] > 0);
    if (ok) {
      double yy = logy ? log10(S->y[i]) : S->y[i];
      if (style == PF_STYLE_STEP && k > 0) {
        bx[k] = S->x[i];
        by[k] = by[k - 1];
        k++;
      }
      bx[k] = S->x[i];
      by[k] = yy;
      k++;
      continue;
    }
    int pts = k > 0 && (style == PF_STYLE_POINTS || style == PF_STYLE_LINE_POINTS || k == 1);
    if (o) {
      for (size_t j = 0; j < k; j++) {
        if (j > 0 && style != PF_STYLE_POINTS)
          occ_segment(o, wu(w, bx[j - 1]), wv(w, by[j - 1]), wu(w, bx[j]), wv(w, by[j]));
        else occ_point(o, wu(w, bx[j]), wv(w, by[j]));
      }
    }
    if (draw && k >= 2 && style != PF_STYLE_POINTS) plline((PLINT)k, bx, by);
    if (draw && (pts || mark_every > 0)) {
      pllsty(1);
      plschr(0.0, pts ? (n > DENSE_PTS ? 0.4 : 0.6) : 0.8);
      for (size_t j = 0; j < k; j++) {
        int keep = pts ? (style != PF_STYLE_STEP || j % 2 == 0 || j + 1 == k) : j % mark_every == 0;
        if (keep) plstring(1, &bx[j], &by[j], glyphs[pts ? PF_MARK_DOT : PF_MARK_DIAMOND]);
      }
      plschr(0.0, 1.0);
    }
    k = 0;
  }
}

/* 1 if series b lies on series a on this plot: the same x values and every y within tol
 * (world units; log10 on a log axis). *dmax receives the largest |difference|. */
static int coincide(const pf_series *a, const pf_series *b, int logy, double tol, double *dmax) {
  if (a->n != b->n || a->n == 0 || a->style == PF_STYLE_POINTS || b->style == PF_STYLE_POINTS)
    return 0;
  double dm = 0;
  size_t nboth = 0;
  for (size_t i = 0; i < a->n; i++) {
    int fa = isfinite(a->x[i]) && isfinite(a->y[i]) && (!logy || a->y[i] > 0);
    int fb = isfinite(b->x[i]) && isfinite(b->y[i]) && (!logy || b->y[i] > 0);
    if (fa != fb) return 0;
    if (!fa) continue;
    if (a->x[i] != b->x[i]) return 0;
    double d = logy ? fabs(log10(a->y[i]) - log10(b->y[i])) : fabs(a->y[i] - b->y[i]);
    if (!(d <= tol)) return 0;
    dm = fmax(dm, d);
    nboth++;
  }
  *dmax = dm;
  return nboth > 0;
}

/* Validates the series and gathers their ranges (log10 y on a log axis). */
static int xy_check(pf_report *r, const pf_plot_spec *spec, const pf_series *series, int nseries,
                    size_t *nmax, double *mn, pf_error *err) {
  static const char fn[] = "pf_report_plot_xy";
  if (nseries < 1 || !series)
    return fail(r, err, PF_ERR_INVALID, "%s: nseries must be >= 1 with a non-NULL array%s", fn, "");
  for (int s = 0; s < nseries; s++) {
    const pf_series *S = &series[s];
    if (S->n > 0 && (!S->x || !S->y))
      return fail(r, err, PF_ERR_INVALID, "%s: series '%s' has NULL x or y", fn, S->name);
    if (S->style < PF_STYLE_LINE || S->style > PF_STYLE_STEP || !valid_color(S->color))
      return fail(r, err, PF_ERR_INVALID, "%s: series '%s' has an invalid style or color "
                  "(style 0..3, color 0..11)", fn, S->name);
    if (S->n > *nmax) *nmax = S->n;
    for (size_t i = 0; i < S->n; i++) {
      if (!isfinite(S->x[i]) || !isfinite(S->y[i]) || (spec->logy && S->y[i] <= 0)) continue;
      minmax(S->x[i], &mn[0], &mn[1]);
      minmax(spec->logy ? log10(S->y[i]) : S->y[i], &mn[2], &mn[3]);
    }
  }
  if (spec->logy && ((isfinite(spec->ymin) && spec->ymin <= 0) || (isfinite(spec->ymax) && spec->ymax <= 0)))
    return fail(r, err, PF_ERR_INVALID, "%s: plot '%s': log axis needs ymin, ymax > 0", fn, spec->name);
  return PF_OK;
}

/* World window of an xy plot from the data ranges mn = {xmin, xmax, ymin, ymax}. */
static int xy_window(pf_report *r, const pf_plot_spec *spec, const double *mn, wmap *w,
                     pf_error *err) {
  double fy0 = spec->logy && isfinite(spec->ymin) ? log10(spec->ymin) : spec->ymin;
  double fy1 = spec->logy && isfinite(spec->ymax) ? log10(spec->ymax) : spec->ymax;
  if (make_range(mn[0], mn[1], spec->xmin, spec->xmax, &w->x0, &w->x1) ||
      make_range(mn[2], mn[3], fy0, fy1, &w->y0, &w->y1))
    return fail(r, err, PF_ERR_INVALID, "pf_report_plot_xy: plot '%s': invalid axis range (need "
                "min < max, finite span)", spec->name, "");
  /* A log axis shows labels only at decades: automatic ends snap to whole decades. */
  if (spec->logy && mn[2] <= mn[3]) {
    if (!isfinite(fy0)) w->y0 = floor(mn[2]);
    if (!isfinite(fy1)) w->y1 = ceil(mn[3]);
    if (!(w->y1 > w->y0)) {
      if (isfinite(fy1)) w->y0 = w->y1 - 1.0;
      else w->y1 = w->y0 + 1.0;
    }
  }
  return PF_OK;
}

/* Coincidence tolerance: 0.2 % of the vertical span, about one pixel of a 500 px plot. */
#define SAME_FRAC 0.002

pf_status pf_report_plot_xy(pf_report *r, const pf_plot_spec *spec, const pf_series *series,
                      int nseries, pf_error *err) {
  size_t nmax = 0;
  double mn[4] = {INFINITY, -INFINITY, INFINITY, -INFINITY};
  wmap w = {0, 1, 0, 1};
  if (r && spec) {
    int st0 = xy_check(r, spec, series, nseries, &nmax, mn, err);
    if (st0 == PF_OK) st0 = xy_window(r, spec, mn, &w, err);
    if (st0 != PF_OK) return st0;
  }
  plot_ctx c;
  int st = plot_begin(r, spec, &c, "pf_report_plot_xy", err);
  if (st != PF_OK) return c.have_strm ? plot_end(&c, st, err) : st;
  PLFLT *bx = malloc((2 * nmax + 1) * sizeof *bx), *by = malloc((2 * nmax + 1) * sizeof *by);
  int *same = calloc((size_t)nseries, sizeof *same);
  double *sdiff = calloc((size_t)nseries, sizeof *sdiff);
  occ *o = calloc(1, sizeof *o);
  legend L;
  if (legend_init(&L, nseries) != PF_OK || !bx || !by || !same || !sdiff || !o) {
    st = fail(r, err, PF_ERR_NOMEM, "out of memory drawing plot '%s'%s", spec->name, "");
    goto out;
  }
  /* first pass: coinciding series, legend entries (line style = position among the line
   * series: solid, dashes, ...), occupied cells */
  char txt[TXT];
  int nline = 0;
  for (int s = 0; s < nseries; s++) {
    const pf_series *S = &series[s];
    same[s] = -1;
    for (int a = 0; a < s && same[s] < 0; a++)
      if (coincide(&series[a], S, spec->logy, SAME_FRAC * (w.y1 - w.y0), &sdiff[s])) same[s] = a;
    PLINT col = cmap0_of(S->color, s);
    if (S->style == PF_STYLE_POINTS && S->n > DENSE_PTS) col += COL_LIGHT;
    PLINT kind = S->style == PF_STYLE_POINTS ? PL_LEGEND_SYMBOL
               : S->style == PF_STYLE_LINE_POINTS || same[s] >= 0 ? (PL_LEGEND_LINE | PL_LEGEND_SYMBOL)
               : PL_LEGEND_LINE;
    const char *nm = S->name;
    if (nm && same[s] >= 0 && series[same[s]].name) {
      snprintf(txt, sizeof txt, "%s (= %s)", nm, series[same[s]].name);
      nm = txt;
    }
    legend_add(&L, kind, nm, col, glyphs[same[s] >= 0 ? PF_MARK_DIAMOND : PF_MARK_DOT]);
    if (S->name) {
      L.sscale[L.n - 1] = same[s] >= 0 ? 0.8 : 0.6;
      L.lsty[L.n - 1] = 1 + nline % 8;
    }
    if (S->style != PF_STYLE_POINTS) nline++;
    draw_runs(S, spec->logy, bx, by, 0, 0, o, &w);
  }
  plvsta();
  legend_pos lp = legend_place(&L, o);
  plwind(w.x0, w.x1, w.y0, w.y1);
  draw_frame(spec, "bcnst", spec->logy ? "bcnstvl" : "bcnstv", 3);
  nline = 0;
  for (int s = 0; s < nseries; s++) {
    const pf_series *S = &series[s];
    plcol0(cmap0_of(S->color, s) + (S->style == PF_STYLE_POINTS && S->n > DENSE_PTS ? COL_LIGHT : 0));
    plwidth(2.0);
    pllsty(1 + nline % 8);
    size_t every = same[s] >= 0 ? (S->n > 25 ? S->n / 25 : 1) : 0;
    draw_runs(S, spec->logy, bx, by, 1, every, NULL, &w);
    pllsty(1);
    plwidth(1.0);
    if (S->style != PF_STYLE_POINTS) nline++;
  }
  legend_draw(&L, lp.pos, lp.x, lp.y, lp.nrow, lp.ncol);
out:
  legend_free(&L);
  free(bx);
  free(by);
  free(o);
  st = plot_end(&c, st, err);
  for (int s = 0; st == PF_OK && s < nseries; s++)
    if (same[s] >= 0)
      pf_report_para(r, "Note: on this plot '%s' coincides with '%s' (largest difference %.3g in "
                     "the units of the vertical axis%s, below one pixel); it is drawn dashed with "
                     "diamond markers on top.", series[s].name ? series[s].name : "a series",
                     series[same[s]].name ? series[same[s]].name : "another series", sdiff[s],
                     spec->logy ? ", as log10" : "");
  free(same);
  free(sdiff);
  return st;
}

/* ---------------------------------------------------------------- bar charts */

static void fill_rect(double x0, double x1, double y0, double y1) {
  PLFLT px[5] = {x0, x1, x1, x0, x0}, py[5] = {y0, y0, y1, y1, y0};
  plfill(4, px, py);
}

/* Value range of a bar chart (always includes zero and the error bar ends; symmetric about
 * zero for a horizontal chart with a negative value). */
static int bar_range(pf_report *r, const pf_plot_spec *spec, int ncat, const char *const *labels,
                     const pf_bar_group *groups, int ngroups, double *v0, double *v1,
                     pf_error *err) {
  static const char fn[] = "pf_report_plot_bars";
  double vmn = 0.0, vmx = 0.0;
  int negative = 0;
  if (ncat < 1 || ngroups < 1 || !groups || !labels)
    return fail(r, err, PF_ERR_INVALID, "%s: need ncat >= 1, ngroups >= 1 and non-NULL "
                "labels and groups%s", fn, "");
  for (int g = 0; g < ngroups; g++) {
    const pf_bar_group *G = &groups[g];
    if (!G->value || (!G->lo) != (!G->hi) || !valid_color(G->color))
      return fail(r, err, PF_ERR_INVALID, "%s: group '%s' needs values, lo and hi both or "
                  "neither, color 0..11", fn, G->name);
    for (int k = 0; k < ncat; k++) {
      minmax(G->value[k], &vmn, &vmx);
      if (G->lo && isfinite(G->value[k])) {
        minmax(G->lo[k], &vmn, &vmx);
        minmax(G->hi[k], &vmn, &vmx);
      }
      if (G->value[k] < 0) negative = 1;
    }
  }
  if (spec->horizontal && negative) { /* tornado: centred on zero */
    double m = fmax(fabs(vmn), fabs(vmx));
    vmn = -m;
    vmx = m;
  }
  double flo = spec->horizontal ? spec->xmin : spec->ymin;
  double fhi = spec->horizontal ? spec->xmax : spec->ymax;
  if (make_range(vmn, vmx, flo, fhi, v0, v1))
    return fail(r, err, PF_ERR_INVALID, "%s: plot '%s': invalid value range", fn, spec->name);
  /* Bars start at zero: do not pad below a zero data minimum (unless fixed). */
  if (vmn == 0.0 && !isfinite(flo)) *v0 = 0.0;
  if (vmx == 0.0 && !isfinite(fhi)) *v1 = 0.0;
  if (!(*v0 < *v1)) *v1 = *v0 + 1.0;
  return PF_OK;
}

/* Bar k of group g: extent [a, b] across the category axis, [lo, hi] along the values. */
static void bar_rect(const pf_plot_spec *spec, int ncat, int ngroups, int g, int k, double v,
                     double v0, double v1, double *a, double *b, double *lo, double *hi) {
  double bw = 0.8 / ngroups;
  double pos = spec->horizontal ? ncat - 1 - k : k;
  *a = pos - 0.4 + g * bw + 0.05 * bw;
  *b = pos - 0.4 + (g + 1) * bw - 0.05 * bw;
  if (spec->horizontal) { /* first group on top */
    *b = pos + 0.4 - g * bw - 0.05 * bw;
    *a = *b - 0.9 * bw;
  }
  *lo = fmax(fmin(0.0, v), v0);
  *hi = fmin(fmax(0.0, v), v1);
}

/* Category axis range and its labels; sets the viewport (margins from the labels). */
static void bar_axes(const pf_plot_spec *spec, int ncat, const char *const *labels, double v0,
                     double v1, const legend *L, const occ *o, legend_pos *lp) {
  PLFLT def_mm, ht_mm, sx0, sx1, sy0, sy1;
  plgchr(&def_mm, &ht_mm);
  plgspa(&sx0, &sx1, &sy0, &sy1);
  double wmm = sx1 - sx0, hmm = sy1 - sy0, maxem = 0;
  for (int k = 0; k < ncat; k++) maxem = fmax(maxem, text_em(labels[k]));
  double c0 = -0.6, c1 = ncat - 0.4; /* category axis */
  int vert_labels = 0;
  if (spec->horizontal) {
    double left = fmin(0.5, ((maxem + 1.0) * ht_mm + (spec->ylabel ? 3.0 * ht_mm : 0)) / wmm + 0.02);
    plvpor(fmax(left, 0.08), 0.95, 0.14, 0.9);
  } else {
    double slot_mm = 0.85 * wmm / ncat;
    vert_labels = maxem * ht_mm > 0.9 * slot_mm;
    double bottom = vert_labels ? fmin(0.5, ((maxem + 1.0) * ht_mm + 3.5 * ht_mm) / hmm) : 0.14;
    plvpor(0.1, 0.95, bottom, 0.9);
  }
  *lp = legend_place(L, o);
  if (spec->horizontal) {
    plwind(v0, v1, c0, c1);
    draw_frame(spec, "bcnst", "bc", 1);
  } else {
    plwind(c0, c1, v0, v1);
    draw_frame(spec, "bc", "bcnstv", 2);
  }
  /* Category labels; the category axis label (pllab) would collide: place it ourselves. */
  char buf[TXT];
  for (int k = 0; k < ncat; k++) {
    double pos = spec->horizontal ? (ncat - 1 - k - c0) / (c1 - c0) : (k - c0) / (c1 - c0);
    pltxt(buf, TXT, labels[k]);
    if (spec->horizontal) plmtex("lv", 0.7, pos, 1.0, buf);
    else if (vert_labels) plmtex("bv", 0.7, pos, 1.0, buf);
    else plmtex("b", 1.5, pos, 0.5, buf);
  }
}

pf_status pf_report_plot_bars(pf_report *r, const pf_plot_spec *spec, int ncat,
                        const char *const *labels, const pf_bar_group *groups, int ngroups,
                        pf_error *err) {
  double v0 = 0, v1 = 1;
  if (r && spec) {
    int st0 = bar_range(r, spec, ncat, labels, groups, ngroups, &v0, &v1, err);
    if (st0 != PF_OK) return st0;
  }
  plot_ctx c;
  int st = plot_begin(r, spec, &c, "pf_report_plot_bars", err);
  if (st != PF_OK) return c.have_strm ? plot_end(&c, st, err) : st;
  legend L;
  occ *o = calloc(1, sizeof *o);
  if (legend_init(&L, ngroups) != PF_OK || !o) {
    legend_free(&L);
    free(o);
    fail(r, err, PF_ERR_NOMEM, "out of memory drawing plot '%s'%s", spec->name, "");
    return plot_end(&c, PF_ERR_NOMEM, err);
  }
  /* occupied cells: bars and error bars, in the normalised coordinates of the window */
  const double c0 = -0.6, c1 = ncat - 0.4;
  for (int g = 0; g < ngroups; g++) {
    const pf_bar_group *G = &groups[g];
    for (int k = 0; k < ncat; k++) {
      if (!isfinite(G->value[k])) continue;
      double a, b, lo, hi;
      bar_rect(spec, ncat, ngroups, g, k, G->value[k], v0, v1, &a, &b, &lo, &hi);
      if (G->lo && isfinite(G->lo[k]) && isfinite(G->hi[k])) {
        lo = fmin(lo, G->lo[k]);
        hi = fmax(hi, G->hi[k]);
      }
      double ca = (a - c0) / (c1 - c0), cb = (b - c0) / (c1 - c0);
      double va = (lo - v0) / (v1 - v0), vb = (hi - v0) / (v1 - v0);
      if (spec->horizontal) occ_rect(o, va, vb, ca, cb);
      else occ_rect(o, ca, cb, va, vb);
    }
    legend_add(&L, PL_LEGEND_COLOR_BOX, G->name, cmap0_of(G->color, g), NULL);
  }
  legend_pos lp;
  bar_axes(spec, ncat, labels, v0, v1, &L, o, &lp);
  for (int g = 0; g < ngroups; g++) {
    const pf_bar_group *G = &groups[g];
    PLINT col = cmap0_of(G->color, g);
    for (int k = 0; k < ncat; k++) {
      double v = G->value[k];
      if (!isfinite(v)) continue;
      double a, b, lo, hi;
      bar_rect(spec, ncat, ngroups, g, k, v, v0, v1, &a, &b, &lo, &hi);
      plcol0(col);
      if (spec->horizontal) fill_rect(lo, hi, a, b);
      else fill_rect(a, b, lo, hi);
      if (G->lo && isfinite(G->lo[k]) && isfinite(G->hi[k])) {
        PLFLT m = 0.5 * (a + b), el = G->lo[k], eh = G->hi[k];
        plcol0(COL_FG);
        plwidth(1.5);
        if (spec->horizontal) plerrx(1, &el, &eh, &m);
        else plerry(1, &m, &el, &eh);
        plwidth(1.0);
      }
    }
  }
  plcol0(COL_FG); /* zero line */
  if (v0 < 0 && v1 > 0) {
    PLFLT zx[2] = {0, 0}, zy[2] = {c0, c1};
    if (spec->horizontal) plline(2, zx, zy);
    else plline(2, zy, zx);
  }
  legend_draw(&L, lp.pos, lp.x, lp.y, lp.nrow, lp.ncol);
  legend_free(&L);
  free(o);
  return plot_end(&c, PF_OK, err);
}

/* ---------------------------------------------------------------- heatmaps */

/* Cell edge i (0..n) of cell centres v[0..n-1]. */
static double edge(const double *v, int n, int i) {
  if (n == 1) return v[0] + (i == 0 ? -0.5 : 0.5);
  if (i == 0) return v[0] - 0.5 * (v[1] - v[0]);
  if (i == n) return v[n - 1] + 0.5 * (v[n - 1] - v[n - 2]);
  return 0.5 * (v[i - 1] + v[i]);
}

static int increasing(const double *v, int n) {
  for (int i = 0; i < n; i++)
    if (!isfinite(v[i]) || (i > 0 && !(v[i] > v[i - 1]))) return 0;
  return 1;
}

/* Offset of marker m along x: markers sharing one position (e.g. a cell that both
 * oscillates and saturates) are spread side by side, dx apart, centred on the cell. */
static double marker_offset(const pf_marker *mk, int nmarkers, int m, double dx) {
  int idx = 0, cnt = 0;
  for (int q = 0; q < nmarkers; q++) {
    if (mk[q].x != mk[m].x || mk[q].y != mk[m].y) continue;
    if (q < m) idx++;
    cnt++;
  }
  return dx * (idx - 0.5 * (cnt - 1));
}

/* Heat-map markers in two layers: every white halo first, then every glyph, so that no
 * halo covers another marker; co-located markers are spread across their cell. */
static void draw_heat_markers(int nx, const double *x, const pf_marker *markers, int nmarkers) {
  double dx = INFINITY;
  for (int i = 1; i < nx; i++) dx = fmin(dx, x[i] - x[i - 1]);
  if (!isfinite(dx)) dx = edge(x, nx, nx) - edge(x, nx, 0);
  dx *= 0.3;
  for (int layer = 0; layer < 2; layer++)
    for (int m = 0; m < nmarkers; m++) {
      const pf_marker *M = &markers[m];
      if (!isfinite(M->x) || !isfinite(M->y)) continue;
      PLFLT px = M->x + marker_offset(markers, nmarkers, m, dx), py = M->y;
      double sc = M->kind == PF_MARK_STAR ? 1.6 : 1.2;
      if (layer == 0) { /* white halo: markers stay visible on dark cells */
        plcol0(COL_BG);
        plschr(0.0, 1.35 * sc);
        plstring(1, &px, &py, glyphs[M->kind == PF_MARK_CROSS ? PF_MARK_CROSS : PF_MARK_DOT]);
      } else {
        plcol0(M->color ? cmap0_of(M->color, 0) : COL_FG);
        plschr(0.0, sc);
        plstring(1, &px, &py, glyphs[M->kind]);
      }
      plschr(0.0, 1.0);
    }
}

pf_status pf_report_plot_heatmap(pf_report *r, const pf_plot_spec *spec, int nx, const double *x,
                           int ny, const double *y, const double *z,
                           const pf_marker *markers, int nmarkers, pf_error *err) {
  static const char fn[] = "pf_report_plot_heatmap";
  double z0 = 0, z1 = 1;
  int nnan = 0;
  if (r && spec) {
    if (nx < 1 || ny < 1 || !x || !y || !z || nmarkers < 0 || (nmarkers > 0 && !markers))
      return fail(r, err, PF_ERR_INVALID, "%s: need nx, ny >= 1, non-NULL x, y, z and markers "
                  "if nmarkers > 0%s", fn, "");
    if (!increasing(x, nx) || !increasing(y, ny))
      return fail(r, err, PF_ERR_INVALID, "%s: plot '%s': x and y grids must be finite and "
                  "strictly increasing", fn, spec->name);
    for (int m = 0; m < nmarkers; m++)
      if (markers[m].kind < 0 || markers[m].kind >= NGLYPH || !valid_color(markers[m].color))
        return fail(r, err, PF_ERR_INVALID, "%s: marker '%s' has an invalid kind or color",
                    fn, markers[m].label);
    double mn = INFINITY, mx = -INFINITY;
    for (long i = 0; i < (long)nx * ny; i++) {
      if (isfinite(z[i])) minmax(z[i], &mn, &mx);
      else nnan++;
    }
    if (mn <= mx && mn == mx) { /* constant map: exact colour range, no margin needed */
      double d = fabs(mn) > 0 ? MARGIN * fabs(mn) : 1.0;
      mn -= d;
      mx += d;
    }
    if (make_range(mn, mx, spec->zmin, spec->zmax, &z0, &z1))
      return fail(r, err, PF_ERR_INVALID, "%s: plot '%s': invalid colour range", fn, spec->name);
    if (mn < mx) { /* undo the 5 % margin: colours should span the data */
      if (!isfinite(spec->zmin)) z0 = mn;
      if (!isfinite(spec->zmax)) z1 = mx;
      if (!(z0 < z1)) make_range(mn, mx, spec->zmin, spec->zmax, &z0, &z1);
    }
  }
  plot_ctx c;
  int st = plot_begin(r, spec, &c, fn, err);
  if (st != PF_OK) return c.have_strm ? plot_end(&c, st, err) : st;
  legend L;
  if (legend_init(&L, nmarkers + 1) != PF_OK) {
    legend_free(&L);
    fail(r, err, PF_ERR_NOMEM, "out of memory drawing plot '%s'%s", spec->name, "");
    return plot_end(&c, PF_ERR_NOMEM, err);
  }
  for (int m = 0; m < nmarkers; m++) {
    const char *g = glyphs[markers[m].kind];
    if (markers[m].label && !legend_has(&L, markers[m].label, PL_LEGEND_SYMBOL, g))
      legend_add(&L, PL_LEGEND_SYMBOL, markers[m].label,
                 markers[m].color ? cmap0_of(markers[m].color, 0) : COL_FG, g);
  }
  if (nnan > 0) legend_add(&L, PL_LEGEND_COLOR_BOX, "no value", COL_NAN, NULL);
  double xe0 = edge(x, nx, 0), xe1 = edge(x, nx, nx), ye0 = edge(y, ny, 0), ye1 = edge(y, ny, ny);
  double bottom = L.n > 0 ? 0.27 : 0.13; /* room for the legend below the x label */
  plvpor(0.1, 0.8, bottom, 0.9);
  plwind(isfinite(spec->xmin) ? spec->xmin : xe0, isfinite(spec->xmax) ? spec->xmax : xe1,
         isfinite(spec->ymin) ? spec->ymin : ye0, isfinite(spec->ymax) ? spec->ymax : ye1);
  for (int j = 0; j < ny; j++) {
    double ya = edge(y, ny, j), yb = edge(y, ny, j + 1);
    for (int i = 0; i < nx; i++) {
      double v = z[(size_t)j * (size_t)nx + (size_t)i];
      if (isfinite(v)) plcol1(fmin(1.0, fmax(0.0, (v - z0) / (z1 - z0))));
      else plcol0(COL_NAN);
      fill_rect(edge(x, nx, i), edge(x, nx, i + 1), ya, yb);
    }
  }
  draw_frame(spec, "bcnst", "bcnstv", 0);
  draw_heat_markers(nx, x, markers, nmarkers);
  if (L.n > 0)
    legend_draw(&L, PL_POSITION_BOTTOM | PL_POSITION_OUTSIDE | PL_POSITION_VIEWPORT, 0.0, 0.2,
                1, L.n);
  legend_free(&L);
  /* Colour bar: 128 strips in a narrow viewport at the right. */
  plvpor(0.84, 0.87, bottom, 0.9);
  plwind(0.0, 1.0, z0, z1);
  for (int k = 0; k < 128; k++) {
    plcol1((k + 0.5) / 128.0);
    fill_rect(0.0, 1.0, z0 + (z1 - z0) * k / 128.0, z0 + (z1 - z0) * (k + 1) / 128.0);
  }
  plcol0(COL_FG);
  plbox("bc", 0.0, 0, "bcmstv", 0.0, 0);
  char buf[TXT];
  plmtex("r", 5.5, 0.5, 0.5, pltxt(buf, TXT, spec->zlabel));
  return plot_end(&c, PF_OK, err);
}

/* ---------------------------------------------------------------- drawings */

#define LABEL_CHR 0.8  /* character scale of point labels */
#define NAME_CHR 0.65  /* character scale of PF_MARK_TEXT names (smaller: they sit on lines) */
#define LABEL_PAD_MM 1.0

/* The drawing's scale for the current viewport and window range: axis units per mm on
 * each axis and the default character height (mm). Labels have a fixed size in mm, so
 * their room in axis units follows from it. */
typedef struct dscale {
  double kx, ky, def_mm;
} dscale;

static dscale drawing_scale(double x0, double x1, double y0, double y1) {
  PLFLT def, ht, sx0, sx1, sy0, sy1, vx0, vx1, vy0, vy1;
  plgchr(&def, &ht);
  plgspa(&sx0, &sx1, &sy0, &sy1);
  plgvpd(&vx0, &vx1, &vy0, &vy1);
  dscale d = {(x1 - x0) / ((vx1 - vx0) * (sx1 - sx0)), (y1 - y0) / ((vy1 - vy0) * (sy1 - sy0)), def};
  return d;
}

/* Box {xmin, xmax, ymin, ymax} in axis units that point m's glyph and label cover: the
 * label left-aligned just right of the glyph, or centred on the point (PF_MARK_TEXT).
 * *lx receives where the label starts (plptex reference with the justification used). */
static void label_box(const pf_marker *m, const dscale *d, double b[4], double *lx) {
  const int name = m->kind == PF_MARK_TEXT;
  /* PLplot's character height is about 1/1.31 of the svg font size (measured: 4.59 mm
   * height, 6.0 mm font); the text sits 0.39 font sizes above its baseline */
  const double h = d->def_mm * (name ? NAME_CHR : LABEL_CHR), fs = 1.31 * h;
  const double w = text_em(m->label) * fs, glyph = name ? 0.0 : 0.5 * fs;
  *lx = name ? m->x : m->x + (glyph + 0.2 * fs) * d->kx;
  b[0] = name ? m->x - 0.5 * w * d->kx : m->x - glyph * d->kx;
  b[1] = name ? m->x + 0.5 * w * d->kx : *lx + (m->label ? w : 0.0) * d->kx;
  b[2] = m->y - 0.65 * fs * d->ky; /* descenders */
  b[3] = m->y + 0.5 * fs * d->ky;
}

/* Sets the equal-aspect viewport in the box vp {x0, x1, y0, y1} (normalised page
 * coordinates) and widens the automatic ends of the range until every point label fits
 * inside the frame: a label clipped at the edge of the axes reads as another word. The
 * room a label needs in axis units grows with the range, so this iterates; the viewport
 * always matches the final range. */
static void fit_labels(const pf_plot_spec *spec, const pf_marker *pts, int n, const double vp[4],
                       double *x0, double *x1, double *y0, double *y1) {
  for (int it = 0; it < 8; it++) {
    plvpas(vp[0], vp[1], vp[2], vp[3], (*y1 - *y0) / (*x1 - *x0));
    const dscale d = drawing_scale(*x0, *x1, *y0, *y1);
    double nx0 = *x0, nx1 = *x1, ny0 = *y0, ny1 = *y1, b[4], lx;
    for (int m = 0; m < n; m++) {
      if (!isfinite(pts[m].x) || !isfinite(pts[m].y)) continue;
      label_box(&pts[m], &d, b, &lx);
      nx0 = fmin(nx0, b[0] - LABEL_PAD_MM * d.kx);
      nx1 = fmax(nx1, b[1] + LABEL_PAD_MM * d.kx);
      ny0 = fmin(ny0, b[2] - LABEL_PAD_MM * d.ky);
      ny1 = fmax(ny1, b[3] + LABEL_PAD_MM * d.ky);
    }
    if (isfinite(spec->xmin)) nx0 = *x0; /* fixed ends stay where the caller put them */
    if (isfinite(spec->xmax)) nx1 = *x1;
    if (isfinite(spec->ymin)) ny0 = *y0;
    if (isfinite(spec->ymax)) ny1 = *y1;
    /* converged: the growth is below a thousandth of the range */
    if (nx1 - nx0 <= 1.001 * (*x1 - *x0) && ny1 - ny0 <= 1.001 * (*y1 - *y0)) break;
    if (it == 7) break; /* labels too long for the page: keep the last range */
    *x0 = nx0;
    *x1 = nx1;
    *y0 = ny0;
    *y1 = ny1;
  }
}

/* Legend entries of a drawing and their place (see legend_place); an outside legend
 * keeps the drawing's equal aspect in the narrowed viewport, labels still fitted. */
static legend_pos drawing_legend(const pf_plot_spec *spec, legend *L, const pf_polyline *polys,
                                 int npoly, const pf_marker *points, int npoints, double *x0,
                                 double *x1, double *y0, double *y1) {
  occ *o = calloc(1, sizeof *o);
  wmap w = {*x0, *x1, *y0, *y1};
  for (int p = 0; p < npoly; p++) {
    const pf_polyline *P = &polys[p];
    if (P->name && !legend_has(L, P->name, PL_LEGEND_LINE, NULL)) {
      legend_add(L, PL_LEGEND_LINE, P->name, cmap0_of(P->color, p), NULL);
      L->lwidth[L->n - 1] = isfinite(P->width_px) && P->width_px > 0 ? P->width_px : 1.0;
    }
    for (int i = 0; o && i < P->n; i++) {
      int j = i + 1 < P->n ? i + 1 : (P->closed ? 0 : i);
      if (isfinite(P->x[i]) && isfinite(P->y[i]) && isfinite(P->x[j]) && isfinite(P->y[j]))
        occ_segment(o, wu(&w, P->x[i]), wv(&w, P->y[i]), wu(&w, P->x[j]), wv(&w, P->y[j]));
    }
  }
  const dscale d = drawing_scale(*x0, *x1, *y0, *y1);
  for (int m = 0; o && m < npoints; m++) /* the point and its label */
    if (isfinite(points[m].x) && isfinite(points[m].y)) {
      double b[4], lx;
      label_box(&points[m], &d, b, &lx);
      occ_rect(o, wu(&w, b[0]), wu(&w, b[1]), wv(&w, b[2]), wv(&w, b[3]));
    }
  legend_pos lp = {PL_POSITION_TOP | PL_POSITION_RIGHT | PL_POSITION_INSIDE, LEG_DX, LEG_DY, 0, 0};
  if (o) {
    lp = legend_place(L, o);
    if (lp.pos & PL_POSITION_OUTSIDE) { /* keep the equal aspect above the legend */
      PLFLT vx0, vx1, vy0, vy1;
      plgvpd(&vx0, &vx1, &vy0, &vy1);
      const double vp[4] = {0.1, 0.95, vy0, 0.9};
      fit_labels(spec, points, npoints, vp, x0, x1, y0, y1);
      PLFLT nx0, nx1, ny0, ny1;
      plgvpd(&nx0, &nx1, &ny0, &ny1);
      lp.y *= (vy1 - vy0) / (ny1 - ny0); /* same distance in mm below the new viewport */
      lp.y += (ny0 - vy0) / (ny1 - ny0);
    }
  }
  free(o);
  return lp;
}

pf_status pf_report_plot_drawing(pf_report *r, const pf_plot_spec *spec, const pf_polyline *polys,
                           int npoly, const pf_marker *points, int npoints, pf_error *err) {
  static const char fn[] = "pf_report_plot_drawing";
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  int nmax = 0;
  if (r && spec) {
    if (npoly < 0 || npoints < 0 || (npoly > 0 && !polys) || (npoints > 0 && !points) ||
        npoly + npoints < 1)
      return fail(r, err, PF_ERR_INVALID, "%s: need at least one polyline or point and "
                  "non-NULL arrays%s", fn, "");
    double xmn = INFINITY, xmx = -INFINITY, ymn = INFINITY, ymx = -INFINITY;
    for (int p = 0; p < npoly; p++) {
      const pf_polyline *P = &polys[p];
      if (P->n < 0 || (P->n > 0 && (!P->x || !P->y)) || !valid_color(P->color))
        return fail(r, err, PF_ERR_INVALID, "%s: polyline '%s' has n < 0, NULL x/y or an "
                    "invalid color", fn, P->name);
      if (P->n > nmax) nmax = P->n;
      for (int i = 0; i < P->n; i++)
        if (isfinite(P->x[i]) && isfinite(P->y[i])) {
          minmax(P->x[i], &xmn, &xmx);
          minmax(P->y[i], &ymn, &ymx);
        }
    }
    for (int m = 0; m < npoints; m++) {
      if (points[m].kind < 0 || points[m].kind >= NGLYPH || !valid_color(points[m].color))
        return fail(r, err, PF_ERR_INVALID, "%s: point '%s' has an invalid kind or color", fn,
                    points[m].label);
      if (isfinite(points[m].x) && isfinite(points[m].y)) {
        minmax(points[m].x, &xmn, &xmx);
        minmax(points[m].y, &ymn, &ymx);
      }
    }
    if (make_range(xmn, xmx, spec->xmin, spec->xmax, &x0, &x1) ||
        make_range(ymn, ymx, spec->ymin, spec->ymax, &y0, &y1))
      return fail(r, err, PF_ERR_INVALID, "%s: plot '%s': invalid axis range", fn, spec->name);
  }
  plot_ctx c;
  int st = plot_begin(r, spec, &c, fn, err);
  if (st != PF_OK) return c.have_strm ? plot_end(&c, st, err) : st;
  legend L;
  PLFLT *bx = malloc(((size_t)nmax + 2) * sizeof *bx), *by = malloc(((size_t)nmax + 2) * sizeof *by);
  if (legend_init(&L, npoly) != PF_OK || !bx || !by) {
    legend_free(&L);
    free(bx);
    free(by);
    fail(r, err, PF_ERR_NOMEM, "out of memory drawing plot '%s'%s", spec->name, "");
    return plot_end(&c, PF_ERR_NOMEM, err);
  }
  /* Equal scales: the largest viewport in the standard margins whose physical aspect
   * ratio (height / width in mm) equals the world one. (plenv with just = 1 would do the
   * same but also advance the page, which makes the svg driver drop the plot.) */
  static const double vp0[4] = {0.1, 0.95, 0.12, 0.9};
  fit_labels(spec, points, npoints, vp0, &x0, &x1, &y0, &y1);
  legend_pos lp = drawing_legend(spec, &L, polys, npoly, points, npoints, &x0, &x1, &y0, &y1);
  plwind(x0, x1, y0, y1);
  draw_frame(spec, "bcnst", "bcnstv", 3);
  for (int p = 0; p < npoly; p++) {
    const pf_polyline *P = &polys[p];
    PLINT col = cmap0_of(P->color, p);
    plcol0(col);
    plwidth(isfinite(P->width_px) && P->width_px > 0 ? P->width_px : 1.0);
    int k = 0;
    int closed_ok = P->closed && P->n > 2;
    for (int i = 0; i <= P->n; i++) {
      if (i < P->n && isfinite(P->x[i]) && isfinite(P->y[i])) {
        bx[k] = P->x[i];
        by[k] = P->y[i];
        k++;
        continue;
      }
      if (i < P->n) closed_ok = 0; /* a gap: do not close across it */
      if (i == P->n && closed_ok && k == P->n) {
        bx[k] = bx[0];
        by[k] = by[0];
        k++;
      }
      if (k >= 2) plline(k, bx, by);
      k = 0;
    }
    plwidth(1.0);
  }
  char buf[TXT];
  const dscale ds = drawing_scale(x0, x1, y0, y1);
  for (int m = 0; m < npoints; m++) {
    const pf_marker *M = &points[m];
    if (!isfinite(M->x) || !isfinite(M->y)) continue;
    PLFLT px = M->x, py = M->y;
    double b[4], lx;
    label_box(M, &ds, b, &lx);
    plcol0(M->color ? cmap0_of(M->color, 0) : COL_FG);
    if (M->kind == PF_MARK_TEXT) { /* a label on its own, centred, small: names on lines */
      plschr(0.0, NAME_CHR);
      if (M->label) plptex(px, py, 1.0, 0.0, 0.5, pltxt(buf, TXT, M->label));
      plschr(0.0, 1.0);
      continue;
    }
    plschr(0.0, LABEL_CHR);
    plstring(1, &px, &py, glyphs[M->kind]);
    if (M->label) plptex(lx, py, 1.0, 0.0, 0.0, pltxt(buf, TXT, M->label));
    plschr(0.0, 1.0);
  }
  legend_draw(&L, lp.pos, lp.x, lp.y, lp.nrow, lp.ncol);
  legend_free(&L);
  free(bx);
  free(by);
  return plot_end(&c, PF_OK, err);
}

pf_status pf_report_plot_lines(pf_report *r, const char *name, const char *title, const char *xlabel,
                         const char *ylabel, const pf_series *series, int nseries,
                         pf_error *err) {
  pf_plot_spec sp;
  pf_plot_spec_init(&sp, name);
  sp.title = title;
  sp.xlabel = xlabel;
  sp.ylabel = ylabel;
  return pf_report_plot_xy(r, &sp, series, nseries, err);
}
