/*
 * table.c: a general CSV table reader on libcsv (pf_csv_table_read), for the small data files
 * of the front ends (finger sets, path points): a header row of unique names, then rows
 * of cells kept as text with their physical line, so that every error names FILE:LINE:
 * COLUMN. Same dialect as the run reader (io.c): one physical line at a time through
 * libcsv (CSV_STRICT | CSV_STRICT_FINI | CSV_APPEND_NULL), a UTF-8 BOM skipped, '#' lines
 * outside quotes are comments, blank lines skipped, CR/LF/CRLF, cells trimmed of blanks,
 * lines of any length. Errors: a directory, a NUL byte, a duplicated or empty header
 * name, a row with more or fewer fields than the header, malformed quoting.
 */
#include "pf_model.h"
#include "model_internal.h"

#include <csv.h>
#include <stdarg.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

typedef struct tctx {
  pf_csv_table *t;
  int lineno, field, failed;
  size_t cap;       /* rows allocated */
  char **row;       /* cells of the row being read (ncol, or header growth) */
  int rowcap;
  pf_error e;
} tctx;

static char *tdup(const char *s, size_t n) {
  char *d = malloc(n + 1);
  if (d) {
    memcpy(d, s, n);
    d[n] = '\0';
  }
  return d;
}

#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static void tfail(tctx *c, int st, const char *fmt, ...) {
  if (c->failed) return;
  c->failed = 1;
  char buf[PF_ERRMSG_LEN];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  pf_seterr(&c->e, st, "%s:%d:%d: %s", c->t->path, c->lineno, c->field + 1, buf);
}

static void t_field(void *s, size_t len, void *user) {
  tctx *c = user;
  if (c->failed) return;
  const char *p = s ? (const char *)s : "";
  if (s && memchr(s, '\0', len)) {
    tfail(c, PF_ERR_PARSE, "the cell contains a NUL byte (a binary file?)");
    return;
  }
  while (len && (*p == ' ' || *p == '\t')) p++, len--;
  while (len && (p[len - 1] == ' ' || p[len - 1] == '\t' || p[len - 1] == '\r' || p[len - 1] == '\n')) len--;
  if (c->field >= c->rowcap) {
    int nc = c->rowcap ? 2 * c->rowcap : 16;
    char **nr = realloc(c->row, sizeof *nr * (size_t)nc);
    if (!nr) { tfail(c, PF_ERR_NOMEM, "out of memory"); return; }
    for (int k = c->rowcap; k < nc; k++) nr[k] = NULL;
    c->row = nr;
    c->rowcap = nc;
  }
  if (c->t->ncol > 0 && c->field >= c->t->ncol) {
    tfail(c, PF_ERR_PARSE, "row has more fields than the header (%d)", c->t->ncol);
    return;
  }
  if (!(c->row[c->field] = tdup(p, len))) { tfail(c, PF_ERR_NOMEM, "out of memory"); return; }
  c->field++;
}

static void free_row(tctx *c) {
  for (int k = 0; k < c->rowcap; k++) {
    free(c->row[k]);
    c->row[k] = NULL;
  }
}

static void t_header(tctx *c) {
  pf_csv_table *t = c->t;
  for (int j = 0; j < c->field; j++) {
    if (!c->row[j][0]) { c->field = j; tfail(c, PF_ERR_PARSE, "empty column name in the header"); return; }
    for (int k = 0; k < j; k++)
      if (strcmp(c->row[j], c->row[k]) == 0) {
        c->field = j;
        tfail(c, PF_ERR_PARSE, "column '%.200s' appears twice (also column %d)", c->row[j], k + 1);
        return;
      }
  }
  t->col = malloc(sizeof *t->col * (size_t)c->field);
  if (!t->col) { tfail(c, PF_ERR_NOMEM, "out of memory"); return; }
  for (int j = 0; j < c->field; j++) {
    t->col[j] = c->row[j];
    c->row[j] = NULL;
  }
  t->ncol = c->field;
}

static void t_row(int term, void *user) {
  tctx *c = user;
  (void)term;
  pf_csv_table *t = c->t;
  if (!c->failed && t->ncol == 0) {
    t_header(c);
  } else if (!c->failed && c->field < t->ncol) {
    tfail(c, PF_ERR_PARSE, "row has %d fields, fewer than the header", c->field);
  } else if (!c->failed) {
    if (t->nrow == c->cap) {
      size_t nc = c->cap ? 2 * c->cap : 32;
      char **ncell = realloc(t->cell, sizeof *ncell * nc * (size_t)t->ncol);
      if (ncell) t->cell = ncell;
      int *nl = ncell ? realloc(t->line, sizeof *nl * nc) : NULL;
      if (nl) t->line = nl;
      if (!nl) { tfail(c, PF_ERR_NOMEM, "out of memory"); goto out; }
      c->cap = nc;
    }
    for (int j = 0; j < t->ncol; j++) {
      t->cell[t->nrow * (size_t)t->ncol + (size_t)j] = c->row[j];
      c->row[j] = NULL;
    }
    t->line[t->nrow++] = c->lineno;
  }
out:
  free_row(c);
  c->field = 0;
}

