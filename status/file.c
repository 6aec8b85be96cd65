/*
 * file.c: output files (pf_file.h): symlink resolution, the temp-file creator, the
 * atomic writer and the output transaction pf_outset. POSIX (lstat, readlink, mkstemp,
 * mkdtemp, rename, fsync). Inputs and outputs are compared by st_dev/st_ino, so two
 * spellings of one file (./a, a symlink, a hard link) are recognised. Nothing is global.
 */
#define _GNU_SOURCE /* mkdtemp under -std=c11 */
#include "pf_file.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

#define MAX_LINKS 40 /* as the kernel's ELOOP limit */

static char *dupstr(const char *s) {
  size_t n = strlen(s) + 1;
  char *d = malloc(n);
  if (d) memcpy(d, s, n);
  return d;
}

/* "dir/name" where dir is the directory part of `base` (base itself if dir_is_base). */
static char *join_dir(const char *base, int dir_is_base, const char *name) {
  size_t dl = strlen(base);
  if (!dir_is_base) {
    const char *sl = strrchr(base, '/');
    dl = sl ? (size_t)(sl - base) + 1 : 0;
  }
  size_t nl = strlen(name);
  char *p = malloc(dl + nl + 2);
  if (!p) return NULL;
  memcpy(p, base, dl);
  if (dir_is_base && dl && base[dl - 1] != '/') p[dl++] = '/';
  memcpy(p + dl, name, nl + 1);
  return p;
}

/* Target of the symbolic link `path` (size from lstat, grown if the link changed). */
static char *read_link(const char *path, size_t hint) {
  size_t cap = hint + 2 > 64 ? hint + 2 : 64;
  for (;;) {
    char *b = malloc(cap);
    if (!b) return NULL;
    ssize_t n = readlink(path, b, cap);
    if (n < 0) { free(b); return NULL; }
    if ((size_t)n < cap) { b[n] = '\0'; return b; }
    free(b);
    cap *= 2;
  }
}

pf_status pf_output_resolve(const char *path, char **real_out, int *direct, pf_error *err) {
  if (!path || !path[0]) return pf_seterr(err, PF_ERR_INVALID, "empty output path");
  /* "out.csv/" names a directory whatever exists (else: "cannot create a temporary file") */
  if (path[strlen(path) - 1] == '/')
    return pf_seterr(err, PF_ERR_INVALID, "%s: ends in '/', a directory name; expected a file name", path);
  char *cur = dupstr(path);
  if (!cur) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", path);
  *direct = 0;
  for (int hop = 0;; hop++) {
    struct stat st;
    if (lstat(cur, &st) != 0) break; /* a new file (its directory is checked on creation) */
    if (S_ISLNK(st.st_mode)) {
      if (hop >= MAX_LINKS) {
        free(cur);
        return pf_seterr(err, PF_ERR_IO, "%s: %s", path, strerror(ELOOP));
      }
      char *t = read_link(cur, (size_t)st.st_size);
      char *next = !t ? NULL : t[0] == '/' ? dupstr(t) : join_dir(cur, 0, t);
      free(t);
      free(cur);
      if (!next) return pf_seterr(err, PF_ERR_NOMEM, "%s: cannot resolve the link", path);
      cur = next;
      continue;
    }
    if (S_ISDIR(st.st_mode)) {
      free(cur);
      return pf_seterr(err, PF_ERR_IO, "%s: is a directory, expected a file name", path);
    }
    *direct = !S_ISREG(st.st_mode);
    break;
  }
  *real_out = cur;
  return PF_OK;
}

/* Why nothing can be created at `final` (errno e of mkstemp beside it), in the user's
 * terms: a missing directory is named as such ("--output nodir/x.csv": "the directory
 * 'nodir' does not exist", not "cannot create a temporary file: No such file ..."). */
