/*
 * test_csv.c: reading run CSV files (libcsv) with FILE:LINE:COLUMN errors, meta comments,
 * BOM/CRLF/quotes, alpha1_deg conversion; writing traces (shortest exact numbers, NaN
 * refusal leaving no file); the atomic writer. Temp files live in the working directory.
 */
#include "pf_random.h"
#include "../pf_test.h"
#include "pf_math.h"
#include "pf_model.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void write_file(const char *path, const char *text, size_t n) {
  FILE *f = fopen(path, "wb");
  CHECK(f != NULL);
  if (!f) return;
  CHECK(fwrite(text, 1, n, f) == n);
  fclose(f);
}

/* Reads text as "run.csv" and expects status st and needle in the message. */
static void expect_error_n(const char *text, size_t n, pf_status st, const char *needle) {
  pf_run_data r;
  pf_error err;
  pf_clearerr(&err);
  write_file("run.csv", text, n);
  pf_status rc = pf_run_read("run.csv", &r, &err);
  if (rc != st) fprintf(stderr, "status %d, message: %s\n", rc, err.msg);
  CHECK(rc == st);
  CHECK(err.status == st);
  CHECK_STR_CONTAINS(err.msg, needle);
  CHECK(r.n == 0 && r.time_s == NULL && r.alpha1_rad == NULL);
  pf_run_free(&r);
  unlink("run.csv");
}
#define expect_error(text, st, needle) expect_error_n(text, strlen(text), st, needle)

