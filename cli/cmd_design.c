/*
 * cmd_design.c: `pamfinger design` designs the identification experiment
 * (identify/pf_identify.h, experiment design): it maximises the D, A or E criterion of the
 * Fisher information of the fitted parameters over piecewise-constant valve commands
 * (replay) or alpha_1 levels (closed loop) within the rig limits, compares the result with
 * a hand-made staircase and the shipped experiments, optionally verifies it by fitting a
 * simulated noisy recording, and writes EXPERIMENT.csv (the replay format `identify
 * --drive replay` and `simulate` read), a --summary CSV and a --report.
 *
 * Outputs are written only after everything was computed; if a later one fails the
 * earlier ones of this run are removed. No output may be one of the inputs. Exit codes:
 * 0 ok, 1 failure (bad input file, failed simulation, no feasible input, the correlation
 * cap not met: the closest input is then written, as synthesize writes its least violating
 * design, failed verification fit), 2 usage error (the message names the option and its
 * range).
 */
#define _GNU_SOURCE
#include "cli.h"
#include "pf_math.h"
#include "pf_identify.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define MAXCMP 8

static void help(void) {
  printf(
      "Usage: pamfinger design [--params BASE.ini] [--set k=v]... [--fit E,n_i,zeta,omega_n,C,b]\n"
      "                        --out EXPERIMENT.csv [--duration 8s] [--rate 1kHz] [--criterion D|A|E]\n"
      "                        [--max-force 80N] [--max-pressure 600kPa]\n"
      "                        [--alpha1-range 20:50deg [--setpoints 16] | --alpha1 30deg]\n"
      "                        [--drive replay|closed]\n"
      "                        [--levels 16] [--min-hold 0.1s] [--robust N]\n"
      "                        [--robust-box 1.3 | --robust-cov FITTED.ini]\n"
      "                        [--max-corr 0.8]\n"
      "                        [--evals 800] [--compare RUN.csv]... [--verify] [--truth TRUE.ini]\n"
      "                        [--sigma force_N=0.05,alpha1_deg=0.026,pmu_Pa=off] [--seed S]\n"
      "                        [--threads T] [--report DIR] [--summary S.csv] [--columns MAP]\n\n"
      "Design the rig experiment that determines the fitted parameters best: maximise an\n"
      "optimality criterion of their Fisher information (relative parameters, the noise model\n"
      "below) over piecewise-constant inputs, within the rig limits.\n\n"
      "  --params BASE.ini   the parameters the design assumes (default: Table 1)\n"
      "  --set K=V           override a parameter (repeatable)\n"
      "  --fit LIST          parameters to determine (default E,n_i,zeta,omega_n,C,b)\n"
      "  --out FILE.csv      the designed experiment: time_s,alpha1_rad,vref_V (required)\n"
      "  --duration T        experiment length, (0, 600] s (default 8s)\n"
      "  --rate R            sample rate, [10, 1e5] Hz (default 1kHz)\n"
      "  --criterion C       A (sum of squared relative s.e., default), D (log det) or E\n"
      "                      (smallest eigenvalue) of the information\n"
      "  --max-force F       |F| limit of the force sensor, N (default 80N)\n"
      "  --max-pressure P    muscle gauge pressure limit (default 600kPa)\n"
      "  --alpha1-range L:H  the set-points are chosen by the design in [L, H] (replay), or\n"
      "                      the range of the alpha_1 levels (closed); default 20:50deg\n"
      "  --setpoints G       replay: G set-points, each held for consecutive levels, 80 ms\n"
      "                      ramps between (default 16, one per level: each hold's encoder\n"
      "                      error is one offset; one held angle cannot separate E from n_i)\n"
      "  --alpha1 A          one fixed alpha_1 set-point for replay instead\n"
      "  --drive MODE        replay (default): valve command levels at a held alpha_1;\n"
      "                      closed: alpha_1 levels (ramps of 80 ms) under the controller\n"
      "  --levels N          number of levels, 2..64 (default 16)\n"
      "  --min-hold T        shortest hold of a level (valve bandwidth), > 0 s (default 0.1s);\n"
      "                      above the 80 ms ramp when alpha_1 moves (closed, --setpoints > 1)\n"
      "  --robust N          average the criterion over N points of the parameter box (the\n"
      "                      base and N-1 Latin hypercube points), 1..256 (default 1)\n"
      "  --robust-box F      that box: [p/F, p F] per fitted parameter, (1, 10] (default 1.3)\n"
      "  --robust-cov FILE   instead of the box: draw the N-1 points from the covariance of\n"
      "                      a previous fit, read from the header of the FITTED.ini that\n"
      "                      `pamfinger identify --out` wrote (centred on the base: give\n"
      "                      --params FITTED.ini to design at the fit)\n"
      "  --max-corr R        constraint on the worst predicted |correlation|, (0, 1] (default\n"
      "                      0.8; 1 = none); if no input meets it the one within the\n"
      "                      limits closest to it is written, and the exit status is 1\n"
      "  --evals N           criterion evaluations: 40 %% global (CRS2), 60 %% local (COBYLA),\n"
      "                      2..1000000 (default 800)\n"
      "  --compare RUN.csv   an experiment to compare with, simulated closed loop (repeatable;\n"
      "                      default datasets/steps.csv and datasets/paper_free_motion.csv\n"
      "                      when they exist); a built-in staircase (16 x 0.5 s, 0-4 V,\n"
      "                      30 deg, replay) is always compared\n"
      "  --columns MAP       read --compare columns of other names: OURS=THEIRS[,...], e.g.\n"
      "                      time_ms=t,alpha1_deg=angle (OURS: time_s, time_ms, alpha1_rad,\n"
      "                      alpha1_deg, vref_V, force_N, pmu_Pa, p1_Pa)\n"
      "  --verify            simulate the design, add the noise model, fit it with identify\n"
      "                      from a perturbed start and compare with the prediction\n"
      "  --truth TRUE.ini    the parameters the verification simulates (default: the base)\n"
      "  --sigma LIST        noise model: force_N (N, default 0.05), alpha1_deg (encoder error\n"
      "                      s.d., default 0.09/sqrt(12) = 0.026 deg), pmu_Pa (default off:\n"
      "                      no pressure sensor)\n"
      "  --seed S            seed of NLopt, the robust points and the verification noise (1)\n"
      "  --threads T         worker threads, 0 = all cores (default 0); results do not\n"
      "                      depend on T\n"
      "  --report DIR        DIR/report.md with the designed input, the predicted response,\n"
      "                      what each level is for, the comparison and plots\n"
      "  --summary S.csv     the comparison table as CSV\n"
      "  -q, --quiet         errors only;  -v, --verbose  more detail\n"
      "  -h, --help          this text\n\n"
      "Exit status: 0 success, 1 failure, 2 usage error.\n");
}

