/* fuzz_table: the CSV table reader (cmf/ tables and scene `file:` spectra), then every column
 * extracted as the scene loader extracts a spectrum. */
#include "arena.h"
#include "diag.h"
#include "harness.h"
#include "table.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[1024];
    if (!fuzz_scratch_path(path, sizeof(path), "table", "input.csv") ||
        !fuzz_write_file(path, data, size)) {
        fuzz_fail("cannot write", path);
    }
    Arena arena;
    arena_init(&arena);
    Table table;
    Diag diag;
    diag_init(&diag);
    if (table_load(path, NULL, &arena, &table, &diag)) {
        for (int c = 1; c < table.columns; c++) {
            float *lambda = NULL;
            float *values = NULL;
            (void)table_find_column(&table, table.names[c]);
            (void)table_extract(&table, c, &arena, &lambda, &values, &diag);
        }
    }
    arena_free(&arena);
    return 0;
}
