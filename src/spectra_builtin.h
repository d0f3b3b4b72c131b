/* spectra_builtin: the catalogue of built-in spectra that scenes name (illuminants, glasses,
 * silicon).
 *
 * Contract: the catalogue is a constant table, so it is thread-safe and owns nothing. Each entry
 * names a CSV table in the data directory (cmf/); spectra_builtin_load reads it into a Curve
 * whose sample arrays live in the caller's Arena (freed with it). Illuminants load as tabulated,
 * in relative power (E, D65 and A are 100 at 560 nm, F12 has its own scale); render setup
 * normalises them to luminance 1 (`illuminant`).
 */
#ifndef SRC_SPECTRA_BUILTIN_H
#define SRC_SPECTRA_BUILTIN_H

#include "common.h"

struct Arena;
struct Curve;
struct Diag;

typedef enum BuiltinForm {
    BUILTIN_TABLE,               /* a column of a wavelength table: piecewise linear */
    BUILTIN_SELLMEIER,           /* Sellmeier coefficients: columns <column>_B and <column>_C
                                    (um^2) of a table indexed by term 1, 2, 3 */
    BUILTIN_FORM_COUNT
} BuiltinForm;

typedef struct BuiltinSpectrum {
    const char *name;            /* as written in scenes */
    BuiltinForm form;
    const char *file;            /* CSV in the data directory */
    const char *column;          /* column name (or column prefix) in that file */
    bool illuminant;             /* normalised to luminance Y = 1 at render setup */
    const char *description;     /* one line: what it is and where the data come from */
} BuiltinSpectrum;

/* The catalogue, and its length. */
extern const BuiltinSpectrum spectra_builtins[];
extern const int spectra_builtin_count;

/* The built-in called `name` (exact match), or NULL. */
const BuiltinSpectrum *spectra_builtin_find(const char *name);

/* Load a built-in's data into `curve` (sample arrays in `arena`). `loc` is the scene position
 * that named it, used when its file cannot be read; NULL when no scene named it. */
bool spectra_builtin_load(const BuiltinSpectrum *builtin, const char *data_dir,
                          const SrcLoc *loc, struct Arena *arena, struct Curve *curve,
                          struct Diag *diag);

#endif
