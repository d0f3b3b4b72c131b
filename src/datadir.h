/* datadir: locate the directory of spectral tables (cmf/) at run time.
 *
 * Search order, first match wins (a match is a directory holding cie1931_2deg_1nm.csv):
 *   1. $TRISTIM_DATA_DIR (when set it must be valid: an invalid override is an error, not
 *      silently skipped);
 *   2. relative to the file holding this code (the executable, or libtristim.so when the
 *      library is embedded): ../share/tristim/cmf (installed layout), then ../cmf, ../../cmf
 *      and ../../../cmf (source tree: bin/, build/, build/tests/);
 *   3. the current directory's cmf/.
 * Thread-safe; reads the environment.
 */
#ifndef SRC_DATADIR_H
#define SRC_DATADIR_H

#include "common.h"

struct Diag;

#define DATADIR_ENV "TRISTIM_DATA_DIR"

/* Write the data directory into `out`. Input error naming what was tried when none is found. */
bool datadir_find(char *out, size_t out_len, struct Diag *diag);

#endif
