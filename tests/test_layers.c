/* The layering check (make layers, tests/check_layers.sh): the real src/ follows the order of
 * docs/ARCHITECTURE.md, and copies of src/ with an upward include or an unlisted module fail with
 * a message that names the file, the line and the include. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <string.h>

#include "testutil.h"

static char output[65536];

/* Run the checker on `src_dir` (its document is src_dir/../docs/ARCHITECTURE.md), return the
 * exit status; its messages land in `output`. */
static int check_layers(const char *src_dir)
{
    char command[1024];
    snprintf(command, sizeof(command), "sh tests/check_layers.sh %s", src_dir);
    return tu_run(command, output, sizeof(output));
}

/* A fresh copy of src/ and docs/ARCHITECTURE.md in build/tests/tmp/<name>/; `src_dir` gets the
 * copy's src/. Criterion runs tests in parallel processes: each test has its own copy. */
static void copy_tree(char *src_dir, size_t len, const char *name)
{
    char root[512];
    tu_tmp_path(root, sizeof(root), name);
    char command[4096];
    snprintf(command, sizeof(command),
             "rm -rf %s && mkdir -p %s/docs && cp -R src %s/src"
             " && cp docs/ARCHITECTURE.md %s/docs/", root, root, root, root);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    snprintf(src_dir, len, "%s/src", root);
}

/* Append `line` (with its newline) to src_dir/file; returns the line number it lands on. */
static int append_line(const char *src_dir, const char *file, const char *line)
{
    char path[1024];
    snprintf(path, sizeof(path), "%s/%s", src_dir, file);
    FILE *f = fopen(path, "r");
    cr_assert_not_null(f, "%s", path);
    int lines = 0;
    int c;
    while ((c = fgetc(f)) != EOF) {
        lines += c == '\n';
    }
    fclose(f);
    f = fopen(path, "a");
    cr_assert_not_null(f, "%s", path);
    cr_assert(fprintf(f, "%s\n", line) > 0);
    cr_assert_eq(fclose(f), 0);
    return lines + 1;
}

static void write_src(const char *src_dir, const char *file, const char *text)
{
    char path[1024];
    snprintf(path, sizeof(path), "%s/%s", src_dir, file);
    cr_assert(tu_write_file(path, text), "%s", path);
}

static void expect_in_output(const char *text)
{
    cr_assert(strstr(output, text) != NULL, "expected \"%s\" in:\n%s", text, output);
}

/* The real tree: every include points down the order, no cycle, every module listed. */
Test(layers, real_src_follows_architecture_md)
{
    cr_assert_eq(check_layers("src"), 0, "%s", output);
    cr_assert_eq(output[0], '\0', "%s", output);
}

/* Append `#include "render.h"` to `file` (of module `module`) in a copy of src/ named `copy`:
 * the check must fail and name the file, the line and both modules. */
static void expect_upward_include_fails(const char *copy, const char *file, const char *module)
{
    char src_dir[512];
    copy_tree(src_dir, sizeof(src_dir), copy);
    int line = append_line(src_dir, file, "#include \"render.h\"");
    cr_assert_eq(check_layers(src_dir), 1, "%s", output);
    char expected[1024];
    snprintf(expected, sizeof(expected),
             "%s/%s:%d: includes \"render.h\" (module render, layer ", src_dir, file, line);
    expect_in_output(expected);
    snprintf(expected, sizeof(expected), ") from module %s (layer ", module);
    expect_in_output(expected);
}

Test(layers, upward_include_in_a_source_file_fails)
{
    expect_upward_include_fails("layers_upward_c", "arena.c", "arena");
    /* render reaches arena again (render.c -> color.h -> arena.h): the cycle is named too. */
    expect_in_output("include cycle: arena -> render -> ");
}

Test(layers, upward_include_in_a_header_fails)
{
    expect_upward_include_fails("layers_upward_h", "vecmath.h", "vecmath");
}

Test(layers, unlisted_module_fails)
{
    char src_dir[512];
    copy_tree(src_dir, sizeof(src_dir), "layers_unlisted");
    write_src(src_dir, "newmod.h", "#include \"common.h\"\n");
    write_src(src_dir, "newmod.c", "#include \"newmod.h\"\n#include \"diag.h\"\n");
    cr_assert_eq(check_layers(src_dir), 1, "%s", output);
    char expected[1024];
    snprintf(expected, sizeof(expected), "%s/newmod.c:1: module newmod is not listed in ", src_dir);
    expect_in_output(expected);
    snprintf(expected, sizeof(expected), "%s/newmod.h:1: module newmod is not listed in ", src_dir);
    expect_in_output(expected);
    expect_in_output("docs/ARCHITECTURE.md: add a line for it to the layers block");
}

/* <module>_<part> files belong to <module> when not listed themselves (image_exr.c -> image). */
Test(layers, module_part_files_belong_to_their_module)
{
    char src_dir[512];
    copy_tree(src_dir, sizeof(src_dir), "layers_part");
    write_src(src_dir, "image_webp.c", "#include \"image.h\"\n#include \"color.h\"\n");
    check_layers(src_dir);
    cr_assert(strstr(output, "image_webp") == NULL, "%s", output);
    /* A part may not reach above its module either. */
    int line = append_line(src_dir, "image_webp.c", "#include \"film.h\"");
    cr_assert_eq(check_layers(src_dir), 1, "%s", output);
    char expected[1024];
    snprintf(expected, sizeof(expected),
             "%s/image_webp.c:%d: includes \"film.h\" (module film, layer ", src_dir, line);
    expect_in_output(expected);
    expect_in_output("from module image (layer ");
}
