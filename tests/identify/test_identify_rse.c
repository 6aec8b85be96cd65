/*
 * test_identify_rse.c: the relative standard error of an estimate near 0. On a rig-like
 * recording with b = 0.15 (the stress harness's row b0.15, seed 1, recording 10: fitted
 * from the harness's start) flow.b is driven to its lower bound near 0 with an s.e. of
 * about 0.09, and se / |b| read 5.48e+04 % on stdout and in the report, a number that says
 * only that b is small. Now (id_text.c: id_rse_shown) the relative s.e. is "n/a" where the
 * estimate is within one s.e. of 0, and the absolute s.e. is said instead:
 *   - stdout (pf_id_summary_text): b's rel_se_% cell is n/a with a note, E's is a number,
 *     no percentage of 1e3 or more anywhere, the not-determined line and the verdict give
 *     the s.e. against the estimate;
 *   - the report (pf_id_write_report): the same cell n/a, the note, the verdict cell;
 *   - the fit's table read back for a design prior (pf_id_read_covariance): the other
 *     parameters still read, b refused with a message that says why;
 *   - id_rse_cell / id_rse_shown on hand-made values (at one s.e., NaN).
 */
#include "pf_identify.h"
#include "id_internal.h" /* id_rse_cell, id_rse_shown */
#include "pf_math.h"
#include "rig_recording.h"
#include "../pf_test.h"

#include <gsl/gsl_errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void steps035(gsl_rng *rng, const double *t, size_t n, double *a) { rig_steps(rng, t, n, 0.35, a); }

/* The line of text starting with name (after blanks), NULL if none; its length in *len. */
static const char *line_of(const char *text, const char *name, size_t *len) {
  for (const char *l = text; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : NULL) {
    const char *s = l + strspn(l, " ");
    if (!strncmp(s, name, strlen(name)) && s[strlen(name)] == ' ') {
      *len = strcspn(l, "\n");
      return l;
    }
  }
  return NULL;
}

/* Whether some "NUMBER %" in text has NUMBER >= 1000 (the old 5.48e+04 %). */
static int huge_percent(const char *text) {
  for (const char *p = strchr(text, '%'); p; p = strchr(p + 1, '%')) {
    const char *q = p;
    while (q > text && q[-1] == ' ') q--;
    const char *b = q;
    while (b > text && (strchr("0123456789.e+-", b[-1]))) b--;
    if (b < q && atof(b) >= 1000) return 1;
  }
  return 0;
}

static void hand_made(void) {
  pf_id_result *res = calloc(1, sizeof *res);
  if (!res) return;
  res->n = 3;
  res->idx[0] = res->idx[1] = res->idx[2] = pf_param_index("flow.b");
  const double v[3] = {0.3, 1e-4, 0.2}, se[3] = {0.03, 0.08, 0.2};
  for (int j = 0; j < 3; j++) res->value[j] = v[j], res->se[j] = se[j], res->rse[j] = se[j] / v[j];
  res->se[2] = 0.2 * (1 + 1e-15); /* just over one s.e. from 0 */
  char buf[64];
  CHECK(id_rse_shown(res, 0) && !strcmp(id_rse_cell(res, 0, 1, buf, sizeof buf), "10 %"));
  CHECK(!id_rse_shown(res, 1) && !strcmp(id_rse_cell(res, 1, 1, buf, sizeof buf), "n/a"));
  CHECK(!id_rse_shown(res, 2));
  res->se[2] = 0.2; /* exactly one s.e.: shown */
  CHECK(id_rse_shown(res, 2) && !strcmp(id_rse_cell(res, 2, 0, buf, sizeof buf), "100"));
  res->se[0] = res->rse[0] = NAN; /* no covariance */
  CHECK(!strcmp(id_rse_cell(res, 0, 0, buf, sizeof buf), "n/a"));
  char w[160];
  id_rse_words(res, 1, 0.5, w, sizeof w);
  CHECK_STR_CONTAINS(w, "s.e. 0.08 against an estimate of 0.0001: within one s.e. of 0");
  res->value[1] = 0.1;
  res->rse[1] = 0.8;
  id_rse_words(res, 1, 0.5, w, sizeof w);
  CHECK_STR_CONTAINS(w, "rel. s.e. 80 % > 50 %");
  free(res);
}

