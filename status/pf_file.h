/*
 * pf_file.h: how pamfinger writes files (module status/, POSIX): the one temp-file
 * creator of the project, the atomic single-file writer and the output transaction
 * (pf_outset) that commits all outputs of a run together or none.
 *
 * Rules every output follows:
 *   - A regular file (or a new name) is written to "<path>.tmp.XXXXXX" in the directory
 *     of its real location and renamed over it only when complete, so an existing file
 *     survives a failed write. A symbolic link is resolved first: its target is replaced
 *     and the link is kept. A path that exists but is not a regular file (a character
 *     device such as a terminal, a FIFO) is written directly, never replaced by a file;
 *     a directory is an error.
 *   - Errors carry the system's reason (strerror), e.g. "No space left on device".
 *   - An output that is the same file as a registered input (same st_dev/st_ino, not the
 *     same string) is refused before anything is written.
 * Nothing here is global; a pf_outset belongs to one thread at a time.
 */
#ifndef PF_FILE_H
#define PF_FILE_H

#include <stddef.h>
#include <stdio.h>

#include "pf_status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Resolves where an output named path really goes: follows symbolic links (also a
 * dangling one: its target is created), and sets *direct = 1 if the result exists and is
 * not a regular file (write through it, no temp file), 0 otherwise. Returns PF_OK with
 * a malloc'ed path in *real_out, PF_ERR_IO (a directory, a link loop) or PF_ERR_NOMEM. */
pf_status pf_output_resolve(const char *path, char **real_out, int *direct, pf_error *err);

/* The temp-file creator: makes "<final>.tmp.XXXXXX" beside `final` (which must already
 * be resolved, see pf_output_resolve) with mkstemp, mode 0644 (or the mode of an existing
 * final). Stores the malloc'ed name in *tmp_out and, if f_out is not NULL, an open "w"
 * stream in *f_out (else the descriptor is closed). PF_OK, PF_ERR_NOMEM or PF_ERR_IO. */
pf_status pf_tempfile(const char *final, char **tmp_out, FILE **f_out, pf_error *err);

/* Flushes, checks, fsyncs (regular files only) and closes f, written for `path` (named
 * in the message). PF_OK or PF_ERR_IO with the system's reason. f is closed either way. */
pf_status pf_stream_close(FILE *f, const char *path, pf_error *err);

/* Writes path atomically: writer(f, user) fills a temp file beside the real location of
 * path (see the rules above), renamed over it when writer returns 0 and the data reached
 * the disk; removed otherwise (the old file is untouched). A non-regular existing path is
 * written directly. writer returns 0 or a pf_status; it may leave its own message in err
 * (which is cleared before it runs). */
pf_status pf_write_atomic(const char *path, int (*writer)(FILE *f, void *user), void *user,
                    pf_error *err);

/* mkdir -p: creates every missing component of path (mode 0777 & ~umask). Returns 0 or an
 * errno value; then *failed (may be NULL) is the length of the prefix that failed.
 * *created (may be NULL) = 1 if the last component was created by this call. */
int pf_mkdir_p(const char *path, size_t *failed, int *created);

/* ---------------------------------------------------------------- path spelling */

/* Tidies the path p in place for messages and joins, without touching the file system:
 * runs of '/' become one, "." components after the first are dropped ("a/./b" -> "a/b",
 * "rep/." -> "rep"; a leading "./" is kept as the user wrote it) and trailing '/' are
 * removed ("rep//" -> "rep"; "/" stays "/"). ".." is kept (it depends on symbolic links).
 * Returns p (NULL is returned as is). */
char *pf_path_tidy(char *p);
/* "dir/name" tidied ("rep/" + "report.md" -> "rep/report.md"), malloc'ed; NULL when out
 * of memory. dir "" gives name. */
char *pf_path_join(const char *dir, const char *name);

/* ---------------------------------------------------------------- output transaction */

/* All outputs of one run: register the run's inputs and outputs early (before the
 * expensive work: this checks that every output can be created), write each output to
 * the stage path it is given, then pf_outset_commit renames them all into place, or
 * pf_outset_abort removes every stage (existing outputs stay as they were, nothing new
 * is left behind). */
typedef struct pf_outset pf_outset;

/* NULL (err filled, PF_ERR_NOMEM) on failure. */
pf_outset *pf_outset_create(pf_error *err);
/* Remembers an input file (if it exists) so that no output can be the same file. */
pf_status pf_outset_input(pf_outset *os, const char *path, pf_error *err);
/* Registers the output file `path` and creates its stage now (so a missing or read-only
 * directory fails here, with the reason). *stage (owned by os, valid until destroy) is
 * where to write it: "<real path>.tmp.XXXXXX", or the real path itself for a non-regular
 * file. PF_ERR_INVALID if path is an input or already registered (as a file or as an
 * output directory), PF_ERR_IO if it cannot be created, PF_ERR_NOMEM. */
pf_status pf_outset_file(pf_outset *os, const char *path, const char **stage, pf_error *err);
/* Registers the output directory `dir` (created with its parents at commit if missing)
 * and gives in *stage an empty staging directory on the same file system; every file
 * written there is moved into dir at commit (*.md last). PF_ERR_INVALID if dir is already
 * an output directory or an output file of this run; PF_ERR_IO if dir or one of its
 * existing parents is not a directory, or nothing can be created there. */
pf_status pf_outset_dir(pf_outset *os, const char *dir, const char **stage, pf_error *err);
/* Rewrites the message msg (a NUL-terminated string in a buffer of len bytes, in place)
 * so that it names outputs as the user gave them: every stage path of os (a temp file, a
 * staging directory, or the resolved path of a device written directly) is replaced by
 * its output's name, tidied ("rep.tmp.Ab12Cd/report.md" -> "rep/report.md"). Text that
 * no longer fits is cut at len - 1 bytes. os or msg NULL: nothing. */
void pf_outset_unstage(const pf_outset *os, char *msg, size_t len);
/* Moves every staged output into place. Before the first rename it creates the missing
 * directories and checks that no staged file would replace an input; a failure there
 * aborts cleanly. PF_OK, PF_ERR_INVALID, PF_ERR_IO. After it, os only needs destroying. */
pf_status pf_outset_commit(pf_outset *os, pf_error *err);
/* Removes every stage and the directories the commit created (idempotent). */
void pf_outset_abort(pf_outset *os);
/* Aborts unless committed, then frees os (NULL is fine). */
void pf_outset_destroy(pf_outset *os);

#ifdef __cplusplus
}
#endif
#endif /* PF_FILE_H */
