/* harness: what the fuzz targets in tests/fuzz/ share (tests only, never linked into tristim).
 *
 * A target is one file, tests/fuzz/fuzz_<name>.c, defining LLVMFuzzerTestOneInput: it feeds the
 * bytes to one parser through tristim's public functions and releases everything it got back,
 * whatever the verdict (an input error is the expected outcome for most inputs). The same file
 * is linked two ways: with libFuzzer by clang (`make fuzz`), and with replay.c by the test
 * compiler under the sanitizers (`make test` replays tests/fuzz/corpus/<name>/).
 *
 * Files the parsers read are written under the scratch directory: $TRISTIM_FUZZ_SCRATCH, or
 * build/fuzz/scratch, then a directory per target. Paths are relative to the repository root,
 * which is where the fuzzers and the replay run. Not thread-safe (one input at a time).
 */
#ifndef TESTS_FUZZ_HARNESS_H
#define TESTS_FUZZ_HARNESS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* libFuzzer's entry point; every target defines it. Returns 0. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* `out` = <scratch>/<target>/<name>, creating the directories (and any directory in `name`).
 * False when the path does not fit or a directory cannot be made. */
bool fuzz_scratch_path(char *out, size_t out_len, const char *target, const char *name);

/* Write `size` bytes to `path`, replacing it. */
bool fuzz_write_file(const char *path, const uint8_t *data, size_t size);

/* Copy the file `from` to `to` unless `to` exists already. */
bool fuzz_copy_once(const char *from, const char *to);

/* Abort with a message on a harness failure (not a finding in the code under test). */
void fuzz_fail(const char *what, const char *path);

#endif
