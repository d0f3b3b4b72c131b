/* testutil: helpers shared by the test binaries (paths, temporary files, running the CLI).
 *
 * Tests run from the repository root and write only under build/tests/tmp/.
 */
#ifndef TESTS_TESTUTIL_H
#define TESTS_TESTUTIL_H

#include <stdbool.h>
#include <stddef.h>

/* The data directory of the source tree ("cmf"). */
const char *tu_data_dir(void);

/* Directory for test outputs (created on first use): build/tests/tmp/<name>. Returns a pointer
 * to a static buffer per call site content; copy it if needed. */
void tu_tmp_path(char *out, size_t out_len, const char *name);

/* Path of the sanitizer-built CLI (build/test/tristim). */
const char *tu_cli(void);

/* Run a shell command, capture stdout+stderr (truncated to out_len - 1) and return its exit
 * status (-1 when it did not exit normally). */
int tu_run(const char *command, char *out, size_t out_len);

/* True when the file exists. */
bool tu_file_exists(const char *path);

/* Write `text` to `path` (overwriting). */
bool tu_write_file(const char *path, const char *text);

/* Write a UV sphere of radius 1 about the origin as an ASCII PLY without normals: nu segments
 * around y, nv rings (nu (nv - 1) + 2 vertices, 2 nu (nv - 1) triangles), wound counter-
 * clockwise seen from outside. False when it cannot be written. */
bool tu_write_uv_sphere(const char *path, int nu, int nv);

#endif