/* ---------------------------------------------------------------- option values */

typedef struct unit_def {
  const char *name;
  double scale; /* SI per unit */
} unit_def;

static const unit_def U_TIME[] = {{"s", 1}, {"ms", 1e-3}, {"min", 60}, {NULL, 0}};
static const unit_def U_FREQ[] = {{"Hz", 1}, {"kHz", 1e3}, {NULL, 0}};
static const unit_def U_FORCE[] = {{"N", 1}, {"kN", 1e3}, {NULL, 0}};
static const unit_def U_PRES[] = {{"Pa", 1}, {"kPa", 1e3}, {"MPa", 1e6}, {"bar", 1e5}, {NULL, 0}};
static const unit_def U_ANGLE[] = {{"deg", PF_PI / 180}, {"rad", 1}, {NULL, 0}};

/* A number with an optional unit of the table (a bare number is in the table's first
 * unit). 0 on success; on failure a usage error naming the option. */
static int parse_qty(const cli_ctx *c, const char *opt, const char *text, const unit_def *u,
                     double lo, double hi, double *v) {
  char *end;
  const double x = pf_strtod_decimal(text, &end);
  if (end != text && !isfinite(x) && !cli_edge_space(text)) /* 1e400, inf: not "no number" */
    return cli_usage_error(c, "%s '%s': not a finite number (expected %g to %g %s)", opt, text,
                           lo / u[0].scale, hi / u[0].scale, u[0].name);
  if (end == text || cli_edge_space(text))
    return cli_usage_error(c, "%s '%s': expected a number with a unit (%s)%s", opt, text, u[0].name,
                           cli_edge_space(text) ? ", without spaces around them" : "");
  while (*end == ' ') end++;
  double sc = u[0].scale;
  if (*end) {
    int found = 0;
    for (int i = 0; u[i].name; i++)
      if (!strcmp(end, u[i].name)) sc = u[i].scale, found = 1;
    if (!found) {
      char list[128] = "";
      for (int i = 0; u[i].name; i++)
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", i ? ", " : "", u[i].name);
      return cli_usage_error(c, "%s '%s': unknown unit '%s' (expected %s)", opt, text, end, list);
    }
  }
  const double si = x * sc;
  if (!(si >= lo && si <= hi))
    return cli_usage_error(c, "%s '%s': out of range [%g, %g] %s", opt, text, lo / u[0].scale,
                           hi / u[0].scale, u[0].name);
  *v = si;
  return 0;
}

