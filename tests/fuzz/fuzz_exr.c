/* fuzz_exr: an EXR read as `tristim compare` and `tristim merge` read one: the pixels
 * (exr_read), the merge weight (render_meta_read_weight, the tristim.* string attributes),
 * then the statistics and the weighted mean over what was read. */
#include "compare.h"
#include "diag.h"
#include "harness.h"
#include "image.h"
#include "render_meta.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char path[1024];
    if (!fuzz_scratch_path(path, sizeof(path), "exr", "input.exr") ||
        !fuzz_write_file(path, data, size)) {
        fuzz_fail("cannot write", path);
    }
    Diag diag;
    diag_init(&diag);
    double weight = 1.0;
    Diag weight_diag;
    diag_init(&weight_diag);
    (void)render_meta_read_weight(path, &weight, &weight_diag);
    Image image;
    if (exr_read(path, &image, &diag)) {
        CmpRect rect = cmp_full_rect(image.width, image.height);
        CmpStats stats;
        cmp_stats(&image, &image, &rect, &stats);
        Image merged;
        if (cmp_merge(&image, &weight, 1, &merged, &diag)) {
            image_free(&merged);
        }
        image_free(&image);
    }
    return 0;
}
