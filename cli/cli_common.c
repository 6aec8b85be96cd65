/*
 * cli_common.c: messages, progress, parameter loading and run-header overrides shared by
 * the subcommands. Only this layer prints; the libraries return statuses and messages.
 */
#include "cli.h"
#include "pf_clock.h"
#include "pf_file.h"
#include "pf_math.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

void cli_init(cli_ctx *c, const char *cmd, pf_outset *outer) {
  memset(c, 0, sizeof *c);
  c->cmd = cmd;
  c->outer = outer;
  c->tty = isatty(fileno(stderr));
}

static void vmsg(const cli_ctx *c, const char *kind, const char *fmt, va_list ap) {
  fprintf(stderr, "pamfinger %s: %s", c->cmd, kind);
  vfprintf(stderr, fmt, ap);
  fputc('\n', stderr);
}

int cli_error(const cli_ctx *c, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vmsg(c, "error: ", fmt, ap);
  va_end(ap);
  return CLI_FAIL;
}

int cli_usage_error(const cli_ctx *c, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  vmsg(c, "error: ", fmt, ap);
  va_end(ap);
  fprintf(stderr, "Try 'pamfinger %s --help'.\n", c->cmd);
  return CLI_USAGE;
}

void cli_warn(const cli_ctx *c, const char *fmt, ...) {
  if (c->quiet) return;
  va_list ap;
  va_start(ap, fmt);
  vmsg(c, "warning: ", fmt, ap);
  va_end(ap);
}

void cli_info(const cli_ctx *c, const char *fmt, ...) {
  if (c->quiet) return;
  va_list ap;
  va_start(ap, fmt);
  vmsg(c, "", fmt, ap);
  va_end(ap);
}

void cli_debug(const cli_ctx *c, const char *fmt, ...) {
  if (!c->verbose || c->quiet) return;
  va_list ap;
  va_start(ap, fmt);
  vmsg(c, "", fmt, ap);
  va_end(ap);
}

/* "12 s", "3 min 05 s", "2 h 10 min" */
static void duration_text(double s, char *buf, size_t len) {
  if (s < 0.5) snprintf(buf, len, "< 1 s");
  else if (s < 59.5) snprintf(buf, len, "%.0f s", s);
  else if (s < 3570) snprintf(buf, len, "%d min %02d s", (int)(s / 60), (int)fmod(s, 60));
  else snprintf(buf, len, "%d h %02d min", (int)(s / 3600), (int)fmod(s / 60, 60));
}

#define CLI_PROGRESS_WIDTH 100 /* characters cleared by cli_progress_end */

void cli_progress_show(cli_progress *p, double done, double total, const char *extra_fmt, ...) {
  if (!p || !p->c->tty || p->c->quiet) return;
  const double now = pf_clock_s();
  if (p->t0 == 0) p->t0 = now, p->done0 = done;
  p->done = done;
  p->total = total;
  if (p->shown && now - p->t_draw < 0.1 && done < total) return; /* throttle redraws */
  p->t_draw = now;
  char line[256], left[64] = "", extra[128] = "";
  const double el = now - p->t0;
  if (el >= 0.5 && done > p->done0 && done < total) {
    char d[32];
    duration_text(el / (done - p->done0) * (total - done), d, sizeof d);
    snprintf(left, sizeof left, ", %s %s left", p->upper ? "at most" : "about", d);
  }
  if (extra_fmt) {
    va_list ap;
    va_start(ap, extra_fmt);
    vsnprintf(extra, sizeof extra, extra_fmt, ap);
    va_end(ap);
  }
  const double pct = total > 0 ? 100.0 * done / total : 100.0;
  snprintf(line, sizeof line, "%s: %.0f/%.0f (%.0f%%)%s%s%s", p->label, done, total, pct, left,
           extra[0] ? "  " : "", extra);
  fprintf(stderr, "\r%-*.*s", CLI_PROGRESS_WIDTH - 1, CLI_PROGRESS_WIDTH - 1, line);
  fflush(stderr);
  p->shown = 1;
}

int cli_progress_cb(size_t done, size_t total, void *user) {
  if (cli_interrupted()) return 1; /* SIGINT/SIGTERM: cancel the remaining work */
  cli_progress_show(user, (double)done, (double)total, NULL);
  return 0;
}

