/*
 * cmd_sensitivity.c: `pamfinger sensitivity` runs a sensitivity study of the tracking
 * metrics (optimize/sensitivity.c) over controller gains, spring or any other real
 * parameter on one input CSV, and writes a Markdown report (DIR/report.md plus
 * DIR/runs.csv) and optionally a CSV of every result number. Thin: parsing, checking of
 * the --vary specs (usage errors, exit 2), files and messages; the library does the work.
 */
#define _GNU_SOURCE
#include "cli.h"

#include "pf_clock.h"
#include "pf_report.h"
#include "pf_sensitivity.h"

#include <ctype.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(void) {
  printf(
      "Usage: pamfinger sensitivity [--params P.ini] --input IN.csv [--vary KEY=LO:HI[:N]]...\n"
      "         [--method local|sweep|grid|morris|sobol] [--samples N] [--seed S] [--threads T]\n"
      "         [--report DIR] [--csv OUT.csv] [--metric NAME] [--levels P] [--trajectories R]\n"
      "         [--boot B] [--set section.key=value]... [--columns MAP] [-q] [-v]\n\n"
      "How the force-tracking metrics (rmse_N, max_abs_error_N, mean_error_loaded_N,\n"
      "steady_state_error_N, overshoot_pct, settling_time_s, oscillation_index_N, peak_pmu_kPa,\n"
      "saturated_fraction; docs/sensitivity.md) depend on parameters, closed loop (a vref_V\n"
      "column of IN.csv is ignored).\n\n"
      "  --input IN.csv    time_s and alpha1_rad|alpha1_deg; '# alpha_contact = 20 deg' header\n"
      "                    comments apply\n"
      "  --columns MAP     read IN.csv columns of other names: OURS=THEIRS[,...], e.g.\n"
      "                    time_ms=t,alpha1_deg=angle (OURS: time_s, time_ms, alpha1_rad,\n"
      "                    alpha1_deg, vref_V, force_N, pmu_Pa, p1_Pa)\n"
      "  --vary K=LO:HI[:N] vary parameter K over [LO, HI] (SI or with units: 5N:20N, 20deg:30deg),\n"
      "                    N points for sweep/grid; repeatable. Default: controller.Kp=0.05:1,\n"
      "                    controller.Ki=0:2, controller.Kd=0:0.01, spring.F_m0=5:20, spring.k_m=50:300\n"
      "                    (grid: controller.Kp x spring.F_m0)\n"
      "  --method M        local (default): normalised sensitivities at the nominal point, checked\n"
      "                    central differences; sweep: one at a time; grid: 2-D map of the first\n"
      "                    two --vary; morris: elementary effects; sobol: S1 and S_T with intervals\n"
      "  --samples N       sobol: base rows N (256, N (k+2) runs); morris: trajectories (20)\n"
      "  --trajectories R  morris trajectories (same as --samples);  --levels P  Morris levels (4)\n"
      "  --boot B          Sobol bootstrap replicates (500)\n"
      "  --metric NAME     grid: metric of the best cell (rmse_N)\n"
      "  --seed S          Morris plan and bootstrap seed (1)\n"
      "  --threads T       worker threads, 0 = all cores (default 0); results do not depend on T\n"
      "  --report DIR      DIR/report.md with plots and tables, DIR/runs.csv with every run\n"
      "  --csv OUT.csv     every result number; local: metric,parameter,nominal,value,\n"
      "                    normalized_sensitivity (value = metric at the nominal point); empty\n"
      "                    cell = not available\n"
      "  --max-runs N      refuse a study of more than N simulations (default 200000)\n"
      "  --max-time S      refuse a study estimated (simulations x the measured time of one)\n"
      "                    to take more than S seconds (default 600);  --force: no limits\n"
      "  --set K=V         override a parameter (repeatable)\n"
      "  -q, --quiet       errors only;  -v, --verbose  the plan and more detail;  -h, --help\n\n"
      "Runs that cannot be simulated are recorded with their reason and excluded (exit 0);\n"
      "exit 1 if the nominal point (the parameters as given) cannot be simulated (then no\n"
      "study runs) or no other run could, 2 for usage errors.\n");
}

