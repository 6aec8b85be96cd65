/*
 * cmd_simulate.c: `pamfinger simulate` reads an input CSV (time_s, alpha1_rad or
 * alpha1_deg, optional vref_V for open-loop replay and measured channels), simulates
 * the plant with the effective parameters, writes the full trace atomically (one row
 * per input sample) and optionally a Markdown report.
 */
#define _GNU_SOURCE
#include "cli.h"
#include "pf_math.h"
#include "pf_sensitivity.h"

#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

static void help(void) {
  printf(
      "Usage: pamfinger simulate [--params P.ini] --input IN.csv --output OUT.csv\n"
      "                          [--set section.key=value]... [--report DIR] [--closed-loop]\n"
      "                          [--columns MAP]\n\n"
      "Simulate the haptic finger on the alpha_1(t) of IN.csv and write one output row per\n"
      "input sample. Without --params the built-in defaults (the paper's Table 1) apply.\n\n"
      "  --params P.ini   parameter file ([section] key = value [unit])\n"
      "  --input IN.csv   time_s (or time_ms) and alpha1_rad or alpha1_deg; optional vref_V\n"
      "                   (replayed open loop instead of the controller), force_N, pmu_Pa, p1_Pa;\n"
      "                   '# alpha_contact = 20 deg' style header comments set run parameters\n"
      "  --output OUT.csv trace: time_s, alpha1_rad, F_N, Fref_N, e_N, vref_V, p1_Pa, pmu_Pa,\n"
      "                   Fmu_N, Fx_N, l5_m, stroke_m, theta1_rad, theta2_rad, beta_rad\n"
      "                   (pressures gauge), plus the measured columns of IN.csv when present\n"
      "  --set K=V        override a parameter: SI number, number with unit (20deg, 0.95MPa)\n"
      "                   or a word for options (linkage.tendon=bilateral); repeatable\n"
      "  --report DIR     write DIR/report.md with plots\n"
      "  --closed-loop    ignore a vref_V column and use the controller\n"
      "  --columns MAP    read IN.csv columns of other names: OURS=THEIRS[,...], e.g.\n"
      "                   force_N=Force,time_ms=t (OURS: time_s, time_ms, alpha1_rad,\n"
      "                   alpha1_deg, vref_V, force_N, pmu_Pa, p1_Pa)\n"
      "  -q, --quiet      errors only;  -v, --verbose  integration statistics\n"
      "  -h, --help       this text\n");
}

