/*
 * cmd_synth_path.c: `pamfinger synthesize path`: classic coupler-curve path generation
 * (pf_pathsyn_run_ex) on target points from a CSV file. Options are validated strictly
 * (whole-token numbers in range, no positional arguments); the result is printed with
 * units and optionally written as --summary/--out CSV (name,value,unit; atomic; never
 * NaN) and a --report directory. An infeasible or non-assembling best design exits 1
 * with the library's diagnosis (which constraint or which point, and why) and writes no
 * file.
 */
#define _GNU_SOURCE
#include "cli.h"
#include "pf_math.h"
#include "pf_optimize.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


static void path_help(void) {
  printf(
      "Usage: pamfinger synthesize path --points PTS.csv [options]\n\n"
      "Four-bar path generation: find r1..r4, the coupler point (p_along, p_perp), the\n"
      "ground pivot (x0, y0) and ground angle th0 (and, for free timing, the input angles)\n"
      "that bring the coupler point closest to the target points (sum of squared\n"
      "distances). PTS.csv: header with x and y (or x_UNIT, y_UNIT, e.g. x_mm) and\n"
      "optionally theta_deg or theta_rad (input angles from the ground line).\n\n"
      "  --points FILE          target points (required)\n"
      "  --timing prescribed|free  default: prescribed when the file has input angles\n"
      "  --closed               closed path (free timing: the angles span one turn)\n"
      "  --cyclic               with --closed: the first point may sit anywhere in the turn\n"
      "                         (cyclic order; finds timings that wrap past 360 deg)\n"
      "  --order increasing|decreasing|none  free timing order (default increasing)\n"
      "  --free-offset          prescribed timing: the file's angles plus one free offset\n"
      "                         (only their differences are prescribed)\n"
      "  --assembly both|+1|-1  assembly modes searched (default both)\n"
      "  --crank-rocker         r2 the shortest link and Grashof (the input turns fully)\n"
      "  --grashof              only r1 + r2 <= r3 + r4\n"
      "  --min-transmission-deg MU  transmission angle at B within [MU, 180 - MU] deg at\n"
      "                         every target angle (default 0: off)\n"
      "  --bound KEY=LO:HI      bounds; KEY r1 r2 r3 r4 p_along p_perp x0 y0 (length unit of\n"
      "                         the points), th0 or theta (deg, or with a rad suffix);\n"
      "                         LO = HI fixes a variable. Defaults: lengths 0:60,\n"
      "                         others -60:60, th0 and theta 0:360 deg\n"
      "  --unit U               name of the length unit for the output (default: from the\n"
      "                         x_UNIT column, else \"units\")\n"
      "  --seed S  --starts N  --maxeval N   seed (default 1), independent starts\n"
      "                         (default 3), global evaluations per start (default 10000)\n"
      "  --summary OUT.csv      name,value,unit rows (--out is the same, kept for scripts)\n"
      "  --report DIR           DIR/report.md with plots of the result\n"
      "  -q, --quiet  -v, --verbose  -h, --help\n"
      "Exit status: 0 success, 1 failure (infeasible, bad data), 2 usage error.\n");
}

static int parse_real(const char *s, double *out, const char **rest) {
  char *end;
  errno = 0;
  if (!s || !*s || isspace((unsigned char)*s)) return -1;
  double v = pf_strtod_decimal(s, &end);
  if (end == s || errno == ERANGE || !isfinite(v)) return -1;
  *out = v;
  *rest = end;
  return 0;
}

