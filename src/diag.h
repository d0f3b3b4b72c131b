/* diag: error and warning records with `path:line:col:` formatting.
 *
 * Contract: a Diag is a plain struct owned by the caller (usually on the stack); it holds at most
 * one error (the first one reported wins, later errors are ignored so the root cause is kept) and
 * up to DIAG_MAX_WARNINGS warnings (further warnings are counted but not stored). Library code
 * fills a Diag and returns false; it never prints. Messages are formatted as
 *     path:line:col: error: text        (a located error)
 *     path: error: text                 (a file without a position)
 *     error: text                       (no file at all, e.g. a bad option)
 * A Diag is not thread-safe; give each thread its own.
 */
#ifndef SRC_DIAG_H
#define SRC_DIAG_H

#include "common.h"

#define DIAG_MSG_LEN 1024
#define DIAG_MAX_WARNINGS 16

/* What kind of failure the error is; the CLI maps it to an exit status. */
typedef enum DiagKind {
    DIAG_NONE,    /* no error */
    DIAG_INPUT,   /* bad scene, bad option, bad data file: exit status 2 */
    DIAG_RUNTIME, /* I/O failure, out of memory, library failure while running: exit status 1 */
    DIAG_KIND_COUNT
} DiagKind;

typedef struct Diag {
    DiagKind kind;
    char error[DIAG_MSG_LEN];                     /* fully formatted, no trailing newline */
    int warning_count;                            /* all warnings, stored or not */
    char warnings[DIAG_MAX_WARNINGS][DIAG_MSG_LEN];
} Diag;

/* Reset to "no error, no warnings". */
void diag_init(Diag *diag);

/* Record an input error at `loc` (loc may be NULL or have line 0). Returns false so callers can
 * write `return diag_input(diag, &loc, "...")`. Only the first error is kept. */
bool diag_input(Diag *diag, const SrcLoc *loc, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Record a runtime error (I/O, memory, library). Same conventions as diag_input. */
bool diag_runtime(Diag *diag, const SrcLoc *loc, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Record a warning at `loc`. */
void diag_warn(Diag *diag, const SrcLoc *loc, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* True when an error has been recorded. */
bool diag_has_error(const Diag *diag);

/* The recorded error's text after its location and "error: " (borrowed from `diag`): what a
 * caller that carries on quotes in a warning of its own. "" when there is no error. */
const char *diag_error_text(const Diag *diag);

/* Levenshtein distance between two strings, capped at `cap` (returns cap when larger). Used for
 * "did you mean" hints. */
int diag_edit_distance(const char *a, const char *b, int cap);

/* Pick the candidate closest to `word` (edit distance <= max(1, len/3), case-insensitive
 * comparison counts as distance 0); returns NULL when none is close enough. */
const char *diag_closest(const char *word, const char *const *candidates, int count);

/* Append ", "-joined `items` to buf (truncated with "..." when long). */
void diag_join_list(char *buf, size_t cap, const char *const *items, int count);

/* Into buf: " (did you mean 'x'?)" when a candidate is close to `word`, else
 * " (<label>: a, b, c)"; "" when there is nothing to list. */
void diag_suggest(char *buf, size_t cap, const char *word, const char *const *candidates,
                  int count, const char *label);

#endif
