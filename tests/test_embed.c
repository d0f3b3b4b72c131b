/* The embedding API as a program outside the project would use it: only tristim.h (plus the
 * test helpers that run the command line). */
#include <criterion/criterion.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>

#include "testutil.h"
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

/* The documented flow up to the options: the data, a context, the scene, its options. */
static void open_scene(const char *path, Diag *diag, RenderContext **ctx, Scene **scene,
                       RenderOptions *opt)
{
    diag_init(diag);
    char data_dir[4096];
    cr_assert(datadir_find(data_dir, sizeof(data_dir), diag), "%s", diag->error);
    *ctx = render_context_create(data_dir, 2, diag);
    cr_assert_not_null(*ctx, "%s", diag->error);
    *scene = scene_load(path, data_dir, diag);
    cr_assert_not_null(*scene, "%s", diag->error);
    cr_assert(render_options_init(opt, *scene, diag), "%s", diag->error);
}

Test(embed, documented_flow_with_progress_and_stop, .timeout = 60)
{
    Diag diag;
    RenderContext *ctx;
    Scene *scene;
    RenderOptions opt;
    open_scene("scenes/furnace.yaml", &diag, &ctx, &scene, &opt);
    cr_assert_eq(opt.spp, 64);          /* from the scene's render: block */
    cr_assert_eq(opt.width, 160);
    opt.width = 20;
    opt.height = 15;
    opt.spp = 9;
    Watch watch = {0, 0, 0, 0};
    RenderHooks hooks = {0};
    hooks.progress = on_progress;
    hooks.progress_user = &watch;
    Image image;
    RenderStats stats;
    cr_assert(render_image(ctx, scene, &opt, &hooks, &image, &stats, &diag), "%s", diag.error);
    cr_assert_eq(watch.calls, 9);
    cr_assert_eq(stats.passes, 9);
    cr_assert_eq(stats.counters.paths, 9u * 20u * 15u);
    cr_assert_gt(stats.counters.rays, stats.counters.paths);
    cr_assert(!stats.stopped);
    cr_assert_eq(image.width, 20);
    /* The corner sees the background: Y = 1. */
    cr_assert_float_eq(image.xyz[1], 1.0f, 1e-5f);
    image_free(&image);

    /* A stop request ends the render after the current pass. */
    Watch stopper = {0, 0, 3, 0};
    hooks.progress_user = &stopper;
    hooks.stop = &stopper.stop;
    opt.spp = 1000;
    cr_assert(render_image(ctx, scene, &opt, &hooks, &image, &stats, &diag), "%s", diag.error);
    cr_assert(stats.stopped);
    cr_assert_eq(stats.passes, 3);
    image_free(&image);

    /* Bad options are input errors before any work. */
    opt.spp = 0;
    opt.time_s = 0.0;
    cr_assert(!render_image(ctx, scene, &opt, NULL, &image, &stats, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    scene_destroy(scene);
    render_context_destroy(ctx);
}

/* An embedding program's EXR carries the same tristim.* attributes as the command line's, so
 * `tristim merge` weighs the two renders of one scene by their samples. */
Test(embed, embedded_render_merges_with_a_cli_render, .timeout = 60)
{
    Diag diag;
    RenderContext *ctx;
    Scene *scene;
    RenderOptions opt;
    open_scene("scenes/cornell.yaml", &diag, &ctx, &scene, &opt);
    opt.width = 24;
    opt.height = 18;
    opt.spp = 3;
    opt.seed = 5;
    Image image;
    RenderStats stats;
    cr_assert(render_image(ctx, scene, &opt, NULL, &image, &stats, &diag), "%s", diag.error);
    char embedded[512], cli[512], merged[512], command[4096], output[8192];
    tu_tmp_path(embedded, sizeof(embedded), "embed_part.exr");
    tu_tmp_path(cli, sizeof(cli), "embed_cli_part.exr");
    tu_tmp_path(merged, sizeof(merged), "embed_merged.exr");
    RenderMeta meta;
    render_meta_init(&meta, scene, &opt, &stats);
    cr_assert(exr_write(embedded, &image, &meta.meta, &diag), "%s", diag.error);

    snprintf(command, sizeof(command), "%s render scenes/cornell.yaml --resolution 24x18 --spp 1 "
             "--seed 6 --quiet -o %s && %s merge %s %s %s", tu_cli(), cli, tu_cli(), merged,
             embedded, cli);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    cr_assert(strstr(output, "merged 2 images (4 spp in all)") != NULL, "%s", output);
    Image part, all;
    cr_assert(exr_read(cli, &part, &diag) && exr_read(merged, &all, &diag), "%s", diag.error);
    for (size_t i = 0; i < 3u * 24u * 18u; i++) {
        double expected = (3.0 * (double)image.xyz[i] + (double)part.xyz[i]) / 4.0;
        cr_assert_float_eq(all.xyz[i], expected, 1e-6 * (1.0 + fabs(expected)), "%zu", i);
    }
    image_free(&part);
    image_free(&all);
    image_free(&image);
    scene_destroy(scene);
    render_context_destroy(ctx);
}
