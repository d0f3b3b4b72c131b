/* table: reader for the project's CSV data tables (cmf/ and scene `file:` spectra).
 *
 * Format: lines starting with '#' are comments (they name the source); the first other line is
 * a header of comma-separated column names; every following non-blank line holds one number per
 * column. The first column is the wavelength in nm and must increase strictly.
 *
 * Contract: table_load stores names and data in the caller's Arena (freed with it). Errors are
 * input errors located as `path:line:col` at the offending field.
 */
#ifndef SRC_TABLE_H
#define SRC_TABLE_H

#include "common.h"

struct Arena;
struct Diag;

typedef struct Table {
    const char *path;
    int rows;
    int columns;
    const char **names;      /* columns entries */
    float *data;             /* rows x columns, row-major */
} Table;

/* Load `path`. `loc`, when non-NULL, is the place that asked for the file (a scene node); an
 * unreadable file is then reported there, naming the file. */
bool table_load(const char *path, const SrcLoc *loc, struct Arena *arena, Table *table,
                struct Diag *diag);

/* Index of the column called `name` (exact match), or -1. */
int table_find_column(const Table *table, const char *name);

/* Copy column `column` (and the wavelength column) into fresh arena arrays. */
bool table_extract(const Table *table, int column, struct Arena *arena, float **lambda,
                   float **values, struct Diag *diag);

#endif
