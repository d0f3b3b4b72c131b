#include "spectra_builtin.h"

#include <stdio.h>
#include <string.h>

#include "arena.h"
#include "curve.h"
#include "diag.h"
#include "table.h"

const BuiltinSpectrum spectra_builtins[] = {
    {"E", BUILTIN_TABLE, "illuminant_e.csv", "relative_power", true,
     "CIE equal-energy illuminant E"},
    {"D65", BUILTIN_TABLE, "illuminant_d65.csv", "relative_power", true,
     "CIE standard illuminant D65 (daylight)"},
    {"A", BUILTIN_TABLE, "illuminant_a.csv", "relative_power", true,
     "CIE standard illuminant A (tungsten)"},
    {"F12", BUILTIN_TABLE, "illuminant_f12.csv", "relative_power", true,
     "CIE illuminant F12 (narrow-band fluorescent, spiky)"},
    {"BK7", BUILTIN_SELLMEIER, "sellmeier.csv", "BK7", false,
     "SCHOTT N-BK7 borosilicate crown glass, index of refraction (Sellmeier)"},
    {"SF11", BUILTIN_SELLMEIER, "sellmeier.csv", "SF11", false,
     "SCHOTT N-SF11 dense flint glass, strongly dispersive, index of refraction (Sellmeier)"},
    {"SiO2", BUILTIN_SELLMEIER, "sellmeier.csv", "SiO2", false,
     "fused silica (Malitson 1965), index of refraction (Sellmeier)"},
    {"Si_n", BUILTIN_TABLE, "si_green2008.csv", "n", false,
     "crystalline silicon, real part of the complex index (Green 2008)"},
    {"Si_k", BUILTIN_TABLE, "si_green2008.csv", "k", false,
     "crystalline silicon, extinction coefficient (Green 2008)"},
};

const int spectra_builtin_count = (int)ARRAY_LEN(spectra_builtins);

const BuiltinSpectrum *spectra_builtin_find(const char *name)
{
    for (int i = 0; i < spectra_builtin_count; i++) {
        if (strcmp(spectra_builtins[i].name, name) == 0) {
            return &spectra_builtins[i];
        }
    }
    return NULL;
}

/* Sellmeier terms from columns <prefix>_B and <prefix>_C of a table whose rows are terms. */
static bool load_sellmeier(const BuiltinSpectrum *builtin, const Table *table, Curve *curve,
                           Diag *diag)
{
    char b_name[64], c_name[64];
    snprintf(b_name, sizeof(b_name), "%s_B", builtin->column);
    snprintf(c_name, sizeof(c_name), "%s_C", builtin->column);
    int b = table_find_column(table, b_name);
    int c = table_find_column(table, c_name);
    SrcLoc at = srcloc_file(table->path);
    if (b < 1 || c < 1) {
        return diag_input(diag, &at, "no columns '%s' and '%s' (built-in spectrum %s)", b_name,
                          c_name, builtin->name);
    }
    if (table->rows < 1 || table->rows > CURVE_SELLMEIER_TERMS) {
        return diag_input(diag, &at, "expected 1 to %d Sellmeier terms, got %d",
                          CURVE_SELLMEIER_TERMS, table->rows);
    }
    *curve = curve_constant(0.0f);
    curve->kind = CURVE_SELLMEIER;
    /* Tables hold floats: the coefficients keep ~7 digits, which moves n by ~1e-8. */
    for (int r = 0; r < table->rows; r++) {
        const float *row = table->data + (size_t)r * (size_t)table->columns;
        curve->sellmeier_b[r] = (double)row[b];
        curve->sellmeier_c[r] = (double)row[c];
    }
    return true;
}

bool spectra_builtin_load(const BuiltinSpectrum *builtin, const char *data_dir,
                          const SrcLoc *loc, Arena *arena, Curve *curve, Diag *diag)
{
    char path[4096];
    snprintf(path, sizeof(path), "%s/%s", data_dir, builtin->file);
    Table table;
    if (!table_load(path, loc, arena, &table, diag)) {
        return false;
    }
    if (builtin->form == BUILTIN_SELLMEIER) {
        return load_sellmeier(builtin, &table, curve, diag);
    }
    int column = table_find_column(&table, builtin->column);
    if (column < 1) {
        SrcLoc at = srcloc_file(table.path);
        return diag_input(diag, &at, "no column '%s' (built-in spectrum %s)", builtin->column,
                          builtin->name);
    }
    float *lambda = NULL;
    float *values = NULL;
    if (!table_extract(&table, column, arena, &lambda, &values, diag)) {
        return false;
    }
    *curve = curve_piecewise(lambda, values, table.rows);
    return true;
}
