/*
 * io.c: data files of pamfinger: reading a recorded/reference run from CSV (libcsv),
 * writing a simulation trace as CSV, and the atomic file writer used by every output.
 *
 * Assumptions and choices:
 *   - pf_run_read reads the file one physical line at a time (pf__getline: LF, CRLF or a lone CR) and feeds each line
 *     to libcsv (CSV_STRICT | CSV_STRICT_FINI | CSV_APPEND_NULL), so that every cell is
 *     located by its physical line (1-based; for a quoted cell spanning lines, the line it
 *     ends on) and column (1-based field index). Lines whose first non-blank character is
 *     '#' are comments unless they continue a quoted field; comments before the header of
 *     the form "# key = value" are kept as meta data. libcsv itself skips blank lines and
 *     handles CR, LF and CRLF. A UTF-8 BOM at the very start is skipped.
 *   - time_ms is an alias of time_s in milliseconds (divided by 1000 after parsing; messages name
 *     the column as the file spells it). A one-field header containing ';' is a
 *     semicolon-separated (European locale) export and is refused with "use commas".
 *   - Only the columns we use are parsed; other columns may hold anything. A cell must be
 *     finite decimal number (pf_strtod_decimal: no hex, inf or nan) consumed completely
 *     (after trimming blanks).
 *   - Outputs never contain NaN/Inf and are written with pf_write_atomic (status/pf_file.h).
 */
#include "pf_model.h"
#include "model_internal.h"
#include "pf_math.h"

#include <csv.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>


/* ---------------------------------------------------------------- trace columns */

static const char *const trace_names[] = {
    "time_s", "alpha1_rad", "F_N",    "Fref_N", "e_N",     "vref_V",     "p1_Pa",     "pmu_Pa",
    "Fmu_N",  "Fx_N",       "l5_m",   "stroke_m", "theta1_rad", "theta2_rad", "beta_rad"};
#define NTRACE ((int)(sizeof trace_names / sizeof trace_names[0]))

int pf_trace_ncols(void) { return NTRACE; }

const char *pf_trace_colname(int c) { return (c >= 0 && c < NTRACE) ? trace_names[c] : NULL; }

const double *pf_trace_col(const pf_trace *tr, int c) {
  if (!tr) return NULL;
  switch (c) {
  case 0: return tr->time_s;
  case 1: return tr->alpha1_rad;
  case 2: return tr->F_N;
  case 3: return tr->Fref_N;
  case 4: return tr->e_N;
  case 5: return tr->vref_V;
  case 6: return tr->p1_Pa;
  case 7: return tr->pmu_Pa;
  case 8: return tr->Fmu_N;
  case 9: return tr->Fx_N;
  case 10: return tr->l5_m;
  case 11: return tr->stroke_m;
  case 12: return tr->theta1_rad;
  case 13: return tr->theta2_rad;
  case 14: return tr->beta_rad;
  default: return NULL;
  }
}

/* ---------------------------------------------------------------- numbers */

int pf_format_double(double v, char *buf, size_t len) {
  if (!buf || len == 0) return 0;
  buf[0] = '\0';
  if (!isfinite(v)) return 0;
  /* %.15g reads back for most data; %.17g always does (IEEE double) */
  for (int prec = 15; prec <= 17; prec++) {
    const int n = snprintf(buf, len, "%.*g", prec, v);
    if (n < 0 || (size_t)n >= len) {
      buf[0] = '\0';
      return 0;
    }
    if (prec == 17 || strtod(buf, NULL) == v) return n;
  }
  return (int)strlen(buf);
}

int pf_format_display(double v, int ulps, char *buf, size_t len) {
  const int n = pf_format_double(v, buf, len);
  if (n == 0 || ulps <= 0) return n;
  /* a unit conversion (rad -> deg, m -> mm) rounds: 15 deg reads back as 14.999999999999998;
   * the shortest text within ulps units in the last place of v is the honest display */
  const double step = fabs(nextafter(v, INFINITY) - v);
  char t[32];
  for (int prec = 1; prec < 15; prec++) {
    const int k = snprintf(t, sizeof t, "%.*g", prec, v);
    if (k <= 0 || (size_t)k >= sizeof t || (size_t)k >= (size_t)n) break;
    if (fabs(strtod(t, NULL) - v) <= ulps * step) {
      memcpy(buf, t, (size_t)k + 1);
      return k;
    }
  }
  return n;
}