/* Feeds the file to libcsv line by line (see the file comment). */
static void t_parse(tctx *c, FILE *f, struct csv_parser *p) {
  char *line = NULL;
  size_t cap = 0;
  ssize_t n;
  int pending = 0;
  while (!c->failed && (n = pf__getline(&line, &cap, f)) >= 0) {
    c->lineno++;
    char *s = line;
    size_t len = (size_t)n;
    if (c->lineno == 1 && len >= 3 && !memcmp(s, "\xEF\xBB\xBF", 3)) s += 3, len -= 3;
    if (memchr(s, '\0', len) && pending) { /* libcsv would read on in the quoted field */
      tfail(c, PF_ERR_PARSE, "NUL byte inside a quoted cell (a binary file?)");
      break;
    }
    if (!pending && !memchr(s, '\0', len)) { /* a line with a NUL is refused by t_field */
      const char *q = s + strspn(s, " \t");
      /* comment, or blank in every byte (a line starting with a NUL is not blank) */
      if (*q == '#' || strspn(q, "\r\n") == len - (size_t)(q - s)) continue;
    }
    const size_t rows = c->t->nrow + (c->t->ncol == 0);
    const size_t used = csv_parse(p, s, len, t_field, t_row, c);
    pending = c->t->nrow + (c->t->ncol == 0) == rows && !c->failed;
    if (used != len && !c->failed)
      tfail(c, PF_ERR_PARSE, "malformed CSV (%s)", csv_strerror(csv_error(p)));
  }
  if (!c->failed && n == -2) tfail(c, PF_ERR_NOMEM, "out of memory reading the line");
  if (!c->failed && ferror(f)) tfail(c, PF_ERR_IO, "read error: %s", strerror(errno));
  if (!c->failed && csv_fini(p, t_field, t_row, c) != 0)
    tfail(c, PF_ERR_PARSE, "malformed CSV at end of file (%s; unterminated quote?)", csv_strerror(csv_error(p)));
  free(line);
}

pf_status pf_csv_table_read(const char *path, pf_csv_table *t, pf_error *err) {
  if (!path || !t) return pf_seterr(err, PF_ERR_INVALID, "pf_csv_table_read: no path or table");
  memset(t, 0, sizeof *t);
  if (strlen(path) >= sizeof t->path)
    return pf_seterr(err, PF_ERR_INVALID, "%.200s...: file name longer than %d bytes", path, (int)sizeof t->path - 1);
  snprintf(t->path, sizeof t->path, "%s", path);
  FILE *f = fopen(path, "rb");
  if (!f && !path[0]) return pf_seterr(err, PF_ERR_IO, "empty file name");
  if (!f) return pf_seterr(err, PF_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  struct stat st;
  if (fstat(fileno(f), &st) == 0 && S_ISDIR(st.st_mode)) {
    fclose(f);
    return pf_seterr(err, PF_ERR_IO, "%s: is a directory, expected a CSV file", path);
  }
  tctx c;
  memset(&c, 0, sizeof c);
  c.t = t;
  struct csv_parser p;
  if (csv_init(&p, CSV_STRICT | CSV_STRICT_FINI | CSV_APPEND_NULL) != 0) {
    fclose(f);
    return pf_seterr(err, PF_ERR_NOMEM, "%s: cannot initialise the CSV parser", path);
  }
  t_parse(&c, f, &p);
  csv_free(&p);
  fclose(f);
  free_row(&c);
  free(c.row);
  if (!c.failed && t->ncol == 0) {
    c.failed = 1;
    pf_seterr(&c.e, PF_ERR_PARSE, "%s: no header row", path);
  }
  if (c.failed) {
    const int s2 = pf_seterr(err, c.e.status, "%s", c.e.msg);
    pf_csv_table_free(t);
    return s2;
  }
  return PF_OK;
}

int pf_csv_table_col(const pf_csv_table *t, const char *name) {
  for (int j = 0; t && name && j < t->ncol; j++)
    if (strcmp(t->col[j], name) == 0) return j;
  return -1;
}

const char *pf_csv_table_cell(const pf_csv_table *t, size_t row, int col) {
  if (!t || row >= t->nrow || col < 0 || col >= t->ncol) return NULL;
  return t->cell[row * (size_t)t->ncol + (size_t)col];
}

pf_status pf_csv_table_number(const pf_csv_table *t, size_t row, int col, double *v, pf_error *err) {
  const char *s = pf_csv_table_cell(t, row, col);
  if (!s) return pf_seterr(err, PF_ERR_INVALID, "pf_csv_table_number: no cell (%zu, %d)", row, col);
  char *end;
  errno = 0;
  const double x = pf_strtod_decimal(s, &end);
  if (end == s || *end || errno == ERANGE || !isfinite(x))
    return pf_seterr(err, PF_ERR_PARSE, "%s:%d:%d: '%.200s' is not a finite number (column %s)", t->path,
                     t->line[row], col + 1, s, t->col[col]);
  *v = x;
  return PF_OK;
}

void pf_csv_table_free(pf_csv_table *t) {
  if (!t) return;
  for (int j = 0; j < t->ncol; j++) free(t->col[j]);
  for (size_t i = 0; t->cell && i < t->nrow * (size_t)t->ncol; i++) free(t->cell[i]);
  free(t->col);
  free(t->cell);
  free(t->line);
  memset(t, 0, sizeof *t);
}
