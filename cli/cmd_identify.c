/*
 * cmd_identify.c: `pamfinger identify` fits model parameters to recorded runs
 * (identify/pf_identify.h): reads the runs (each with its own header-comment overrides
 * such as alpha_contact and K_obj), fits the chosen parameters jointly, prints the
 * estimates with standard errors, intervals, correlations and identifiability warnings,
 * scores validation runs, and writes FITTED.ini (complete, loads back into every
 * subcommand), optionally DIR/report.md and a --summary CSV.
 *
 * All outputs form one transaction (cli_outputs_*): checked before the fit (directories
 * exist and are writable, no output is an input), written to temp files after it and
 * committed together only when everything succeeded, so a failed or interrupted run leaves
 * the existing files as they were and no new ones. A fit that did not converge, or that
 * explains less of the measured force than --min-fit, is a failure (exit 1, no file):
 * it must not look like a result. Exit codes: 0 ok, 1 bad data or failed
 * fit, 2 usage error (unknown option or fit key, malformed --bounds/--sigma/--loss).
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

static void help(void) {
  printf(
      "Usage: pamfinger identify [--params BASE.ini] [--set k=v]... --data RUN.csv [--data RUN2.csv]...\n"
      "                          [--fit E,n_i,zeta,omega_n,C,b] [--bounds key=lo:hi]...\n"
      "                          [--loss huber:0.1] [--sigma force_N=0.05,pmu_Pa=500]\n"
      "                          [--drive closed|replay] [--validate RUN3.csv]... [--starts N]\n"
      "                          [--threads T] [--columns MAP]\n"
      "                          --out FITTED.ini [--report DIR] [--summary OUT.csv]\n\n"
      "Fit model parameters to recorded runs by weighted nonlinear least squares (Ceres) and\n"
      "report what the data could and could not determine.\n\n"
      "  --params BASE.ini  starting parameters (default: the paper's Table 1); the start of the\n"
      "                     fit is the value of each fitted parameter there\n"
      "  --set K=V          override a parameter (repeatable); wins over the run headers\n"
      "  --data RUN.csv     a recorded run: time_s, alpha1_rad|alpha1_deg, force_N (required),\n"
      "                     optional pmu_Pa, p1_Pa (fitted when present), vref_V (for replay);\n"
      "                     '# alpha_contact = 20 deg' / '# K_obj = 8' header comments set that\n"
      "                     run's own values. Several --data runs are fitted jointly.\n"
      "  --columns MAP      read --data/--validate columns of other names: OURS=THEIRS[,...],\n"
      "                     e.g. force_N=Force,time_ms=t (OURS: time_s, time_ms, alpha1_rad,\n"
      "                     alpha1_deg, vref_V, force_N, pmu_Pa, p1_Pa)\n"
      "  --fit LIST         parameters to fit, short (E, n_i, zeta, omega_n, C, b) or full\n"
      "                     section.key names; default E,n_i,zeta,omega_n,C,b\n"
      "  --bounds K=LO:HI   bounds of a fitted parameter, numbers in SI or with units\n"
      "                     (E=0.5MPa:2MPa); an empty side keeps the default (repeatable).\n"
      "                     Defaults: the model's admissible range, > 0 ends as 1e-3 x start\n"
      "  --loss KIND:A      robust loss on the weighted residuals: none, huber:A, cauchy:A,\n"
      "                     softl1:A (A in units of sigma, 1 when omitted); default none\n"
      "  --sigma LIST       noise levels: force_N=0.05 (N), pmu_Pa=500, p1_Pa=500 (Pa); a\n"
      "                     pressure channel with sigma 'off' is not fitted; the measured\n"
      "                     angle's error: alpha1_step_deg=0.09 (encoder quantisation step)\n"
      "                     and/or alpha1_deg=0.02 (white angle noise); default from the run's\n"
      "                     '# alpha1_step = 0.09 deg' / '# alpha1_sigma = ...' header, else\n"
      "                     unknown (said in the output: the intervals then ignore it)\n"
      "  --jacobian KIND    auto (default: forward sensitivities when the model has them) or\n"
      "                     fd (central differences)\n"
      "  --cov KIND         robust (default: Newey-West sandwich + propagated angle error) or\n"
      "                     classic (s^2 (J^T J)^-1: white noise, exact angle)\n"
      "  --drive MODE       closed (default): simulate the controller; replay: drive the valve\n"
      "                     with the recorded vref_V\n"
      "  --validate RUN.csv score the fitted parameters on another run (repeatable)\n"
      "  --starts N         N starts: the given one plus N-1 Latin hypercube points around it\n"
      "                     inside the bounds (fixed seed, --seed); keeps the best; default 1\n"
      "  --seed S           seed of the Latin hypercube (default 12345; needs --starts >= 2)\n"
      "  --threads T        worker threads, 0 = all cores (default 0): the starts run in\n"
      "                     parallel (--starts > 1), else the Jacobian's simulations; results\n"
      "                     do not depend on T\n"
      "  --max-iterations N solver iterations per start (default 100); a fit that stops there\n"
      "                     has not converged: exit 1, no file\n"
      "  --min-fit PCT      fail (exit 1, no file) if the fit explains less than PCT %% of the\n"
      "                     measured force variation in every run (default 10; -1e9 disables)\n"
      "  --out FITTED.ini   the complete fitted parameter file (required)\n"
      "  --report DIR       DIR/report.md with tables, warnings and plots\n"
      "  --summary OUT.csv  name,value,std_error,ci95_low,ci95_high,unit per fitted parameter\n"
      "                     (one held by a bound: no s.e. or interval, and an on_bound:NAME\n"
      "                     row), then cost, rmse_force_N and per-run RMSE rows\n"
      "  -q, --quiet        errors only;  -v, --verbose  more detail\n"
      "  -h, --help         this text\n\n"
      "The verdict (ok / warning / failed) is printed first. A FAILED fit (no convergence, no\n"
      "covariance, s^2 far above its expected value, absurd estimates) writes no output file.\n"
      "The same recording given twice (--data, or --data and --validate) is refused.\n\n"
      "Exit status: 0 success (verdict ok or warning), 1 bad data or failed fit, 2 usage error.\n");
}

/* Progress of the fit (cli_progress): iterations against the budget of every start when
 * the starts run one after the other (the time left is then an upper bound), finished
 * starts when they run in parallel. */