/* ---------------------------------------------------------------- trace output */

typedef struct trace_ctx {
  const pf_trace *tr;
  int n_extra;
  const char *const *names;
  const double *const *cols;
} trace_ctx;

static int trace_writer(FILE *f, void *user) {
  const trace_ctx *c = user;
  int nc = NTRACE + c->n_extra;
  for (int j = 0; j < nc; j++)
    fprintf(f, "%s%s", j ? "," : "", j < NTRACE ? trace_names[j] : c->names[j - NTRACE]);
  fputc('\n', f);
  for (size_t i = 0; i < c->tr->n; i++) {
    for (int j = 0; j < nc; j++) {
      const double *col = j < NTRACE ? pf_trace_col(c->tr, j) : c->cols[j - NTRACE];
      char num[32];
      pf_format_double(col[i], num, sizeof num);
      if (j) fputc(',', f);
      fputs(num, f);
    }
    fputc('\n', f);
  }
  return ferror(f) ? PF_ERR_IO : PF_OK;
}

pf_status pf_trace_write(const char *path, const pf_trace *tr, int n_extra, const char *const *extra_names,
                   const double *const *extra_cols, pf_error *err) {
  if (!path || !tr) return pf_seterr(err, PF_ERR_INVALID, "pf_trace_write: no path or trace");
  if (n_extra < 0 || (n_extra > 0 && (!extra_names || !extra_cols)))
    return pf_seterr(err, PF_ERR_INVALID, "%s: %d extra columns but no names or data", path, n_extra);
  int nc = NTRACE + n_extra;
  for (int j = 0; j < nc; j++) {
    const char *name = j < NTRACE ? trace_names[j] : extra_names[j - NTRACE];
    const double *col = j < NTRACE ? pf_trace_col(tr, j) : extra_cols[j - NTRACE];
    if (!name || !name[0] || strpbrk(name, ",\"\r\n"))
      return pf_seterr(err, PF_ERR_INVALID, "%s: column %d has no valid name", path, j + 1);
    if (!col && tr->n > 0)
      return pf_seterr(err, PF_ERR_INVALID, "%s: column %s has no data", path, name);
    for (size_t i = 0; i < tr->n; i++)
      if (!isfinite(col[i]))
        return pf_seterr(err, PF_ERR_NONFINITE,
                         "%s: non-finite value %g in column %s at row %zu (file line %zu, t = "
                         "%.17g s); nothing written",
                         path, col[i], name, i + 1, i + 2, tr->time_s ? tr->time_s[i] : NAN);
  }
  trace_ctx c = {tr, n_extra, extra_names, extra_cols};
  return pf_write_atomic(path, trace_writer, &c, err);
}

/* ---------------------------------------------------------------- run input */

enum { C_TIME, C_RAD, C_DEG, C_VREF, C_FORCE, C_PMU, C_P1, C_NUSED };
static const char *const used_names[C_NUSED] = {"time_s",  "alpha1_rad", "alpha1_deg", "vref_V",
                                                "force_N", "pmu_Pa",     "p1_Pa"};

typedef struct read_ctx {
  const char *path;
  pf_run_data *run;
  int lineno;           /* physical line being fed */
  int have_header;
  int field;            /* index of the next field in the current row */
  int nheader;          /* fields in the header */
  int colof[C_NUSED];   /* field index of each used column, -1 if absent */
  int *use;             /* use[field] = used column id or -1 (size nheader) */
  char *hnames;         /* header names joined by ", " for messages */
  double row[C_NUSED];
  size_t cap;
  int rows_done;        /* cb2 count (to know whether a row is in progress) */
  int time_ms;          /* the time column is time_ms (cells / 1000 into time_s) */
  double prev_time;     /* previous row's time cell as written (for messages) */
  const char *map[C_NUSED]; /* column mapping: the file's name of used column k, or NULL */
  int map_ms;           /* the mapped time column is in milliseconds (time_ms=NAME) */
  int failed;
  pf_error e;
} read_ctx;

