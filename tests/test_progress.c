/* The live progress line: redrawn at most every 0.1 s but always for the last pass, each redraw
 * blanking what is left of a longer line before it. */
#include <criterion/criterion.h>
#include <string.h>

#include "progress.h"

static RenderProgress pass(int done, int total)
{
    RenderProgress p = {done, total, 1.0, 0.0, 1000.0, 0.0};
    return p;
}

Test(progress, redraws_at_most_every_tenth_of_a_second_and_always_the_last_pass)
{
    ProgressLine line = {-1.0, 0};
    char out[512];
    RenderProgress first = pass(1, 1000);
    progress_redraw(&line, &first, 10.0, out, sizeof(out));
    char expected[256];
    char text[192];
    progress_format(&first, text, sizeof(text));
    snprintf(expected, sizeof(expected), "\r%s", text);
    cr_assert_str_eq(out, expected);
    cr_assert_eq(line.last_length, (int)strlen(text));
    RenderProgress second = pass(2, 1000);
    progress_redraw(&line, &second, 10.05, out, sizeof(out));
    cr_assert_str_eq(out, "", "redrawn after 0.05 s");
    RenderProgress last = pass(1000, 1000);
    progress_redraw(&line, &last, 10.06, out, sizeof(out));
    cr_assert(out[0] == '\r', "the last pass is drawn at once");
}

Test(progress, a_shorter_line_blanks_the_rest_of_the_longer_one)
{
    ProgressLine line = {-1.0, 0};
    char out[512];
    RenderProgress long_line = pass(999, 1000);
    long_line.elapsed_s = 36000.0;
    progress_redraw(&line, &long_line, 1.0, out, sizeof(out));
    int longer = line.last_length;
    RenderProgress short_line = pass(1, 0);
    progress_redraw(&line, &short_line, 2.0, out, sizeof(out));
    char text[192];
    progress_format(&short_line, text, sizeof(text));
    cr_assert_lt((int)strlen(text), longer);
    cr_assert_eq((int)strlen(out), 1 + longer, "%s", out);
    cr_assert(strncmp(out + 1, text, strlen(text)) == 0);
    cr_assert_eq(strspn(out + 1 + strlen(text), " "), (size_t)(longer - (int)strlen(text)));
}