/* "L:H" with a unit after H (or both): the alpha_1 range. */
static int parse_range(const cli_ctx *c, const char *opt, const char *text, double *lo, double *hi) {
  char buf[128];
  snprintf(buf, sizeof buf, "%s", text);
  char *colon = strchr(buf, ':');
  if (!colon) return cli_usage_error(c, "%s '%s': expected LO:HI, e.g. 20:50deg", opt, text);
  *colon = '\0';
  const char *hs = colon + 1;
  const char *unit = hs;
  while (*unit && (strchr("0123456789.+-eE ", *unit))) unit++;
  char lob[160];
  /* a bare low end takes the unit of the high end */
  const int bare = strcspn(buf, "abcdfghijklmnopqrstuvwxyzABCDFGHIJKLMNOPQRSTUVWXYZ") == strlen(buf);
  snprintf(lob, sizeof lob, "%s%s", buf, bare ? unit : "");
  if (parse_qty(c, opt, lob, U_ANGLE, -PF_PI, PF_PI, lo) || parse_qty(c, opt, hs, U_ANGLE, -PF_PI, PF_PI, hi))
    return CLI_USAGE;
  if (!(*lo < *hi)) return cli_usage_error(c, "%s '%s': the low end must be below the high end", opt, text);
  return 0;
}

static int parse_sigma(const cli_ctx *c, const char *arg, pf_design_noise *nz) {
  char buf[512], *keys[8], *vals[8];
  const int n = cli_split_kv(c, "--sigma", arg, buf, sizeof buf, keys, vals, 8);
  if (n < 0) return CLI_USAGE;
  for (int i = 0; i < n; i++) {
    const char *k = keys[i], *v = vals[i];
    double x = 0;
    char opt[96];
    snprintf(opt, sizeof opt, "--sigma %s", k);
    if (strcmp(v, "off") && cli_parse_double(c, opt, v, 0, HUGE_VAL, 0, &x)) return CLI_USAGE;
    if (!strcmp(k, "force_N")) {
      if (!(x > 0)) return cli_usage_error(c, "--sigma force_N=%s: must be > 0 N", v);
      nz->sigma_force_N = x;
    } else if (!strcmp(k, "alpha1_deg")) {
      nz->sigma_alpha1_rad = x * PF_PI / 180;
    } else if (!strcmp(k, "pmu_Pa")) {
      nz->sigma_pmu_Pa = x;
    } else {
      return cli_usage_error(c, "--sigma: unknown channel '%s' (known: force_N, alpha1_deg, pmu_Pa)", k);
    }
  }
  return 0;
}

/* ---------------------------------------------------------------- the command */

typedef struct dargs {
  const char *pfile, *fit, *out, *rep, *sum, *truth, *columns, *rcov;
  const char *cmp[MAXCMP];
  int ncmp, verify, range_set, alpha_set, evals, box_set;
  cli_sets sets;
  pf_design_options o;
} dargs;