void cli_progress_end(cli_progress *p) {
  if (!p || !p->shown) return;
  fprintf(stderr, "\r%*s\r", CLI_PROGRESS_WIDTH - 1, "");
  fflush(stderr);
  p->shown = 0;
  char d[32];
  duration_text(pf_clock_s() - p->t0, d, sizeof d);
  cli_debug(p->c, "%s: %.0f/%.0f in %s", p->label, p->done, p->total, d);
}

/* The parameter index an assignment "KEY=VALUE" names (blanks around KEY ignored, as
 * pf_params_set_text does; short names resolved), -1 if none: its errors are reported
 * when the list is applied. */
static int set_param_index(const char *a) {
  const char *eq = strchr(a, '='), *e = eq;
  if (!eq) return -1;
  while (a < eq && isspace((unsigned char)*a)) a++;
  while (e > a && isspace((unsigned char)e[-1])) e--;
  char name[128];
  if ((size_t)(e - a) >= sizeof name) return -1;
  memcpy(name, a, (size_t)(e - a));
  name[e - a] = '\0';
  return pf_param_lookup(name, NULL);
}

int cli_sets_add(const cli_ctx *c, cli_sets *s, const char *a) {
  if (s->n >= (int)(sizeof s->v / sizeof s->v[0]))
    return cli_usage_error(c, "too many --set options (at most %d)", (int)(sizeof s->v / sizeof s->v[0]));
  /* one value per parameter, as in a parameter file (a duplicate key there is an error):
   * of two, one would be ignored silently */
  const int idx = set_param_index(a);
  for (int j = 0; idx >= 0 && j < s->n; j++)
    if (set_param_index(s->v[j]) == idx)
      return cli_usage_error(c, "--set '%s' and --set '%s' both set %s; give it once", s->v[j], a,
                             pf_param_info(idx)->name);
  s->v[s->n++] = a;
  return CLI_OK;
}

static int apply_sets(const cli_ctx *c, const cli_sets *sets, pf_params *p, pf_param_origins *o) {
  pf_error err;
  for (int i = 0; sets && i < sets->n; i++)
    if (pf_params_set_text(p, sets->v[i], o, &err) != PF_OK) return cli_error(c, "%s", err.msg);
  return CLI_OK;
}

