/* progress: the text of a running render's progress line — fraction done by whichever limit
 * (samples, passes or time) is nearer, passes, rate, elapsed time and ETA — for the command
 * line and for embedding programs that show progress their own way; and the summary line of
 * a finished render.
 *
 * Contract: pure formatting into caller buffers (always NUL-terminated); no state,
 * thread-safe.
 */
#ifndef SRC_PROGRESS_H
#define SRC_PROGRESS_H

#include <stddef.h>

#include "options.h"
#include "render_hooks.h"
#include "render_stats.h"

/* "  42.0%  12/64 spp  1.00 M samples/s  elapsed 0:12  ETA 0:17" (photons/s and passes for
 * ppm). */
void progress_format(const RenderProgress *progress, char *out, size_t cap);

/* A live progress line on a terminal: when it was last drawn (seconds of a monotonic clock) and
 * how long it was. Starts as {-1, 0}. */
typedef struct ProgressLine {
    double last_draw;
    int last_length;
} ProgressLine;

/* What to write to a terminal to redraw `line` for `progress` at `now` (the same clock): a
 * carriage return, the line, blanks over the rest of a longer previous one; "" when it was drawn
 * less than 0.1 s ago and this is not the last pass. */
void progress_redraw(ProgressLine *line, const RenderProgress *progress, double now, char *out,
                     size_t cap);

/* What a finished render did, in one line: "320x240, pt, tristimulus:1, 64 spp in 2.00 s
 * (1.00 M samples/s, 5.37 M rays/s, 3 lanes, 2 threads)"; for ppm the radius schedule, passes,
 * photons, photon rate, lookup share and memory; then ", 2 checkpoint saves failed" when
 * any did. With wavelengths auto the mode reads
 * "hero:15 (auto; efficiency tristimulus:1 0.41, ...)" (wl_auto_format_line). */
void progress_format_summary(const RenderOptions *options, const RenderStats *stats, char *out,
                             size_t cap);

/* Seconds as m:ss or h:mm:ss; "--:--" when unknown (negative, NaN or absurdly long). */
void progress_format_duration(double seconds, char *out, size_t cap);

/* A rate scaled to k/M/G with a trailing space ("1.00 M "), for "<rate>samples/s". */
void progress_format_rate(double rate, char *out, size_t cap);

#endif
