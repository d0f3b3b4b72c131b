/* The embedding API as a program outside the project would use it: only tristim.h. */
#include <criterion/criterion.h>
#include <signal.h>

#include "tristim.h"

typedef struct Watch {
    int calls;
    int last_done;
    int stop_after;
    volatile sig_atomic_t stop;
} Watch;

static void on_progress(const RenderProgress *p, void *user)
{
    Watch *w = user;
    w->calls++;
    cr_assert_eq(p->passes_done, w->last_done + 1, "passes are reported one by one");
    w->last_done = p->passes_done;
    cr_assert_geq(p->elapsed_s, 0.0);
    if (w->stop_after > 0 && p->passes_done >= w->stop_after) {
        w->stop = 1;
    }
}

Test(embed, documented_flow_with_progress_and_stop, .timeout = 60)
{
    Diag diag;
    diag_init(&diag);
    char data_dir[4096];
    cr_assert(datadir_find(data_dir, sizeof(data_dir), &diag), "%s", diag.error);
    RenderContext *ctx = render_context_create(data_dir, 2, &diag);
    cr_assert_not_null(ctx, "%s", diag.error);
    Scene *scene = scene_load("scenes/furnace.yaml", data_dir, &diag);
    cr_assert_not_null(scene, "%s", diag.error);
    RenderOptions opt;
    cr_assert(render_options_init(&opt, scene, &diag), "%s", diag.error);
    cr_assert_eq(opt.spp, 64);          /* from the scene's render: block */
    cr_assert_eq(opt.width, 160);
    opt.width = 20;
    opt.height = 15;
    opt.spp = 9;
    Watch watch = {0, 0, 0, 0};
    opt.progress = on_progress;
    opt.progress_user = &watch;
    Image image;
    RenderStats stats;
    cr_assert(render_image(ctx, scene, &opt, &image, &stats, &diag), "%s", diag.error);
    cr_assert_eq(watch.calls, 9);
    cr_assert_eq(stats.passes, 9);
    cr_assert_eq(stats.paths, 9u * 20u * 15u);
    cr_assert_gt(stats.rays, stats.paths);
    cr_assert(!stats.stopped);
    cr_assert_eq(image.width, 20);
    /* The corner sees the background: Y = 1. */
    cr_assert_float_eq(image.xyz[1], 1.0f, 1e-5f);
    image_free(&image);

    /* A stop request ends the render after the current pass. */
    Watch stopper = {0, 0, 3, 0};
    opt.progress_user = &stopper;
    opt.stop = &stopper.stop;
    opt.spp = 1000;
    cr_assert(render_image(ctx, scene, &opt, &image, &stats, &diag), "%s", diag.error);
    cr_assert(stats.stopped);
    cr_assert_eq(stats.passes, 3);
    image_free(&image);

    /* Bad options are input errors before any work. */
    opt.stop = NULL;
    opt.spp = 0;
    opt.time_s = 0.0;
    cr_assert(!render_image(ctx, scene, &opt, &image, &stats, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    scene_destroy(scene);
    render_context_destroy(ctx);
}