/* 1 if path names a directory (an input given as a directory is said so, not "read error"). */
static int is_dir(const char *path) {
  struct stat st;
  return path && stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

int cli_load_params(const cli_ctx *c, const char *file, const cli_sets *sets, pf_params *p,
                    pf_param_origins *o) {
  pf_error err;
  pf_default_params(p);
  if (o) pf_origins_init(o);
  if (file && is_dir(file)) return cli_error(c, "%s: is a directory, expected a parameter file (.ini)", file);
  if (file && pf_params_load(file, p, o, &err) != PF_OK) return cli_error(c, "%s", err.msg);
  if (apply_sets(c, sets, p, o) != CLI_OK) return CLI_FAIL;
  if (pf_params_validate(p, &err) != PF_OK) return cli_error(c, "%s", err.msg);
  return CLI_OK;
}

int cli_apply_run_meta(const cli_ctx *c, const pf_run_data *run, const cli_sets *sets,
                       pf_params *p, pf_param_origins *o) {
  pf_error err;
  int any = 0;
  for (int i = 0; i < run->nmeta; i++) {
    /* full or unique short names (alpha_contact, K_obj); other comments are notes */
    const int idx = pf_param_lookup(run->meta_key[i], NULL);
    if (idx < 0) continue;
    for (int j = 0; j < i; j++) /* "alpha_contact" and "object.alpha_contact" both given */
      if (pf_param_lookup(run->meta_key[j], NULL) == idx)
        return cli_error(c, "%s: header comments '%s' and '%s' both set %s", run->path,
                         run->meta_key[j], run->meta_key[i], pf_param_info(idx)->name);
    double v;
    if (pf_param_parse(idx, run->meta_val[i], &v, &err) != PF_OK)
      return cli_error(c, "%s: header comment '%s = %s': %s", run->path, run->meta_key[i],
                       run->meta_val[i], err.msg);
    if (pf_param_set(p, idx, v, &err) != PF_OK)
      return cli_error(c, "%s: header comment '%s': %s", run->path, run->meta_key[i], err.msg);
    if (o) {
      /* keep the end of long paths: the file name is what identifies the run */
      const size_t lp = strlen(run->path), keep = PF_ORIGIN_LEN - 16;
      const char *tail = lp > keep ? run->path + (lp - keep) : run->path;
      snprintf(o->where[idx], PF_ORIGIN_LEN, "%.*s (header)", (int)keep, tail);
    }
    any = 1;
  }
  if (any && apply_sets(c, sets, p, o) != CLI_OK) return CLI_FAIL;
  if (any && pf_params_validate(p, &err) != PF_OK)
    return cli_error(c, "%s: after its header comments: %s", run->path, err.msg);
  return CLI_OK;
}

int cli_read_run(const cli_ctx *c, const char *path, const char *columns, const cli_sets *sets,
                 pf_params *p, pf_param_origins *o, pf_run_data *run) {
  pf_error err;
  if (is_dir(path)) return cli_error(c, "%s: is a directory, expected a CSV file", path); /* not "read error" */
  if (pf_run_read_columns(path, columns, run, &err) != PF_OK) return cli_error(c, "%s", err.msg);
  if (p && cli_apply_run_meta(c, run, sets, p, o) != CLI_OK) {
    pf_run_free(run);
    return CLI_FAIL;
  }
  return CLI_OK;
}

int cli_parse_columns(const cli_ctx *c, const char *text, const char **out) {
  pf_error err;
  if (*out)
    return cli_usage_error(c, "--columns given twice ('%s' and '%s'): give one mapping, e.g. "
                              "--columns %s,%s", *out, text, *out, text);
  if (pf_run_columns_check(text, &err) != PF_OK) return cli_usage_error(c, "--columns: %s", err.msg);
  *out = text;
  return CLI_OK;
}

void cli_summary_add(cli_summary *s, const char *name, double v, const char *unit) {
  if (s->n >= CLI_SUMMARY_MAX) return;
  snprintf(s->name[s->n], sizeof s->name[0], "%s", name);
  s->val[s->n] = isfinite(v) ? v : NAN; /* never 0.0 for "not available" */
  snprintf(s->unit[s->n], sizeof s->unit[0], "%s", unit);
  s->n++;
}

int cli_summary_writer(FILE *f, void *user) {
  const cli_summary *s = user;
  fprintf(f, "name,value,unit\n");
  for (int i = 0; i < s->n; i++) {
    char num[32];
    /* "" for NaN (not available); values converted to a display unit without the
     * conversion's last-place noise */
    pf_format_display(s->val[i], 4, num, sizeof num);
    fprintf(f, "%s,%s,%s\n", s->name[i], num, s->unit[i]);
  }
  return ferror(f) ? PF_ERR_IO : PF_OK;
}

int cli_split(char *buf, char sep, char **out, int max) {
  int n = 0;
  char *s = buf;
  while (s && *s && n < max) {
    char *e = strchr(s, sep);
    if (e) *e = '\0';
    out[n++] = s;
    s = e ? e + 1 : NULL;
  }
  return n;
}

int cli_split_kv(const cli_ctx *c, const char *opt, const char *text, char *buf, size_t len, char **keys,
                 char **vals, int max) {
  snprintf(buf, len, "%s", text);
  const int n = cli_split(buf, ',', keys, max);
  for (int i = 0; i < n; i++) {
    char *eq = strchr(keys[i], '=');
    if (!eq) {
      cli_usage_error(c, "%s '%s': expected name=value", opt, keys[i]);
      return -1;
    }
    *eq = '\0';
    vals[i] = eq + 1;
  }
  return n;
}

int cli_exists(const char *path) {
  struct stat st;
  return stat(path, &st) == 0;
}

/* ---------------------------------------------------------------- strict option values */

/* A blank at either end of an option's value: strtol and strtod skip leading blanks, so
 * "--seed ' 5'" would be taken as 5 (a quoting slip in a script, seen as another value). */
int cli_edge_space(const char *text) {
  const size_t n = text ? strlen(text) : 0;
  return n && (isspace((unsigned char)text[0]) || isspace((unsigned char)text[n - 1]));
}


/* The one reader of whole numbers in option values: decimal digits with an optional sign,
 * nothing before or after, no overflow, in [lo, hi]. 1 if it is one. */
static int whole_number(const char *text, long long lo, long long hi, long long *out) {
  if (!text || !text[0] || cli_edge_space(text)) return 0;
  char *end = NULL;
  errno = 0;
  const long long v = strtoll(text, &end, 10);
  if (end == text || *end || errno == ERANGE || v < lo || v > hi) return 0;
  *out = v;
  return 1;
}

/* "OPT 'TEXT': expected a whole number from LO to HI" (with why a blank is refused). */
static int whole_number_error(const cli_ctx *c, const char *opt, const char *text, long long lo, long long hi) {
  return cli_usage_error(c, "%s '%s': expected a whole number from %lld to %lld%s", opt, text ? text : "", lo,
                         hi, cli_edge_space(text) ? " (without spaces around it)" : "");
}

int cli_parse_long(const cli_ctx *c, const char *opt, const char *text, long lo, long hi, long *out) {
  long long v = 0;
  if (!whole_number(text, lo, hi, &v)) return whole_number_error(c, opt, text, lo, hi);
  *out = (long)v;
  return CLI_OK;
}

int cli_parse_int(const cli_ctx *c, const char *opt, const char *text, int lo, int hi, int *out) {
  long v = 0;
  if (cli_parse_long(c, opt, text, lo, hi, &v) != CLI_OK) return CLI_USAGE;
  *out = (int)v;
  return CLI_OK;
}

int cli_parse_seed(const cli_ctx *c, const char *opt, const char *text, unsigned long *out) {
  long long v = 0;
  if (!whole_number(text, 0, CLI_SEED_MAX, &v)) return whole_number_error(c, opt, text, 0, CLI_SEED_MAX);
  *out = (unsigned long)v;
  return CLI_OK;
}

int cli_parse_threads(const cli_ctx *c, const char *text, int *out) {
  return cli_parse_int(c, "--threads", text, 0, CLI_THREADS_MAX, out);
}

/* "[lo, hi]" with open ends and infinite bounds spelled out. */
static void range_text(double lo, double hi, int flags, char *buf, size_t len) {
  char a[32], b[32];
  if (isinf(lo)) snprintf(a, sizeof a, "-inf");
  else snprintf(a, sizeof a, "%.6g", lo);
  if (isinf(hi)) snprintf(b, sizeof b, "inf");
  else snprintf(b, sizeof b, "%.6g", hi);
  snprintf(buf, len, "%c%s, %s%c", (flags & CLI_OPEN_LO) || isinf(lo) ? '(' : '[', a, b,
           (flags & CLI_OPEN_HI) || isinf(hi) ? ')' : ']');
}

static int in_range(double v, double lo, double hi, int flags) {
  if (!isfinite(v)) return 0;
  if ((flags & CLI_OPEN_LO) ? !(v > lo) : !(v >= lo)) return 0;
  if ((flags & CLI_OPEN_HI) ? !(v < hi) : !(v <= hi)) return 0;
  return 1;
}

/* The one reader of numbers in option values (also each field of a list): the whole text
 * is a finite decimal number, no blank before or after it, no overflow. */
static int strict_double(const char *text, double *v) {
  char *end = NULL;
  errno = 0;
  if (!text || cli_edge_space(text)) return 0;
  *v = pf_strtod_decimal(text, &end);
  return end != text && !*end && errno != ERANGE && isfinite(*v);
}

int cli_parse_double(const cli_ctx *c, const char *opt, const char *text, double lo, double hi,
                     int flags, double *out) {
  double v;
  if (!strict_double(text, &v) || !in_range(v, lo, hi, flags)) {
    char r[80];
    range_text(lo, hi, flags, r, sizeof r);
    return cli_usage_error(c, "%s '%s': expected a finite number in %s%s", opt, text ? text : "", r,
                           cli_edge_space(text) ? " (without spaces around it)" : "");
  }
  *out = v;
  return CLI_OK;
}

int cli_parse_numbers(const cli_ctx *c, const char *opt, const char *text, char sep, int n,
                      const char *form, double lo, double hi, int flags, double *v) {
  int ok = text != NULL && n > 0;
  const char *p = text;
  for (int i = 0; ok && i < n; i++) {
    /* field i runs to the next separator (the last one to the end): strict_double on a
     * copy, so that "1:2x" or "1::2" or a missing field is refused */
    const char *e = i + 1 < n ? strchr(p, sep) : p + strlen(p);
    if (!e) { ok = 0; break; }
    char *field = malloc((size_t)(e - p) + 1);
    if (!field) return cli_error(c, "out of memory");
    memcpy(field, p, (size_t)(e - p));
    field[e - p] = '\0';
    ok = strict_double(field, &v[i]) && in_range(v[i], lo, hi, flags);
    free(field);
    p = e + 1;
  }
  for (int i = 0; ok && (flags & CLI_ASCENDING_PAIRS) && i + 1 < n; i += 2) ok = v[i] < v[i + 1];
  if (ok) return CLI_OK;
  char r[80];
  range_text(lo, hi, flags, r, sizeof r);
  int blank = 0;
  for (const char *q = text; q && *q && !blank; q++) blank = isspace((unsigned char)*q);
  return cli_usage_error(c, "%s '%s': expected %s, finite numbers in %s%s", opt, text ? text : "", form, r,
                         blank ? " (without spaces)" : "");
}

void cli_warn_vref_range(const cli_ctx *c, const char *path, const pf_run_data *run, const pf_params *p) {
  if (!run->vref_V) return;
  const double lo = p->valve.V_min, hi = p->valve.V_max;
  size_t n_out = 0, first = 0;
  for (size_t i = 0; i < run->n; i++)
    if (run->vref_V[i] < lo || run->vref_V[i] > hi) {
      if (!n_out++) first = i;
    }
  if (n_out)
    cli_warn(c, "%s: vref_V = %g V at t = %g s is outside the valve's range [%g, %g] V (valve.V_min, "
                "valve.V_max; %zu of %zu samples): the replay clips it to the range; is the column in volts?",
             path, run->vref_V[first], run->time_s[first], lo, hi, n_out, run->n);
}

/* ---------------------------------------------------------------- getopt errors */

int cli_option_error(const cli_ctx *c, int ch, int argc, char **argv, const struct option *opts) {
  if (optopt && !(optind > 1 && optind <= argc && !strncmp(argv[optind - 1], "--", 2)))
    return ch == ':' ? cli_usage_error(c, "option '-%c' needs a value", optopt)
                     : cli_usage_error(c, "unknown option '-%c'", optopt);
  const char *arg = optind > 1 && optind <= argc ? argv[optind - 1] : "?";
  const char *eq = strchr(arg, '=');
  const int len = eq ? (int)(eq - arg) : (int)strlen(arg);
  if (ch == ':') return cli_usage_error(c, "option '%.*s' needs a value", len, arg);
  const char *name = arg + 2;
  const int nlen = len - 2;
  char list[512] = "";
  int n = 0;
  const struct option *match = NULL; /* an exact name, else the one prefix match */
  for (const struct option *o = opts; nlen > 0 && o->name; o++) {
    if (strncmp(o->name, name, (size_t)nlen)) continue;
    if ((int)strlen(o->name) == nlen) { match = o; n = 1; break; }
    const size_t used = strlen(list);
    snprintf(list + used, sizeof list - used, "%s--%s", n ? ", " : "", o->name);
    match = o;
    n++;
  }
  if (n > 1) return cli_usage_error(c, "ambiguous option '%.*s' (%s)", len, arg, list);
  if (n == 1 && eq && match->has_arg == no_argument)
    return cli_usage_error(c, "option '--%s' takes no value (got '%s')", match->name, arg);
  return cli_usage_error(c, "unknown option '%.*s'", len, arg);
}

void cli_getopt_init(cli_getopt *g, cli_ctx *c, int argc, char **argv, const struct option *opts) {
  memset(g, 0, sizeof *g);
  g->c = c;
  g->argc = argc;
  g->argv = argv;
  g->opts = opts;
  char *sh = g->shorts;
  *sh++ = CLI_GETOPT_SHORT[0];
  for (const struct option *o = opts; o->name; o++)
    if ((o->val == 'q' && !strcmp(o->name, "quiet")) || (o->val == 'v' && !strcmp(o->name, "verbose")) ||
        (o->val == 'h' && !strcmp(o->name, "help")))
      *sh++ = (char)o->val;
  *sh = '\0';
  optind = 1;
  opterr = 0;
}

int cli_getopt_next(cli_getopt *g) {
  for (;;) {
    int idx = -1;
    const int ch = getopt_long(g->argc, g->argv, g->shorts, g->opts, &idx);
    if (ch == -1) {
      if (optind < g->argc) g->rc = cli_usage_error(g->c, "unexpected argument '%s'", g->argv[optind]);
      else if (g->given['q'] && g->given['v']) /* else one of them would be ignored */
        g->rc = cli_usage_error(g->c, "--quiet and --verbose exclude each other; give one");
      return CLI_GETOPT_END;
    }
    if (ch == ':' || ch == '?') {
      g->rc = cli_option_error(g->c, ch, g->argc, g->argv, g->opts);
      return CLI_GETOPT_END;
    }
    /* 0: an option with a flag pointer, which getopt_long has already stored; not the end
     * of the options (the remaining ones must still be read) and nothing for the caller */
    /* --sigma "" or --columns "": no option takes an empty value (a list would be read as
     * "nothing given" and the defaults used silently, a file name fails as ": cannot open") */
    if (idx >= 0 && g->opts[idx].has_arg == required_argument && optarg && !optarg[0]) {
      g->rc = cli_usage_error(g->c, "--%s: empty value (expected a file name or value)", g->opts[idx].name);
      return CLI_GETOPT_END;
    }
    if (ch == 0) continue;
    g->given[(unsigned char)ch] = 1;
    if (!strchr(g->shorts + 1, ch)) return ch; /* the caller's option */
    if (ch == 'h') {
      g->help = 1;
      return CLI_GETOPT_END;
    }
    if (ch == 'q') g->c->quiet = 1, g->c->tty = 0;
    else g->c->verbose = 1;
  }
}

int cli_given(const cli_getopt *g, const char *name) {
  for (const struct option *o = g->opts; o->name; o++)
    if (!strcmp(o->name, name)) return !o->flag && o->val > 0 && o->val < 256 && g->given[o->val];
  return 0;
}

int cli_no_effect(const cli_getopt *g, const char *names, const char *why) {
  for (const char *s = names; *s;) {
    const size_t n = strcspn(s, ",");
    char name[64];
    snprintf(name, sizeof name, "%.*s", (int)(n < sizeof name ? n : sizeof name - 1), s);
    if (cli_given(g, name)) return cli_usage_error(g->c, "--%s has no effect%s", name, why);
    s += n + (s[n] == ',');
  }
  return CLI_OK;
}

int cli_once(const cli_ctx *c, const char **slot, const struct option *opts, int ch) {
  const char *name = "?";
  for (const struct option *o = opts; o->name; o++)
    if (o->val == ch) { name = o->name; break; }
  /* --input "": no file, word or list is empty (else the message would be ": cannot open") */
  if (!optarg[0]) return cli_usage_error(c, "--%s: empty value (expected a file name or value)", name);
  if (!*slot) {
    *slot = optarg;
    return CLI_OK;
  }
  return cli_usage_error(c, "--%s given twice ('%s' and '%s'); it takes one value", name, *slot, optarg);
}

/* ---------------------------------------------------------------- signals */

static volatile sig_atomic_t g_signal; /* the one process-wide flag: set by the handler only */

static void on_signal(int sig) { g_signal = sig; } /* SA_RESETHAND: a second one kills */

void cli_signals_install(void) {
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  /* over a file-size limit (ulimit -f) write() fails with EFBIG instead of the process
   * being killed by SIGXFSZ: the run then fails like on a full disk, temp files removed */
  sa.sa_handler = SIG_IGN;
  sa.sa_flags = 0;
  sigaction(SIGXFSZ, &sa, NULL);
}

int cli_interrupted(void) { return (int)g_signal; }

int cli_exit_code(int rc) { return g_signal ? 128 + (int)g_signal : rc; }

int cli_sim_cancel(double t_s, void *user) {
  (void)t_s;
  (void)user;
  return g_signal != 0;
}

/* ---------------------------------------------------------------- outputs */

pf_outset *cli_outputs_begin(const cli_ctx *c) {
  if (c->outer) return c->outer;
  pf_error err;
  pf_outset *os = pf_outset_create(&err);
  if (!os) cli_error(c, "%s", err.msg);
  return os;
}

int cli_outputs_input(const cli_ctx *c, pf_outset *os, const char *opt, const char *path) {
  pf_error err;
  if (!path || pf_outset_input(os, path, &err) == PF_OK) return CLI_OK;
  return cli_error(c, "%s %s", opt, err.msg);
}

/* "-" is standard output by convention; as a name it would make a file called "-". */
static int refuse_dash(const cli_ctx *c, const char *opt, const char *path) {
  if (!path || strcmp(path, "-")) return 0;
  cli_error(c, "%s -: writing to standard output is not supported; give a file or directory name", opt);
  return 1;
}

const char *cli_outputs_file(const cli_ctx *c, pf_outset *os, const char *opt, const char *path) {
  pf_error err;
  const char *stage = NULL;
  if (refuse_dash(c, opt, path)) return NULL;
  if (pf_outset_file(os, path, &stage, &err) != PF_OK) {
    cli_error(c, "%s %s", opt, err.msg);
    return NULL;
  }
  return stage;
}

const char *cli_outputs_dir(const cli_ctx *c, pf_outset *os, const char *opt, const char *dir) {
  pf_error err;
  const char *stage = NULL;
  if (refuse_dash(c, opt, dir)) return NULL;
  if (pf_outset_dir(os, dir, &stage, &err) != PF_OK) {
    cli_error(c, "%s %s", opt, err.msg);
    return NULL;
  }
  return stage;
}

int cli_outputs_end(const cli_ctx *c, pf_outset *os, int rc) {
  if (os && os == c->outer) return cli_exit_code(rc); /* its owner commits or aborts */
  if (cli_interrupted()) {
    const int sig = cli_interrupted();
    cli_error(c, "interrupted by %s: stopped, no output written, temporary files removed",
              sig == SIGINT ? "SIGINT" : sig == SIGTERM ? "SIGTERM" : "a signal");
    rc = CLI_FAIL;
  }
  if (!os) return cli_exit_code(rc);
  if (rc == CLI_OK) {
    pf_error err;
    if (pf_outset_commit(os, &err) != PF_OK) rc = cli_error(c, "%s", err.msg);
  }
  pf_outset_destroy(os);
  return cli_exit_code(rc);
}

int cli_output_error(const cli_ctx *c, const pf_outset *os, const char *opt, const char *path,
                     const pf_error *err) {
  char msg[PF_ERRMSG_LEN + 256];
  snprintf(msg, sizeof msg, "%s", err && err->msg[0] ? err->msg : "cannot write");
  pf_outset_unstage(os, msg, sizeof msg);
  if (!path) return cli_error(c, "%s%s%s", opt ? opt : "", opt ? " " : "", msg);
  char *name = pf_path_join("", path); /* tidied copy */
  const size_t ln = name ? strlen(name) : 0;
  /* "x: cannot write: ..." or "rep/report.md: ..." already names the output */
  const int named = ln && strncmp(msg, name, ln) == 0 && (msg[ln] == ':' || (msg[ln] == '/' && strcmp(name, "/")));
  free(name);
  if (named) return cli_error(c, "%s %s", opt, msg);
  return cli_error(c, "%s %s: %s", opt, path, msg);
}

void cli_wrote(const cli_ctx *c, const char *dir, const char *name, const char *name2) {
  char *a = name ? pf_path_join(dir, name) : pf_path_join("", dir);
  char *b = name2 ? pf_path_join(dir, name2) : NULL;
  if (b) cli_info(c, "wrote %s and %s", a ? a : dir, b);
  else cli_info(c, "wrote %s", a ? a : dir);
  free(a);
  free(b);
}

void cli_angle_hint(const pf_run_data *run, const pf_params *p, char *buf, size_t len) {
  if (!len) return;
  buf[0] = '\0';
  const double lo = p->linkage.alpha_min, hi = p->linkage.alpha_max, d2r = PF_PI / 180;
  size_t first = run->n;
  int as_deg = run->n > 0, as_rad = run->n > 0; /* every value inside in the other unit */
  for (size_t i = 0; i < run->n; i++) {
    const double a = run->alpha1_rad[i];
    if ((a < lo || a > hi) && first == run->n) first = i;
    as_deg = as_deg && a * d2r >= lo && a * d2r <= hi;
    as_rad = as_rad && a / d2r >= lo && a / d2r <= hi;
  }
  if (first == run->n) return;
  snprintf(buf, len, "; the input angle leaves the working range [%.6g, %.6g] deg (linkage.alpha_min, "
                     "linkage.alpha_max) at t = %.6g s (alpha1 = %.6g deg)%s",
           lo / d2r, hi / d2r, run->time_s[first], run->alpha1_rad[first] / d2r,
           as_deg   ? ": read as degrees every value would be inside it; is the column alpha1_deg?"
           : as_rad ? ": read as radians every value would be inside it; is the column alpha1_rad?"
                    : "");
}
