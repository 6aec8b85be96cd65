/*
 * test_outset.c: the output transaction (status/pf_file.h) on the spellings of one name:
 * an output directory "rep", "rep/" and "./rep" is one directory (a second registration
 * is refused, whichever comes first, and "rep/" commits like "rep"); an output file and an
 * output directory of one name are refused in either order; an output file name ending
 * in '/' is refused with the reason. The spelling helpers: pf_path_tidy and
 * pf_path_join ("rep//" + "report.md" is "rep/report.md"), and pf_outset_unstage, which
 * makes a message about a stage (temp file, staging directory) name the output as given.
 * Runs in a private scratch directory.
 */
#include "pf_file.h"
#include "pf_test.h"

#include <errno.h>

static int exists_file(const char *p) {
  struct stat st;
  return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

static void write_stage(const char *stage, const char *name) {
  char p[4096];
  snprintf(p, sizeof p, "%s/%s", stage, name);
  FILE *f = fopen(p, "w");
  CHECK(f != NULL);
  if (f) fputs("x\n", f), fclose(f);
}

/* Registers a then b (each "d:NAME" a directory or "f:NAME" a file); the second must be
 * refused (PF_ERR_INVALID; PF_ERR_IO for a file name where a directory exists) with `why`
 * in the message. */
static void refused_pair(const char *a, const char *b, const char *why) {
  pf_error err;
  pf_outset *os = pf_outset_create(&err);
  const char *st = NULL;
  const int ra = a[0] == 'd' ? pf_outset_dir(os, a + 2, &st, &err) : pf_outset_file(os, a + 2, &st, &err);
  CHECK(ra == PF_OK);
  const int rb = b[0] == 'd' ? pf_outset_dir(os, b + 2, &st, &err) : pf_outset_file(os, b + 2, &st, &err);
  if (rb == PF_OK) fprintf(stderr, "%s then %s: accepted\n", a, b);
  CHECK(rb == PF_ERR_INVALID || (rb == PF_ERR_IO && strstr(why, "is a directory")));
  if (rb != PF_OK) CHECK_STR_CONTAINS(err.msg, why);
  pf_outset_destroy(os);
}

static void tidy_is(const char *in, const char *want) {
  char b[256];
  snprintf(b, sizeof b, "%s", in);
  pf_path_tidy(b);
  if (strcmp(b, want)) fprintf(stderr, "pf_path_tidy('%s') = '%s', expected '%s'\n", in, b, want);
  CHECK(strcmp(b, want) == 0);
}

static void join_is(const char *dir, const char *name, const char *want) {
  char *j = pf_path_join(dir, name);
  CHECK(j != NULL);
  if (j && strcmp(j, want)) fprintf(stderr, "pf_path_join('%s', '%s') = '%s', expected '%s'\n", dir, name, j, want);
  CHECK(j && strcmp(j, want) == 0);
  free(j);
}

static void test_spelling(void) {
  tidy_is("rep", "rep");
  tidy_is("rep/", "rep");
  tidy_is("rep//", "rep");
  tidy_is("./rep", "./rep");
  tidy_is("./rep/./", "./rep");
  tidy_is("a//b///c", "a/b/c");
  tidy_is("a/./b/.", "a/b");
  tidy_is("a/../b", "a/../b"); /* ".." depends on links: kept */
  tidy_is("a/.b/..c", "a/.b/..c");
  tidy_is("/", "/");
  tidy_is("//", "/");
  tidy_is("/./", "/");
  tidy_is(".", ".");
  tidy_is("./", ".");
  tidy_is("", "");
  join_is("rep/", "report.md", "rep/report.md");
  join_is("rep//", "report.md", "rep/report.md");
  join_is("./rep", "report.md", "./rep/report.md");
  join_is("/", "x", "/x");
  join_is("", "x.csv", "x.csv");
  CHECK(pf_path_tidy(NULL) == NULL);

  /* a message about the stages names the outputs as given, tidied */
  pf_error err;
  pf_outset *os = pf_outset_create(&err);
  const char *sd = NULL, *sf = NULL;
  CHECK(pf_outset_dir(os, "urep//", &sd, &err) == PF_OK);
  CHECK(pf_outset_file(os, "u.csv", &sf, &err) == PF_OK);
  char msg[512];
  snprintf(msg, sizeof msg, "%s/report.md: cannot write: No space left on device; and %s: too", sd, sf);
  pf_outset_unstage(os, msg, sizeof msg);
  CHECK_STR_CONTAINS(msg, "urep/report.md: cannot write: No space left on device; and u.csv: too");
  CHECK(strstr(msg, ".tmp.") == NULL);
  pf_outset_unstage(NULL, msg, sizeof msg); /* nothing */
  pf_outset_destroy(os);
  CHECK(!exists_file("u.csv"));
}

int main(void) {
  char dir[4096];
  if (!pf_test_scratch_dir("outset", dir, sizeof dir) || chdir(dir) != 0) return 1;
  for (int exist = 0; exist < 2; exist++) { /* the directory new, then existing */
    if (exist) CHECK(mkdir("rep", 0777) == 0);
    refused_pair("d:rep", "d:rep/", "already an output directory");
    refused_pair("d:rep/", "d:rep", "already an output directory");
    refused_pair("d:rep", "d:./rep//", "already an output directory");
    refused_pair("d:rep/", "f:rep", exist ? "is a directory" : "already an output directory");
    if (!exist) refused_pair("f:rep", "d:rep/", "already an output file");
  }
  CHECK(rmdir("rep") == 0);
  test_spelling();
  /* an output file name that ends in '/' */
  pf_error err;
  pf_outset *os = pf_outset_create(&err);
  const char *st = NULL;
  CHECK(pf_outset_file(os, "new.csv/", &st, &err) == PF_ERR_INVALID);
  CHECK_STR_CONTAINS(err.msg, "ends in '/'");
  pf_outset_destroy(os);
  /* "rep/" commits like "rep": created, the file moved in, no staging directory left */
  os = pf_outset_create(&err);
  CHECK(pf_outset_dir(os, "rep/", &st, &err) == PF_OK);
  write_stage(st, "report.md");
  CHECK(pf_outset_commit(os, &err) == PF_OK);
  pf_outset_destroy(os);
  CHECK(exists_file("rep/report.md"));
  DIR *d = opendir(".");
  struct dirent *e;
  int left = 0;
  while (d && (e = readdir(d)))
    if (strstr(e->d_name, ".tmp.")) left++;
  if (d) closedir(d);
  CHECK(left == 0);
  /* and into the existing directory "rep/" again: replaced in place */
  os = pf_outset_create(&err);
  CHECK(pf_outset_dir(os, "rep//", &st, &err) == PF_OK);
  write_stage(st, "report.md");
  write_stage(st, "runs.csv");
  CHECK(pf_outset_commit(os, &err) == PF_OK);
  pf_outset_destroy(os);
  CHECK(exists_file("rep/runs.csv"));
  CHECK(chdir("/") == 0);
  pf_test_rm_rf(dir);
  PF_TEST_END();
}