static void test_read_ok(void) {
  pf_run_data r;
  pf_error err;
  const char *t1 = "time_s,alpha1_rad,force_N,extra\n"
                   "0,0.25,1.5,abc\n"
                   "0.001,0.26,-2e-3,\n"
                   "0.002,0.27,3,x\n";
  write_file("ok.csv", t1, strlen(t1));
  int st = pf_run_read("ok.csv", &r, &err);
  CHECK(st == PF_OK);
  if (st) fprintf(stderr, "%s\n", err.msg);
  CHECK(r.n == 3);
  CHECK(r.time_s && r.time_s[1] == 0.001 && r.alpha1_rad[2] == 0.27);
  CHECK(r.force_N && r.force_N[1] == -2e-3);
  CHECK(r.vref_V == NULL && r.pmu_Pa == NULL && r.p1_Pa == NULL);
  CHECK(r.nmeta == 0 && pf_run_meta(&r, "x") == NULL);
  CHECK(strcmp(r.path, "ok.csv") == 0);
  pf_run_free(&r);
  CHECK(r.n == 0 && r.time_s == NULL);
  pf_run_free(&r); /* twice is fine */
  unlink("ok.csv");

  /* BOM, CRLF, meta comments, blank lines, quoted fields (header and data, with a comma
   * inside an ignored column), spaces around cells, comments after the header, degrees */
  const char *t2 = "\xEF\xBB\xBF# source = bench rig 2\r\n"
                   "#   input=steps   \r\n"
                   "# not a key value comment\r\n"
                   "\r\n"
                   " \"time_s\" , \"alpha1_deg\",vref_V,\"note\",pmu_Pa,p1_Pa\r\n"
                   "0, 90 ,1,\"a, b\",100,200\r\n"
                   "# a comment between rows\r\n"
                   "\r\n"
                   "\"0.5\",\"180\",2,\"multi\r\nline\",101,201\r\n"
                   "1,45,3,,102,202"; /* no final newline */
  write_file("ok2.csv", t2, strlen(t2));
  st = pf_run_read("ok2.csv", &r, &err);
  CHECK(st == PF_OK);
  if (st) fprintf(stderr, "%s\n", err.msg);
  CHECK(r.n == 3);
  if (r.n == 3) {
    CHECK(r.time_s[0] == 0 && r.time_s[1] == 0.5 && r.time_s[2] == 1);
    CHECK(r.alpha1_rad[0] == 90 * PF_PI / 180);
    CHECK_NEAR(r.alpha1_rad[1], PF_PI, 1e-15);
    CHECK(r.vref_V && r.vref_V[2] == 3);
    CHECK(r.pmu_Pa && r.pmu_Pa[1] == 101 && r.p1_Pa && r.p1_Pa[2] == 202);
    CHECK(r.force_N == NULL);
  }
  CHECK(r.nmeta == 2);
  CHECK(pf_run_meta(&r, "source") && strcmp(pf_run_meta(&r, "source"), "bench rig 2") == 0);
  CHECK(pf_run_meta(&r, "input") && strcmp(pf_run_meta(&r, "input"), "steps") == 0);
  pf_run_free(&r);
  unlink("ok2.csv");

  /* many rows (growth) and many meta lines: none dropped, none cut (issue 13) */
  FILE *f = fopen("big.csv", "w");
  CHECK(f != NULL);
  if (f) {
    for (int i = 0; i < 40; i++) fprintf(f, "# k%d = %d\n", i, i);
    fprintf(f, "# controller.Kp = 1%*s mV/N\n", 140, "");
    fprintf(f, "alpha1_rad,time_s\n");
    for (int i = 0; i < 5000; i++) fprintf(f, "%.17g,%.17g\n", i * 1e-4, i * 1e-3);
    fclose(f);
  }
  st = pf_run_read("big.csv", &r, &err);
  CHECK(st == PF_OK && r.n == 5000);
  CHECK(r.nmeta == 41);
  CHECK(pf_run_meta(&r, "k3") && strcmp(pf_run_meta(&r, "k3"), "3") == 0);
  CHECK(pf_run_meta(&r, "k39") && strcmp(pf_run_meta(&r, "k39"), "39") == 0);
  {
    const char *kp = pf_run_meta(&r, "controller.Kp"); /* 1 + 140 blanks + unit, whole */
    CHECK(kp && strlen(kp) == 146 && strcmp(kp + strlen(kp) - 4, "mV/N") == 0);
  }
  if (r.n == 5000) CHECK(r.time_s[4999] == 4999 * 1e-3 && r.alpha1_rad[4999] == 4999 * 1e-4);
  pf_run_free(&r);
  unlink("big.csv");

  /* a quoted cell spanning lines may hold blank and '#' lines; line numbers stay physical */
  const char *t3 = "time_s,alpha1_rad,note\n0,1,\"a\n\n# not a comment\"\n1,2,z\n2,x,z\n";
  write_file("ok3.csv", t3, strlen(t3));
  CHECK(pf_run_read("ok3.csv", &r, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "ok3.csv:6:2: 'x' is not a number (column alpha1_rad)");
  unlink("ok3.csv");

  /* a zeroed struct can be freed */
  pf_run_data z;
  memset(&z, 0, sizeof z);
  pf_run_free(&z);
  pf_run_free(NULL);
}

static void test_read_errors(void) {
  expect_error("", PF_ERR_PARSE,
               "run.csv: empty file, expected a header row with time_s and alpha1_rad or alpha1_deg");
  expect_error("\xEF\xBB\xBF", PF_ERR_PARSE, "run.csv: empty file");
  expect_error("\n\r\n  \n", PF_ERR_PARSE, "run.csv: empty file");
  expect_error("# only = comments\n", PF_ERR_PARSE, "run.csv: no header row (only comments)");
  expect_error("# c\nalpha1_rad,force_N\n0,1\n1,2\n", PF_ERR_PARSE,
               "run.csv:2: missing column 'time_s' or 'time_ms' (header has: alpha1_rad, force_N)");
  expect_error("time_s,alpha1\n0,1\n1,2\n", PF_ERR_PARSE,
               "run.csv:1: missing column 'alpha1_rad' or 'alpha1_deg' (header has: time_s, alpha1)");
  expect_error("time_s,alpha1_rad,alpha1_deg\n0,1,2\n1,2,3\n", PF_ERR_PARSE,
               "run.csv:1: both alpha1_rad (column 2) and alpha1_deg (column 3) are present");
  expect_error("time_s,alpha1_rad,time_s\n0,1,2\n1,2,3\n", PF_ERR_PARSE,
               "run.csv:1:3: column 'time_s' appears twice (also column 1)");
  expect_error("time_s,alpha1_deg\n0,1\n0.001,2\n0.002,2\n0.003,abc\n", PF_ERR_PARSE,
               "run.csv:5:2: 'abc' is not a number (column alpha1_deg)");
  expect_error("time_s,alpha1_deg\n0,1\n0.001,2x\n", PF_ERR_PARSE,
               "run.csv:3:2: '2x' is not a number (column alpha1_deg)");
  expect_error("time_s,alpha1_deg\n0,1\n0.001,\n", PF_ERR_PARSE,
               "run.csv:3:2: empty cell in column alpha1_deg");
  expect_error("time_s,alpha1_rad,force_N\n0,1,2\n1,1,nan\n", PF_ERR_NONFINITE,
               "run.csv:3:3: non-finite value 'nan' in column force_N");
  expect_error("time_s,alpha1_rad,force_N\n0,1,2\n1,-inf,3\n", PF_ERR_NONFINITE,
               "run.csv:3:2: non-finite value '-inf' in column alpha1_rad");
  expect_error("time_s,alpha1_rad,force_N\n0,1,2\n1,1e999,3\n", PF_ERR_NONFINITE,
               "run.csv:3:2: non-finite value '1e999' in column alpha1_rad");
  expect_error("# m = 1\ntime_s,alpha1_rad\n0,1\n\n0.001,1\n0.002,1\n\n0.003,1\n0.002,1\n",
               PF_ERR_PARSE,
               "run.csv:9:1: time_s 0.002 is not greater than the previous 0.003 "
               "(time must increase strictly)");
  expect_error("time_s,alpha1_rad\n0,1\n0,1\n", PF_ERR_PARSE,
               "run.csv:3:1: time_s 0 is not greater than the previous 0");
  expect_error("time_s,alpha1_rad\n0,1\n", PF_ERR_PARSE, "run.csv:2: 1 data row, need at least 2");
  expect_error("time_s,alpha1_rad\n", PF_ERR_PARSE, "run.csv:1: 0 data rows, need at least 2");
  expect_error("time_s,alpha1_rad,force_N\n0,1,2\n1,2\n2,3,4\n", PF_ERR_PARSE,
               "run.csv:3:3: row has 2 fields but the header has 3 (no value for column force_N)");
  expect_error("time_s,alpha1_rad,note\n0,1,x\n1,2\n", PF_ERR_PARSE,
               "run.csv:3:3: row has 2 fields but the header has 3 (no value for column note)");
  expect_error("time_s,alpha1_rad\n0,1\n1,2,3\n", PF_ERR_PARSE,
               "run.csv:3:3: row has more fields than the header (2)");
  expect_error("time_s,alpha1_rad\n0,1\n1,\"2\n", PF_ERR_PARSE, "run.csv:3: malformed CSV at end of file");
  expect_error("time_s,alpha1_rad\n0,1\n1,2\"x\"\n", PF_ERR_PARSE, "run.csv:3: malformed CSV");
  /* a lone CR ends a line (classic Mac files): messages count the lines an editor shows */
  expect_error("time_s,alpha1_rad\r0,1\r1,x\r", PF_ERR_PARSE, "run.csv:3:2:");
  expect_error("time_s,alpha1_rad\n0,1\r\r1,0.5\r0.5,1\n", PF_ERR_PARSE, "run.csv:5:1:");

  pf_run_data r;
  pf_error err;
  CHECK(pf_run_read("no_such_file.csv", &r, &err) == PF_ERR_IO);
  CHECK_STR_CONTAINS(err.msg, "no_such_file.csv: cannot open: No such file or directory");
  CHECK(r.n == 0 && r.time_s == NULL);
}

/* Number of entries of the working directory whose name starts with prefix. */
static int count_files(const char *prefix) {
  DIR *d = opendir(".");
  int n = 0;
  if (!d) return -1;
  struct dirent *e;
  while ((e = readdir(d)))
    if (strncmp(e->d_name, prefix, strlen(prefix)) == 0) n++;
  closedir(d);
  return n;
}

static int failing_writer(FILE *f, void *user) {
  (void)user;
  fprintf(f, "partial\n");
  return PF_ERR_INTERNAL;
}

/* Header comments: a duplicate key is an error; a NUL byte in a cell is not "0.3". */
static void test_meta_and_nul(void) {
  pf_run_data r;
  pf_error err;
  const char *t = "# K_obj = 8\n# note = a\n# K_obj = 9\ntime_s,alpha1_rad\n0,1\n1,2\n";
  write_file("dup.csv", t, strlen(t));
  CHECK(pf_run_read("dup.csv", &r, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "dup.csv:3: header comment 'K_obj' given twice");
  pf_run_free(&r);
  unlink("dup.csv");
  const char t2[] = "time_s,alpha1_rad\n0,0.3\0junk\n1,2\n";
  write_file("nul.csv", t2, sizeof t2 - 1);
  CHECK(pf_run_read("nul.csv", &r, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "nul.csv:2:2: the cell contains a NUL byte");
  pf_run_free(&r);
  /* a row that starts with a NUL is not a blank line to skip (it was dropped silently) */
  const char t2b[] = "time_s,alpha1_rad\n0,0.3\n\0\1,3\n2,0.4\n";
  write_file("nul.csv", t2b, sizeof t2b - 1);
  CHECK(pf_run_read("nul.csv", &r, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "nul.csv:3:1: the cell contains a NUL byte");
  pf_run_free(&r);
  unlink("nul.csv");
  /* alpha1_deg = 1e308 must not overflow to inf: x pi / 180 is computed without it */
  const char t3[] = "time_s,alpha1_deg\n0,1e308\n1,20\n";
  write_file("big_deg.csv", t3, sizeof t3 - 1);
  CHECK(pf_run_read("big_deg.csv", &r, &err) == PF_OK);
  if (r.n == 2) CHECK(isfinite(r.alpha1_rad[0]) && fabs(r.alpha1_rad[0] - 1e308 / 180 * PF_PI) < 1e293);
  pf_run_free(&r);
  unlink("big_deg.csv");
  /* a file name too long for pf_run_data.path is an error, not a silent cut */
  char longname[PF_RUN_PATH_LEN + 10];
  memset(longname, 'a', sizeof longname - 1);
  longname[sizeof longname - 1] = '\0';
  CHECK(pf_run_read(longname, &r, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "file name longer than");
}

/* The public trace is read-only (its cached columns are reused by later runs): a write
 * through pf_sim_trace's view or pf_trace_col does not compile. */
#define PF_IS_CONST_COLUMN(x) _Generic((x), const double *: 1, default: 0)
_Static_assert(PF_IS_CONST_COLUMN(((pf_trace *)0)->time_s) && PF_IS_CONST_COLUMN(((pf_trace *)0)->F_N) &&
                   PF_IS_CONST_COLUMN(((pf_trace *)0)->l5_m) && PF_IS_CONST_COLUMN(((pf_trace *)0)->beta_rad) &&
                   PF_IS_CONST_COLUMN(pf_trace_col((const pf_trace *)0, 0)),
               "pf_trace columns must be const double *");

/* Points the 15 columns of tr at base[c * n], c = 0..14 (n samples each). */
static void bind_trace(pf_trace *tr, double *base, size_t n) {
  memset(tr, 0, sizeof *tr);
  tr->n = n;
  for (int c = 0; c < 15; c++) {
    const double **col[15] = {&tr->time_s, &tr->alpha1_rad, &tr->F_N,   &tr->Fref_N,     &tr->e_N,
                              &tr->vref_V, &tr->p1_Pa,      &tr->pmu_Pa, &tr->Fmu_N,     &tr->Fx_N,
                              &tr->l5_m,   &tr->stroke_m,   &tr->theta1_rad, &tr->theta2_rad, &tr->beta_rad};
    *col[c] = base + (size_t)c * n;
  }
}

static void test_trace_write(void) {
  enum { N = 50 };
  double cols[15][N], extra[N];
  pf_trace tr;
  bind_trace(&tr, cols[0], N);
  for (int c = 0; c < 15; c++) {
    for (int i = 0; i < N; i++) cols[c][i] = (c == 0) ? i * 1e-3 : sin(0.1 * i + c) / (c + 3.0) * 1e3;
  }
  for (int i = 0; i < N; i++) extra[i] = 1.0 / (i + 7);
  CHECK(pf_trace_ncols() == 15);
  const char *want[15] = {"time_s", "alpha1_rad", "F_N",  "Fref_N",   "e_N",        "vref_V",     "p1_Pa",   "pmu_Pa",
                          "Fmu_N",  "Fx_N",       "l5_m", "stroke_m", "theta1_rad", "theta2_rad", "beta_rad"};
  for (int c = 0; c < 15; c++) {
    CHECK(strcmp(pf_trace_colname(c), want[c]) == 0);
    CHECK(pf_trace_col(&tr, c) == cols[c]);
  }
  CHECK(pf_trace_colname(15) == NULL && pf_trace_col(&tr, -1) == NULL);

  const char *names[1] = {"alpha1_deg"};
  const double *ex[1] = {extra};
  pf_error err;
  CHECK(pf_trace_write("trace_out.csv", &tr, 1, names, ex, &err) == PF_OK);
  FILE *f = fopen("trace_out.csv", "r");
  CHECK(f != NULL);
  if (f) {
    char line[8192];
    CHECK(fgets(line, sizeof line, f) != NULL);
    CHECK(strcmp(line, "time_s,alpha1_rad,F_N,Fref_N,e_N,vref_V,p1_Pa,pmu_Pa,Fmu_N,Fx_N,l5_m,"
                       "stroke_m,theta1_rad,theta2_rad,beta_rad,alpha1_deg\n") == 0);
    int rows = 0, exact = 1;
    while (fgets(line, sizeof line, f)) {
      char *s = line, *end;
      for (int c = 0; c < 16; c++) {
        double v = strtod(s, &end);
        double w = c < 15 ? cols[c][rows] : extra[rows];
        if (memcmp(&v, &w, sizeof v) != 0) exact = 0;
        s = end + 1;
      }
      rows++;
    }
    CHECK(rows == N);
    CHECK(exact);
    fclose(f);
  }
  /* the file reads back as a run (time_s and alpha1_rad; extra alpha1_deg would clash) */
  pf_run_data r;
  CHECK(pf_trace_write("trace_out.csv", &tr, 0, NULL, NULL, &err) == PF_OK);
  CHECK(pf_run_read("trace_out.csv", &r, &err) == PF_OK && r.n == N);
  if (r.n == N) CHECK(r.alpha1_rad[17] == cols[1][17] && r.vref_V && r.vref_V[3] == cols[5][3]);
  pf_run_free(&r);
  unlink("trace_out.csv");

  /* NaN refused, row and column named, no file and no temp file left */
  cols[2][17] = NAN;
  CHECK(pf_trace_write("trace_nan.csv", &tr, 0, NULL, NULL, &err) == PF_ERR_NONFINITE);
  CHECK_STR_CONTAINS(err.msg, "trace_nan.csv: non-finite value nan in column F_N at row 18");
  CHECK(access("trace_nan.csv", F_OK) != 0);
  cols[2][17] = 0;
  extra[3] = INFINITY;
  CHECK(pf_trace_write("trace_nan.csv", &tr, 1, names, ex, &err) == PF_ERR_NONFINITE);
  CHECK_STR_CONTAINS(err.msg, "in column alpha1_deg at row 4");
  CHECK(access("trace_nan.csv", F_OK) != 0);
  CHECK(count_files("trace_nan.csv") == 0);

  /* atomic writer: failures leave neither the file nor a temp file */
  CHECK(pf_write_atomic("atomic_out.txt", failing_writer, NULL, &err) == PF_ERR_INTERNAL);
  CHECK_STR_CONTAINS(err.msg, "atomic_out.txt: writing failed");
  CHECK(count_files("atomic_out.txt") == 0);
  CHECK(pf_trace_write("no_such_dir/t.csv", &tr, 0, NULL, NULL, &err) == PF_ERR_IO);
  CHECK_STR_CONTAINS(err.msg, "no_such_dir/t.csv: cannot be created: the directory 'no_such_dir' does not exist");
  /* an existing file is replaced only on success */
  write_file("atomic_keep.csv", "old\n", 4);
  cols[0][5] = NAN;
  CHECK(pf_trace_write("atomic_keep.csv", &tr, 0, NULL, NULL, &err) == PF_ERR_NONFINITE);
  CHECK(pf_write_atomic("atomic_keep.csv", failing_writer, NULL, &err) == PF_ERR_INTERNAL);
  f = fopen("atomic_keep.csv", "r");
  char buf[16] = "";
  if (f) {
    CHECK(fgets(buf, sizeof buf, f) != NULL);
    fclose(f);
  }
  CHECK(strcmp(buf, "old\n") == 0);
  CHECK(count_files("atomic_keep.csv") == 1);
  unlink("atomic_keep.csv");
}

/* Shortest round-trip numbers: the first of %.15g, %.16g, %.17g that reads back exactly. */
static void test_shortest(void) {
  char b[32];
  CHECK(pf_format_double(0.28, b, sizeof b) == 4 && strcmp(b, "0.28") == 0);
  CHECK(pf_format_double(0.003, b, sizeof b) && strcmp(b, "0.003") == 0);
  CHECK(pf_format_double(0.1 + 0.2, b, sizeof b) && strcmp(b, "0.30000000000000004") == 0);
  CHECK(pf_format_double(-0.0, b, sizeof b) && strcmp(b, "-0") == 0);
  CHECK(pf_format_double(NAN, b, sizeof b) == 0 && b[0] == '\0');
  CHECK(pf_format_double(INFINITY, b, sizeof b) == 0 && b[0] == '\0');
  CHECK(pf_format_double(1.0 / 3, b, 4) == 0 && b[0] == '\0'); /* too small a buffer */
  /* random doubles of every magnitude: exact, and no longer than needed */
  pf_rng r;
  pf_rng_seed(&r, 1, 0); /* the project's one generator */
  int bad = 0, shorter = 0;
  for (int i = 0; i < 20000; i++) {
    const unsigned long long x = pf_rng_next(&r);
    double v;
    if (i % 2) {
      v = ((double)(x >> 11) / 9007199254740992.0 - 0.5) * pow(10.0, (double)(int)(x % 40) - 20);
    } else {
      unsigned long long bits = x & 0x7fefffffffffffffULL; /* finite */
      memcpy(&v, &bits, sizeof v);
    }
    const int n = pf_format_double(v, b, sizeof b);
    if (n <= 0 || strtod(b, NULL) != v) bad++;
    char c15[32];
    snprintf(c15, sizeof c15, "%.15g", v);
    if (strtod(c15, NULL) == v && strcmp(c15, b) != 0) bad++; /* %.15g suffices: must be used */
    shorter += strlen(b) < 24;
  }
  CHECK(bad == 0);
  CHECK(shorter > 0);
  /* display values: the conversion's last-place noise goes, nothing else changes */
  CHECK(pf_format_display(PF_DEG2RAD(15.0) / PF_RAD_PER_DEG, 4, b, sizeof b) == 2 && strcmp(b, "15") == 0);
  CHECK(pf_format_display(0.0553 / 1e-3, 4, b, sizeof b) && strcmp(b, "55.3") == 0);
  CHECK(pf_format_display(0.1 + 0.2, 4, b, sizeof b) && strcmp(b, "0.3") == 0); /* 1 ulp off */
  CHECK(pf_format_display(0.1 + 0.2, 0, b, sizeof b) && strcmp(b, "0.30000000000000004") == 0);
  CHECK(pf_format_display(1.0 / 3, 4, b, sizeof b) && strtod(b, NULL) == 1.0 / 3); /* no shorter one */
  CHECK(pf_format_display(14.99999999999, 4, b, sizeof b) && strcmp(b, "14.99999999999") == 0);
  CHECK(pf_format_display(NAN, 4, b, sizeof b) == 0 && b[0] == '\0');
  /* a trace file holds the short forms */
  enum { N = 3 };
  double c[15][N];
  pf_trace tr;
  bind_trace(&tr, c[0], N);
  for (int k = 0; k < 15; k++) {
    for (int i = 0; i < N; i++) c[k][i] = k == 0 ? i * 0.001 : 0.28;
  }
  pf_error err;
  CHECK(pf_trace_write("trace_short.csv", &tr, 0, NULL, NULL, &err) == PF_OK);
  FILE *f = fopen("trace_short.csv", "r");
  char line[1024] = "";
  if (f) {
    CHECK(fgets(line, sizeof line, f) && fgets(line, sizeof line, f) && fgets(line, sizeof line, f));
    fclose(f);
  }
  CHECK(strncmp(line, "0.001,0.28,0.28,", 16) == 0);
  unlink("trace_short.csv");
}

/* time_ms is read into time_s (x 1e-3); ';'-separated files are told to use commas. */
static void test_time_ms_and_semicolons(void) {
  pf_run_data r;
  pf_error err;
  const char *t = "alpha1_deg,time_ms\n10,0\n11,1.5\n12,3\n";
  write_file("ms.csv", t, strlen(t));
  int st = pf_run_read("ms.csv", &r, &err);
  CHECK(st == PF_OK);
  if (st) fprintf(stderr, "%s\n", err.msg);
  CHECK(r.n == 3 && r.time_s && r.time_s[1] == 1.5e-3 && r.time_s[2] == 3e-3);
  pf_run_free(&r);
  unlink("ms.csv");
  expect_error("time_ms,alpha1_rad\n0,1\n2,2\n2,3\n", PF_ERR_PARSE,
               "run.csv:4:1: time_ms 2 is not greater than the previous 2");
  expect_error("time_ms,alpha1_rad\n0,1\n,2\n", PF_ERR_PARSE,
               "run.csv:3:1: empty cell in column time_ms");
  expect_error("time_s,alpha1_rad,time_ms\n0,1,0\n1,2,1\n", PF_ERR_PARSE,
               "run.csv:1:3: both time_s and time_ms are present (also column 1); keep one");
  expect_error("time_s;alpha1_rad\n0;0,1\n1;0,2\n", PF_ERR_PARSE,
               "run.csv:1: the header is separated by ';' (header: time_s;alpha1_rad); use commas");
}

/* Reads text as "map.csv" with mapping cols; expects status st and needle in the message
 * (st == PF_OK: no needle, the run is returned in *r). */
static int read_mapped(const char *text, const char *cols, pf_run_data *r, pf_error *err) {
  write_file("map.csv", text, strlen(text));
  pf_clearerr(err);
  const int st = pf_run_read_columns("map.csv", cols, r, err);
  unlink("map.csv");
  return st;
}

static void expect_map_error(const char *text, const char *cols, int st, const char *needle) {
  pf_run_data r;
  pf_error err;
  const int rc = read_mapped(text, cols, &r, &err);
  if (rc != st) fprintf(stderr, "status %d, message: %s\n", rc, err.msg);
  CHECK(rc == st);
  CHECK_STR_CONTAINS(err.msg, needle);
  CHECK(r.n == 0 && r.time_s == NULL);
  pf_run_free(&r);
}

/* The column mapping: the mapped columns are read (ms and deg converted as their own
 * spellings), a column carrying our name is ignored once the quantity is mapped, and each
 * kind of mistake gets its own message (the header's columns listed when one is missing). */
static void test_columns(void) {
  pf_run_data r, ref;
  pf_error err;
  const char *plain = "time_s,alpha1_rad,force_N\n0,0.25,1.5\n0.003,0.26,2\n";
  const char *other = "t, angle ,Force,force_N\n0,0.25,1.5,99\n3,0.26,2,98\n";
  CHECK(read_mapped(plain, NULL, &ref, &err) == PF_OK);
  int st = read_mapped(other, " time_ms = t,alpha1_rad=angle,force_N=Force", &r, &err);
  if (st) fprintf(stderr, "%s\n", err.msg);
  CHECK(st == PF_OK && r.n == 2 && ref.n == 2);
  if (st == PF_OK && r.n == 2 && ref.n == 2)
    for (size_t i = 0; i < 2; i++) {
      CHECK(r.time_s[i] == ref.time_s[i]); /* 3 ms == 0.003 s exactly */
      CHECK(r.alpha1_rad[i] == ref.alpha1_rad[i]);
      CHECK(r.force_N[i] == ref.force_N[i]); /* Force, not the stale force_N column */
    }
  pf_run_free(&r);
  pf_run_free(&ref);
  /* alpha1_deg=NAME converts; the file's own alpha1_rad is then ignored */
  CHECK(read_mapped("time_s,alpha1_rad,a\n0,7,90\n1,7,180\n", "alpha1_deg=a", &r, &err) == PF_OK);
  CHECK(r.n == 2 && fabs(r.alpha1_rad[1] - PF_PI) < 1e-15);
  pf_run_free(&r);
  /* NULL and "" are no mapping */
  CHECK(read_mapped(plain, "", &r, &err) == PF_OK && r.n == 2);
  pf_run_free(&r);

  expect_map_error(other, "force_N=Force", PF_ERR_PARSE,
                   "map.csv:1: missing column 'time_s' or 'time_ms' (header has: t, angle, Force, "
                   "force_N); another column can be mapped to it");
  expect_map_error(plain, "force_N=Kraft", PF_ERR_PARSE,
                   "map.csv:1: no column 'Kraft' (mapped to force_N by the column mapping "
                   "force_N=Kraft; header has: time_s, alpha1_rad, force_N)");
  expect_map_error(plain, "force_N=alpha1_rad", PF_ERR_PARSE,
                   "map.csv:1:2: column 'alpha1_rad' would be read both as alpha1_rad and as force_N");
  expect_map_error("time_s,alpha1_rad,F\n0,1,x\n1,2,3\n", "force_N=F", PF_ERR_PARSE,
                   "map.csv:2:3: 'x' is not a number (column F)");
  expect_map_error(plain, "forceN=Force", PF_ERR_INVALID, "unknown column 'forceN' (one of time_s, time_ms,");
  expect_map_error(plain, "force_N", PF_ERR_INVALID, "column mapping 'force_N': expected OURS=THEIRS");
  expect_map_error(plain, "force_N= ", PF_ERR_INVALID, "column mapping force_N=: no file column named");
  expect_map_error(plain, "time_s=a,time_ms=b", PF_ERR_INVALID, "time_ms is mapped twice (time_s=a and time_ms=b)");
  expect_map_error(plain, "alpha1_rad=a,alpha1_deg=b", PF_ERR_INVALID, "alpha1_deg is mapped twice");
  expect_map_error(plain, "force_N=a,pmu_Pa=a", PF_ERR_INVALID, "file column 'a' is mapped to both force_N and pmu_Pa");
  /* a bad mapping is refused before the file is opened */
  CHECK(pf_run_read_columns("no_such_file.csv", "x=y", &r, &err) == PF_ERR_INVALID);
  pf_run_free(&r);
  CHECK(pf_run_columns_check("force_N=Force,time_ms=t", &err) == PF_OK);
  CHECK(pf_run_columns_check(NULL, &err) == PF_OK);
  CHECK(pf_run_columns_check("force_N=a,force_N=b", &err) == PF_ERR_INVALID);
}

/* The table reader (finger sets, path points): rows keep their physical line, a lone CR
 * ends a line, and messages carry no stray format residue. */
static void test_table(void) {
  const char *t1 = "name,x_mm\r\"a\",1\r\r b ,2\n# c\nc,3\r\n";
  write_file("table.csv", t1, strlen(t1));
  pf_csv_table t;
  pf_error err;
  CHECK(pf_csv_table_read("table.csv", &t, &err) == PF_OK);
  CHECK(t.ncol == 2 && t.nrow == 3);
  if (t.nrow == 3) {
    CHECK(t.line[0] == 2 && t.line[1] == 4 && t.line[2] == 6);
    CHECK(strcmp(pf_csv_table_cell(&t, 1, 0), "b") == 0);
    double v = 0;
    CHECK(pf_csv_table_number(&t, 2, 1, &v, &err) == PF_OK && v == 3);
  }
  pf_csv_table_free(&t);
  /* a line that starts with a NUL is not blank: an error, not a row dropped silently */
  const char t1b[] = "name,x_mm\na,1\n\0\1,5\nb,2\n";
  write_file("table.csv", t1b, sizeof t1b - 1);
  CHECK(pf_csv_table_read("table.csv", &t, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "table.csv:3:1: the cell contains a NUL byte");
  pf_csv_table_free(&t);
  const char *t2 = "name,x_mm\na,1\nb,2\"x\"\n";
  write_file("table.csv", t2, strlen(t2));
  CHECK(pf_csv_table_read("table.csv", &t, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "table.csv:3:");
  const size_t n = strlen(err.msg);
  CHECK(n > 0 && err.msg[n - 1] == ')'); /* "(...)", not "(...)0" */
  pf_csv_table_free(&t);
  const char *t3 = "name,x_mm\na,1\nb,\"2\n";
  write_file("table.csv", t3, strlen(t3));
  CHECK(pf_csv_table_read("table.csv", &t, &err) == PF_ERR_PARSE);
  CHECK_STR_CONTAINS(err.msg, "unterminated quote?)");
  CHECK(strstr(err.msg, "?)0") == NULL);
  pf_csv_table_free(&t);
  unlink("table.csv");
}

int main(void) {
  test_columns();
  test_time_ms_and_semicolons();
  test_shortest();
  test_meta_and_nul();
  test_read_ok();
  test_read_errors();
  test_trace_write();
  test_table();
  PF_TEST_END();
}
