/* fuzz_checkpoint: the checkpoint reader of --resume (render_state_load), then every section a
 * resume reads looked up. The render's options are the defaults, its scene and build hashes 0; a
 * seed from another build is refused at its identity, so the mutations that get past the header and
 * the checksum test the section walk and the identity comparison.
 */
#include "diag.h"
#include "harness.h"
#include "options.h"
#include "render_state.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[1024];
    if (!fuzz_scratch_path(path, sizeof(path), "checkpoint", "input.state") ||
        !fuzz_write_file(path, data, size)) {
        fuzz_fail("cannot write", path);
    }
    RenderOptions options;
    options_defaults(&options);
    RenderState state;
    Diag diag;
    diag_init(&diag);
    if (render_state_load(&state, path, &options, 0, 0, &diag)) {
        static const char *const TAGS[] = {"loop",        "wl_auto",      "pt.film",
                                           "pt.samples",  "pt.counters",  "ppm.pixels",
                                           "ppm.scalars", "ppm.counters", "curve.rows"};
        for (size_t i = 0; i < sizeof(TAGS) / sizeof(TAGS[0]); i++) {
            size_t bytes = 0;
            (void)render_state_find(&state, TAGS[i], &bytes);
        }
        render_state_free(&state);
    }
    return 0;
}
