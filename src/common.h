/* common: project-wide basic types and helpers.
 *
 * Contract: header-only, no state. ASSERT checks programmer errors; it aborts in debug and test
 * builds (TRISTIM_ASSERTS defined) and compiles to nothing in release builds. SrcLoc is a 1-based
 * position in an input file; its `file` pointer is borrowed (usually from the Scene's arena).
 * str_appendf builds text in a caller's buffer.
 */
#ifndef SRC_COMMON_H
#define SRC_COMMON_H

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#define TRISTIM_VERSION "0.1.0"

/* The rendering version: what the images are. It changes exactly when some render's image
 * changes (scripts/check_identical.sh against the previous binary fails), and only then; a
 * change that keeps every image bit-identical keeps it. `tristim --version` prints it, and
 * `make experiments` keys its stored references by it instead of by the binary, so refactors
 * keep hours of references (docs/testing.md). */
#define TRISTIM_RENDERING_VERSION 4

#define ARRAY_LEN(a) (sizeof(a) / sizeof((a)[0]))

#ifdef TRISTIM_ASSERTS
#include <stdio.h>
#include <stdlib.h>
#define ASSERT(cond)                                                                         \
    do {                                                                                     \
        if (!(cond)) {                                                                       \
            fprintf(stderr, "%s:%d: assertion failed: %s\n", __FILE__, __LINE__, #cond);    \
            abort();                                                                         \
        }                                                                                    \
    } while (0)
#else
#define ASSERT(cond) ((void)0)
#endif

/* Append to out[cap] at *used as snprintf would, advancing *used by the full length even when
 * it does not fit (so `*used >= cap` afterwards says the text was truncated). */
static inline void str_appendf(char *out, size_t cap, size_t *used, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static inline void str_appendf(char *out, size_t cap, size_t *used, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(*used < cap ? out + *used : NULL, *used < cap ? cap - *used : 0, fmt, ap);
    va_end(ap);
    *used += n > 0 ? (size_t)n : 0;
}

/* A position in an input file, 1-based line and column; line 0 means "no position". */
typedef struct SrcLoc {
    const char *file;
    int line;
    int col;
} SrcLoc;

/* SrcLoc for a whole file (no line/column known). */
static inline SrcLoc srcloc_file(const char *file)
{
    SrcLoc loc = {file, 0, 0};
    return loc;
}

/* min/max/clamp by comparison: in standard C mode fminf and fmaxf are libm calls (they must
 * handle NaN operands), too slow for per-ray code. With a NaN operand these return b. */
static inline float minf(float a, float b) { return a < b ? a : b; }
static inline float maxf(float a, float b) { return a > b ? a : b; }
static inline int imin(int a, int b) { return a < b ? a : b; }
static inline int imax(int a, int b) { return a > b ? a : b; }
static inline float clampf(float x, float lo, float hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

#endif