static pf_status create_error(const char *final, int e, pf_error *err) {
  const char *sl = strrchr(final, '/');
  char *dir = !sl ? dupstr(".") : sl == final ? dupstr("/") : malloc((size_t)(sl - final) + 1);
  if (dir && sl && sl != final) {
    memcpy(dir, final, (size_t)(sl - final));
    dir[sl - final] = '\0';
  }
  if (!dir) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", final);
  struct stat st;
  const int there = stat(dir, &st) == 0;
  int rc;
  if ((e == ENOENT || e == ENOTDIR) && !there)
    rc = pf_seterr(err, PF_ERR_IO, "%s: cannot be created: the directory '%s' does not exist", final, dir);
  else if (there && !S_ISDIR(st.st_mode))
    rc = pf_seterr(err, PF_ERR_IO, "%s: cannot be created: '%s' is not a directory", final, dir);
  else
    rc = pf_seterr(err, PF_ERR_IO, "%s: cannot create a file in '%s': %s", final, dir, strerror(e));
  free(dir);
  return rc;
}

pf_status pf_tempfile(const char *final, char **tmp_out, FILE **f_out, pf_error *err) {
  static const char suffix[] = ".tmp.XXXXXX";
  size_t n = strlen(final);
  char *t = malloc(n + sizeof suffix);
  if (!t) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory for a temp name", final);
  memcpy(t, final, n);
  memcpy(t + n, suffix, sizeof suffix);
  int fd = mkstemp(t);
  if (fd < 0) {
    int e = errno;
    free(t);
    return create_error(final, e, err);
  }
  /* mkstemp makes 0600 files; outputs are ordinary files, or keep the mode they had */
  struct stat st;
  (void)fchmod(fd, stat(final, &st) == 0 && S_ISREG(st.st_mode) ? (st.st_mode & 07777) : 0644);
  if (f_out) {
    FILE *f = fdopen(fd, "w");
    if (!f) {
      int e = errno;
      close(fd);
      unlink(t);
      free(t);
      return pf_seterr(err, PF_ERR_IO, "%s: cannot open a temp file: %s", final, strerror(e));
    }
    *f_out = f;
  } else {
    close(fd);
  }
  *tmp_out = t;
  return PF_OK;
}

pf_status pf_stream_close(FILE *f, const char *path, pf_error *err) {
  int e = 0;
  errno = 0;
  if (fflush(f) != 0 || ferror(f)) {
    e = errno;
    if (!e) { /* the error happened earlier: flushing again reports it again */
      clearerr(f);
      fflush(f);
      e = errno;
    }
    if (!e) e = EIO;
  }
  struct stat st;
  if (!e && fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && fsync(fileno(f)) != 0) e = errno;
  if (fclose(f) != 0 && !e) e = errno ? errno : EIO;
  if (e) return pf_seterr(err, PF_ERR_IO, "%s: cannot write: %s", path, strerror(e));
  return PF_OK;
}