/* Shortest "%.Ng" that reads back to exactly v (for messages). */
static void fmt_short(double v, char *buf, size_t len) {
  for (int prec = 1; prec <= 17; prec++) {
    snprintf(buf, len, "%.*g", prec, v);
    if (strtod(buf, NULL) == v) return;
  }
}

static void rd_fail(read_ctx *c, int status, const char *msg) {
  if (c->failed) return;
  c->failed = 1;
  pf_seterr(&c->e, status, "%s", msg);
}

static double **run_col(pf_run_data *r, int id) {
  switch (id) {
  case C_TIME: return &r->time_s;
  case C_RAD:
  case C_DEG: return &r->alpha1_rad;
  case C_VREF: return &r->vref_V;
  case C_FORCE: return &r->force_N;
  case C_PMU: return &r->pmu_Pa;
  case C_P1: return &r->p1_Pa;
  default: return NULL;
  }
}

/* 1 if header cell `name` is used column k. A mapped column is found under its mapped
 * name only (a file column that happens to carry our name is then ignored); time_ms and
 * alpha1_deg are the alternative spellings of time_s and alpha1_rad: once either of a pair
 * is mapped, neither default spelling of the pair is looked for. *is_ms: time in ms. */
static int column_matches(const read_ctx *c, const char *name, int k, int *is_ms) {
  const int pair = k == C_RAD ? C_DEG : k == C_DEG ? C_RAD : -1;
  if (c->map[k]) {
    if (strcmp(name, c->map[k]) != 0) return 0;
    *is_ms = k == C_TIME && c->map_ms;
    return 1;
  }
  if (pair >= 0 && c->map[pair]) return 0;
  if (k == C_TIME && strcmp(name, "time_ms") == 0) return *is_ms = 1;
  return strcmp(name, used_names[k]) == 0;
}

static void header_field(read_ctx *c, char *name) {
  int j = c->nheader++;
  int *nu = realloc(c->use, sizeof(int) * (size_t)c->nheader);
  size_t hl = c->hnames ? strlen(c->hnames) : 0;
  char *nh = realloc(c->hnames, hl + strlen(name) + 3);
  if (!nu || !nh) {
    if (nu) c->use = nu;
    if (nh) c->hnames = nh;
    c->failed = 1;
    pf_seterr(&c->e, PF_ERR_NOMEM, "%s: out of memory", c->path);
    return;
  }
  c->use = nu;
  c->hnames = nh;
  snprintf(c->hnames + hl, strlen(name) + 3, "%s%s", hl ? ", " : "", name);
  c->use[j] = -1;
  for (int k = 0; k < C_NUSED; k++) {
    int is_ms = 0;
    if (!column_matches(c, name, k, &is_ms)) continue;
    if (c->use[j] >= 0) { /* the mapping made one file column two of ours */
      char msg[PF_ERRMSG_LEN];
      snprintf(msg, sizeof msg, "%s:%d:%d: column '%.200s' would be read both as %s and as %s; "
               "map each quantity to its own column", c->path, c->lineno, j + 1, name,
               used_names[c->use[j]], used_names[k]);
      rd_fail(c, PF_ERR_PARSE, msg);
      return;
    }
    if (c->colof[k] >= 0) {
      char msg[PF_ERRMSG_LEN];
      if (k == C_TIME && (is_ms || c->time_ms))
        snprintf(msg, sizeof msg,
                 "%s:%d:%d: both time_s and time_ms are present (also column %d); keep one",
                 c->path, c->lineno, j + 1, c->colof[k] + 1);
      else
        snprintf(msg, sizeof msg, "%s:%d:%d: column '%s' appears twice (also column %d)", c->path,
                 c->lineno, j + 1, name, c->colof[k] + 1);
      rd_fail(c, PF_ERR_PARSE, msg);
      return;
    }
    c->colof[k] = j;
    c->use[j] = k;
    if (k == C_TIME) c->time_ms = is_ms;
  }
}

