/* tristim: the public header for programs that embed the renderer.
 *
 *     #include <tristim.h>          (pkg-config --cflags --libs tristim)
 *
 *     Diag diag;  diag_init(&diag);
 *     char data_dir[4096];
 *     datadir_find(data_dir, sizeof(data_dir), &diag);        // cmf/ tables
 *     RenderContext *ctx = render_context_create(data_dir, 0, &diag);
 *     Scene *scene = scene_load("scene.yaml", data_dir, &diag);
 *     RenderOptions opt;  render_options_init(&opt, scene, &diag);   // defaults + render:
 *     opt.spp = 16;
 *     // or parse user text as the command line does: options_parse + render_options_resolve
 *     RenderHooks hooks = {0};  hooks.progress = my_callback;  hooks.progress_user = me;
 *     Image image;  RenderStats stats;
 *     if (render_image(ctx, scene, &opt, &hooks, &image, &stats, &diag)) {   // or NULL hooks
 *         // image.xyz: width * height * 3 floats, CIE XYZ, row-major from the top left
 *         RenderMeta meta;  render_meta_init(&meta, scene, &opt, &stats);
 *         exr_write("out.exr", &image, &meta.meta, &diag);   // `tristim merge` can weigh it
 *     } else {
 *         fprintf(stderr, "%s\n", diag.error);   // path:line:col: error: ...
 *     }
 *     image_free(&image);  scene_destroy(scene);  render_context_destroy(ctx);
 *
 * A long render survives being killed: set hooks.checkpoint_path (and hooks.checkpoint_every_s, and
 * a stop flag to end it early) to save its state; to continue it, render_state_load the file
 * against the same options and set hooks.resume (render_state.h). opt.first_sample (first_pass)
 * renders a range of the sequence, which `tristim merge` joins with the others.
 *
 * Every function reports failure by returning false/NULL with a Diag; the library never prints
 * or exits. See each module's header for its full contract.
 */
#ifndef SRC_TRISTIM_H
#define SRC_TRISTIM_H

#include "datadir.h"
#include "diag.h"
#include "image.h"
#include "options.h"
#include "progress.h"
#include "render.h"
#include "render_hooks.h"
#include "render_meta.h"
#include "render_state.h"
#include "scene.h"
#include "spectrum.h"

#endif
