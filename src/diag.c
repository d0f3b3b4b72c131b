#include "diag.h"

#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void diag_init(Diag *diag)
{
    memset(diag, 0, sizeof(*diag));
}

static void format_located(char *out, size_t cap, const SrcLoc *loc, const char *severity,
                           const char *fmt, va_list ap)
{
    int len = 0;
    if (loc && loc->file && loc->line > 0) {
        len = snprintf(out, cap, "%s:%d:%d: %s: ", loc->file, loc->line, loc->col, severity);
    } else if (loc && loc->file) {
        len = snprintf(out, cap, "%s: %s: ", loc->file, severity);
    } else {
        len = snprintf(out, cap, "%s: ", severity);
    }
    if (len < 0) {
        len = 0;
    }
    if ((size_t)len < cap) {
        vsnprintf(out + len, cap - (size_t)len, fmt, ap);
    }
}

static bool record_error(Diag *diag, DiagKind kind, const SrcLoc *loc, const char *fmt,
                         va_list ap)
{
    if (diag->kind != DIAG_NONE) {
        return false;
    }
    diag->kind = kind;
    format_located(diag->error, sizeof(diag->error), loc, "error", fmt, ap);
    return false;
}

bool diag_input(Diag *diag, const SrcLoc *loc, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    record_error(diag, DIAG_INPUT, loc, fmt, ap);
    va_end(ap);
    return false;
}

bool diag_runtime(Diag *diag, const SrcLoc *loc, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    record_error(diag, DIAG_RUNTIME, loc, fmt, ap);
    va_end(ap);
    return false;
}

void diag_warn(Diag *diag, const SrcLoc *loc, const char *fmt, ...)
{
    if (diag->warning_count < DIAG_MAX_WARNINGS) {
        va_list ap;
        va_start(ap, fmt);
        format_located(diag->warnings[diag->warning_count], DIAG_MSG_LEN, loc, "warning", fmt,
                       ap);
        va_end(ap);
    }
    diag->warning_count++;
}

bool diag_has_error(const Diag *diag)
{
    return diag->kind != DIAG_NONE;
}

const char *diag_error_text(const Diag *diag)
{
    const char *text = strstr(diag->error, "error: ");
    return text ? text + strlen("error: ") : diag->error;
}

int diag_edit_distance(const char *a, const char *b, int cap)
{
    size_t la = strlen(a);
    size_t lb = strlen(b);
    if (la > 64 || lb > 64) {
        return cap;
    }
    int row[65];
    for (size_t j = 0; j <= lb; j++) {
        row[j] = (int)j;
    }
    for (size_t i = 1; i <= la; i++) {
        int diag_prev = row[0];
        row[0] = (int)i;
        for (size_t j = 1; j <= lb; j++) {
            int up = row[j];
            int cost = tolower((unsigned char)a[i - 1]) == tolower((unsigned char)b[j - 1]) ? 0 : 1;
            int best = diag_prev + cost;
            if (up + 1 < best) {
                best = up + 1;
            }
            if (row[j - 1] + 1 < best) {
                best = row[j - 1] + 1;
            }
            row[j] = best;
            diag_prev = up;
        }
    }
    return row[lb] < cap ? row[lb] : cap;
}

const char *diag_closest(const char *word, const char *const *candidates, int count)
{
    int limit = (int)strlen(word) / 3;
    if (limit < 1) {
        limit = 1;
    }
    const char *best = NULL;
    int best_distance = limit + 1;
    for (int i = 0; i < count; i++) {
        int d = diag_edit_distance(word, candidates[i], best_distance);
        if (d < best_distance) {
            best_distance = d;
            best = candidates[i];
        }
    }
    return best;
}

/* Append ", "-joined `items` to buf (truncated with "..." when long). */
void diag_join_list(char *buf, size_t cap, const char *const *items, int count)
{
    size_t used = strlen(buf);
    for (int i = 0; i < count; i++) {
        size_t need = strlen(items[i]) + 2;
        if (used + need + 8 >= cap || used > 400) {
            snprintf(buf + used, cap - used, "...");
            return;
        }
        int n = snprintf(buf + used, cap - used, "%s%s", i ? ", " : "", items[i]);
        used += n > 0 ? (size_t)n : 0;
    }
}

/* " (did you mean 'x'?)" when a candidate is close, else " (<label>: a, b, c)"; "" when there
 * is nothing to list. */
void diag_suggest(char *buf, size_t cap, const char *word, const char *const *candidates,
                    int count, const char *label)
{
    buf[0] = '\0';
    const char *best = count > 0 ? diag_closest(word, candidates, count) : NULL;
    if (best) {
        snprintf(buf, cap, " (did you mean '%s'?)", best);
        return;
    }
    if (count == 0) {
        return;
    }
    snprintf(buf, cap, " (%s: ", label);
    diag_join_list(buf, cap - 1, candidates, count);
    size_t used = strlen(buf);
    snprintf(buf + used, cap - used, ")");
}