typedef struct prog {
  cli_progress p;
  int max_iterations;
} prog;

static int progress_cb(int start, int nstarts, const pf_lsq_iter *it, void *user) {
  prog *g = user;
  g->p.label = "fit: iterations";
  g->p.upper = 1;
  cli_progress_show(&g->p, (double)start * g->max_iterations + it->iteration,
                    (double)nstarts * g->max_iterations, "start %d/%d, cost %.8g", start + 1,
                    nstarts, it->cost);
  return cli_interrupted(); /* SIGINT/SIGTERM: stop the fit */
}

static int starts_cb(int done, int nstarts, void *user) {
  prog *g = user;
  g->p.label = "fit: starts finished";
  cli_progress_show(&g->p, done, nstarts, NULL);
  return cli_interrupted();
}

static int parse_sigma(const cli_ctx *c, const char *arg, pf_id_options *o) {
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
      if (!(x > 0)) return cli_usage_error(c, "--sigma force_N must be > 0 (the force is always fitted)");
      o->sigma_force_N = x;
    } else if (!strcmp(k, "pmu_Pa")) {
      o->sigma_pmu_Pa = x;
    } else if (!strcmp(k, "p1_Pa")) {
      o->sigma_p1_Pa = x;
    } else if (!strcmp(k, "alpha1_deg")) {
      o->sigma_alpha1_rad = x * PF_PI / 180;
    } else if (!strcmp(k, "alpha1_step_deg")) {
      o->alpha1_step_rad = x * PF_PI / 180;
    } else {
      return cli_usage_error(c, "--sigma: unknown channel '%s' (known: force_N, pmu_Pa, p1_Pa, "
                                "alpha1_deg, alpha1_step_deg)", k);
    }
  }
  return CLI_OK;
}

