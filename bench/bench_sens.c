/*
 * bench_sens.c: throughput of the sensitivity-study engine (optimize/sensitivity.c) on the
 * reference inputs: simulations per second on 1 and 2 threads, (a) raw pf_simulate of the
 * paper's parameters with pf_parallel_for (one pf_sim per thread, one shared model) and
 * (b) end-to-end study rows (per-row model creation, simulation and all metrics) of a
 * Kp sweep around the paper's value, and the wall time of a ~1000-simulation Sobol study
 * (the five default parameters and ranges, N = 143 -> 1 + 143 x 7 = 1002 runs) on all
 * cores. One line per figure:
 *   NAME value unit [details]
 * Usage: bench_sens DATASETS_DIR [n_sims]
 */
#include "pf_sensitivity.h"
#include "pf_math.h"
#include "pf_clock.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>


typedef struct raw {
  const pf_model *m;
  pf_sim **sims;
  int *fail;
} raw;

static int raw_task(size_t i, int thread, void *user) {
  raw *r = user;
  r->fail[i] = pf_simulate(r->m, r->sims[thread], NULL) != PF_OK;
  return 0;
}

/* Reads DIR/NAME.csv and the Table 1 parameters with the inputs' alpha_contact. */
static int load(const char *dir, const char *name, pf_run_data *run, pf_params *p) {
  char path[1024];
  snprintf(path, sizeof path, "%s/%s.csv", dir, name);
  memset(run, 0, sizeof *run);
  pf_error err;
  if (pf_run_read(path, run, &err) != PF_OK) {
    fprintf(stderr, "bench_sens: %s\n", err.msg);
    return 1;
  }
  pf_default_params(p);
  p->object.alpha_contact = 20 * PF_PI / 180; /* the inputs' header comment */
  return 0;
}

static int bench_input(const char *dir, const char *name, size_t nsim) {
  pf_run_data run;
  pf_params p;
  pf_error err;
  if (load(dir, name, &run, &p)) return 1;
  pf_model *m = pf_model_create(&p, &err);
  int *fail = calloc(nsim, sizeof *fail);
  for (int nth = 1; nth <= 2; nth++) {
    pf_sim *sims[2];
    for (int w = 0; w < nth; w++) {
      sims[w] = pf_sim_create(run.n, &err);
      pf_sim_set_input(sims[w], run.n, run.time_s, run.alpha1_rad, NULL, &err);
      pf_simulate(m, sims[w], &err); /* warm-up: geometry cache, page faults */
    }
    raw r = {m, sims, fail};
    const double t0 = pf_clock_s();
    pf_parallel_for(nsim, nth, raw_task, &r, NULL, NULL);
    const double dt = pf_clock_s() - t0;
    int nf = 0;
    for (size_t i = 0; i < nsim; i++) nf += fail[i];
    printf("%s_raw_sims_per_s_%dthread%s %.0f sims/s (%zu sims in %.3f s, %d failed)\n", name, nth,
           nth > 1 ? "s" : "", nsim / dt, nsim, dt, nf);
    for (int w = 0; w < nth; w++) pf_sim_destroy(sims[w]);
  }
  /* end-to-end study rows: a Kp sweep 0.2 .. 0.4 V/N (stable, like the paper's 0.28) */
  pf_study_param sp = {pf_param_index("controller.Kp"), 0.2, 0.4, (int)nsim - 1};
  for (int nth = 1; nth <= 2; nth++) {
    pf_study_options o;
    pf_study_default_options(&o);
    o.method = PF_STUDY_SWEEP;
    o.nthreads = nth;
    pf_study *s = NULL;
    const double t0 = pf_clock_s();
    if (pf_study_run(&p, run.n, run.time_s, run.alpha1_rad, NULL, 1, &sp, &o, &s, &err) != PF_OK) {
      fprintf(stderr, "bench_sens: %s\n", err.msg);
      break;
    }
    const double dt = pf_clock_s() - t0;
    printf("%s_study_sims_per_s_%dthread%s %.0f sims/s (%zu study rows incl. model creation and metrics in %.3f s, %zu failed)\n",
           name, nth, nth > 1 ? "s" : "", s->nrun / dt, s->nrun, dt, s->nfailed);
    pf_study_destroy(s);
  }
  free(fail);
  pf_model_destroy(m);
  pf_run_free(&run);
  return 0;
}

static int bench_sobol(const char *dir, const char *name) {
  pf_run_data run;
  pf_params p;
  pf_error err;
  if (load(dir, name, &run, &p)) return 1;
  pf_study_param par[8];
  const int k = pf_study_default_params(par, 8);
  pf_study_options o;
  pf_study_default_options(&o);
  o.method = PF_STUDY_SOBOL;
  o.samples = 143;
  pf_study *s = NULL;
  const double t0 = pf_clock_s();
  const int st = pf_study_run(&p, run.n, run.time_s, run.alpha1_rad, NULL, (size_t)k, par, &o, &s, &err);
  const double dt = pf_clock_s() - t0;
  if (st != PF_OK) {
    fprintf(stderr, "bench_sens: %s\n", err.msg);
    pf_run_free(&run);
    return 1;
  }
  size_t refined = 0, checked = 0;
  for (size_t i = 0; i < s->nrun; i++) {
    refined += (s->guard[i] & PF_GUARD_REFINED) != 0;
    checked += (s->guard[i] & PF_GUARD_CHECKED) != 0;
  }
  printf("%s_sobol_1000_wall_s %.3f s (%zu sims incl. %zu bootstrap replicates, %zu failed, %d threads, %.0f sims/s; "
         "accuracy guard: %zu refined, %zu checked, %zu warned)\n",
         name, dt, s->nrun, o.n_boot, s->nfailed, s->nthreads_used, s->nrun / dt, refined, checked, s->nwarned);
  pf_study_destroy(s);
  pf_run_free(&run);
  return 0;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: bench_sens DATASETS_DIR [n_sims]\n");
    return 2;
  }
  const size_t n = argc > 2 ? (size_t)atol(argv[2]) : 400;
  FILE *la = fopen("/proc/loadavg", "r"); /* other load on the machine skews the 2-thread figures */
  char buf[128] = "";
  if (la) {
    if (!fgets(buf, sizeof buf, la)) buf[0] = '\0';
    fclose(la);
  }
  printf("# cores %d, load average before the run: %s", pf_ncores(), buf[0] ? buf : "n/a\n");
  int rc = bench_input(argv[1], "paper_free_motion", n);
  rc |= bench_input(argv[1], "steps", n);
  rc |= bench_sobol(argv[1], "paper_free_motion");
  rc |= bench_sobol(argv[1], "steps");
  return rc;
}