/* Parses KEY=LO:HI[:N] into sp; usage error messages printed. */
static int parse_vary(const cli_ctx *c, const char *spec, pf_study_param *sp) {
  char buf[512];
  if (strlen(spec) >= sizeof buf) return cli_usage_error(c, "--vary '%.40s...': too long", spec);
  strcpy(buf, spec);
  char *eq = strchr(buf, '=');
  if (!eq) return cli_usage_error(c, "--vary '%s': expected KEY=LO:HI[:N], e.g. controller.Kp=0.05:1:11", spec);
  *eq = '\0';
  const char *key = buf;
  pf_error le;
  const int idx = pf_param_lookup(key, &le);
  if (idx < 0) return cli_usage_error(c, "--vary: %s", le.msg);
  const pf_param_desc *d = pf_param_info(idx);
  if (d->kind != PF_PARAM_REAL)
    return cli_usage_error(c, "--vary: %s is a word option (%s) and cannot be varied", d->name, d->words ? d->words : "");
  if (!pf_param_is_physical(idx))
    return cli_usage_error(c, "--vary: %s is a solver setting or a discrete option, not a physical "
                              "quantity of the device; it cannot be varied", d->name);
  char *f[4];
  const int nf = cli_split(eq + 1, ':', f, 4);
  if (nf < 2 || nf > 3)
    return cli_usage_error(c, "--vary '%s': expected %s=LO:HI[:N]", spec, d->name);
  pf_error err;
  double lo, hi;
  char adm[128];
  snprintf(adm, sizeof adm, "%s%.6g, %.6g%s %s", d->lo_open ? "(" : "[", d->lo, d->hi, d->hi_open ? ")" : "]", d->unit);
  /* a value out of range names the range itself (PF_ERR_INVALID); text that is no value
   * (PF_ERR_PARSE) gets it added */
  for (int e = 0; e < 2; e++) {
    const int st = pf_param_parse(idx, f[e], e ? &hi : &lo, &err);
    if (st != PF_OK)
      return cli_usage_error(c, "--vary %s: %s: %s%s%s%s", d->name, e ? "HI" : "LO", err.msg,
                             st == PF_ERR_PARSE ? " (admissible range " : "", st == PF_ERR_PARSE ? adm : "",
                             st == PF_ERR_PARSE ? ")" : "");
  }
  int n = 0;
  if (nf == 3) {
    char opt[96];
    snprintf(opt, sizeof opt, "--vary %s: N", d->name);
    if (cli_parse_int(c, opt, f[2], 2, 10000, &n)) return CLI_USAGE;
  }
  if (!(lo < hi))
    return cli_usage_error(c, "--vary %s: lo = %.6g %s must be less than hi = %.6g %s", d->name, lo, d->unit, hi, d->unit);
  sp->index = idx;
  sp->lo = lo;
  sp->hi = hi;
  sp->n = n;
  if (pf_study_param_check(sp, &err) != PF_OK) return cli_usage_error(c, "--vary: %s", err.msg);
  return CLI_OK;
}

/* The options only some methods read: given to another method, a usage error (it would
 * be ignored). --samples and --trajectories are one option (Morris trajectories). */
static int method_options(const cli_getopt *g, int meth) {
  static const struct {
    const char *names;
    unsigned methods; /* bit m: read by method m */
    const char *readers;
  } rule[] = {
      {"samples", 1u << PF_STUDY_MORRIS | 1u << PF_STUDY_SOBOL, "morris and sobol"},
      {"trajectories,levels", 1u << PF_STUDY_MORRIS, "morris"},
      {"boot", 1u << PF_STUDY_SOBOL, "sobol"},
      {"seed", 1u << PF_STUDY_MORRIS | 1u << PF_STUDY_SOBOL, "morris and sobol"},
      {"metric", 1u << PF_STUDY_GRID, "grid"},
  };
  if (cli_given(g, "samples") && cli_given(g, "trajectories"))
    return cli_usage_error(g->c, "--samples and --trajectories are the same option (Morris trajectories); give one");
  for (size_t i = 0; i < sizeof rule / sizeof rule[0]; i++) {
    if (rule[i].methods >> meth & 1u) continue;
    char why[128];
    snprintf(why, sizeof why, " with --method %s (it is read by %s)", pf_study_method_name(meth), rule[i].readers);
    if (cli_no_effect(g, rule[i].names, why)) return CLI_USAGE;
  }
  return CLI_OK;
}