/* KEY=LO:HI; angles in deg unless suffixed "rad". */
static int parse_path_bound(const cli_ctx *c, pf_pathsyn_problem *p, const char *arg) {
  char key[32];
  const char *eq = strchr(arg, '=');
  if (!eq || (size_t)(eq - arg) >= sizeof key)
    return cli_usage_error(c, "--bound %s: expected KEY=LO:HI", arg);
  memcpy(key, arg, (size_t)(eq - arg));
  key[eq - arg] = 0;
  int j = -1, theta = !strcmp(key, "theta");
  for (int k = 0; k < PF_PS_NDESIGN; k++)
    if (!strcmp(key, pf_pathsyn_var_name(k))) j = k;
  if (j < 0 && !theta)
    return cli_usage_error(c, "--bound: unknown variable '%s' (r1 r2 r3 r4 p_along p_perp x0 "
                           "y0 th0 theta)", key);
  int ang = theta || j == PF_PS_TH0;
  double v[2];
  const char *s = eq + 1;
  for (int k = 0; k < 2; k++) {
    const char *rest;
    if (parse_real(s, &v[k], &rest))
      return cli_usage_error(c, "--bound %s: LO and HI must be finite numbers", arg);
    double sc = ang ? PF_RAD_PER_DEG : 1.0;
    if (ang && !strncmp(rest, "rad", 3)) {
      sc = 1.0;
      rest += 3;
    } else if (ang && !strncmp(rest, "deg", 3)) {
      rest += 3;
    }
    v[k] *= sc;
    if (k == 0 && *rest != ':') return cli_usage_error(c, "--bound %s: expected KEY=LO:HI", arg);
    if (k == 1 && *rest) return cli_usage_error(c, "--bound %s: unexpected '%s'", arg, rest);
    s = rest + 1;
  }
  if (v[0] > v[1]) return cli_usage_error(c, "--bound %s: LO > HI", arg);
  if (j >= PF_PS_R1 && j <= PF_PS_R4 && v[0] < 0)
    return cli_usage_error(c, "--bound %s: link lengths must be >= 0", arg);
  if (theta) {
    p->theta_lb = v[0];
    p->theta_ub = v[1];
  } else {
    p->lb[j] = v[0];
    p->ub[j] = v[1];
  }
  return CLI_OK;
}

typedef struct path_pts {
  int n, has_theta;
  double x[PF_PS_MAXPOINTS], y[PF_PS_MAXPOINTS], th[PF_PS_MAXPOINTS];
  char unit[16];
} path_pts;

/* Which of x, y, theta a header name is (-1: another column); the unit of x_UNIT / y_UNIT
 * into unit (x first; "" for none) and the angle scale as a side effect. */
static int pts_role(const char *name, double *thsc, char *unit, size_t ul) {
  if (!strcmp(name, "x") || !strncmp(name, "x_", 2) || !strcmp(name, "y") || !strncmp(name, "y_", 2)) {
    if (name[1] == '_') snprintf(unit, ul, "%s", name + 2);
    return name[0] == 'y';
  }
  if (!strcmp(name, "theta_rad") || !strcmp(name, "theta_deg")) {
    *thsc = name[6] == 'r' ? 1.0 : PF_RAD_PER_DEG;
    return 2;
  }
  return -1;
}

/* --points through the model's CSV table reader (libcsv: BOM, quotes, lines of any
 * length, comments; duplicated columns, ragged rows and directories are errors). */
static int read_points(const cli_ctx *c, const char *file, path_pts *p) {
  pf_csv_table t;
  pf_error err;
  if (pf_csv_table_read(file, &t, &err) != PF_OK) return cli_error(c, "--points: %s", err.msg);
  int col[3] = {-1, -1, -1}, st = CLI_OK;
  double thsc = 1.0;
  char u[2][16] = {"", ""}; /* the units of x and y: one length unit for both */
  p->n = 0;
  for (int j = 0; j < t.ncol && st == CLI_OK; j++) {
    char unit[16] = "";
    const int r = pts_role(t.col[j], &thsc, unit, sizeof unit);
    if (r < 0) continue;
    if (r < 2) snprintf(u[r], sizeof u[r], "%s", unit);
    if (col[r] >= 0)
      st = cli_error(c, "%s:1:%d: column '%s' names the same coordinate as column %d ('%s')", file, j + 1,
                     t.col[j], col[r] + 1, t.col[col[r]]);
    col[r] = j;
  }
  if (st == CLI_OK && (col[0] < 0 || col[1] < 0))
    st = cli_error(c, "%s:1: the header needs columns x and y (or x_UNIT, y_UNIT)", file);
  /* x_mm with y_cm: the y values would be read in mm silently */
  if (st == CLI_OK && u[0][0] && u[1][0] && strcmp(u[0], u[1]))
    st = cli_error(c, "%s:1: column '%s' is in %s but '%s' in %s: give x and y in one length unit", file,
                   t.col[col[1]], u[1], t.col[col[0]], u[0]);
  if (st == CLI_OK) snprintf(p->unit, sizeof p->unit, "%s", u[0][0] ? u[0] : u[1]);
  if (st == CLI_OK && t.nrow > PF_PS_MAXPOINTS)
    st = cli_error(c, "%s:%d: more than %d points", file, t.line[PF_PS_MAXPOINTS], PF_PS_MAXPOINTS);
  for (size_t i = 0; i < t.nrow && st == CLI_OK; i++) {
    double v[3] = {0, 0, 0};
    for (int q = 0; q < 3 && st == CLI_OK; q++)
      if (col[q] >= 0 && pf_csv_table_number(&t, i, col[q], &v[q], &err) != PF_OK) st = cli_error(c, "%s", err.msg);
    p->x[p->n] = v[0];
    p->y[p->n] = v[1];
    p->th[p->n] = v[2] * thsc;
    p->n++;
  }
  pf_csv_table_free(&t);
  if (st) return st;
  if (p->n < 3) return cli_error(c, "%s: need at least 3 points (got %d)", file, p->n);
  /* the same point repeated is one target: a "path" through fewer than 3 distinct points
   * is met by any linkage and would be reported as a perfect fit */
  int distinct = 0;
  for (int i = 0; i < p->n && distinct < 3; i++) {
    int seen = 0;
    for (int j = 0; j < i && !seen; j++) seen = p->x[j] == p->x[i] && p->y[j] == p->y[i];
    distinct += !seen;
  }
  if (distinct < 3)
    return cli_error(c, "%s: need at least 3 distinct points (the %d rows hold %d)", file, p->n, distinct);
  p->has_theta = col[2] >= 0;
  return CLI_OK;
}