/* Writes through a non-regular file (device, FIFO) directly. */
static int write_direct(const char *real, const char *path,
                        int (*writer)(FILE *f, void *user), void *user, pf_error *err) {
  int fd = open(real, O_WRONLY | O_NOCTTY);
  if (fd < 0) return pf_seterr(err, PF_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  FILE *f = fdopen(fd, "w");
  if (!f) {
    close(fd);
    return pf_seterr(err, PF_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
  }
  if (err) pf_clearerr(err);
  int rc = writer(f, user);
  pf_error ce;
  int cs = pf_stream_close(f, path, &ce);
  if (cs != PF_OK) {
    if (err) *err = ce;
    return cs;
  }
  if (rc != 0) {
    if (err && err->status != PF_OK) return err->status;
    return pf_seterr(err, rc, "%s: writing failed (%s)", path, pf_strerror(rc));
  }
  return PF_OK;
}

pf_status pf_write_atomic(const char *path, int (*writer)(FILE *f, void *user), void *user,
                    pf_error *err) {
  if (!path || !writer) return pf_seterr(err, PF_ERR_INVALID, "pf_write_atomic: no path or writer");
  char *real = NULL, *tmp = NULL;
  int direct = 0, st = pf_output_resolve(path, &real, &direct, err);
  if (st != PF_OK) return st;
  if (direct) {
    st = write_direct(real, path, writer, user, err);
    free(real);
    return st;
  }
  FILE *f = NULL;
  if ((st = pf_tempfile(real, &tmp, &f, err)) != PF_OK) {
    free(real);
    return st;
  }
  if (err) pf_clearerr(err);
  int rc = writer(f, user);
  pf_error ce;
  int cs = pf_stream_close(f, path, &ce); /* the system's reason (ENOSPC) wins */
  if (cs == PF_OK && rc == 0 && rename(tmp, real) != 0)
    cs = pf_seterr(&ce, PF_ERR_IO, "%s: cannot rename the temp file into place: %s", path,
                   strerror(errno));
  if (cs == PF_OK && rc == 0) {
    free(tmp);
    free(real);
    return PF_OK;
  }
  unlink(tmp);
  free(tmp);
  free(real);
  if (cs != PF_OK) {
    if (err) *err = ce;
    return cs;
  }
  if (err && err->status != PF_OK) return err->status; /* the writer explained */
  return pf_seterr(err, rc > 0 ? rc : PF_ERR_IO, "%s: writing failed (%s)", path,
                   pf_strerror(rc > 0 ? rc : PF_ERR_IO));
}

/* ---------------------------------------------------------------- path spelling */

char *pf_path_tidy(char *p) {
  if (!p) return p;
  char *w = p;
  char prev = '\0'; /* the previous character read (w may have overwritten it) */
  for (const char *r = p; *r;) {
    const char ch = *r;
    if (ch == '/') {
      if (w == p || w[-1] != '/') *w++ = '/';
      r++;
    } else if (ch == '.' && (r[1] == '/' || !r[1]) && prev == '/') {
      r += r[1] ? 2 : 1; /* a "." component after the first */
      continue;            /* prev stays '/' */
    } else {
      *w++ = *r++;
    }
    prev = ch;
  }
  while (w - p > 1 && w[-1] == '/') w--;
  *w = '\0';
  return p;
}

char *pf_path_join(const char *dir, const char *name) {
  if (!dir || !name) return NULL;
  const size_t a = strlen(dir), b = strlen(name);
  char *p = malloc(a + b + 2);
  if (!p) return NULL;
  memcpy(p, dir, a);
  size_t k = a;
  if (a > 0) p[k++] = '/';
  memcpy(p + k, name, b + 1);
  return pf_path_tidy(p);
}

/* ---------------------------------------------------------------- output transaction */

typedef struct os_item {
  char *path;   /* as given (for messages) */
  char *real;   /* resolved final file or directory */
  char *stage;  /* temp file / staging directory; NULL when written directly or done */
  int is_dir;
  int direct;   /* non-regular file written in place */
  int created;  /* commit created the directory real (remove it again on abort) */
} os_item;

typedef struct os_id {
  dev_t dev;
  ino_t ino;
  char *path;
} os_id;

struct pf_outset {
  os_item *it;
  int n, cap;
  os_id *in;
  int nin, capin;
  int committed;
};

pf_outset *pf_outset_create(pf_error *err) {
  pf_outset *os = calloc(1, sizeof *os);
  if (!os) pf_seterr(err, PF_ERR_NOMEM, "out of memory creating the output set");
  return os;
}

/* The input that `path` (if it exists) is, or NULL. */
static const char *same_as_input(const pf_outset *os, const char *path) {
  struct stat st;
  if (stat(path, &st) != 0) return NULL;
  for (int i = 0; i < os->nin; i++)
    if (os->in[i].dev == st.st_dev && os->in[i].ino == st.st_ino) return os->in[i].path;
  return NULL;
}

pf_status pf_outset_input(pf_outset *os, const char *path, pf_error *err) {
  if (!os || !path) return pf_seterr(err, PF_ERR_INVALID, "pf_outset_input: NULL argument");
  struct stat st;
  if (stat(path, &st) != 0) return PF_OK; /* reading it will report the problem */
  for (int i = 0; i < os->n; i++) {
    struct stat o;
    if (!os->it[i].is_dir && stat(os->it[i].real, &o) == 0 && o.st_dev == st.st_dev && o.st_ino == st.st_ino)
      return pf_seterr(err, PF_ERR_INVALID, "%s: is also an output (%s); refusing to overwrite an input",
                       path, os->it[i].path);
  }
  if (os->nin == os->capin) {
    int cap = os->capin ? 2 * os->capin : 8;
    os_id *n = realloc(os->in, (size_t)cap * sizeof *n);
    if (!n) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", path);
    os->in = n;
    os->capin = cap;
  }
  char *p = dupstr(path);
  if (!p) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", path);
  os->in[os->nin++] = (os_id){st.st_dev, st.st_ino, p};
  return PF_OK;
}

/* Appends an item (takes ownership of real and stage). */
static int add_item(pf_outset *os, const char *path, char *real, char *stage, int is_dir,
                    int direct, pf_error *err) {
  if (os->n == os->cap) {
    int cap = os->cap ? 2 * os->cap : 8;
    os_item *n = realloc(os->it, (size_t)cap * sizeof *n);
    if (!n) goto nomem;
    os->it = n;
    os->cap = cap;
  }
  char *p = dupstr(path);
  if (!p) goto nomem;
  os->it[os->n++] = (os_item){p, real, stage, is_dir, direct, 0};
  return PF_OK;
nomem:
  if (stage && is_dir) rmdir(stage);
  else if (stage && !direct) unlink(stage);
  free(stage);
  free(real);
  return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", path);
}

/* Canonical spelling of a (resolved) file name that need not exist yet: the real path of
 * its directory joined with its base name ("./a" and "a" and "d/../a" are one name). */
static char *canon_name(const char *p) {
  const char *sl = strrchr(p, '/');
  char *dir = NULL;
  if (!sl) dir = dupstr(".");
  else if (sl == p) dir = dupstr("/");
  else if ((dir = malloc((size_t)(sl - p) + 1))) {
    memcpy(dir, p, (size_t)(sl - p));
    dir[sl - p] = '\0';
  }
  char *rd = dir ? realpath(dir, NULL) : NULL;
  char *out = rd ? join_dir(rd, 1, sl ? sl + 1 : p) : dupstr(p);
  free(rd);
  free(dir);
  return out;
}

/* canon_name of a path without its trailing slashes ("rep/" and "rep" are one name). */
static char *canon_dir(const char *p) {
  size_t n = strlen(p);
  while (n > 1 && p[n - 1] == '/') n--;
  char *t = malloc(n + 1);
  if (!t) return NULL;
  memcpy(t, p, n);
  t[n] = '\0';
  char *c = canon_name(t);
  free(t);
  return c;
}

/* The output directory of this run that has the canonical name c (a file there would be
 * renamed onto the directory at commit, after all the work), or NULL. */
static const char *dir_named(const pf_outset *os, const char *c) {
  for (int i = 0; i < os->n; i++) {
    if (!os->it[i].is_dir) continue;
    char *d = canon_dir(os->it[i].real);
    const int same = d && strcmp(d, c) == 0;
    free(d);
    if (same) return os->it[i].path;
  }
  return NULL;
}

/* Refuses an output that is an input or another output of this run. */
static int check_new_output(const pf_outset *os, const char *path, const char *real, pf_error *err) {
  const char *in = same_as_input(os, real);
  if (in)
    return pf_seterr(err, PF_ERR_INVALID, "%s: is the input file %s; refusing to overwrite an input",
                     path, in);
  struct stat a, b;
  const int ea = stat(real, &a) == 0;
  char *ca = canon_name(real);
  if (!ca) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", path);
  int rc = PF_OK;
  const char *d = dir_named(os, ca);
  if (d) rc = pf_seterr(err, PF_ERR_INVALID, "%s: is already an output directory of this run (%s)", path, d);
  for (int i = 0; i < os->n && rc == PF_OK; i++) {
    if (os->it[i].is_dir) continue;
    char *cb = canon_name(os->it[i].real);
    const int same = (cb && strcmp(ca, cb) == 0) ||
                     (ea && stat(os->it[i].real, &b) == 0 && a.st_dev == b.st_dev && a.st_ino == b.st_ino);
    free(cb);
    if (same)
      rc = pf_seterr(err, PF_ERR_INVALID, "%s: is already an output of this run (%s)", path,
                     os->it[i].path);
  }
  free(ca);
  return rc;
}

pf_status pf_outset_file(pf_outset *os, const char *path, const char **stage, pf_error *err) {
  if (!os || !path || !stage) return pf_seterr(err, PF_ERR_INVALID, "pf_outset_file: NULL argument");
  char *real = NULL, *tmp = NULL;
  int direct = 0, st = pf_output_resolve(path, &real, &direct, err);
  if (st != PF_OK) return st;
  if ((st = check_new_output(os, path, real, err)) != PF_OK) {
    free(real);
    return st;
  }
  if (!direct && (st = pf_tempfile(real, &tmp, NULL, err)) != PF_OK) {
    free(real);
    return st;
  }
  if ((st = add_item(os, path, real, tmp, 0, direct, err)) != PF_OK) return st;
  *stage = direct ? os->it[os->n - 1].real : os->it[os->n - 1].stage;
  return PF_OK;
}

/* The longest existing prefix of dir in *anc (malloc'ed; "." or "/" at the top) and the
 * first missing component after it in *first ("" if dir exists). */
static int split_existing(const char *dir, char **anc, char **first) {
  size_t n = strlen(dir);
  while (n > 1 && dir[n - 1] == '/') n--;
  char *p = malloc(n + 2), *f = dupstr("");
  if (!p || !f) {
    free(p);
    free(f);
    return -1;
  }
  memcpy(p, dir, n);
  p[n] = '\0';
  struct stat st;
  while (stat(p, &st) != 0) {
    char *sl = strrchr(p, '/');
    free(f);
    if (!(f = dupstr(sl ? sl + 1 : p))) {
      free(p);
      return -1;
    }
    if (!sl) {
      strcpy(p, ".");
      break;
    }
    if (sl == p) {
      p[1] = '\0';
      break;
    }
    while (sl > p && *sl == '/') *sl-- = '\0';
  }
  *anc = p;
  *first = f;
  return 0;
}

pf_status pf_outset_dir(pf_outset *os, const char *dir, const char **stage, pf_error *err) {
  if (!os || !dir || !stage) return pf_seterr(err, PF_ERR_INVALID, "pf_outset_dir: NULL argument");
  if (!dir[0]) return pf_seterr(err, PF_ERR_INVALID, "empty output directory name");
  char *anc = NULL, *first = NULL;
  if (split_existing(dir, &anc, &first) != 0) return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", dir);
  struct stat st;
  if (stat(anc, &st) != 0 || !S_ISDIR(st.st_mode)) {
    int st2 = pf_seterr(err, PF_ERR_IO, "%s: '%s' %s", dir, anc,
                        first[0] ? "is not a directory, cannot create a directory in it"
                                 : "exists and is not a directory");
    free(anc);
    free(first);
    return st2;
  }
  /* by canonical name: "rep", "rep/" and "./rep" are one directory */
  char *cd = canon_dir(dir);
  const char *twice = cd ? dir_named(os, cd) : NULL;
  if (twice) {
    const int st2 = pf_seterr(err, PF_ERR_INVALID, "%s: is already an output directory of this run (%s)", dir,
                              twice);
    free(cd);
    free(anc);
    free(first);
    return st2;
  }
  /* an output file of the same name (--out X --report X) would meet the directory at
   * commit, after all the work: refused now */
  for (int i = 0; cd && i < os->n; i++) {
    if (os->it[i].is_dir) continue;
    char *cf = canon_name(os->it[i].real);
    const int same = cf && strcmp(cf, cd) == 0;
    free(cf);
    if (same) {
      const int st2 = pf_seterr(err, PF_ERR_INVALID, "%s: is already an output file of this run (%s)", dir,
                                os->it[i].path);
      free(cd);
      free(anc);
      free(first);
      return st2;
    }
  }
  free(cd);
  /* the staging directory: inside dir if it exists, else beside its first missing part */
  char *name = malloc(strlen(first) + 32);
  char *tmpl = name ? (sprintf(name, "%s.tmp.XXXXXX", first[0] ? first : "pamfinger"), join_dir(anc, 1, name)) : NULL;
  free(name);
  free(first);
  free(anc);
  char *real = dupstr(dir);
  if (!tmpl || !real) {
    free(tmpl);
    free(real);
    return pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", dir);
  }
  if (!mkdtemp(tmpl)) {
    int e = errno;
    free(tmpl);
    free(real);
    return pf_seterr(err, PF_ERR_IO, "%s: cannot create files there: %s", dir, strerror(e));
  }
  int rc = add_item(os, dir, real, tmpl, 1, 0, err);
  if (rc == PF_OK) *stage = os->it[os->n - 1].stage;
  return rc;
}

/* Replaces every occurrence of `from` in msg (buffer of len bytes) by `to`, cut to fit. */
static void replace_all(char *msg, size_t len, const char *from, const char *to) {
  const size_t lf = strlen(from);
  if (!lf || !strstr(msg, from)) return;
  char *out = malloc(len);
  if (!out) return; /* the message keeps the stage name: still true, only less tidy */
  size_t w = 0;
  for (const char *r = msg; *r && w + 1 < len;) {
    if (strncmp(r, from, lf) == 0) {
      for (const char *t = to; *t && w + 1 < len; t++) out[w++] = *t;
      r += lf;
    } else {
      out[w++] = *r++;
    }
  }
  out[w] = '\0';
  memcpy(msg, out, w + 1);
  free(out);
}

void pf_outset_unstage(const pf_outset *os, char *msg, size_t len) {
  if (!os || !msg || !len) return;
  for (int i = 0; i < os->n; i++) {
    const os_item *it = &os->it[i];
    /* a direct output's stage is its resolved path (a link's target): named as given */
    const char *stage = it->direct ? it->real : it->stage;
    if (!stage || !stage[0]) continue;
    char *name = dupstr(it->path);
    if (!name) return;
    pf_path_tidy(name);
    if (strcmp(stage, name) != 0) replace_all(msg, len, stage, name);
    free(name);
  }
}

/* Removes a staging directory and what is in it (files and, depth-limited, folders). */
static void remove_tree(const char *path, int depth) {
  DIR *d = opendir(path);
  if (d) {
    struct dirent *e;
    while ((e = readdir(d))) {
      if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
      char *p = join_dir(path, 1, e->d_name);
      if (!p) continue;
      struct stat st;
      if (lstat(p, &st) == 0 && S_ISDIR(st.st_mode) && depth < 8) remove_tree(p, depth + 1);
      else unlink(p);
      free(p);
    }
    closedir(d);
  }
  rmdir(path);
}

int pf_mkdir_p(const char *path, size_t *failed, int *created) {
  char *p = dupstr(path);
  if (!p) return ENOMEM;
  size_t n = strlen(p);
  int rc = 0;
  if (created) *created = 0;
  for (size_t i = 1; i <= n && !rc; i++) {
    if (p[i] != '/' && p[i] != '\0') continue;
    char save = p[i];
    p[i] = '\0';
    struct stat st;
    if (stat(p, &st) == 0) {
      if (!S_ISDIR(st.st_mode)) rc = ENOTDIR;
    } else if (errno != ENOENT) {
      rc = errno;
    } else if (mkdir(p, 0777) != 0) {
      rc = errno == EEXIST ? 0 : errno;
    } else if (created && (save == '\0' || p[i + 1] == '\0')) {
      *created = 1;
    }
    if (rc && failed) *failed = i;
    p[i] = save;
  }
  free(p);
  return rc;
}

/* Moves the entries of a staging directory into it->real: *.md last, temp leftovers
 * skipped. check_only = 1: only verifies that no entry would replace an input. */
static int move_entries(pf_outset *os, os_item *it, int check_only, pf_error *err) {
  DIR *d = opendir(it->stage);
  if (!d) return pf_seterr(err, PF_ERR_IO, "%s: cannot read the staging directory: %s", it->path, strerror(errno));
  int rc = PF_OK;
  for (int pass = 0; pass < 2 && rc == PF_OK; pass++) {
    rewinddir(d);
    struct dirent *e;
    while (rc == PF_OK && (e = readdir(d))) {
      const char *nm = e->d_name;
      const size_t l = strlen(nm);
      if (!strcmp(nm, ".") || !strcmp(nm, "..") || strstr(nm, ".tmp.")) continue;
      const int md = l > 3 && !strcmp(nm + l - 3, ".md");
      if (md != pass) continue;
      char *from = join_dir(it->stage, 1, nm), *to = join_dir(it->real, 1, nm);
      const char *in = to ? same_as_input(os, to) : NULL;
      if (!from || !to) rc = pf_seterr(err, PF_ERR_NOMEM, "%s: out of memory", it->path);
      else if (in) rc = pf_seterr(err, PF_ERR_INVALID, "%s: would replace the input file %s", to, in);
      else if (!check_only && rename(from, to) != 0)
        rc = pf_seterr(err, PF_ERR_IO, "%s: cannot move into place: %s", to, strerror(errno));
      free(from);
      free(to);
    }
  }
  closedir(d);
  return rc;
}

pf_status pf_outset_commit(pf_outset *os, pf_error *err) {
  if (!os) return pf_seterr(err, PF_ERR_INVALID, "pf_outset_commit: NULL output set");
  int rc = PF_OK;
  for (int i = 0; i < os->n && rc == PF_OK; i++) {
    os_item *it = &os->it[i];
    if (!it->is_dir || !it->stage) continue;
    int e = pf_mkdir_p(it->real, NULL, &it->created);
    if (e) rc = pf_seterr(err, e == ENOMEM ? PF_ERR_NOMEM : PF_ERR_IO, "%s: cannot create the directory: %s",
                          it->path, strerror(e));
    else rc = move_entries(os, it, 1, err);
  }
  if (rc != PF_OK) {
    pf_outset_abort(os);
    return rc;
  }
  for (int i = 0; i < os->n && rc == PF_OK; i++) {
    os_item *it = &os->it[i];
    if (it->is_dir || !it->stage) continue;
    if (rename(it->stage, it->real) != 0)
      rc = pf_seterr(err, PF_ERR_IO, "%s: cannot move into place: %s", it->path, strerror(errno));
    else {
      free(it->stage);
      it->stage = NULL;
    }
  }
  for (int i = 0; i < os->n && rc == PF_OK; i++) {
    os_item *it = &os->it[i];
    if (!it->is_dir || !it->stage) continue;
    rc = move_entries(os, it, 0, err);
    if (rc == PF_OK) {
      remove_tree(it->stage, 0);
      free(it->stage);
      it->stage = NULL;
      it->created = 0;
    }
  }
  if (rc != PF_OK) pf_outset_abort(os);
  else os->committed = 1;
  return rc;
}

void pf_outset_abort(pf_outset *os) {
  if (!os) return;
  for (int i = 0; i < os->n; i++) {
    os_item *it = &os->it[i];
    if (it->stage && it->is_dir) remove_tree(it->stage, 0);
    else if (it->stage && !it->direct) unlink(it->stage);
    if (it->created) rmdir(it->real); /* only if still empty */
    if (!it->direct) free(it->stage);
    it->stage = NULL;
    it->created = 0;
  }
}

void pf_outset_destroy(pf_outset *os) {
  if (!os) return;
  if (!os->committed) pf_outset_abort(os);
  for (int i = 0; i < os->n; i++) {
    if (!os->it[i].direct) free(os->it[i].stage);
    free(os->it[i].path);
    free(os->it[i].real);
  }
  for (int i = 0; i < os->nin; i++) free(os->in[i].path);
  free(os->it);
  free(os->in);
  free(os);
}