static int parse_args(cli_ctx *c, int argc, char **argv, dargs *a) {
  static const struct option opts[] = {
      {"params", required_argument, 0, 'p'},      {"set", required_argument, 0, 's'},
      {"fit", required_argument, 0, 'f'},         {"out", required_argument, 0, 'o'},
      {"duration", required_argument, 0, 'T'},    {"rate", required_argument, 0, 'R'},
      {"criterion", required_argument, 0, 'C'},   {"max-force", required_argument, 0, 'F'},
      {"max-pressure", required_argument, 0, 'P'},{"alpha1", required_argument, 0, 'a'},
      {"alpha1-range", required_argument, 0, 'A'},{"drive", required_argument, 0, 'D'},
      {"levels", required_argument, 0, 'L'},      {"min-hold", required_argument, 0, 'H'},
      {"robust", required_argument, 0, 'N'},      {"robust-box", required_argument, 0, 'B'},
      {"max-corr", required_argument, 0, 'K'},    {"setpoints", required_argument, 0, 'G'},
      {"evals", required_argument, 0, 'E'},       {"compare", required_argument, 0, 'c'},
      {"verify", no_argument, 0, 'y'},            {"truth", required_argument, 0, 't'},
      {"sigma", required_argument, 0, 'g'},       {"seed", required_argument, 0, 'S'},
      {"threads", required_argument, 0, 'j'},     {"report", required_argument, 0, 'r'},
      {"summary", required_argument, 0, 'u'},     {"columns", required_argument, 0, 'M'},
      {"robust-cov", required_argument, 0, 'W'},  CLI_OPTS_QUIET_VERBOSE_HELP, {0, 0, 0, 0}};
  long iv = 0;
  double lo = 0, hi = 0;
  cli_getopt g;
  cli_getopt_init(&g, c, argc, argv, opts);
  for (int ch; (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    switch (ch) {
    case 'p': if (cli_once(c, &a->pfile, opts, ch)) return CLI_USAGE; break;
    case 's': if (cli_sets_add(c, &a->sets, optarg)) return CLI_USAGE; break;
    case 'f': if (cli_once(c, &a->fit, opts, ch)) return CLI_USAGE; break;
    case 'o': if (cli_once(c, &a->out, opts, ch)) return CLI_USAGE; break;
    case 'T': if (parse_qty(c, "--duration", optarg, U_TIME, 1e-3, 600, &a->o.duration_s)) return CLI_USAGE; break;
    case 'R': if (parse_qty(c, "--rate", optarg, U_FREQ, 10, 1e5, &a->o.rate_Hz)) return CLI_USAGE; break;
    case 'C':
      if (!strcmp(optarg, "D")) a->o.criterion = PF_DESIGN_D;
      else if (!strcmp(optarg, "A")) a->o.criterion = PF_DESIGN_A;
      else if (!strcmp(optarg, "E")) a->o.criterion = PF_DESIGN_E;
      else return cli_usage_error(c, "--criterion '%s': expected D, A or E", optarg);
      break;
    case 'F': if (parse_qty(c, "--max-force", optarg, U_FORCE, 1e-3, 1e4, &a->o.max_force_N)) return CLI_USAGE; break;
    case 'P': if (parse_qty(c, "--max-pressure", optarg, U_PRES, 1e3, 1e7, &a->o.max_pressure_Pa)) return CLI_USAGE; break;
    case 'a':
      if (parse_qty(c, "--alpha1", optarg, U_ANGLE, -PF_PI, PF_PI, &lo)) return CLI_USAGE;
      a->o.alpha1_lo_rad = a->o.alpha1_hi_rad = lo;
      a->alpha_set = 1;
      break;
    case 'A':
      if (parse_range(c, "--alpha1-range", optarg, &lo, &hi)) return CLI_USAGE;
      a->o.alpha1_lo_rad = lo, a->o.alpha1_hi_rad = hi;
      a->range_set = 1;
      break;
    case 'D':
      if (!strcmp(optarg, "replay")) a->o.closed = 0;
      else if (!strcmp(optarg, "closed")) a->o.closed = 1;
      else return cli_usage_error(c, "--drive '%s': expected replay or closed", optarg);
      break;
    case 'L': if (cli_parse_long(c, "--levels", optarg, 2, PF_DESIGN_MAXLEVELS, &iv)) return CLI_USAGE; a->o.levels = (int)iv; break;
    case 'H': if (parse_qty(c, "--min-hold", optarg, U_TIME, 1e-4, 600, &a->o.min_hold_s)) return CLI_USAGE; break;
    case 'N': if (cli_parse_long(c, "--robust", optarg, 1, 256, &iv)) return CLI_USAGE; a->o.robust = (int)iv; break;
    case 'B':
      if (cli_parse_double(c, "--robust-box", optarg, 1, 10, CLI_OPEN_LO, &a->o.robust_factor)) return CLI_USAGE;
      a->box_set = 1;
      break;
    case 'G': if (cli_parse_long(c, "--setpoints", optarg, 1, PF_DESIGN_MAXLEVELS, &iv)) return CLI_USAGE; a->o.setpoints = (int)iv; break;
    case 'K': if (cli_parse_double(c, "--max-corr", optarg, 0, 1, CLI_OPEN_LO, &a->o.max_corr)) return CLI_USAGE; break;
    case 'E': if (cli_parse_long(c, "--evals", optarg, 2, 1000000, &iv)) return CLI_USAGE; a->evals = (int)iv; break;
    case 'c':
      if (a->ncmp >= MAXCMP) return cli_usage_error(c, "at most %d --compare runs", MAXCMP);
      a->cmp[a->ncmp++] = optarg;
      break;
    case 'y': a->verify = 1; break;
    case 'W': if (cli_once(c, &a->rcov, opts, ch)) return CLI_USAGE; break;
    case 't': if (cli_once(c, &a->truth, opts, ch)) return CLI_USAGE; break;
    case 'g': if (parse_sigma(c, optarg, &a->o.noise)) return CLI_USAGE; break;
    case 'S': if (cli_parse_seed(c, "--seed", optarg, &a->o.seed)) return CLI_USAGE; break;
    case 'j': if (cli_parse_threads(c, optarg, &a->o.nthreads)) return CLI_USAGE; break;
    case 'M': if (cli_parse_columns(c, optarg, &a->columns)) return CLI_USAGE; break;
    case 'r': if (cli_once(c, &a->rep, opts, ch)) return CLI_USAGE; break;
    case 'u': if (cli_once(c, &a->sum, opts, ch)) return CLI_USAGE; break;
    }
  }
  if (g.help) help();
  if (g.help) return -1;
  if (g.rc) return g.rc;
  if (!a->out) return cli_usage_error(c, "--out EXPERIMENT.csv is required");
  if (a->alpha_set && a->range_set) return cli_usage_error(c, "--alpha1 and --alpha1-range exclude each other");
  if (a->o.closed && a->alpha_set)
    return cli_usage_error(c, "--alpha1: with --drive closed the design moves alpha_1; give --alpha1-range");
  if (a->truth && !a->verify) return cli_usage_error(c, "--truth needs --verify");
  /* the set-points are optimised only in replay over an alpha_1 range (else ignored) */
  if (a->alpha_set && cli_no_effect(&g, "setpoints", " with --alpha1 (one fixed set-point; it is read with --alpha1-range)"))
    return CLI_USAGE;
  if (a->o.closed && cli_no_effect(&g, "setpoints", " with --drive closed (the levels are the alpha_1 set-points; it is read by replay)"))
    return CLI_USAGE;
  if (cli_given(&g, "setpoints") && a->o.setpoints > a->o.levels)
    return cli_usage_error(c, "--setpoints %d: more set-points than --levels %d (each set-point is held for "
                              "at least one level)", a->o.setpoints, a->o.levels);
  if (a->rcov && a->o.robust < 2) return cli_usage_error(c, "--robust-cov needs --robust N with N >= 2");
  if (a->rcov && a->box_set) return cli_usage_error(c, "--robust-box and --robust-cov exclude each other");
  if (a->box_set && a->o.robust < 2) /* the box would be ignored silently */
    return cli_usage_error(c, "--robust-box needs --robust N with N >= 2");
  if (a->evals) {
    a->o.global_evals = (int)(0.4 * a->evals);
    a->o.local_evals = a->evals - a->o.global_evals;
  }
  return 0;
}

static int progress_cb(int evals, int budget, double best, void *user) {
  if (cli_interrupted()) return 1;
  cli_progress_show(user, evals, budget, "best criterion %.6g", best);
  return 0;
}

/* The inputs read only after the design's work (the --compare runs, the --truth file),
 * read once now so that a bad one fails before that work, naming the file. */
static int check_late_inputs(const cli_ctx *c, const dargs *a, const pf_params *base) {
  for (int k = 0; k < a->ncmp; k++) {
    pf_run_data rd;
    pf_params p = *base;
    if (cli_read_run(c, a->cmp[k], a->columns, &a->sets, &p, NULL, &rd)) return CLI_FAIL;
    pf_run_free(&rd);
  }
  pf_params truth;
  if (a->truth && cli_load_params(c, a->truth, &a->sets, &truth, NULL) != CLI_OK) return CLI_FAIL;
  return CLI_OK;
}

/* The comparison rows besides the design: the staircase and the closed-loop runs. */
static int compare_rows(const cli_ctx *c, const dargs *a, const pf_params *base, const pf_id_spec *spec,
                        pf_design_compare *rows, char names[][160], int *nrows) {
  pf_error err;
  /* the same forward sensitivities as the design: they agree with tight differences and
   * with identify's fits even on nearly singular experiments (docs/design.md) */
  const pf_design_options oc = a->o;
  pf_run_data st;
  if (pf_design_staircase(16, 0.0, 4.0, 0.5, 30 * PF_PI / 180, a->o.rate_Hz, &st, &err))
    return cli_error(c, "%s", err.msg);
  snprintf(names[*nrows], 160, "staircase (16 x 0.5 s, 0-4 V, 30 deg, replay)");
  rows[*nrows].name = names[*nrows];
  int rc = pf_design_evaluate(base, spec, &st, &oc, &rows[*nrows].ev, NULL, NULL, &err);
  pf_run_free(&st);
  if (rc) return cli_error(c, "staircase: %s", err.msg);
  (*nrows)++;
  const char *deflt[2] = {"datasets/steps.csv", "datasets/paper_free_motion.csv"};
  const int ndef = a->ncmp ? 0 : 2;
  for (int k = 0; k < a->ncmp + ndef; k++) {
    const char *path = a->ncmp ? a->cmp[k] : deflt[k];
    if (!a->ncmp && !cli_exists(path)) {
      cli_info(c, "comparison run %s not found (run from the repository root or give --compare)", path);
      continue;
    }
    pf_run_data rd;
    pf_params p = *base;
    if (cli_read_run(c, path, a->columns, &a->sets, &p, NULL, &rd)) return CLI_FAIL;
    free(rd.vref_V); /* compared under the closed loop */
    rd.vref_V = NULL;
    if (pf_design_evaluate(&p, spec, &rd, &oc, &rows[*nrows].ev, NULL, NULL, &err))
      rc = cli_error(c, "%s: %s", path, err.msg);
    pf_run_free(&rd);
    if (rc) return CLI_FAIL;
    const char *bn = strrchr(path, '/');
    snprintf(names[*nrows], 160, "%s (closed loop)", bn ? bn + 1 : path);
    rows[*nrows].name = names[*nrows];
    (*nrows)++;
  }
  return CLI_OK;
}

static void print_rows(const pf_design_compare *rows, int n, const pf_id_spec *spec) {
  char nm[64];
  printf("%-48s %10s %10s", "experiment", "log det M", "worst|corr|");
  for (int j = 0; j < spec->n; j++) printf(" %9s", pf_id_short_name(spec->idx[j], nm, sizeof nm));
  printf("   (relative s.e., %%)\n");
  for (int r = 0; r < n; r++) {
    const pf_design_eval *e = &rows[r].ev;
    printf("%-48.48s %10.3f %10.4f", rows[r].name, e->logdet, e->worst_corr);
    for (int j = 0; j < spec->n; j++) printf(" %9.3g", 100 * e->rse[j]);
    printf("\n");
  }
}

static void print_verify(const pf_design_verify *v, const pf_id_spec *spec) {
  char nm[64];
  printf("verification (simulated recording, fitted by identify from a perturbed start):\n");
  printf("%-10s %14s %14s %12s %12s %12s %8s\n", "parameter", "truth", "estimate", "error_%", "fit_rse_%",
         "pred_rse_%", "z_pred");
  for (int j = 0; j < spec->n; j++)
    printf("%-10s %14.6g %14.6g %12.4g %12.4g %12.4g %8.2f\n", pf_id_short_name(spec->idx[j], nm, sizeof nm),
           v->truth[j], v->fit.value[j], 100 * v->rel_err[j], 100 * v->fit.rse[j], 100 * v->pred_rse[j], v->z_pred[j]);
  double wc = 0;
  for (int i = 0; i < spec->n; i++)
    for (int j = i + 1; j < spec->n; j++) wc = fmax(wc, fabs(v->fit.corr[i * spec->n + j]));
  printf("worst |corr|: fitted %.4f (predicted %.4f with the held-angle offsets; %.4f ignoring them); "
         "s^2 = %.4g\n", wc, v->pred_worst_corr, v->pred_worst_corr_fit, v->fit.s2);
}

/* Verification: the fit starts from the truth x 1.1 / 0.9 alternately. */
static int run_verify(const cli_ctx *c, const dargs *a, const pf_params *base, const pf_id_spec *spec,
                      const pf_design_result *res, pf_design_verify *v) {
  pf_params truth = *base;
  if (a->truth && cli_load_params(c, a->truth, &a->sets, &truth, NULL) != CLI_OK) return CLI_FAIL;
  pf_params start = truth;
  pf_error err;
  for (int j = 0; j < spec->n; j++) {
    const double f = (j % 2) ? 0.9 : 1.1;
    if (pf_param_set(&start, spec->idx[j], pf_param_get(&truth, spec->idx[j]) * f, &err))
      return cli_error(c, "verification start: %s", err.msg);
  }
  cli_info(c, "verifying: simulating the design at %s and fitting it", a->truth ? a->truth : "the base");
  if (pf_design_run_verify(&truth, &start, spec, &res->exp, &a->o, a->o.seed, v, &err))
    return cli_error(c, "verification: %s", err.msg);
  return CLI_OK;
}

/* Stage paths of the outputs (NULL when not asked for). */
typedef struct stages {
  const char *out, *sum, *rep;
} stages;

/* Registers inputs and outputs of the run (before the work: an output that is an input
 * or cannot be created fails now). */
static pf_outset *begin_outputs(const cli_ctx *c, const dargs *a, stages *sg) {
  pf_outset *os = cli_outputs_begin(c);
  if (!os) return NULL;
  int bad = cli_outputs_input(c, os, "--params", a->pfile) || cli_outputs_input(c, os, "--truth", a->truth) ||
            cli_outputs_input(c, os, "--robust-cov", a->rcov);
  for (int i = 0; i < a->ncmp && !bad; i++) bad = cli_outputs_input(c, os, "--compare", a->cmp[i]);
  if (!bad && !a->ncmp)
    bad = cli_outputs_input(c, os, "--compare", "datasets/steps.csv") ||
          cli_outputs_input(c, os, "--compare", "datasets/paper_free_motion.csv");
  if (!bad) bad = !(sg->out = cli_outputs_file(c, os, "--out", a->out));
  if (!bad && a->sum) bad = !(sg->sum = cli_outputs_file(c, os, "--summary", a->sum));
  if (!bad && a->rep) bad = !(sg->rep = cli_outputs_dir(c, os, "--report", a->rep));
  if (bad) {
    pf_outset_destroy(os);
    return NULL;
  }
  return os;
}

static int write_outputs(const cli_ctx *c, const pf_outset *os, const dargs *a, const stages *sg,
                         const pf_design_report_input *in) {
  pf_error err;
  if (pf_design_write_experiment(sg->out, in, &err) != PF_OK) return cli_output_error(c, os, "--out", a->out, &err);
  if (a->sum && pf_design_write_summary(sg->sum, in, &err) != PF_OK)
    return cli_output_error(c, os, "--summary", a->sum, &err);
  if (a->rep && pf_design_write_report(sg->rep, in, &err) != PF_OK)
    return cli_output_error(c, os, "--report", a->rep, &err);
  return CLI_OK;
}

static void print_result(const dargs *a, const pf_design_result *res, const pf_design_compare *rows, int nrows,
                         const pf_id_spec *spec, const pf_design_verify *ver) {
  printf("design: %d evaluations, %.1f s; criterion %s = %.4f at the base (start %.4f)\n", res->evals,
         res->wall_s, a->o.criterion == PF_DESIGN_A ? "A" : a->o.criterion == PF_DESIGN_E ? "E" : "D",
         res->ev.crit, res->start_crit);
  printf("limits: max |F| %.2f N (< %g), max p_mu %.1f kPa (< %g)", res->ev.max_abs_force_N, a->o.max_force_N,
         res->ev.max_pmu_Pa / 1e3, a->o.max_pressure_Pa / 1e3);
  if (isfinite(res->ev.min_hold_s)) printf(", shortest V_ref hold %.3f s (>= %g)", res->ev.min_hold_s, a->o.min_hold_s);
  printf("\n");
  print_rows(rows, nrows, spec);
  if (ver) print_verify(ver, spec);
}

int cmd_design(int argc, char **argv, pf_outset *outer) {
  cli_ctx c;
  cli_init(&c, "design", outer);
  dargs a;
  memset(&a, 0, sizeof a);
  pf_design_default_options(&a.o);
  a.o.nthreads = CLI_THREADS_DEFAULT;
  int rc = parse_args(&c, argc, argv, &a);
  if (rc) return rc < 0 ? CLI_OK : rc;
  pf_params base;
  if (cli_load_params(&c, a.pfile, &a.sets, &base, NULL) != CLI_OK) return CLI_FAIL;
  pf_error err;
  pf_id_spec spec;
  if (pf_id_spec_init(&spec, a.fit, &base, &err) != PF_OK) return cli_usage_error(&c, "--fit: %s", err.msg);
  if (pf_design_check_options(&a.o, &base, &err) != PF_OK) return cli_usage_error(&c, "%s", err.msg);
  if (a.rcov) {
    if (pf_id_read_covariance(a.rcov, &spec, a.o.robust_logcov, &err) != PF_OK)
      return cli_error(&c, "--robust-cov %s", err.msg);
    a.o.robust_cov = 1;
  }
  if (check_late_inputs(&c, &a, &base) != CLI_OK) return CLI_FAIL;
  stages sg = {0};
  pf_outset *os = begin_outputs(&c, &a, &sg);
  if (!os) return CLI_FAIL;

  /* the result, comparison rows and verification (~190 kB) on the heap, owned here */
  struct design_work {
    pf_design_result res;
    pf_design_compare rows[MAXCMP + 2];
    char names[MAXCMP + 2][160];
    pf_design_verify ver;
  } *wk = calloc(1, sizeof *wk);
  if (!wk) return cli_outputs_end(&c, os, cli_error(&c, "out of memory"));
  pf_design_result *res = &wk->res;
  pf_design_compare *rows = wk->rows;
  pf_design_verify *ver = &wk->ver;
  int nrows = 1, missed = 0;
  double worst = NAN;
  cli_progress pg = {.c = &c, .label = "design: evaluations"};
  a.o.progress = progress_cb;
  a.o.progress_user = &pg;
  cli_debug(&c, "designing for %d parameters: %d levels, %d + %d evaluations, %d robust point(s)", spec.n,
            a.o.levels, a.o.global_evals, a.o.local_evals, a.o.robust);
  const int st = pf_design_optimize(&base, &spec, &a.o, res, &err);
  cli_progress_end(&pg);
  rc = st ? cli_error(&c, "%s", err.msg) : CLI_OK;
  if (!rc) {
    rows[0].name = "designed";
    rows[0].ev = res->ev;
    rc = compare_rows(&c, &a, &base, &spec, rows, wk->names, &nrows);
  }
  if (!rc && a.verify) rc = run_verify(&c, &a, &base, &spec, res, ver);
  if (!rc) {
    if (!res->corr_met && spec.n > 1)
      cli_warn(&c, "no input met the correlation cap %.2f: the closest within the rig limits has |corr| %.4f",
               a.o.max_corr, res->ev.worst_corr);
    missed = !res->corr_met && spec.n > 1;
    worst = res->ev.worst_corr;
    if (!c.quiet) print_result(&a, res, rows, nrows, &spec, a.verify ? ver : NULL);
    char cmdline[4096];
    size_t l = (size_t)snprintf(cmdline, sizeof cmdline, "pamfinger");
    for (int i = 0; i < argc && l < sizeof cmdline; i++)
      l += (size_t)snprintf(cmdline + l, sizeof cmdline - l, " %s", argv[i]);
    pf_design_report_input in = {cmdline, &a.o, res, rows, nrows, a.verify ? ver : NULL, a.out};
    rc = write_outputs(&c, os, &a, &sg, &in);
  }
  pf_design_result_free(res);
  free(wk);
  rc = cli_outputs_end(&c, os, rc);
  if (rc == CLI_OK) {
    cli_wrote(&c, a.out, NULL, NULL);
    if (a.sum) cli_wrote(&c, a.sum, NULL, NULL);
    if (a.rep) cli_wrote(&c, a.rep, "report.md", NULL);
  }
  /* a design that misses its correlation cap does not do its job: the closest input is
   * kept (as synthesize keeps its least violating design), but the exit status says so */
  if (rc == CLI_OK && missed)
    rc = cli_error(&c, "the design does not meet --max-corr %.2f (worst predicted |corr| %.4f): the "
                       "parameters it pairs are not separated; the closest input is written. Allow "
                       "more --evals, a longer --duration, more --levels, or fit fewer parameters",
                   a.o.max_corr, worst);
  return rc;
}