/* Result rows: design with units, errors, Grashof class, transmission range. */
static void result_rows(const pf_pathsyn_problem *prob, const pf_pathsyn_result *res,
                        const double *theta, const char *unit, cli_summary *r) {
  char u2[24];
  snprintf(u2, sizeof u2, "%s^2", unit);
  for (int k = 0; k < PF_PS_NDESIGN; k++)
    cli_summary_add(r, pf_pathsyn_var_name(k), k == PF_PS_TH0 ? res->x[k] / PF_RAD_PER_DEG : res->x[k],
        k == PF_PS_TH0 ? "deg" : unit);
  cli_summary_add(r, "assembly", res->fourbar.assembly, "");
  pf_ps_point_info info[PF_PS_MAXPOINTS];
  pf_pathsyn_points(prob, res->x, res->fourbar.assembly, theta, info);
  double dmax = 0, mu0 = 1e300, mu1 = -1e300;
  for (int i = 0; i < prob->npoints; i++) {
    if (info[i].dist > dmax) dmax = info[i].dist;
    if (info[i].mu < mu0) mu0 = info[i].mu;
    if (info[i].mu > mu1) mu1 = info[i].mu;
  }
  cli_summary_add(r, "objective", res->objective, u2);
  cli_summary_add(r, "rms_distance", sqrt(res->objective / prob->npoints), unit);
  cli_summary_add(r, "max_distance", dmax, unit);
  cli_summary_add(r, "grashof_class", pf_grashof_classify(res->x[0], res->x[1], res->x[2], res->x[3], 1e-9), "");
  cli_summary_add(r, "mu_min", mu0 / PF_RAD_PER_DEG, "deg");
  cli_summary_add(r, "mu_max", mu1 / PF_RAD_PER_DEG, "deg");
  cli_summary_add(r, "unassembled_points", res->unassembled, "points");
  cli_summary_add(r, "max_constraint_violation", res->max_violation, unit);
  cli_summary_add(r, "evaluations", (double)res->evaluations, "");
  cli_summary_add(r, "wall_time", res->wall_s, "s");
}

static void print_result(const pf_pathsyn_problem *prob, const pf_pathsyn_result *res,
                         const cli_summary *r) {
  printf("algorithm          %s\n", res->algorithm);
  for (int i = 0; i < r->n; i++) {
    if (!strcmp(r->name[i], "grashof_class")) {
      printf("%-18s %s\n", "grashof_class", pf_grashof_name((pf_grashof_class)(int)r->val[i]));
      continue;
    }
    if (isfinite(r->val[i])) printf("%-18s %.10g %s\n", r->name[i], r->val[i], r->unit[i]);
    else printf("%-18s n/a %s\n", r->name[i], r->unit[i]);
  }
  (void)prob;
}

static int progress_path(int done, int total, double best, void *user) {
  cli_progress_show(user, done, total, "best objective %.6g", best);
  return cli_interrupted(); /* SIGINT/SIGTERM: stop */
}

typedef struct path_args {
  const char *pts, *sum, *out, *rep, *unit;
  int prescribed, closed, cyclic, offset, order, assembly, crank_rocker, grashof;
  double mu_min_deg;
  const char *bounds[32];
  int nb;
} path_args;