/* --metric NAME: index of the metric, else a usage error listing them all. */
static int parse_metric(const cli_ctx *c, const char *metric, int *out) {
  *out = pf_metric_index(metric);
  if (*out >= 0) return CLI_OK;
  char names[512] = "";
  for (int j = 0; j < pf_metric_count(); j++) {
    const size_t u = strlen(names);
    snprintf(names + u, sizeof names - u, "%s%s", j ? ", " : "", pf_metric_info(j)->name);
  }
  return cli_usage_error(c, "--metric '%s': unknown metric (one of %s)", metric, names);
}

/* Simulations a study will run (the nominal run included), as pf_study_run plans them;
 * local: an upper bound (two steps of the ladder per side). */
static double planned_runs(int meth, int k, const pf_study_param *par, const pf_study_options *so) {
  double n = 1;
  switch (meth) {
  case PF_STUDY_LOCAL: return 1 + 4.0 * k * 3;
  case PF_STUDY_SWEEP:
    for (int q = 0; q < k; q++) n += par[q].n > 0 ? par[q].n : so->sweep_n;
    return n;
  case PF_STUDY_GRID:
    return 1 + (double)(par[0].n > 0 ? par[0].n : so->grid_n) * (par[1].n > 0 ? par[1].n : so->grid_n);
  case PF_STUDY_MORRIS: return 1 + (double)(so->samples ? so->samples : 20) * (k + 1);
  case PF_STUDY_SOBOL: return 1 + (double)(so->samples ? so->samples : 256) * (k + 2);
  default: return n;
  }
}

/* The nominal run (closed loop at p): its wall time into *dt_s, for the cost plan, and its
 * status: a study whose nominal point cannot run (an input the linkage cannot assemble, an
 * angle too steep to interpolate, a failed simulation) is refused before its runs start,
 * with the reason in err (every plan's row 0 is the nominal point). */
static int nominal_run(const pf_params *p, const pf_run_data *run, double *dt_s, pf_error *err) {
  pf_model *m = pf_model_create(p, err);
  pf_sim *s = m ? pf_sim_create(run->n, err) : NULL;
  int st = s ? pf_sim_set_input(s, run->n, run->time_s, run->alpha1_rad, NULL, err) : PF_ERR_NOMEM;
  if (s) pf_sim_set_cancel(s, cli_sim_cancel, NULL); /* SIGINT stops it too */
  const double t0 = pf_clock_s();
  if (st == PF_OK) st = pf_simulate(m, s, err);
  *dt_s = pf_clock_s() - t0;
  pf_sim_destroy(s);
  pf_model_destroy(m);
  return st;
}

/* Plans the cost before running: the number of simulations times the measured time of
 * one; refuses (usage error, with both numbers) above max_runs or max_s unless force. */
static int check_cost(const cli_ctx *c, double nruns, double t1, int nthreads, double max_runs,
                      double max_s, int force) {
  const double est = nruns * (isfinite(t1) ? t1 : 0) / (nthreads > 0 ? nthreads : 1);
  char when[64];
  if (est < 120) snprintf(when, sizeof when, "%.3g s", est);
  else if (est < 7200) snprintf(when, sizeof when, "%.3g min", est / 60);
  else snprintf(when, sizeof when, "%.3g h", est / 3600);
  cli_debug(c, "plan: %.0f simulations of %.3g s each on %d thread(s): about %s", nruns, t1, nthreads, when);
  if (force || (nruns <= max_runs && est <= max_s)) return CLI_OK;
  return cli_usage_error(c, "the study needs %.0f simulations (%.3g s each on %d thread(s): about %s), "
                            "above the limit of %.0f simulations and %.0f s; use fewer --samples or "
                            "grid points, or raise the limits with --max-runs N / --max-time S (or --force)",
                         nruns, t1, nthreads, when, max_runs, max_s);
}

/* The study on stdout: method, runs, the local table, the plain-language reading. */
static void print_study(const pf_study *st, int meth, const char *in, int k, const pf_study_param *par) {
  printf("method      %s\ninput       %s\nruns        %zu (%zu failed), %d threads\n", pf_study_method_name(meth), in,
         st->nrun, st->nfailed, st->nthreads_used);
  if (meth == PF_STUDY_LOCAL) {
    printf("normalised sensitivities (dJ/dp)(p/J); [r] = by range width (p = 0); ! = step check failed\n");
    printf("%-22s", "metric");
    for (int q = 0; q < k; q++) printf(" %16s", pf_param_info(par[q].index)->name);
    printf("\n");
    for (size_t j = 0; j < st->m; j++) {
      printf("%-22s", pf_metric_info((int)j)->name);
      for (int q = 0; q < k; q++) {
        const pf_local_sens *ls = &st->local[j * (size_t)k + (size_t)q];
        char cell[32];
        if (isfinite(ls->normalized)) snprintf(cell, sizeof cell, "%.4g%s%s", ls->normalized, ls->range_norm ? "[r]" : "", ls->check_ok ? "" : "!");
        else snprintf(cell, sizeof cell, "n/a");
        printf(" %16s", cell);
      }
      printf("\n");
    }
  }
  char reading[4096] = "";
  pf_study_reading(st, reading, sizeof reading);
  printf("reading     %s\n", reading);
}