/* Name of used column k as the file spells it (time_ms is read into time_s; a mapped
 * column under its own name). */
static const char *col_name(const read_ctx *c, int k) {
  if (c->map[k]) return c->map[k];
  return k == C_TIME && c->time_ms ? "time_ms" : used_names[k];
}

/* Our name of mapped column k, as the mapping spells it (time_ms=NAME, alpha1_deg=NAME). */
static const char *map_key(const read_ctx *c, int k) {
  return k == C_TIME && c->map_ms ? "time_ms" : used_names[k];
}

static void header_done(read_ctx *c) {
  char msg[PF_ERRMSG_LEN];
  if (c->nheader == 1 && c->hnames && strchr(c->hnames, ';')) { /* European-locale export */
    snprintf(msg, sizeof msg,
             "%s:%d: the header is separated by ';' (header: %.600s); use commas (',') between "
             "columns and '.' as the decimal point",
             c->path, c->lineno, c->hnames);
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  for (int k = 0; k < C_NUSED; k++)
    if (c->map[k] && c->colof[k] < 0) {
      /* a long header is cut at the message's end; the return value is taken so that
       * GCC (Debug, -Wformat-truncation) sees the truncation as intended */
      const int len = snprintf(msg, sizeof msg,
               "%s:%d: no column '%.200s' (mapped to %s by the column mapping %s=%.200s; header "
               "has: %.600s)",
               c->path, c->lineno, c->map[k], map_key(c, k), map_key(c, k), c->map[k],
               c->hnames ? c->hnames : "");
      (void)len;
      rd_fail(c, PF_ERR_PARSE, msg);
      return;
    }
  if (c->colof[C_TIME] < 0) {
    snprintf(msg, sizeof msg,
             "%s:%d: missing column 'time_s' or 'time_ms' (header has: %.700s); another column "
             "can be mapped to it (time_s=NAME or time_ms=NAME)",
             c->path, c->lineno, c->hnames ? c->hnames : "");
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  if (c->colof[C_RAD] < 0 && c->colof[C_DEG] < 0) {
    snprintf(msg, sizeof msg,
             "%s:%d: missing column 'alpha1_rad' or 'alpha1_deg' (header has: %.700s); another "
             "column can be mapped to it (alpha1_rad=NAME or alpha1_deg=NAME)",
             c->path, c->lineno, c->hnames ? c->hnames : "");
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  if (c->colof[C_RAD] >= 0 && c->colof[C_DEG] >= 0) {
    snprintf(msg, sizeof msg,
             "%s:%d: both alpha1_rad (column %d) and alpha1_deg (column %d) are present; keep one",
             c->path, c->lineno, c->colof[C_RAD] + 1, c->colof[C_DEG] + 1);
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  c->have_header = 1;
}

/* libcsv field callback. */
static void cb_field(void *s, size_t len, void *user) {
  read_ctx *c = user;
  if (c->failed) return;
  if (s && memchr(s, '\0', len)) { /* "0.3\0junk" must not read as 0.3 */
    char msg[PF_ERRMSG_LEN];
    snprintf(msg, sizeof msg, "%s:%d:%d: the cell contains a NUL byte (a binary file?)", c->path,
             c->lineno, c->field + 1);
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  char empty[1] = "";
  char *cell = pf__trim(s ? (char *)s : empty);
  if (!c->have_header) {
    header_field(c, cell);
    c->field++;
    return;
  }
  int j = c->field++;
  if (j >= c->nheader) {
    char msg[PF_ERRMSG_LEN];
    snprintf(msg, sizeof msg, "%s:%d:%d: row has more fields than the header (%d)", c->path,
             c->lineno, j + 1, c->nheader);
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  int k = c->use[j];
  if (k < 0) return;
  char msg[PF_ERRMSG_LEN];
  if (!cell[0]) {
    snprintf(msg, sizeof msg, "%s:%d:%d: empty cell in column %s", c->path, c->lineno, j + 1,
             col_name(c, k));
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  char *end, *after;
  double v = pf_strtod_decimal(cell, &end);
  /* inf and nan spellings are named non-finite below; hex is no number */
  if ((end == cell || *end) && pf__nonfinite_text(cell, &after) && !*after) {
    v = NAN;
  } else if (end == cell || *end) {
    snprintf(msg, sizeof msg, "%s:%d:%d: '%.200s' is not a number (column %s)", c->path, c->lineno,
             j + 1, cell, col_name(c, k));
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  if (!isfinite(v)) {
    snprintf(msg, sizeof msg, "%s:%d:%d: non-finite value '%.200s' in column %s", c->path,
             c->lineno, j + 1, cell, col_name(c, k));
    rd_fail(c, PF_ERR_NONFINITE, msg);
    return;
  }
  c->row[k] = v;
}

/* libcsv end-of-row callback. */
static void cb_row(int term, void *user) {
  read_ctx *c = user;
  (void)term;
  c->rows_done++;
  int nf = c->field;
  c->field = 0;
  if (c->failed) return;
  if (!c->have_header) {
    header_done(c);
    return;
  }
  char msg[PF_ERRMSG_LEN];
  if (nf < c->nheader) {
    snprintf(msg, sizeof msg, "%s:%d:%d: row has %d fields but the header has %d (no value for column %s)",
             c->path, c->lineno, nf + 1, nf, c->nheader,
             c->use[nf] >= 0 ? col_name(c, c->use[nf]) : "");
    /* name the first missing column even when we would ignore it */
    if (c->use[nf] < 0) {
      const char *h = c->hnames;
      for (int k = 0; k < nf && h; k++) {
        h = strstr(h, ", ");
        if (h) h += 2;
      }
      size_t hl = h ? strcspn(h, ",") : 0;
      snprintf(msg, sizeof msg, "%s:%d:%d: row has %d fields but the header has %d (no value for column %.*s)",
               c->path, c->lineno, nf + 1, nf, c->nheader, (int)hl, h ? h : "");
    }
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  pf_run_data *r = c->run;
  const double t_cell = c->row[C_TIME];
  if (c->time_ms) c->row[C_TIME] = t_cell / 1000; /* correctly rounded: "3" ms == "0.003" s */
  if (r->n > 0 && !(c->row[C_TIME] > r->time_s[r->n - 1])) {
    char now[32], prev[32];
    fmt_short(t_cell, now, sizeof now);
    fmt_short(c->prev_time, prev, sizeof prev);
    snprintf(msg, sizeof msg,
             "%s:%d:%d: %s %s is not greater than the previous %s (time must increase "
             "strictly)",
             c->path, c->lineno, c->colof[C_TIME] + 1, col_name(c, C_TIME), now, prev);
    rd_fail(c, PF_ERR_PARSE, msg);
    return;
  }
  if (r->n == c->cap) {
    size_t nc = c->cap ? 2 * c->cap : 256;
    for (int k = 0; k < C_NUSED; k++) {
      if (c->colof[k] < 0) continue;
      double **col = run_col(r, k);
      double *nb = realloc(*col, nc * sizeof(double));
      if (!nb) {
        c->failed = 1;
        pf_seterr(&c->e, PF_ERR_NOMEM, "%s:%d: out of memory", c->path, c->lineno);
        return;
      }
      *col = nb;
    }
    c->cap = nc;
  }
  for (int k = 0; k < C_NUSED; k++) {
    if (c->colof[k] < 0) continue;
    double v = c->row[k];
    if (k == C_DEG) /* x pi / 180 as always, but divide first where x pi would overflow */
      v = isfinite(v * PF_PI) ? v * PF_PI / 180 : v / 180 * PF_PI;
    (*run_col(r, k))[r->n] = v;
  }
  c->prev_time = t_cell;
  r->n++;
}

static char *dup_text(const char *t) {
  size_t n = strlen(t) + 1;
  char *d = malloc(n);
  if (d) memcpy(d, t, n);
  return d;
}

/* "# key = value" -> meta entry (any number, any length); a key given twice is an error
 * (as in parameter files: the last one silently winning would hide a mistake). */
ssize_t pf__getline(char **buf, size_t *cap, FILE *f) {
  size_t n = 0;
  int ch = EOF;
  flockfile(f);
  while ((ch = getc_unlocked(f)) != EOF) {
    if (n + 3 > *cap) { /* room for this byte, a following LF and the NUL */
      size_t nc = *cap ? 2 * *cap : 256;
      char *nb = realloc(*buf, nc);
      if (!nb) {
        funlockfile(f);
        return -2;
      }
      *buf = nb;
      *cap = nc;
    }
    (*buf)[n++] = (char)ch;
    if (ch == '\n') break;
    if (ch == '\0') { /* not text: the caller refuses this line (see model_internal.h) */
      (*buf)[n++] = '\n';
      break;
    }
    if (ch == '\r') {
      const int next = getc_unlocked(f);
      if (next == '\n') (*buf)[n++] = '\n';
      else if (next != EOF) ungetc(next, f);
      break;
    }
  }
  funlockfile(f);
  if (n == 0) return -1;
  (*buf)[n] = '\0';
  return (ssize_t)n;
}

static int add_meta(pf_run_data *r, char *text, const char *path, int line, pf_error *e) {
  char *eq = strchr(text, '=');
  if (!eq) return PF_OK;
  *eq = '\0';
  char *k = pf__trim(text), *v = pf__trim(eq + 1);
  if (!*k) return PF_OK;
  for (int i = 0; i < r->nmeta; i++)
    if (strcmp(r->meta_key[i], k) == 0)
      return pf_seterr(e, PF_ERR_PARSE, "%s:%d: header comment '%.200s' given twice", path, line, k);
  char **nk = realloc(r->meta_key, sizeof *nk * (size_t)(r->nmeta + 1));
  if (nk) r->meta_key = nk;
  char **nv = nk ? realloc(r->meta_val, sizeof *nv * (size_t)(r->nmeta + 1)) : NULL;
  if (nv) r->meta_val = nv;
  char *dk = nv ? dup_text(k) : NULL, *dv = dk ? dup_text(v) : NULL;
  if (!dv) {
    free(dk);
    return pf_seterr(e, PF_ERR_NOMEM, "%s:%d: out of memory", path, line);
  }
  r->meta_key[r->nmeta] = dk;
  r->meta_val[r->nmeta] = dv;
  r->nmeta++;
  return PF_OK;
}

void pf_run_free(pf_run_data *run) {
  if (!run) return;
  free(run->time_s);
  free(run->alpha1_rad);
  free(run->vref_V);
  free(run->force_N);
  free(run->pmu_Pa);
  free(run->p1_Pa);
  for (int i = 0; i < run->nmeta; i++) {
    free(run->meta_key[i]);
    free(run->meta_val[i]);
  }
  free(run->meta_key);
  free(run->meta_val);
  memset(run, 0, sizeof *run);
}

const char *pf_run_meta(const pf_run_data *run, const char *key) {
  if (!run || !key) return NULL;
  for (int i = 0; i < run->nmeta; i++)
    if (strcmp(run->meta_key[i], key) == 0) return run->meta_val[i];
  return NULL;
}

/* Parses the column mapping "ours=theirs,..." (copied into *buf, which the caller frees)
 * into c->map / c->map_ms. */
static int parse_mapping(read_ctx *c, const char *spec, char **buf, pf_error *err) {
  static const char valid[] = "time_s, time_ms, alpha1_rad, alpha1_deg, vref_V, force_N, pmu_Pa, p1_Pa";
  *buf = NULL;
  if (!spec || !spec[0]) return PF_OK;
  if (!(*buf = dup_text(spec))) return pf_seterr(err, PF_ERR_NOMEM, "column mapping: out of memory");
  for (char *item = *buf, *next; item; item = next) {
    next = strchr(item, ',');
    if (next) *next++ = '\0';
    char *eq = strchr(item, '=');
    if (!eq)
      return pf_seterr(err, PF_ERR_INVALID, "column mapping '%.200s': expected OURS=THEIRS, e.g. "
                       "force_N=Force (OURS one of %s)", pf__trim(item), valid);
    *eq = '\0';
    const char *ours = pf__trim(item), *theirs = pf__trim(eq + 1);
    int k = -1, ms = strcmp(ours, "time_ms") == 0;
    for (int q = 0; q < C_NUSED && !ms; q++)
      if (strcmp(ours, used_names[q]) == 0) k = q;
    if (ms) k = C_TIME;
    if (k < 0)
      return pf_seterr(err, PF_ERR_INVALID, "column mapping: unknown column '%.100s' (one of %s)",
                       ours, valid);
    if (!theirs[0])
      return pf_seterr(err, PF_ERR_INVALID, "column mapping %s=: no file column named", ours);
    const int pair = k == C_RAD ? C_DEG : k == C_DEG ? C_RAD : k;
    if (c->map[k] || c->map[pair])
      return pf_seterr(err, PF_ERR_INVALID, "column mapping: %s is mapped twice (%s=%.100s and %s=%.100s)",
                       ours, map_key(c, c->map[k] ? k : pair), c->map[c->map[k] ? k : pair], ours, theirs);
    for (int q = 0; q < C_NUSED; q++)
      if (c->map[q] && strcmp(c->map[q], theirs) == 0)
        return pf_seterr(err, PF_ERR_INVALID, "column mapping: file column '%.100s' is mapped to "
                         "both %s and %s", theirs, map_key(c, q), ours);
    c->map[k] = theirs;
    if (k == C_TIME) c->map_ms = ms;
  }
  return PF_OK;
}

pf_status pf_run_read(const char *path, pf_run_data *run, pf_error *err) {
  return pf_run_read_columns(path, NULL, run, err);
}

pf_status pf_run_columns_check(const char *columns, pf_error *err) {
  read_ctx c;
  memset(&c, 0, sizeof c);
  char *buf = NULL;
  const int st = parse_mapping(&c, columns, &buf, err);
  free(buf);
  return st;
}

pf_status pf_run_read_columns(const char *path, const char *columns, pf_run_data *run, pf_error *err) {
  if (!path || !run) return pf_seterr(err, PF_ERR_INVALID, "pf_run_read: no path or run");
  memset(run, 0, sizeof *run);
  if (strlen(path) >= sizeof run->path)
    return pf_seterr(err, PF_ERR_INVALID, "%.200s...: file name longer than %d bytes", path,
                     (int)sizeof run->path - 1);
  snprintf(run->path, sizeof run->path, "%s", path);
  read_ctx c;
  memset(&c, 0, sizeof c);
  c.path = path;
  c.run = run;
  for (int k = 0; k < C_NUSED; k++) c.colof[k] = -1;
  char *mapbuf = NULL;
  const int ms = parse_mapping(&c, columns, &mapbuf, err);
  if (ms != PF_OK) {
    free(mapbuf);
    return ms;
  }
  FILE *f = fopen(path, "rb");
  if (!f) {
    free(mapbuf);
    if (!path[0]) return pf_seterr(err, PF_ERR_IO, "empty file name"); /* not ": cannot open" */
    return pf_seterr(err, PF_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  }
  struct csv_parser p;
  int st = PF_OK;
  if (csv_init(&p, CSV_STRICT | CSV_STRICT_FINI | CSV_APPEND_NULL) != 0) {
    free(mapbuf);
    fclose(f);
    return pf_seterr(err, PF_ERR_NOMEM, "%s: cannot initialise the CSV parser", path);
  }
  char *line = NULL;
  size_t cap = 0;
  ssize_t n;
  int content = 0;  /* any non-comment, non-blank text seen */
  int ncomment = 0; /* comment lines */
  int pending = 0;  /* the row started on an earlier line is not finished */
  while (!c.failed && (n = pf__getline(&line, &cap, f)) >= 0) {
    c.lineno++;
    char *s = line;
    size_t len = (size_t)n;
    if (c.lineno == 1 && len >= 3 && (unsigned char)s[0] == 0xEF && (unsigned char)s[1] == 0xBB &&
        (unsigned char)s[2] == 0xBF) {
      s += 3;
      len -= 3;
    }
    if (memchr(s, '\0', len) && pending) { /* libcsv would read on in the quoted field */
      c.failed = 1;
      pf_seterr(&c.e, PF_ERR_PARSE, "%s:%d: NUL byte inside a quoted cell (a binary file?)", path, c.lineno);
      break;
    }
    /* not inside a quoted field that continues from the previous line; a line with a NUL
     * is not a comment (the cell reader refuses it with its column) */
    if (!pending && !memchr(s, '\0', len)) {
      const char *q = s + strspn(s, " \t");
      if (*q == '#') {
        ncomment++;
        if (!c.have_header && !content &&
            add_meta(run, pf__trim(s + (q - s) + 1), path, c.lineno, &c.e) != PF_OK)
          c.failed = 1;
        continue;
      }
      /* blank: every byte of the line (a NUL is not blank: "\0\1,3" must not vanish) */
      if (strspn(q, "\r\n") == len - (size_t)(q - s)) continue;
    }
    content = 1;
    int rows_before = c.rows_done;
    size_t used = csv_parse(&p, s, len, cb_field, cb_row, &c);
    /* every complete line ends a row unless a quoted field is still open */
    pending = c.rows_done == rows_before;
    if (used != len && !c.failed) {
      c.failed = 1;
      pf_seterr(&c.e, PF_ERR_PARSE, "%s:%d: malformed CSV (%s; a quote inside an unquoted field?)",
                path, c.lineno, csv_strerror(csv_error(&p)));
    }
  }
  if (!c.failed && n == -2) {
    c.failed = 1;
    pf_seterr(&c.e, PF_ERR_NOMEM, "%s:%d: out of memory reading the line", path, c.lineno + 1);
  }
  if (!c.failed && ferror(f)) {
    c.failed = 1;
    pf_seterr(&c.e, PF_ERR_IO, "%s:%d: read error: %s", path, c.lineno + 1, strerror(errno));
  }
  if (!c.failed && csv_fini(&p, cb_field, cb_row, &c) != 0 && !c.failed) {
    c.failed = 1;
    pf_seterr(&c.e, PF_ERR_PARSE, "%s:%d: malformed CSV at end of file (%s; unterminated quote?)",
              path, c.lineno, csv_strerror(csv_error(&p)));
  }
  csv_free(&p);
  free(line);
  fclose(f);

  if (!c.failed && !c.have_header) {
    c.failed = 1;
    if (!content)
      pf_seterr(&c.e, PF_ERR_PARSE,
                "%s: %s, expected a header row with time_s and alpha1_rad or alpha1_deg", path,
                ncomment == 0 ? "empty file" : "no header row (only comments)");
    else
      pf_seterr(&c.e, PF_ERR_PARSE, "%s: no complete header row", path);
  }
  if (!c.failed && run->n < 2) {
    c.failed = 1;
    pf_seterr(&c.e, PF_ERR_PARSE, "%s:%d: %zu data row%s, need at least 2", path, c.lineno,
              run->n, run->n == 1 ? "" : "s");
  }
  free(c.use);
  free(c.hnames);
  free(mapbuf);
  if (c.failed) {
    st = pf_seterr(err, c.e.status, "%s", c.e.msg);
    pf_run_free(run);
    return st;
  }
  return PF_OK;
}