static int parse_path_args(cli_ctx *c, int argc, char **argv, path_args *a,
                           pf_pathsyn_options *o) {
  static const struct option opts[] = {
      {"points", 1, 0, 'P'}, {"timing", 1, 0, 't'}, {"closed", 0, 0, 'C'}, {"cyclic", 0, 0, 'Y'},
      {"min-transmission-deg", 1, 0, 'T'}, {"free-offset", 0, 0, 'F'},
      {"order", 1, 0, 'O'},
      {"assembly", 1, 0, 'A'}, {"crank-rocker", 0, 0, 'K'}, {"grashof", 0, 0, 'G'},
      {"bound", 1, 0, 'B'}, {"unit", 1, 0, 'u'}, {"summary", 1, 0, 'S'}, {"out", 1, 0, 'o'},
      {"report", 1, 0, 'r'}, {"seed", 1, 0, 's'}, {"starts", 1, 0, 'n'}, {"maxeval", 1, 0, 'm'},
      CLI_OPTS_QUIET_VERBOSE_HELP, {0, 0, 0, 0}};
  cli_getopt g;
  cli_getopt_init(&g, c, argc, argv, opts);
  for (int ch; (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    switch (ch) {
    case 'P': if (cli_once(c, &a->pts, opts, ch)) return CLI_USAGE; break;
    case 't':
      if (!strcmp(optarg, "prescribed")) a->prescribed = 1;
      else if (!strcmp(optarg, "free")) a->prescribed = 0;
      else return cli_usage_error(c, "--timing %s: expected prescribed or free", optarg);
      break;
    case 'C': a->closed = 1; break;
    case 'Y': a->cyclic = 1; break;
    case 'F': a->offset = 1; break;
    case 'T':
      if (cli_parse_double(c, "--min-transmission-deg", optarg, 0.0, 89.5, CLI_OPEN_HI, &a->mu_min_deg))
        return CLI_USAGE;
      break;
    case 'O':
      if (!strcmp(optarg, "increasing")) a->order = 1;
      else if (!strcmp(optarg, "decreasing")) a->order = -1;
      else if (!strcmp(optarg, "none")) a->order = 0;
      else return cli_usage_error(c, "--order %s: expected increasing, decreasing or none", optarg);
      break;
    case 'A':
      if (!strcmp(optarg, "both")) a->assembly = 0;
      else if (!strcmp(optarg, "+1") || !strcmp(optarg, "1")) a->assembly = 1;
      else if (!strcmp(optarg, "-1")) a->assembly = -1;
      else return cli_usage_error(c, "--assembly %s: expected both, +1 or -1", optarg);
      break;
    case 'K': a->crank_rocker = 1; break;
    case 'G': a->grashof = 1; break;
    case 'B':
      if (a->nb >= 32) return cli_usage_error(c, "--bound: more than 32");
      a->bounds[a->nb++] = optarg;
      break;
    case 'u':
      if (!*optarg || strlen(optarg) > 12 || strpbrk(optarg, ",\n\r"))
        return cli_usage_error(c, "--unit '%s': expected a short name such as mm", optarg);
      a->unit = optarg;
      break;
    case 'S': if (cli_once(c, &a->sum, opts, ch)) return CLI_USAGE; break;
    case 'o': if (cli_once(c, &a->out, opts, ch)) return CLI_USAGE; break;
    case 'r': if (cli_once(c, &a->rep, opts, ch)) return CLI_USAGE; break;
    case 's': if (cli_parse_seed(c, "--seed", optarg, &o->seed)) return CLI_USAGE; break;
    case 'n': if (cli_parse_int(c, "--starts", optarg, 1, 1000, &o->nstarts)) return CLI_USAGE; break;
    case 'm': if (cli_parse_int(c, "--maxeval", optarg, 0, 100000000, &o->global_maxeval)) return CLI_USAGE; break;
    }
  }
  if (g.help) path_help();
  if (g.help) return -1;
  if (g.rc) return g.rc;
  if (!a->pts) return cli_usage_error(c, "--points PTS.csv is required");
  if (a->cyclic && !a->closed) return cli_usage_error(c, "--cyclic needs --closed");
  return CLI_OK;
}

/* The search and its outputs, one transaction: the outputs are checked (writable, not an
 * input) before the search, written to stages and committed together at the end. */
static int run_path(cli_ctx *c, const path_args *a, const pf_pathsyn_options *o,
                    const pf_pathsyn_problem *prob, const char *unit) {
  pf_outset *os = cli_outputs_begin(c);
  if (!os) return CLI_FAIL;
  const char *sum_st = NULL, *out_st = NULL, *rep_st = NULL;
  int rc = CLI_FAIL;
  if (cli_outputs_input(c, os, "--points", a->pts) != CLI_OK) goto done;
  if (a->sum && !(sum_st = cli_outputs_file(c, os, "--summary", a->sum))) goto done;
  if (a->out && !(out_st = cli_outputs_file(c, os, "--out", a->out))) goto done;
  if (a->rep && !(rep_st = cli_outputs_dir(c, os, "--report", a->rep))) goto done;
  pf_pathsyn_result res;
  pf_error err;
  double theta[PF_PS_MAXPOINTS];
  cli_progress pg = {.c = c, .label = "synthesize path: starts"};
  int st = pf_pathsyn_run_ex(prob, o, &res, theta, progress_path, &pg, &err);
  cli_progress_end(&pg);
  if (st == PF_ERR_INFEASIBLE) {
    cli_error(c, "%s (%ld evaluations, %.2f s); no file written", err.msg, res.evaluations,
              res.wall_s);
    goto done;
  }
  if (st) { cli_error(c, "%s", err.msg); goto done; }
  cli_summary r = {0};
  result_rows(prob, &res, theta, unit, &r);
  if (!c->quiet) print_result(prob, &res, &r);
  if (!res.branch.ok)
    cli_warn(c, "the motion from the first to the last target passes a toggle position "
             "(smallest |sin| of the transmission angle %.3g at input angle %.2f deg) or leaves "
             "the assembly: turning the crank cannot take this linkage through every target; "
             "constrain it with --min-transmission-deg or compare other seeds",
             res.branch.worst_sin_mu, res.branch.worst_theta / PF_RAD_PER_DEG);
  cli_summary_add(&r, "branch_ok", res.branch.ok, "");
  if (sum_st && pf_write_atomic(sum_st, cli_summary_writer, &r, &err)) {
    cli_output_error(c, os, "--summary", a->sum, &err);
    goto done;
  }
  if (out_st && pf_write_atomic(out_st, cli_summary_writer, &r, &err)) {
    cli_output_error(c, os, "--out", a->out, &err);
    goto done;
  }
  if (rep_st) {
    char title[600];
    snprintf(title, sizeof title, "Path synthesis for %s", a->pts);
    if (pf_pathsyn_write_report(rep_st, prob, &res, theta, unit, title, &err)) {
      cli_output_error(c, os, "--report", a->rep, &err);
      goto done;
    }
  }
  rc = CLI_OK;
done:
  rc = cli_outputs_end(c, os, rc);
  if (rc == CLI_OK && a->rep) cli_wrote(c, a->rep, "report.md", NULL);
  return rc;
}

int cli_synth_path(cli_ctx *c, int argc, char **argv) {
  path_args a;
  memset(&a, 0, sizeof a);
  a.prescribed = -1;
  a.order = 1;
  pf_pathsyn_options o;
  pf_pathsyn_options_default(&o);
  int st = parse_path_args(c, argc, argv, &a, &o);
  if (st < 0) return CLI_OK; /* --help */
  if (st) return st;
  path_pts pts;
  memset(&pts, 0, sizeof pts);
  if ((st = read_points(c, a.pts, &pts))) return st;
  const char *unit = a.unit ? a.unit : pts.unit[0] ? pts.unit : "units";
  if (a.prescribed < 0) a.prescribed = pts.has_theta;
  if (a.prescribed && !pts.has_theta)
    return cli_error(c, "%s: --timing prescribed needs a theta_deg or theta_rad column", a.pts);
  if (a.offset && !a.prescribed)
    return cli_error(c, "%s: --free-offset needs prescribed timing (a theta_deg or theta_rad "
                        "column)", a.pts);
  if (a.prescribed && a.cyclic)
    return cli_error(c, "%s: --cyclic is for free timing (the file has input angles)", a.pts);
  pf_pathsyn_problem prob;
  pf_error err;
  if (pf_pathsyn_problem_init(&prob, pts.n, pts.x, pts.y, a.prescribed ? pts.th : NULL, &err))
    return cli_error(c, "%s", err.msg);
  prob.closed = a.closed;
  prob.cyclic = a.cyclic;
  prob.theta_offset = a.offset;
  prob.mu_min = a.mu_min_deg * PF_RAD_PER_DEG;
  prob.order = a.order;
  prob.assembly = a.assembly;
  for (int k = 0; k < a.nb; k++)
    if ((st = parse_path_bound(c, &prob, a.bounds[k]))) return st;
  if ((a.crank_rocker && pf_pathsyn_add_crank_rocker(&prob, &err)) ||
      (a.grashof && pf_pathsyn_add_grashof(&prob, &err)))
    return cli_error(c, "%s", err.msg);
  return run_path(c, &a, &o, &prob, unit);
}