int cmd_simulate(int argc, char **argv, pf_outset *outer) {
  cli_ctx c;
  cli_init(&c, "simulate", outer);
  const char *pfile = NULL, *in = NULL, *out = NULL, *rep = NULL, *columns = NULL;
  int closed = 0;
  cli_sets sets = {0};
  static const struct option opts[] = {
      {"params", required_argument, 0, 'p'},   {"input", required_argument, 0, 'i'},
      {"output", required_argument, 0, 'o'},   {"set", required_argument, 0, 's'},
      {"report", required_argument, 0, 'r'},   {"closed-loop", no_argument, 0, 'C'},
      {"columns", required_argument, 0, 'c'},  CLI_OPTS_QUIET_VERBOSE_HELP, {0, 0, 0, 0}};
  cli_getopt g;
  cli_getopt_init(&g, &c, argc, argv, opts);
  for (int ch; (ch = cli_getopt_next(&g)) != CLI_GETOPT_END;) {
    switch (ch) {
    case 'p': if (cli_once(&c, &pfile, opts, ch)) return CLI_USAGE; break;
    case 'i': if (cli_once(&c, &in, opts, ch)) return CLI_USAGE; break;
    case 'o': if (cli_once(&c, &out, opts, ch)) return CLI_USAGE; break;
    case 's': if (cli_sets_add(&c, &sets, optarg)) return CLI_USAGE; break;
    case 'r': if (cli_once(&c, &rep, opts, ch)) return CLI_USAGE; break;
    case 'C': closed = 1; break;
    case 'c': if (cli_parse_columns(&c, optarg, &columns)) return CLI_USAGE; break;
    }
  }
  if (g.help) help();
  if (g.help || g.rc) return g.rc;
  if (!in) return cli_usage_error(&c, "--input IN.csv is required");
  if (!out && !rep) return cli_usage_error(&c, "--output OUT.csv (or --report DIR) is required");

  pf_params p;
  pf_param_origins o;
  if (cli_load_params(&c, pfile, &sets, &p, &o) != CLI_OK) return CLI_FAIL;
  /* every output is checked before the work and committed together at the end */
  pf_outset *os = cli_outputs_begin(&c);
  if (!os) return CLI_FAIL;
  const char *out_stage = NULL, *rep_stage = NULL;
  pf_error err;
  pf_run_data run;
  memset(&run, 0, sizeof run);
  int rc = CLI_FAIL;
  pf_model *m = NULL;
  pf_sim *s = NULL;
  if (cli_outputs_input(&c, os, "--input", in) || cli_outputs_input(&c, os, "--params", pfile)) goto done;
  if (out && !(out_stage = cli_outputs_file(&c, os, "--output", out))) goto done;
  if (rep && !(rep_stage = cli_outputs_dir(&c, os, "--report", rep))) goto done;
  if (cli_read_run(&c, in, columns, &sets, &p, &o, &run) != CLI_OK) goto done;
  if (!(m = pf_model_create(&p, &err))) { cli_error(&c, "%s", err.msg); goto done; }
  if (!(s = pf_sim_create(run.n, &err))) { cli_error(&c, "%s", err.msg); goto done; }
  const double *vref = closed ? NULL : run.vref_V;
  if (vref) cli_warn_vref_range(&c, in, &run, &p);
  pf_sim_set_cancel(s, cli_sim_cancel, NULL); /* SIGINT/SIGTERM stop a long run promptly */
  int st_sim = pf_sim_set_input(s, run.n, run.time_s, run.alpha1_rad, vref, &err);
  if (st_sim == PF_OK) st_sim = pf_simulate(m, s, &err);
  if (st_sim != PF_OK) {
    char hint[400];
    cli_angle_hint(&run, &p, hint, sizeof hint);
    if (!(st_sim == PF_ERR_CANCELLED && cli_interrupted())) cli_error(&c, "%s: %s%s", in, err.msg, hint);
    goto done; /* interrupted: cli_outputs_end says so and exits 128 + signal */
  }
  const pf_trace *tr = pf_sim_trace(s);
  const pf_sim_stats *st = pf_sim_get_stats(s);
  if (isfinite(st->first_outside_t))
    cli_warn(&c, "%s: alpha1 = %.3f deg at t = %.6g s leaves the working range [%.3f, %.3f] deg "
                 "(linkage.alpha_min/alpha_max); the linkage still assembles",
             in, st->outside_a1 * 180 / PF_PI, st->first_outside_t,
             p.linkage.alpha_min * 180 / PF_PI,
             p.linkage.alpha_max * 180 / PF_PI);
  cli_debug(&c, "%zu samples, %ld steps (%ld rejected), %ld right-hand-side evaluations%s",
            tr->n, st->steps, st->rejected, st->rhs_evals, vref ? ", V_ref replayed" : "");
  cli_debug(&c, "accuracy guard: slowest decay of the linearised loop %.3g 1/s, predicted |F - F_converged| "
               "%.2e N at rtol = %g%s (docs/model.md section 9)",
            st->guard_decay_per_s, st->guard_predicted_N, p.solver.rtol,
            st->guard ? "" : ": within the target, no refinement");
  if (st->guard & PF_GUARD_REFINED)
    cli_debug(&c, "accuracy guard: refined to rtol = atol = %g (%ld more evaluations); the last refinement "
                  "changed F by %.2e N, estimated |F - F_converged| of the result %.2e N",
              st->guard_rtol, st->guard_evals, st->guard_change_N, st->guard_error_N);
  if (st->guard & PF_GUARD_CHECKED)
    cli_debug(&c, "accuracy guard: at the trace's own pressures the loop is less damped (predicted %.2e N); "
                  "a check run at 10x looser tolerances estimated |F - F_converged| %.2e N%s",
              st->guard_transient_N, st->guard_check_N,
              (st->guard & PF_GUARD_RISK) ? ": refined" : ": within the target, no refinement");
  if (st->guard & PF_GUARD_WARN) {
    char msg[512];
    pf_guard_warning(st, PF_GUARD_TARGET_ATOL * p.solver.atol, msg, sizeof msg);
    cli_warn(&c, "%s: %s", in, msg);
  }
  if (st->slides)
    cli_debug(&c, "the command slid along a valve limit %ld times, %.6g s in all (docs/model.md section 5)",
              st->slides, st->slide_s);
  if (out) {
    const char *names[3];
    const double *cols[3];
    int ne = 0;
    if (run.force_N) { names[ne] = "force_meas_N"; cols[ne++] = run.force_N; }
    if (run.pmu_Pa) { names[ne] = "pmu_meas_Pa"; cols[ne++] = run.pmu_Pa; }
    if (run.p1_Pa) { names[ne] = "p1_meas_Pa"; cols[ne++] = run.p1_Pa; }
    if (pf_trace_write(out_stage, tr, ne, names, cols, &err) != PF_OK) {
      cli_output_error(&c, os, "--output", out, &err);
      goto done;
    }
  }
  pf_sim_summary sm;
  pf_sim_summarize(tr, &p, &run, &sm);
  if (!c.quiet) {
    printf("samples            %zu\n", tr->n);
    printf("rmse_N             %.6g\n", sm.rmse_N);
    printf("max_abs_error_N    %.6g\n", sm.max_abs_error_N);
    printf("peak_pmu_kPa       %.6g\n", sm.peak_pmu_kPa);
    if (isfinite(sm.rmse_vs_measured_N)) printf("rmse_vs_measured_N %.6g\n", sm.rmse_vs_measured_N);
  }
  if (rep && pf_sim_report_write(rep_stage, in, &p, &o, &run, tr, st, vref != NULL, &err) != PF_OK) {
    cli_output_error(&c, os, "--report", rep, &err);
    goto done;
  }
  rc = CLI_OK;
done:
  pf_sim_destroy(s);
  pf_model_destroy(m);
  pf_run_free(&run);
  rc = cli_outputs_end(&c, os, rc);
  if (rc == CLI_OK && out) cli_wrote(&c, out, NULL, NULL);
  if (rc == CLI_OK && rep) cli_wrote(&c, rep, "report.md", NULL);
  return rc;
}