/* The study's failed runs: an error (CLI_FAIL) when none but the nominal point ran (row 0
 * alone is no study), a warning naming the first failure when some did. */
static int study_failures(cli_ctx *c, const pf_study *st) {
  const int nom = st->nrun > 1 && st->status[0] == PF_OK;
  if (st->nfailed + (size_t)nom == st->nrun) {
    cli_error(c, "none of the %zu runs of the study could be simulated%s; first reason: %s",
              st->nrun - (size_t)nom, nom ? " (only the nominal point ran)" : "", st->msg[nom]);
    return CLI_FAIL;
  }
  if (st->nwarned) {
    char w[1024];
    pf_study_guard_warning(st, w, sizeof w);
    cli_warn(c, "%s", w);
  }
  if (st->nfailed) {
    size_t f0 = 0;
    while (f0 < st->nrun && st->status[f0] == PF_OK) f0++;
    cli_warn(c, "%zu of %zu runs could not be simulated and are excluded (first: run %zu: %s)", st->nfailed,
             st->nrun, f0, st->msg[f0]);
  }
  return CLI_OK;
}

int cmd_sensitivity(int argc, char **argv, pf_outset *outer) {
  cli_ctx c;
  cli_init(&c, "sensitivity", outer);
  const char *pfile = NULL, *in = NULL, *rep = NULL, *csv = NULL, *method = NULL, *metric = NULL;
  const char *columns = NULL;
  const char *vary[PF_STUDY_MAX_K];
  int nvary = 0;
  long samples = 0, levels = 4, boot = 500;
  unsigned long seed = 1;
  int threads = CLI_THREADS_DEFAULT;
  double max_runs = 2e5, max_s = 600;
  int force = 0;
  cli_sets sets = {0};
  static const struct option opts[] = {
      {"params", required_argument, 0, 'p'},        {"input", required_argument, 0, 'i'},
      {"vary", required_argument, 0, 'V'},          {"method", required_argument, 0, 'm'},
      {"samples", required_argument, 0, 'n'},       {"trajectories", required_argument, 0, 'R'},
      {"levels", required_argument, 0, 'L'},        {"boot", required_argument, 0, 'B'},
      {"seed", required_argument, 0, 'S'},          {"threads", required_argument, 0, 'T'},
      {"report", required_argument, 0, 'r'},        {"csv", required_argument, 0, 'c'},
      {"metric", required_argument, 0, 'M'},        {"set", required_argument, 0, 's'},
      {"max-runs", required_argument, 0, 'X'},      {"max-time", required_argument, 0, 'Y'},
      {"force", no_argument, 0, 'F'},               {"columns", required_argument, 0, 'C'},
      CLI_OPTS_QUIET_VERBOSE_HELP, {0, 0, 0, 0}};
  cli_getopt g;
  cli_getopt_init(&g, &c, argc, argv, opts);
  for (int ch; (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    switch (ch) {
    case 'p': if (cli_once(&c, &pfile, opts, ch)) return CLI_USAGE; break;
    case 'i': if (cli_once(&c, &in, opts, ch)) return CLI_USAGE; break;
    case 'V':
      if (nvary >= PF_STUDY_MAX_K) return cli_usage_error(&c, "at most %d --vary options", PF_STUDY_MAX_K);
      vary[nvary++] = optarg;
      break;
    case 'm': if (cli_once(&c, &method, opts, ch)) return CLI_USAGE; break;
    case 'n': case 'R': if (cli_parse_long(&c, ch == 'n' ? "--samples" : "--trajectories", optarg, 1, 1L << 24, &samples)) return CLI_USAGE; break;
    case 'L': if (cli_parse_long(&c, "--levels", optarg, 2, 1000, &levels)) return CLI_USAGE; break;
    case 'B': if (cli_parse_long(&c, "--boot", optarg, 0, 100000, &boot)) return CLI_USAGE; break;
    case 'S': if (cli_parse_seed(&c, "--seed", optarg, &seed)) return CLI_USAGE; break;
    case 'T': if (cli_parse_threads(&c, optarg, &threads)) return CLI_USAGE; break;
    case 'X': if (cli_parse_double(&c, "--max-runs", optarg, 1, 1e12, 0, &max_runs)) return CLI_USAGE; break;
    case 'Y': if (cli_parse_double(&c, "--max-time", optarg, 0, 1e9, CLI_OPEN_LO, &max_s)) return CLI_USAGE; break;
    case 'F': force = 1; break;
    case 'C': if (cli_parse_columns(&c, optarg, &columns)) return CLI_USAGE; break;
    case 'r': if (cli_once(&c, &rep, opts, ch)) return CLI_USAGE; break;
    case 'c': if (cli_once(&c, &csv, opts, ch)) return CLI_USAGE; break;
    case 'M': if (cli_once(&c, &metric, opts, ch)) return CLI_USAGE; break;
    case 's': if (cli_sets_add(&c, &sets, optarg)) return CLI_USAGE; break;
    }
  }
  if (g.help) help();
  if (g.help || g.rc) return g.rc;
  const int meth = pf_study_method_parse(method ? method : "local");
  if (meth < 0) return cli_usage_error(&c, "--method '%s': expected local, sweep, grid, morris or sobol", method);
  if (method_options(&g, meth) != CLI_OK) return CLI_USAGE;
  if (force && cli_no_effect(&g, "max-runs,max-time", " with --force (which lifts both limits)")) return CLI_USAGE;
  if (!in) return cli_usage_error(&c, "--input IN.csv is required");
  if (levels % 2) return cli_usage_error(&c, "--levels %ld: the number of Morris levels must be even", levels);
  pf_study_options so;
  pf_study_default_options(&so);
  if (metric && parse_metric(&c, metric, &so.grid_metric) != CLI_OK) return CLI_USAGE;
  pf_study_param par[PF_STUDY_MAX_K];
  int k = 0;
  for (int i = 0; i < nvary; i++) {
    if (parse_vary(&c, vary[i], &par[k]) != CLI_OK) return CLI_USAGE;
    for (int q = 0; q < k; q++)
      if (par[q].index == par[k].index)
        return cli_usage_error(&c, "--vary: %s is given twice", pf_param_info(par[k].index)->name);
    k++;
  }
  if (k == 0) {
    k = pf_study_default_params(par, PF_STUDY_MAX_K);
    if (meth == PF_STUDY_GRID) { par[1] = par[3]; k = 2; } /* controller.Kp x spring.F_m0 */
  }
  for (int q = 0; q < k; q++)
    if (par[q].n > 0 && meth != PF_STUDY_SWEEP && meth != PF_STUDY_GRID)
      return cli_usage_error(&c, "--vary %s=LO:HI:N: the number of points N has no effect with --method %s "
                                 "(it is read by sweep and grid; give LO:HI)",
                             pf_param_info(par[q].index)->name, pf_study_method_name(meth));
  if (meth == PF_STUDY_GRID && k != 2)
    return cli_usage_error(&c, "--method grid needs exactly two --vary parameters (got %d)", k);

  pf_params p;
  pf_param_origins o;
  if (cli_load_params(&c, pfile, &sets, &p, &o) != CLI_OK) return CLI_FAIL;
  pf_error err;
  pf_run_data run;
  memset(&run, 0, sizeof run);
  int rc = CLI_FAIL;
  pf_study *st = NULL;
  /* outputs checked now, written after the study, committed together */
  const char *csv_st = NULL, *rep_st = NULL;
  pf_outset *os = cli_outputs_begin(&c);
  if (!os || cli_outputs_input(&c, os, "--input", in) || cli_outputs_input(&c, os, "--params", pfile)) goto done;
  if (csv && !(csv_st = cli_outputs_file(&c, os, "--csv", csv))) goto done;
  if (rep && !(rep_st = cli_outputs_dir(&c, os, "--report", rep))) goto done;
  if (cli_read_run(&c, in, columns, &sets, &p, &o, &run) != CLI_OK) goto done;
  if (run.vref_V) cli_warn(&c, "%s: the vref_V column is ignored (the study is closed loop)", in);
  so.method = meth;
  so.nthreads = threads;
  so.samples = (size_t)samples;
  so.morris_levels = (int)levels;
  so.seed = seed;
  so.n_boot = (size_t)boot;
  cli_progress prog = {.c = &c, .label = "simulations"};
  so.progress = cli_progress_cb;
  so.progress_user = &prog;
  double t1 = 0;
  if (nominal_run(&p, &run, &t1, &err) != PF_OK) {
    if (cli_interrupted()) goto done; /* exit 128 + signal */
    cli_error(&c, "%s: the nominal run (the parameters as given) cannot be simulated, so no study "
                  "was run: %s", in, err.msg);
    goto done;
  }
  if (check_cost(&c, planned_runs(meth, k, par, &so), t1, threads > 0 ? threads : pf_ncores(), max_runs,
                 max_s, force) != CLI_OK) {
    rc = CLI_USAGE;
    goto done;
  }
  for (int q = 0; q < k; q++)
    cli_debug(&c, "vary %s over [%.6g, %.6g] %s (nominal %.6g)", pf_param_info(par[q].index)->name, par[q].lo,
              par[q].hi, pf_param_info(par[q].index)->unit, pf_param_get(&p, par[q].index));
  const int rs = pf_study_run(&p, run.n, run.time_s, run.alpha1_rad, NULL, (size_t)k, par, &so, &st, &err);
  cli_progress_end(&prog);
  if (rs == PF_ERR_CANCELLED && cli_interrupted()) goto done; /* exit 128 + signal, no output */
  if (rs != PF_OK) { cli_error(&c, "%s", err.msg); goto done; }
  if (study_failures(&c, st) != CLI_OK) goto done;
  if (!c.quiet) print_study(st, meth, in, k, par);
  if (csv && pf_study_write_csv(csv_st, st, &err) != PF_OK) { cli_output_error(&c, os, "--csv", csv, &err); goto done; }
  if (rep) {
    if (pf_study_report_write(rep_st, st, in, &err) != PF_OK) { cli_output_error(&c, os, "--report", rep, &err); goto done; }
  }
  rc = CLI_OK;
done:
  pf_study_destroy(st);
  pf_run_free(&run);
  rc = cli_outputs_end(&c, os, rc);
  if (rc == CLI_OK && rep) cli_wrote(&c, rep, "report.md", "runs.csv");
  if (rc == CLI_OK && csv) cli_wrote(&c, csv, NULL, NULL);
  return rc;
}

/* For `pamfinger demo` (cli.h): appends a default sensitivity study of the run's input to
 * the open report r: a local study of the five default parameters and a grid_n x grid_n
 * controller.Kp x spring.F_m0 grid, all cores, closed loop, no runs CSV. Failed runs are
 * listed in the report, not fatal. Returns CLI_OK or prints the error and returns
 * CLI_FAIL. */
int cli_sensitivity_demo(const cli_ctx *c, pf_report *r, int level, const pf_params *p,
                         const pf_run_data *run, const char *input_name, int grid_n) {
  pf_study_param par[PF_STUDY_MAX_K];
  const int k = pf_study_default_params(par, PF_STUDY_MAX_K);
  pf_error err;
  for (int pass = 0; pass < 2; pass++) {
    pf_study_options so;
    pf_study_default_options(&so);
    cli_progress prog = {.c = c, .label = pass ? "sensitivity grid" : "local sensitivities"};
    so.progress = cli_progress_cb;
    so.progress_user = &prog;
    pf_study_param gp[2] = {par[0], par[3]}; /* controller.Kp x spring.F_m0 */
    so.method = pass ? PF_STUDY_GRID : PF_STUDY_LOCAL;
    so.grid_n = grid_n;
    pf_study *st = NULL;
    const int rs = pf_study_run(p, run->n, run->time_s, run->alpha1_rad, NULL, pass ? 2 : (size_t)k,
                                pass ? gp : par, &so, &st, &err);
    cli_progress_end(&prog);
    if (rs != PF_OK) return cli_error(c, "sensitivity study: %s", err.msg);
    const int ws = pf_study_report_append(r, st, level, input_name, NULL, &err); /* no runs CSV */
    pf_study_destroy(st);
    if (ws != PF_OK) return cli_error(c, "sensitivity report: %s", err.msg);
  }
  return CLI_OK;
}