static int parse_loss(const cli_ctx *c, const char *arg, pf_id_options *o) {
  char buf[128];
  snprintf(buf, sizeof buf, "%s", arg);
  char *colon = strchr(buf, ':');
  double a = 1.0;
  if (colon) {
    *colon = '\0';
    char opt[160];
    snprintf(opt, sizeof opt, "--loss %s: the scale A", buf);
    if (cli_parse_double(c, opt, colon + 1, 0, HUGE_VAL, CLI_OPEN_LO, &a)) return CLI_USAGE;
  }
  if (!strcmp(buf, "none") && colon)
    return cli_usage_error(c, "--loss '%s': the plain least squares (none) have no scale A", arg);
  if (!strcmp(buf, "none")) o->loss = PF_LSQ_LOSS_NONE;
  else if (!strcmp(buf, "huber")) o->loss = PF_LSQ_LOSS_HUBER;
  else if (!strcmp(buf, "cauchy")) o->loss = PF_LSQ_LOSS_CAUCHY;
  else if (!strcmp(buf, "softl1")) o->loss = PF_LSQ_LOSS_SOFTL1;
  else return cli_usage_error(c, "--loss '%s': expected none, huber:A, cauchy:A or softl1:A", arg);
  o->loss_scale = a;
  return CLI_OK;
}

#define MAXFILES PF_ID_MAXRUNS
#define MAXBOUNDS 64

/* The command line, parsed. */
typedef struct id_args {
  const char *pfile, *out, *rep, *sumfile, *fit, *columns;
  const char *data[MAXFILES], *val[MAXFILES], *bounds[MAXBOUNDS];
  int ndata, nval, nbounds, replay;
  double min_fit;
  cli_sets sets;
  pf_id_options opt;
} id_args;

/* The options that choose among words. */
static int parse_word_option(const cli_ctx *c, int ch, const char *arg, id_args *a) {
  switch (ch) {
  case 'D':
    if (!strcmp(arg, "closed")) a->replay = 0;
    else if (!strcmp(arg, "replay")) a->replay = 1;
    else return cli_usage_error(c, "--drive '%s': expected closed or replay", arg);
    return CLI_OK;
  case 'J':
    if (!strcmp(arg, "auto")) a->opt.jacobian = PF_ID_JAC_AUTO;
    else if (!strcmp(arg, "fd")) a->opt.jacobian = PF_ID_JAC_FD;
    else return cli_usage_error(c, "--jacobian '%s': expected auto or fd", arg);
    return CLI_OK;
  default:
    if (!strcmp(arg, "robust")) a->opt.cov_method = PF_ID_COV_ROBUST;
    else if (!strcmp(arg, "classic")) a->opt.cov_method = PF_ID_COV_CLASSIC;
    else return cli_usage_error(c, "--cov '%s': expected robust or classic", arg);
    return CLI_OK;
  }
}

/* The options with a number. */
static int parse_number_option(const cli_ctx *c, int ch, const char *arg, id_args *a) {
  switch (ch) {
  case 'n': return cli_parse_int(c, "--starts", arg, 1, PF_ID_MAXSTARTS, &a->opt.starts);
  case 'S': return cli_parse_seed(c, "--seed", arg, &a->opt.seed);
  case 'j': return cli_parse_threads(c, arg, &a->opt.nthreads);
  case 'I': return cli_parse_int(c, "--max-iterations", arg, 1, 100000, &a->opt.max_iterations);
  default: return cli_parse_double(c, "--min-fit", arg, -1e9, 100, 0, &a->min_fit);
  }
}

/* Parses the command line into *a. CLI_OK, CLI_USAGE (message printed) or, for --help,
 * CLI_OK with *help_shown = 1. */