int main(void) {
  gsl_set_error_handler_off();
  hand_made();

  /* bench/coverage_identify b0.15 20 1: recording 10, its start */
  pf_params truth;
  rig_truth_params(&truth);
  truth.flow.b = 0.15;
  pf_run_data d;
  if (rig_recording(&truth, steps035, 2, 0.09, 1000 + 10, "b0.15", &d)) {
    CHECK(0);
    PF_TEST_END();
  }
  pf_params start = truth;
  gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
  gsl_rng_set(rng, 7919 + 10);
  rig_start_off(rng, &start);
  gsl_rng_free(rng);
  pf_id_result *res = malloc(sizeof *res);
  pf_error err;
  pf_id_options o;
  pf_id_default_options(&o);
  if (!res || rig_fit_opt(&d, &start, 0.09, &o, res, &err) != PF_OK) {
    CHECK(0);
    PF_TEST_END();
  }
  const int jb = 5;
  CHECK(!strcmp(pf_param_info(res->idx[jb])->name, "flow.b"));
  fprintf(stderr, "flow.b = %.4g +- %.3g (se/|b| = %.3g %%)\n", res->value[jb], res->se[jb], 100 * res->rse[jb]);
  CHECK(res->cov_ok && isfinite(res->se[jb]) && fabs(res->value[jb]) < res->se[jb]); /* the case */
  CHECK(res->flags[jb] & PF_ID_FLAG_RSE);

  /* stdout */
  pf_id_run run;
  memset(&run, 0, sizeof run);
  run.data = &d;
  run.params = start;
  static char text[1 << 16];
  pf_id_summary_text(res, &run, 1, text, sizeof text);
  size_t len;
  const char *lb = line_of(text, "flow.b", &len), *le = line_of(text, "muscle.E", &len);
  CHECK(lb && le);
  if (lb && le) {
    char row[512];
    snprintf(row, sizeof row, "%.*s", (int)strcspn(lb, "\n"), lb);
    CHECK_STR_CONTAINS(row, " n/a ");
    snprintf(row, sizeof row, "%.*s", (int)strcspn(le, "\n"), le);
    CHECK(!strstr(row, "n/a"));
  }
  CHECK_STR_CONTAINS(text, "rel_se_% n/a: the estimate is within one s.e. of 0");
  CHECK_STR_CONTAINS(text, "(flow.b: s.e. ");
  CHECK_STR_CONTAINS(text, "(the other combination not at all: b is within one s.e. of 0)");
  CHECK_STR_CONTAINS(text, "flow.b is not determined by these data (its estimate is within one s.e. of 0)");
  CHECK_STR_CONTAINS(text, ": within one s.e. of 0)");
  CHECK_STR_CONTAINS(res->verdict_msg, "flow.b is not determined (s.e. ");
  CHECK(!huge_percent(text));
  CHECK(!huge_percent(res->verdict_msg));
  if (huge_percent(text)) fprintf(stderr, "%s\n", text);

  /* the report */
  char dir[512];
  if (pf_test_scratch_dir("rse", dir, sizeof dir)) {
    pf_id_report_input in;
    memset(&in, 0, sizeof in);
    in.runs = &run;
    in.nruns = 1;
    in.opt = &o;
    CHECK(pf_id_write_report(dir, &in, res, &err) == PF_OK);
    char path[600];
    snprintf(path, sizeof path, "%s/report.md", dir);
    char *rep = pf_test_slurp(path);
    CHECK(rep != NULL);
    if (rep) {
      const char *row = strstr(rep, "| flow.b ");
      CHECK(row != NULL);
      if (row) {
        char r2[1024];
        snprintf(r2, sizeof r2, "%.*s", (int)strcspn(row, "\n"), row);
        CHECK_STR_CONTAINS(r2, "| n/a ");
        CHECK_STR_CONTAINS(r2, "NOT determined (within one s.e. of 0)");
      }
      CHECK_STR_CONTAINS(rep, "rel. s.e. n/a: the estimate is within one standard error of 0");
      CHECK(!huge_percent(rep));
      free(rep);
    }
    /* the table read back as a design prior: a header of '#' lines as identify --out writes */
    snprintf(path, sizeof path, "%s/fitted.ini", dir);
    FILE *f = fopen(path, "w");
    CHECK(f != NULL);
    if (f) {
      for (const char *l = text; *l; l += strcspn(l, "\n") + (l[strcspn(l, "\n")] == '\n'))
        fprintf(f, "# %.*s\n", (int)strcspn(l, "\n"), l);
      fprintf(f, "[muscle]\nE = 1\n");
      fclose(f);
      pf_id_spec spec;
      double logcov[PF_ID_MAXP * PF_ID_MAXP];
      CHECK(pf_id_spec_init(&spec, "E,n_i", &start, &err) == PF_OK);
      CHECK(pf_id_read_covariance(path, &spec, logcov, &err) == PF_OK);
      CHECK_NEAR(sqrt(logcov[0]), res->rse[0], 5e-3 * res->rse[0]); /* %.3g in the table */
      CHECK(pf_id_spec_init(&spec, "E,b", &start, &err) == PF_OK);
      CHECK(pf_id_read_covariance(path, &spec, logcov, &err) == PF_ERR_PARSE);
      CHECK_STR_CONTAINS(err.msg, "flow.b has no finite relative standard error (n/a there: its estimate is within one s.e. of 0");
    }
    if (getenv("PF_KEEP")) fprintf(stderr, "kept %s\n", dir); else pf_test_rm_rf(dir);
  }
  free(res);
  pf_run_free(&d);
  PF_TEST_END();
}
