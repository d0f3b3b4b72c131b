#include "table.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "arena.h"
#include "diag.h"

#define TABLE_MAX_COLUMNS 64
#define TABLE_MAX_LINE 4096

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    size_t len = strlen(s);
    while (len > 0 && (s[len - 1] == ' ' || s[len - 1] == '\t' || s[len - 1] == '\r' ||
                       s[len - 1] == '\n')) {
        s[--len] = '\0';
    }
    return s;
}

static bool is_blank(const char *s)
{
    for (; *s; s++) {
        if (*s != ' ' && *s != '\t' && *s != '\r' && *s != '\n') {
            return false;
        }
    }
    return true;
}

/* Split `line` at commas into at most TABLE_MAX_COLUMNS fields; records each field's 1-based
 * column. Returns the field count, or -1 when there are too many. */
static int split_fields(char *line, char **fields, int *cols)
{
    int count = 0;
    char *start = line;
    for (char *p = line;; p++) {
        if (*p == ',' || *p == '\0') {
            bool end = *p == '\0';
            if (count == TABLE_MAX_COLUMNS) {
                return -1;
            }
            *p = '\0';
            char *field = start;
            while (*field == ' ' || *field == '\t') {
                field++;
            }
            cols[count] = (int)(field - line) + 1;
            fields[count++] = trim(field);
            if (end) {
                break;
            }
            start = p + 1;
        }
    }
    return count;
}

typedef struct Rows {
    float *data;
    int count;      /* floats stored */
    int capacity;
} Rows;

bool table_load(const char *path, const SrcLoc *loc, Arena *arena, Table *table, Diag *diag)
{
    memset(table, 0, sizeof(*table));
    FILE *file = fopen(path, "r");
    if (!file) {
        if (loc && loc->line > 0) {
            return diag_input(diag, loc, "cannot read '%s': %s", path, strerror(errno));
        }
        return diag_input(diag, NULL, "cannot read '%s': %s", path, strerror(errno));
    }
    const char *saved_path = arena_strdup(arena, path, diag);
    if (!saved_path) {
        fclose(file);
        return false;
    }
    table->path = saved_path;
    Rows rows = {NULL, 0, 0};
    char line[TABLE_MAX_LINE];
    char *fields[TABLE_MAX_COLUMNS];
    int cols[TABLE_MAX_COLUMNS];
    int line_no = 0;
    bool ok = true;
    double previous_lambda = -INFINITY;
    while (ok && fgets(line, sizeof(line), file)) {
        line_no++;
        SrcLoc here = {saved_path, line_no, 1};
        size_t len = strlen(line);
        if (len == sizeof(line) - 1 && line[len - 1] != '\n') {
            ok = diag_input(diag, &here, "line longer than %d characters", TABLE_MAX_LINE - 2);
            break;
        }
        if (line[0] == '#' || is_blank(line)) {
            continue;
        }
        int count = split_fields(line, fields, cols);
        if (count < 0) {
            ok = diag_input(diag, &here, "more than %d columns", TABLE_MAX_COLUMNS);
            break;
        }
        if (!table->names) {
            if (count < 2) {
                ok = diag_input(diag, &here,
                                "expected a header with a wavelength column and at least one "
                                "value column, got %d column", count);
                break;
            }
            const char **names = arena_alloc(arena, (size_t)count, sizeof(*names), diag);
            if (!names) {
                ok = false;
                break;
            }
            for (int i = 0; i < count && ok; i++) {
                names[i] = arena_strdup(arena, fields[i], diag);
                ok = names[i] != NULL;
            }
            table->names = names;
            table->columns = count;
            continue;
        }
        if (count != table->columns) {
            ok = diag_input(diag, &here, "expected %d values, got %d", table->columns, count);
            break;
        }
        if (!array_reserve((void **)&rows.data, &rows.capacity, rows.count + count,
                           sizeof(float), diag)) {
            ok = false;
            break;
        }
        for (int i = 0; i < count; i++) {
            SrcLoc field_loc = {saved_path, line_no, cols[i]};
            char *end = NULL;
            errno = 0;
            double value = strtod(fields[i], &end);
            if (end == fields[i] || *end != '\0' || !isfinite(value) || errno == ERANGE) {
                ok = diag_input(diag, &field_loc, "expected a finite number, got \"%s\"",
                                fields[i]);
                break;
            }
            if (i == 0) {
                if (value <= previous_lambda) {
                    ok = diag_input(diag, &field_loc,
                                    "wavelengths must increase strictly (%g follows %g)", value,
                                    previous_lambda);
                    break;
                }
                previous_lambda = value;
            }
            rows.data[rows.count++] = (float)value;
        }
    }
    if (ok && ferror(file)) {
        ok = diag_input(diag, NULL, "%s: read error", saved_path);
    }
    fclose(file);
    if (ok && !table->names) {
        SrcLoc at = srcloc_file(saved_path);
        ok = diag_input(diag, &at, "no header row");
    } else if (ok && rows.count == 0) {
        SrcLoc at = srcloc_file(saved_path);
        ok = diag_input(diag, &at, "no data rows");
    }
    if (ok) {
        table->rows = rows.count / table->columns;
        table->data = arena_alloc(arena, (size_t)rows.count, sizeof(float), diag);
        ok = table->data != NULL;
        if (ok) {
            memcpy(table->data, rows.data, (size_t)rows.count * sizeof(float));
        }
    }
    free(rows.data);
    return ok;
}

int table_find_column(const Table *table, const char *name)
{
    for (int i = 0; i < table->columns; i++) {
        if (strcmp(table->names[i], name) == 0) {
            return i;
        }
    }
    return -1;
}

bool table_extract(const Table *table, int column, Arena *arena, float **lambda, float **values,
                   Diag *diag)
{
    ASSERT(column > 0 && column < table->columns);
    *lambda = arena_alloc(arena, (size_t)table->rows, sizeof(float), diag);
    *values = arena_alloc(arena, (size_t)table->rows, sizeof(float), diag);
    if (!*lambda || !*values) {
        return false;
    }
    for (int r = 0; r < table->rows; r++) {
        (*lambda)[r] = table->data[(size_t)r * (size_t)table->columns];
        (*values)[r] = table->data[(size_t)r * (size_t)table->columns + (size_t)column];
    }
    return true;
}