static int parse_args(cli_ctx *c, int argc, char **argv, id_args *a, int *help_shown) {
  static const struct option opts[] = {
      {"params", required_argument, 0, 'p'},   {"set", required_argument, 0, 's'},
      {"data", required_argument, 0, 'd'},     {"fit", required_argument, 0, 'f'},
      {"bounds", required_argument, 0, 'b'},   {"loss", required_argument, 0, 'l'},
      {"sigma", required_argument, 0, 'g'},    {"drive", required_argument, 0, 'D'},
      {"validate", required_argument, 0, 'V'}, {"starts", required_argument, 0, 'n'},
      {"seed", required_argument, 0, 'S'},     {"threads", required_argument, 0, 'j'},
      {"out", required_argument, 0, 'o'},      {"report", required_argument, 0, 'r'},
      {"summary", required_argument, 0, 'u'},  {"jacobian", required_argument, 0, 'J'},
      {"cov", required_argument, 0, 'C'},      {"min-fit", required_argument, 0, 'F'},
      {"max-iterations", required_argument, 0, 'I'}, {"columns", required_argument, 0, 'M'},
      CLI_OPTS_QUIET_VERBOSE_HELP, {0, 0, 0, 0}};
  cli_getopt g;
  cli_getopt_init(&g, c, argc, argv, opts);
  for (int ch; (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    int st = CLI_OK;
    switch (ch) {
    case 'p': if (cli_once(c, &a->pfile, opts, ch)) return CLI_USAGE; break;
    case 's': st = cli_sets_add(c, &a->sets, optarg); break;
    case 'd':
      if (a->ndata >= MAXFILES) return cli_usage_error(c, "at most %d --data runs", MAXFILES);
      a->data[a->ndata++] = optarg;
      break;
    case 'V':
      if (a->nval >= MAXFILES) return cli_usage_error(c, "at most %d --validate runs", MAXFILES);
      a->val[a->nval++] = optarg;
      break;
    case 'f': if (cli_once(c, &a->fit, opts, ch)) return CLI_USAGE; break;
    case 'b':
      if (a->nbounds >= MAXBOUNDS) return cli_usage_error(c, "at most %d --bounds options", MAXBOUNDS);
      a->bounds[a->nbounds++] = optarg;
      break;
    case 'l': st = parse_loss(c, optarg, &a->opt); break;
    case 'g': st = parse_sigma(c, optarg, &a->opt); break;
    case 'D': case 'J': case 'C': st = parse_word_option(c, ch, optarg, a); break;
    case 'n': case 'S': case 'j': case 'I': case 'F': st = parse_number_option(c, ch, optarg, a); break;
    case 'o': if (cli_once(c, &a->out, opts, ch)) return CLI_USAGE; break;
    case 'r': if (cli_once(c, &a->rep, opts, ch)) return CLI_USAGE; break;
    case 'u': if (cli_once(c, &a->sumfile, opts, ch)) return CLI_USAGE; break;
    case 'M': st = cli_parse_columns(c, optarg, &a->columns); break;
    }
    if (st != CLI_OK) return CLI_USAGE;
  }
  if (g.help) help();
  *help_shown = g.help;
  if (g.help || g.rc) return g.rc;
  if (a->opt.starts < 2 &&
      cli_no_effect(&g, "seed", " with one start (it seeds the Latin hypercube of --starts N, N >= 2)"))
    return CLI_USAGE;
  if (a->ndata == 0) return cli_usage_error(c, "--data RUN.csv is required");
  if (!a->out) return cli_usage_error(c, "--out FITTED.ini is required");
  return CLI_OK;
}

/* The fit set and its bounds are command-line matters: usage errors. */
static int make_spec(const cli_ctx *c, const id_args *a, const pf_params *base, pf_id_spec *spec) {
  pf_error err;
  if (pf_id_spec_init(spec, a->fit, base, &err) != PF_OK) return cli_usage_error(c, "--fit: %s", err.msg);
  for (int i = 0; i < spec->n; i++)
    if (!pf_param_is_physical(spec->idx[i]))
      return cli_usage_error(c, "--fit: %s is a solver setting or a discrete option, not a physical "
                                "quantity of the device; it cannot be fitted",
                             pf_param_info(spec->idx[i])->name);
  for (int i = 0; i < a->nbounds; i++)
    if (pf_id_spec_set_bounds(spec, a->bounds[i], &err) != PF_OK)
      return cli_usage_error(c, "--bounds: %s", err.msg);
  return CLI_OK;
}

/* Reads the runs named in files[0..n) into rd / runs, each with the base parameters and
 * its own header values; fitted runs (fitted = 1) must show a force that varies. */
static int read_runs(const cli_ctx *c, const id_args *a, const pf_params *base,
                     const char *const *files, int n, int fitted, pf_run_data *rd, pf_id_run *runs) {
  pf_error err;
  for (int k = 0; k < n; k++) {
    if (cli_read_run(c, files[k], a->columns, NULL, NULL, NULL, &rd[k]) != CLI_OK) return CLI_FAIL;
    if (pf_id_check_run(&rd[k], a->replay, fitted ? a->opt.sigma_force_N : 0, &err) != PF_OK)
      return cli_error(c, "%s", err.msg);
    runs[k].data = &rd[k];
    runs[k].replay = a->replay;
    runs[k].params = *base;
    if (cli_apply_run_meta(c, &rd[k], &a->sets, &runs[k].params, NULL) != CLI_OK) return CLI_FAIL;
    if (a->replay) cli_warn_vref_range(c, files[k], &rd[k], &runs[k].params);
  }
  return CLI_OK;
}

/* 1 if a and b hold the same recording (a file given twice, or a copy of it): the same
 * time, angle and force samples. */
static int same_recording(const pf_run_data *a, const pf_run_data *b) {
  if (a->n != b->n || !a->force_N || !b->force_N) return 0;
  const size_t sz = a->n * sizeof(double);
  return !memcmp(a->time_s, b->time_s, sz) && !memcmp(a->alpha1_rad, b->alpha1_rad, sz) &&
         !memcmp(a->force_N, b->force_N, sz);
}

/* A recording fitted twice counts its information twice (every interval sqrt(2) too
 * narrow), and validating on a fitted recording is no validation: both are refused. */
static int check_distinct(const cli_ctx *c, const pf_run_data *rd, int n, const pf_run_data *vd, int nv) {
  for (int i = 0; i < n; i++)
    for (int j = i + 1; j < n; j++)
      if (same_recording(&rd[i], &rd[j]))
        return cli_error(c, "--data %s and --data %s are the same recording (identical time, angle "
                            "and force samples): fitted twice, its information would count twice and "
                            "every interval would be too narrow by sqrt(2); give it once",
                         rd[i].path, rd[j].path);
  for (int i = 0; i < nv; i++)
    for (int j = 0; j < n; j++)
      if (same_recording(&vd[i], &rd[j]))
        return cli_error(c, "--validate %s is the same recording as --data %s: a validation needs a "
                            "run the fit has not seen", vd[i].path, rd[j].path);
  return CLI_OK;
}

/* Every output is checked now (writable, not an input), written after the fit and
 * committed together at the end; the stage paths go to *_st. */
static int plan_outputs(const cli_ctx *c, pf_outset *os, const id_args *a, const char **out_st,
                        const char **sum_st, const char **rep_st) {
  if (cli_outputs_input(c, os, "--params", a->pfile)) return CLI_FAIL;
  for (int k = 0; k < a->ndata; k++) if (cli_outputs_input(c, os, "--data", a->data[k])) return CLI_FAIL;
  for (int k = 0; k < a->nval; k++) if (cli_outputs_input(c, os, "--validate", a->val[k])) return CLI_FAIL;
  if (!(*out_st = cli_outputs_file(c, os, "--out", a->out))) return CLI_FAIL;
  if (a->sumfile && !(*sum_st = cli_outputs_file(c, os, "--summary", a->sumfile))) return CLI_FAIL;
  if (a->rep && !(*rep_st = cli_outputs_dir(c, os, "--report", a->rep))) return CLI_FAIL;
  return CLI_OK;
}

/* The fit's text, the validation scores and the cost split on stdout. */
static void print_results(const cli_ctx *c, const char *text, const pf_id_result *res,
                          const pf_run_data *vd, const pf_id_quality *vq, int nval) {
  if (c->quiet) return;
  fputs(text, stdout);
  for (int k = 0; k < nval; k++)
    printf("validation %s: RMSE %.4g N, fit %.2f %%, max |residual| %.4g N\n", vd[k].path,
           vq[k].rmse_N, vq[k].nrmse_fit_pct, vq[k].max_abs_N);
  printf("cost split: %ld simulations (%d per Jacobian), %ld Jacobians, %.3f s wall, "
         "%.3f s simulating (%.3f ms per simulation)\n",
         res->n_sims, res->sims_per_jacobian, res->n_jacobian_evals, res->wall_s, res->sim_s,
         res->n_sims ? 1e3 * res->sim_s / (double)res->n_sims : 0.0);
}

/* What the run produced, for the outputs. */
typedef struct id_outcome {
  const pf_id_result *res;
  const pf_id_run *runs, *vruns;
  const pf_id_quality *vq;
  const pf_params *base;
  const char *text;
} id_outcome;

/* FITTED.ini (with the fit summary as its header comment), the summary CSV and the
 * report, into their stages. */
static int write_outputs(const cli_ctx *c, const pf_outset *os, const id_args *a, int argc, char **argv,
                         const id_outcome *w, const char *out_st, const char *sum_st,
                         const char *rep_st) {
  char header[40000];
  pf_error err;
  pf_params fitted = *w->base;
  if (pf_id_apply(w->res, &fitted, &err) != PF_OK) return cli_error(c, "%s", err.msg);
  size_t l = (size_t)snprintf(header, sizeof header, "pamfinger identify %s: parameters fitted to",
                              PF_VERSION);
  for (int k = 0; k < a->ndata && l < sizeof header; k++)
    l += (size_t)snprintf(header + l, sizeof header - l, " %s", a->data[k]);
  if (l < sizeof header)
    snprintf(header + l, sizeof header - l, "\nbase: %s\n%s",
             a->pfile ? a->pfile : "built-in defaults (Table 1)", w->text);
  if (pf_params_save(out_st, &fitted, header, &err) != PF_OK)
    return cli_output_error(c, os, "--out", a->out, &err);
  if (a->sumfile && pf_id_write_summary(sum_st, w->res, w->runs, a->ndata, w->vruns, w->vq, a->nval,
                                        &err) != PF_OK)
    return cli_output_error(c, os, "--summary", a->sumfile, &err);
  if (!a->rep) return CLI_OK;
  char cmdline[4096];
  l = (size_t)snprintf(cmdline, sizeof cmdline, "pamfinger");
  for (int i = 0; i < argc && l < sizeof cmdline; i++)
    l += (size_t)snprintf(cmdline + l, sizeof cmdline - l, " %s", argv[i]);
  pf_id_report_input in = {"Parameter identification", cmdline, w->runs, a->ndata,
                           a->nval ? w->vruns : NULL, a->nval, a->nval ? w->vq : NULL, &a->opt, a->out};
  if (pf_id_write_report(rep_st, &in, w->res, &err) != PF_OK) return cli_output_error(c, os, "--report", a->rep, &err);
  return CLI_OK;
}

/* Reads the runs, fits, validates, prints; the outputs when the result may be written. */
static int run_identify(cli_ctx *c, id_args *a, const pf_params *base, const pf_id_spec *spec,
                        pf_outset *os, int argc, char **argv) {
  /* the runs and the result (~150 kB) live on the heap, owned by this call */
  struct id_work {
    pf_run_data rd[MAXFILES], vd[MAXFILES];
    pf_id_run runs[MAXFILES], vruns[MAXFILES];
    pf_id_quality vq[MAXFILES];
    pf_id_result res;
    char text[32768];
  } *wk = calloc(1, sizeof *wk);
  if (!wk) return cli_error(c, "out of memory");
  pf_run_data *rd = wk->rd, *vd = wk->vd;
  pf_id_run *runs = wk->runs, *vruns = wk->vruns;
  pf_id_quality *vq = wk->vq;
  pf_id_result *resp = &wk->res;
  char *text = wk->text;
  pf_error err;
  const char *out_st = NULL, *sum_st = NULL, *rep_st = NULL;
  int rc = plan_outputs(c, os, a, &out_st, &sum_st, &rep_st);
  if (!rc) rc = read_runs(c, a, base, a->data, a->ndata, 1, rd, runs);
  if (!rc) rc = read_runs(c, a, base, a->val, a->nval, 0, vd, vruns);
  if (!rc) rc = check_distinct(c, rd, a->ndata, vd, a->nval);
  if (!rc && pf_id_spec_check(spec, &runs[0].params, &err) != PF_OK) rc = cli_error(c, "%s", err.msg);
  if (!rc) {
    prog pg = {.p = {.c = c, .label = "fit"}, .max_iterations = a->opt.max_iterations};
    a->opt.iter_cb = progress_cb;
    a->opt.iter_user = &pg;
    a->opt.starts_cb = starts_cb;
    a->opt.starts_user = &pg;
    cli_debug(c, "fitting %d parameter(s) to %d run(s), %d start(s)", spec->n, a->ndata, a->opt.starts);
    const int st = pf_identify(runs, a->ndata, spec, &a->opt, resp, &err);
    cli_progress_end(&pg.p);
    a->opt.iter_cb = NULL;
    a->opt.starts_cb = NULL;
    if (st != PF_OK || pf_id_validate(resp, vruns, a->nval, &a->opt, vq, &err) != PF_OK)
      rc = cli_error(c, "%s", err.msg);
  }
  if (!rc) {
    pf_id_summary_text(resp, runs, a->ndata, text, sizeof wk->text);
    print_results(c, text, resp, vd, vq, a->nval);
    if (pf_id_check_result(resp, a->min_fit, &err) != PF_OK) rc = cli_error(c, "%s", err.msg);
  }
  if (!rc) {
    if (resp->nguard_warned) { /* stderr too: stdout may go to a file */
      pf_id_guard_text(resp, runs, a->ndata, text, sizeof wk->text);
      char *save = NULL;
      for (char *l = strtok_r(text, "\n", &save); l; l = strtok_r(NULL, "\n", &save)) cli_warn(c, "%s", l);
      pf_id_summary_text(resp, runs, a->ndata, text, sizeof wk->text); /* FITTED.ini's header */
    }
    if (resp->verdict == PF_ID_VERDICT_WARNING)
      cli_warn(c, "the fit has warnings (see above): use its numbers with care");
    const id_outcome w = {resp, runs, vruns, vq, base, text};
    rc = write_outputs(c, os, a, argc, argv, &w, out_st, sum_st, rep_st);
  }
  for (int k = 0; k < MAXFILES; k++) {
    pf_run_free(&rd[k]);
    pf_run_free(&vd[k]);
  }
  free(wk);
  return rc;
}

int cmd_identify(int argc, char **argv, pf_outset *outer) {
  cli_ctx c;
  cli_init(&c, "identify", outer);
  id_args a;
  memset(&a, 0, sizeof a);
  a.min_fit = 10.0;
  pf_id_default_options(&a.opt);
  a.opt.nthreads = CLI_THREADS_DEFAULT;
  int help_shown = 0;
  int rc = parse_args(&c, argc, argv, &a, &help_shown);
  if (rc != CLI_OK || help_shown) return rc;

  pf_params base;
  pf_param_origins origins;
  if (cli_load_params(&c, a.pfile, &a.sets, &base, &origins) != CLI_OK) return CLI_FAIL;
  pf_id_spec spec;
  if (make_spec(&c, &a, &base, &spec) != CLI_OK) return CLI_USAGE;

  pf_outset *os = cli_outputs_begin(&c);
  rc = os ? run_identify(&c, &a, &base, &spec, os, argc, argv) : CLI_FAIL;
  rc = cli_outputs_end(&c, os, rc);
  if (rc == CLI_OK) {
    cli_wrote(&c, a.out, NULL, NULL);
    if (a.sumfile) cli_wrote(&c, a.sumfile, NULL, NULL);
    if (a.rep) cli_wrote(&c, a.rep, "report.md", NULL);
  }
  return rc;
}
