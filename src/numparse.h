/* numparse: numbers from text as the scene format reads them (scenes/FORMAT.md, "Values"),
 * shared by the scene loader and the command line so both accept exactly the same values.
 *
 * Contract: pure functions of their text arguments; no state, thread-safe. A number is the
 * whole text as C's strtod reads it, finite (YAML's .inf/.nan spellings are not numbers either)
 * and within single precision; an integer is such a number with an integral value (1e3 counts),
 * decimal digit strings converted exactly.
 */
#ifndef SRC_NUMPARSE_H
#define SRC_NUMPARSE_H

#include "common.h"

typedef enum NumScan {
    NUM_OK,
    NUM_NOT_NUMBER,
    NUM_NOT_FINITE,   /* nan, inf, YAML's .inf/.nan, or overflowing a double (1e999) */
    NUM_TOO_LARGE,    /* finite, but beyond single precision (1e39) */
    NUM_SCAN_COUNT
} NumScan;

/* Scan a number; *out is set only on NUM_OK. */
NumScan num_scan(const char *text, double *out);

/* True for an optional sign followed by one or more decimal digits only. */
bool num_is_decimal_integer(const char *text);

typedef enum IntScan {
    INT_OK,
    INT_BELOW,        /* not an integer, or below lo: "expected an integer >= lo" */
    INT_ABOVE,        /* an integer above hi: "expected an integer in [lo, hi]" */
    INT_SCAN_COUNT
} IntScan;

/* Scan an integer in [lo, hi]; *out is set only on INT_OK. */
IntScan num_scan_integer(const char *text, int64_t lo, int64_t hi, int64_t *out);

/* Scan an integer in [0, 2^64 - 1] (a seed); *out is set only on INT_OK. */
IntScan num_scan_u64(const char *text, uint64_t *out);

#endif
