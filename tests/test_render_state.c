/* The checkpoint file: its sections and checks (truncation, damage, an older format, another
 * scene, other options or another build refused), the path counters' section, and, end to end
 * through the command line, renders killed with SIGKILL at random moments and resumed, each
 * ending bit-identical to the uninterrupted image (pt and ppm); SIGTERM writing the image and
 * the checkpoint within a second; and the faults a long render meets: checkpoint saves that
 * fail (a full file system, the directory removed) while the render goes on, a stop in the
 * middle of a long photon pass, each followed by a resume. */
#define _GNU_SOURCE   /* unshare and mount: a private file system that fills up */
#include <criterion/criterion.h>
#include <errno.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "diag.h"
#include "image.h"
#include "integrator.h"
#include "options.h"
#include "path_counters.h"
#include "render_state.h"
#include "testutil.h"

static char output[65536];

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static void sleep_s(double seconds)
{
    struct timespec ts = {(time_t)seconds, (long)((seconds - (double)(time_t)seconds) * 1e9)};
    nanosleep(&ts, NULL);
}

static void tmp(char *out, size_t len, const char *name)
{
    tu_tmp_path(out, len, name);
    remove(out);
}

static RenderOptions test_options(void)
{
    RenderOptions o;
    options_defaults(&o);
    o.width = 8;
    o.height = 4;
    return o;
}

/* The scene file and the build of test_options' render. */
#define SCENE_HASH 0x1234u
#define BUILD_HASH 0x5678u

/* ---- the file ------------------------------------------------------------------------------ */

Test(render_state, sections_round_trip_through_a_file)
{
    RenderOptions o = test_options();
    RenderState st;
    render_state_init(&st);
    render_state_put_identity(&st, &o, SCENE_HASH, BUILD_HASH);
    double sums[5] = {1.0, 2.5, -3.0, 1e300, 0.0};
    render_state_put(&st, "sums", sums, sizeof(sums));
    render_state_put(&st, "empty", NULL, 0);
    char path[512];
    tmp(path, sizeof(path), "state_round_trip.st");
    Diag diag;
    diag_init(&diag);
    cr_assert(render_state_write(&st, path, &diag), "%s", diag.error);
    RenderState back;
    cr_assert(render_state_load(&back, path, &o, SCENE_HASH, BUILD_HASH, &diag), "%s",
              diag.error);
    double got[5];
    cr_assert(render_state_get(&back, "sums", got, sizeof(got), &diag), "%s", diag.error);
    cr_assert(memcmp(got, sums, sizeof(sums)) == 0);
    size_t bytes = 1;
    cr_assert(render_state_find(&back, "empty", &bytes) != NULL && bytes == 0);
    /* A section of another size, or none, is an input error naming it. */
    double fewer[4];
    cr_assert(!render_state_get(&back, "sums", fewer, sizeof(fewer), &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strstr(diag.error, "'sums'") != NULL, "%s", diag.error);
    diag_init(&diag);
    cr_assert(!render_state_get(&back, "film", fewer, sizeof(fewer), &diag));
    cr_assert(strstr(diag.error, "'film'") != NULL, "%s", diag.error);
    render_state_free(&back);
    render_state_free(&st);
}

/* Every truncation and a flipped byte anywhere are refused as input errors. */
Test(render_state, truncated_or_damaged_files_are_refused)
{
    RenderOptions o = test_options();
    RenderState st;
    render_state_init(&st);
    render_state_put_identity(&st, &o, SCENE_HASH, BUILD_HASH);
    float film[96];
    for (int i = 0; i < 96; i++) {
        film[i] = (float)i;
    }
    render_state_put(&st, "film", film, sizeof(film));
    char path[512];
    char cut[512];
    tmp(path, sizeof(path), "state_whole.st");
    tmp(cut, sizeof(cut), "state_cut.st");
    Diag diag;
    diag_init(&diag);
    cr_assert(render_state_write(&st, path, &diag));
    FILE *f = fopen(path, "rb");
    cr_assert(f);
    unsigned char whole[8192];
    size_t n = fread(whole, 1, sizeof(whole), f);
    fclose(f);
    cr_assert(n > 100 && n < sizeof(whole));
    for (size_t len = 0; len < n; len += (len < 64 ? 1 : 37)) {
        f = fopen(cut, "wb");
        cr_assert(fwrite(whole, 1, len, f) == len || len == 0);
        fclose(f);
        RenderState back;
        diag_init(&diag);
        cr_assert(!render_state_load(&back, cut, &o, SCENE_HASH, BUILD_HASH, &diag),
                  "%zu of %zu bytes accepted", len, n);
        cr_assert_eq(diag.kind, DIAG_INPUT, "%s", diag.error);
    }
    for (size_t at = 0; at < n; at += 13) {
        unsigned char damaged[8192];
        memcpy(damaged, whole, n);
        damaged[at] ^= 0x20;
        f = fopen(cut, "wb");
        cr_assert(fwrite(damaged, 1, n, f) == n);
        fclose(f);
        RenderState back;
        diag_init(&diag);
        cr_assert(!render_state_load(&back, cut, &o, SCENE_HASH, BUILD_HASH, &diag),
                  "byte %zu flipped, accepted", at);
        cr_assert_eq(diag.kind, DIAG_INPUT, "%s", diag.error);
    }
    render_state_free(&st);
}

/* Write a state holding only the identity of a render with `o` to the temporary file `name`,
 * its path into path[0..len). */
static void write_identity(const RenderOptions *o, const char *name, char *path, size_t len)
{
    RenderState st;
    render_state_init(&st);
    render_state_put_identity(&st, o, SCENE_HASH, BUILD_HASH);
    tmp(path, len, name);
    Diag diag;
    diag_init(&diag);
    cr_assert(render_state_write(&st, path, &diag), "%s", diag.error);
    render_state_free(&st);
}

/* A file of format 1 (before the path counters were one record, path_counters.h) is refused
 * at its header, naming its format, whatever its sections hold. */
Test(render_state, an_older_format_is_refused_at_its_header)
{
    RenderOptions o = test_options();
    char path[512];
    write_identity(&o, "state_format.st", path, sizeof(path));
    FILE *f = fopen(path, "r+b");
    cr_assert(f);
    /* The header: 16 bytes of magic, the byte-order mark, the format version (u32 each). */
    uint32_t version = 1;
    cr_assert(fseek(f, 16 + sizeof(uint32_t), SEEK_SET) == 0);
    cr_assert(fwrite(&version, sizeof(version), 1, f) == 1);
    fclose(f);
    RenderState back;
    Diag diag;
    diag_init(&diag);
    cr_assert(!render_state_load(&back, path, &o, SCENE_HASH, BUILD_HASH, &diag));
    cr_assert_eq(diag.kind, DIAG_INPUT);
    cr_assert(strstr(diag.error, "checkpoint of another format or byte order (format 1)") != NULL,
              "%s", diag.error);
}

/* Counts that differ in every counter and worker: counter k (list order) of worker w holds
 * (k + 1) * 100^w. */
static PathCounters distinct_counts(uint64_t scale)
{
    PathCounters c;
    uint64_t k = 0;
#define DISTINCT(name, price_ns, level_price_ns) c.name = ++k * scale;
    PATH_COUNTERS(DISTINCT)
#undef DISTINCT
    return c;
}

/* Every counter of the list is summed over the workers into the statistics, and its total
 * survives a checkpoint file, restored into worker 0 of any number of workers. */
Test(render_state, path_counters_are_summed_and_survive_a_checkpoint)
{
    PathCounters workers[3] = {distinct_counts(1), distinct_counts(100), distinct_counts(10000)};
    PathCounters total = distinct_counts(10101);
    RenderStats stats;
    memset(&stats, 0, sizeof(stats));
    stats.counters = distinct_counts(1);
    integ_counters_into_stats(workers, 3, &stats);
    PathCounters added = distinct_counts(10102);
    cr_assert(memcmp(&stats.counters, &added, sizeof(added)) == 0);

    RenderOptions o = test_options();
    RenderState st;
    render_state_init(&st);
    render_state_put_identity(&st, &o, SCENE_HASH, BUILD_HASH);
    integ_save_counters(workers, 3, "pt.counters", &st);
    char path[512];
    tmp(path, sizeof(path), "state_counters.st");
    Diag diag;
    diag_init(&diag);
    cr_assert(render_state_write(&st, path, &diag), "%s", diag.error);
    render_state_free(&st);
    RenderState back;
    cr_assert(render_state_load(&back, path, &o, SCENE_HASH, BUILD_HASH, &diag), "%s", diag.error);
    PathCounters loaded[2] = {distinct_counts(7), distinct_counts(7)};
    cr_assert(integ_load_counters(loaded, 2, "pt.counters", &back, &diag), "%s", diag.error);
    PathCounters none = {0};
    cr_assert(memcmp(&loaded[0], &total, sizeof(total)) == 0);
    cr_assert(memcmp(&loaded[1], &none, sizeof(none)) == 0);
    render_state_free(&back);
}

/* Another build, scene or option is named; the limits may change. */
Test(render_state, identity_names_what_differs)
{
    RenderOptions o = test_options();
    char path[512];
    write_identity(&o, "state_identity.st", path, sizeof(path));
    Diag diag;
    diag_init(&diag);
    RenderState back;
    RenderOptions other = o;
    other.spp = 1000;
    other.time_s = 5.0;
    cr_assert(render_state_load(&back, path, &other, SCENE_HASH, BUILD_HASH, &diag), "%s",
              diag.error);
    render_state_free(&back);

    cr_assert(!render_state_load(&back, path, &o, SCENE_HASH, 1, &diag));
    cr_assert(strstr(diag.error, "another build") != NULL, "%s", diag.error);
    diag_init(&diag);
    cr_assert(!render_state_load(&back, path, &o, 1, BUILD_HASH, &diag));
    cr_assert(strstr(diag.error, "another scene") != NULL, "%s", diag.error);
    diag_init(&diag);
    other = o;
    other.seed = 2;
    cr_assert(!render_state_load(&back, path, &other, SCENE_HASH, BUILD_HASH, &diag));
    cr_assert(strstr(diag.error, "render.seed 1, this render has 2") != NULL, "%s", diag.error);
    diag_init(&diag);
    other = o;
    other.first_sample = 8;
    cr_assert(!render_state_load(&back, path, &other, SCENE_HASH, BUILD_HASH, &diag));
    cr_assert(strstr(diag.error, "render.first_sample 0, this render has 8") != NULL, "%s",
              diag.error);
    cr_assert_eq(diag.kind, DIAG_INPUT);
    /* The lookup never changes a photon-mapping image: a render resumes with the other. */
    o.integrator = INTEGRATOR_PPM;
    write_identity(&o, "state_identity.st", path, sizeof(path));
    other = o;
    other.ppm_lookup = PPM_LOOKUP_FLANN;
    diag_init(&diag);
    cr_assert(render_state_load(&back, path, &other, SCENE_HASH, BUILD_HASH, &diag), "%s",
              diag.error);
    render_state_free(&back);
}

/* The key ignores seed, range, limits and the photon lookup, and nothing else: another scene
 * file or option changes it. */
Test(render_state, key_of_a_sequence)
{
    RenderOptions a = test_options();
    RenderOptions b = a;
    b.seed = 7;
    b.first_sample = 64;
    b.spp = 3;
    char ka[17];
    char kb[17];
    render_state_key(&a, SCENE_HASH, ka);
    render_state_key(&b, SCENE_HASH, kb);
    cr_assert_str_eq(ka, kb);
    render_state_key(&b, SCENE_HASH + 1, kb);
    cr_assert_str_neq(ka, kb);
    b.max_depth = 3;
    render_state_key(&b, SCENE_HASH, kb);
    cr_assert_str_neq(ka, kb);
    /* Photon-mapping options do not touch a path tracer's key. */
    b = a;
    b.photons = 17;
    render_state_key(&b, SCENE_HASH, kb);
    cr_assert_str_eq(ka, kb);
    /* A photon-mapping render's ranges merge whichever lookup each used (the same image), not
     * across indexes (images equal only up to rounding). */
    a.integrator = INTEGRATOR_PPM;
    render_state_key(&a, SCENE_HASH, ka);
    b = a;
    b.ppm_lookup = PPM_LOOKUP_FLANN;
    render_state_key(&b, SCENE_HASH, kb);
    cr_assert_str_eq(ka, kb);
    b.ppm_index = PPM_INDEX_HIT_POINTS;
    render_state_key(&b, SCENE_HASH, kb);
    cr_assert_str_neq(ka, kb);
}

/* ---- end to end: killed and resumed renders ---------------------------------------------- */

#define SCENE "scenes/cornell.yaml"

/* Start `tristim ARGS` (the test build) in the background, its output (stdout and stderr) into
 * the file `log`, files it writes limited to `file_limit` bytes (0: no limit; a write past it
 * fails with EFBIG, as SIGXFSZ is ignored); its pid. */
static pid_t start_cli_logged(const char *args, const char *log, rlim_t file_limit)
{
    char command[4096];
    snprintf(command, sizeof(command), "exec env TRISTIM_DATA_DIR=cmf %s %s >%s 2>&1",
             tu_cli(), args, log);
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        /* Killed with the test: a failed assertion ends the test's process before it reaps its
         * renders, and a render of a million samples would run on for hours. */
        if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0 || getppid() != parent) {
            _exit(127);
        }
        if (file_limit > 0) {
            struct rlimit limit = {file_limit, file_limit};
            signal(SIGXFSZ, SIG_IGN);
            setrlimit(RLIMIT_FSIZE, &limit);
        }
        execl("/bin/sh", "sh", "-c", command, (char *)NULL);
        _exit(127);
    }
    cr_assert(pid > 0);
    return pid;
}

/* Start `tristim ARGS` in the background, output discarded; its pid. */
static pid_t start_cli(const char *args)
{
    return start_cli_logged(args, "/dev/null", 0);
}

static int wait_cli(pid_t pid, bool *killed)
{
    int status = 0;
    cr_assert_eq(waitpid(pid, &status, 0), pid);
    *killed = WIFSIGNALED(status);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static void assert_same_pixels(const char *a, const char *b, const char *what)
{
    Image ia;
    Image ib;
    Diag diag;
    diag_init(&diag);
    cr_assert(exr_read(a, &ia, &diag) && exr_read(b, &ib, &diag), "%s", diag.error);
    cr_assert(ia.width == ib.width && ia.height == ib.height);
    size_t n = 3 * (size_t)ia.width * (size_t)ia.height;
    cr_assert(memcmp(ia.xyz, ib.xyz, n * sizeof(float)) == 0, "%s: %s differs from %s", what, a,
              b);
    image_free(&ia);
    image_free(&ib);
}

/* The state file's modification time (0 when there is none). */
static double mtime_of(const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        return 0.0;
    }
    return (double)st.st_mtim.tv_sec + 1e-9 * (double)st.st_mtim.tv_nsec;
}

/* Wait until the run `pid` has saved a checkpoint newer than `before` (true), or has ended
 * (false; its status in *status). */
static bool wait_for_save(pid_t pid, const char *state, double before, int *status)
{
    for (;;) {
        if (waitpid(pid, status, WNOHANG) == pid) {
            return false;
        }
        if (mtime_of(state) != before) {
            return true;
        }
        sleep_s(0.002);
    }
}

/* Render `args` once uninterrupted, then again and again with SIGKILL at random moments,
 * each run resuming the last checkpoint, until `kills` kills have landed and a run finishes;
 * every finished image equals the uninterrupted one (rendered on 2 threads; each run takes 1
 * or 2 at random). Every other kill comes at a random moment
 * of the whole run (start-up, a pass, a save), the others at a random moment after the run has
 * saved a checkpoint, so that most resumes continue a checkpoint of a resumed run. */
static void kill_and_resume(const char *name, const char *scene, const char *args, int kills)
{
    char full[512], part[512], state[512], run[4096];
    char full_name[64], part_name[64], state_name[64];
    snprintf(full_name, sizeof(full_name), "%s_full.exr", name);
    snprintf(part_name, sizeof(part_name), "%s_part.exr", name);
    snprintf(state_name, sizeof(state_name), "%s.st", name);
    tmp(full, sizeof(full), full_name);
    tmp(part, sizeof(part), part_name);
    tmp(state, sizeof(state), state_name);
    snprintf(run, sizeof(run), "render %s %s --threads 2 --quiet -o %s", scene, args, full);
    bool killed = false;
    double t0 = now();
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    double t_full = now() - t0;
    unsigned seed = (unsigned)time(NULL) ^ (unsigned)getpid();
    srand(seed);
    int landed = 0;
    int resumed = 0;
    int finished = 0;
    for (int attempt = 0; attempt < 8 * kills && (landed < kills || finished == 0); attempt++) {
        bool have_state = tu_file_exists(state);
        /* Any thread count: a resume need not use the killed run's. */
        snprintf(run, sizeof(run), "render %s %s --threads %d --quiet -o %s --checkpoint %s "
                 "--checkpoint-every 0 %s%s", scene, args, 1 + rand() % 2, part, state,
                 have_state ? "--resume " : "", have_state ? state : "");
        double before = mtime_of(state);
        pid_t pid = start_cli(run);
        int status = 0;
        bool ended = false;
        if (landed < kills) {
            double u = (double)rand() / RAND_MAX;
            if (attempt % 2 == 0) {
                sleep_s(u * t_full);
            } else if (wait_for_save(pid, state, before, &status)) {
                sleep_s(u * 0.25 * t_full);
            } else {
                ended = true;
            }
            if (!ended) {
                kill(pid, SIGKILL);
            }
        }
        if (!ended) {
            cr_assert_eq(waitpid(pid, &status, 0), pid);
        }
        if (WIFSIGNALED(status)) {
            cr_assert_eq(WTERMSIG(status), SIGKILL);
            landed++;
            resumed += have_state;
            continue;
        }
        cr_assert(WIFEXITED(status) && WEXITSTATUS(status) == 0, "run %d (seed %u) failed",
                  attempt, seed);
        assert_same_pixels(part, full, name);
        finished++;
        remove(state);
        remove(part);
    }
    cr_assert_geq(landed, kills, "only %d kills landed (seed %u)", landed, seed);
    cr_assert_geq(finished, 1);
    cr_assert_geq(resumed, kills / 3, "only %d kills landed in resumed runs (seed %u)", resumed,
                  seed);
    cr_log_info("%s: %d kills (%d of them in resumed runs), %d finished renders identical (seed "
                "%u)", name, landed, resumed, finished, seed);
}

Test(render_state, pt_killed_at_random_moments_resumes_bit_identical, .timeout = 240)
{
    kill_and_resume("kill_pt", SCENE, "--resolution 32x24 --spp 160", 12);
}

Test(render_state, ppm_killed_at_random_moments_resumes_bit_identical, .timeout = 240)
{
    kill_and_resume("kill_ppm", SCENE, "--resolution 24x18 --integrator ppm --passes 24 "
                    "--photons 2000", 12);
}

/* The dispersion scene's caustics are connected to the camera (ppm_caustics: connect): their
 * sums are part of the checkpoint. */
Test(render_state, ppm_with_connected_caustics_killed_at_random_moments_resumes_bit_identical,
     .timeout = 240)
{
    kill_and_resume("kill_ppm_caustics", "scenes/dispersion.yaml",
                    "--resolution 24x18 --integrator ppm --passes 24 --photons 4000", 8);
}

/* SIGTERM in the middle of a long photon pass (seconds under the sanitizers): the image and
 * the checkpoint of the last whole pass within a second, and the resume is exact. */
Test(render_state, sigterm_writes_image_and_checkpoint_within_a_second, .timeout = 120)
{
    char full[512], part[512], state[512], run[4096];
    tmp(full, sizeof(full), "term_full.exr");
    tmp(part, sizeof(part), "term_part.exr");
    tmp(state, sizeof(state), "term.st");
    const char *args = "--resolution 24x18 --integrator ppm --passes 3 --photons 40000 "
                       "--threads 2";
    snprintf(run, sizeof(run), "render %s %s --quiet -o %s", SCENE, args, full);
    bool killed = false;
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    snprintf(run, sizeof(run), "render %s %s --quiet -o %s --checkpoint %s --checkpoint-every "
             "1000", SCENE, args, part, state);
    pid_t pid = start_cli(run);
    while (!tu_file_exists(state)) {   /* the first pass's checkpoint */
        sleep_s(0.01);
    }
    sleep_s(0.3);   /* into the second pass */
    double t0 = now();
    kill(pid, SIGTERM);
    cr_assert_eq(wait_cli(pid, &killed), 128 + SIGTERM, "a stopped render exits 143");
    double took = now() - t0;
    cr_assert_lt(took, 1.0, "SIGTERM took %.3f s", took);
    cr_log_info("SIGTERM in a photon pass: image and checkpoint written in %.3f s", took);
    cr_assert(tu_file_exists(part));
    snprintf(run, sizeof(run), "render %s %s --quiet -o %s --resume %s", SCENE, args, part,
             state);
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    assert_same_pixels(part, full, "SIGTERM and resume");
}

/* A finished render's checkpoint extends it: resumed with a larger --spp it equals the longer
 * render, and its error curve goes on with the rows of the first part. */
Test(render_state, resume_extends_a_render_and_its_error_curve, .timeout = 120)
{
    char ref[512], full[512], part[512], state[512], curve[512], command[8192];
    tmp(ref, sizeof(ref), "extend_ref.exr");
    tmp(full, sizeof(full), "extend_full.exr");
    tmp(part, sizeof(part), "extend_part.exr");
    tmp(state, sizeof(state), "extend.st");
    tmp(curve, sizeof(curve), "extend.csv");
    const char *base = "--resolution 16x12 --quiet";
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s render %s %s --spp 8 -o %s && "
             "TRISTIM_DATA_DIR=cmf %s render %s %s --spp 8 --seed 2 -o %s", tu_cli(), SCENE,
             base, full, tu_cli(), SCENE, base, ref);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    const char *curve_args = "--reference %s --curve %s --curve-every 0";
    char with_curve[2048];
    snprintf(with_curve, sizeof(with_curve), curve_args, ref, curve);
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s render %s %s --spp 3 -o %s "
             "--checkpoint %s %s && TRISTIM_DATA_DIR=cmf %s render %s %s --spp 8 -o %s "
             "--resume %s %s", tu_cli(), SCENE, base, part, state, with_curve, tu_cli(), SCENE,
             base, part, state, with_curve);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    assert_same_pixels(part, full, "extended render");
    FILE *f = fopen(curve, "r");
    cr_assert(f);
    char line[512];
    int rows = 0;
    int last = 0;
    while (fgets(line, sizeof(line), f)) {
        int samples = 0;
        double seconds = 0.0;
        if (sscanf(line, "%lf,%d,", &seconds, &samples) == 2) {
            cr_assert_eq(samples, last + 1, "rows in order: %s", line);
            last = samples;
            rows++;
        }
    }
    fclose(f);
    cr_assert_eq(rows, 8, "one row per sample, both runs: %d", rows);
}

/* Bad checkpoint input: exit 2, a message naming it, and nothing written. */
Test(render_state, bad_checkpoints_exit_2_and_write_nothing, .timeout = 120)
{
    char out[512], state[512], cut[512], args[4096], command[8192];
    tmp(out, sizeof(out), "bad_state_out.exr");
    tmp(state, sizeof(state), "bad_state.st");
    tmp(cut, sizeof(cut), "bad_state_cut.st");
    const char *base = "--resolution 16x12 --spp 4 --quiet";
    snprintf(args, sizeof(args), "render %s %s -o %s --checkpoint %s", SCENE, base, out, state);
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s %s", tu_cli(), args);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    remove(out);
    snprintf(command, sizeof(command), "head -c 300 %s > %s", state, cut);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0);
    struct {
        const char *extra;
        const char *file;
        const char *message;
    } cases[] = {
        {"--wavelengths hero:3", state, "render.wavelengths tristimulus:1, this render has hero:3"},
        {"--seed 3", state, "render.seed 1, this render has 3"},
        {"", cut, "truncated or damaged"},
        {"", "build/tests/tmp/no_such.st", "cannot open the checkpoint"},
        {"", "scenes/cornell.yaml", "not a tristim checkpoint"},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s render %s %s %s -o %s "
                 "--resume %s --checkpoint %s.new", tu_cli(), SCENE, base, cases[i].extra, out,
                 cases[i].file, state);
        cr_assert_eq(tu_run(command, output, sizeof(output)), 2, "case %zu: %s", i, output);
        cr_assert(strstr(output, cases[i].message) != NULL, "case %zu: %s", i, output);
        cr_assert(!tu_file_exists(out), "case %zu wrote the image", i);
    }
    /* Another scene (same options otherwise). */
    snprintf(command, sizeof(command), "TRISTIM_DATA_DIR=cmf %s render scenes/furnace.yaml %s "
             "-o %s --resume %s", tu_cli(), base, out, state);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 2, "%s", output);
    cr_assert(strstr(output, "another scene") != NULL, "%s", output);
    cr_assert(!tu_file_exists(out));
    /* Another build: the same program with one more byte at its end. */
    char other[512];
    tmp(other, sizeof(other), "tristim_other_build");
    snprintf(command, sizeof(command), "cp %s %s && printf x >> %s && TRISTIM_DATA_DIR=cmf %s "
             "render %s %s -o %s --resume %s", tu_cli(), other, other, other, SCENE, base, out,
             state);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 2, "%s", output);
    cr_assert(strstr(output, "another build of tristim") != NULL, "%s", output);
    cr_assert(!tu_file_exists(out));
    remove(other);
}

/* ---- faults: failed checkpoint saves, stops in long passes --------------------------------- */

/* The file's bytes (malloc'd, NUL-terminated; NULL when it cannot be read) and their count. */
static char *read_all(const char *path, size_t *length)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *data = n >= 0 ? malloc((size_t)n + 1) : NULL;
    if (data && fread(data, 1, (size_t)n, f) != (size_t)n) {
        free(data);
        data = NULL;
    }
    fclose(f);
    if (data) {
        data[n] = '\0';
        *length = (size_t)n;
    }
    return data;
}

/* Whether the file at `log` holds `text`. */
static bool log_has(const char *log, const char *text)
{
    size_t n = 0;
    char *all = read_all(log, &n);
    bool found = all && strstr(all, text) != NULL;
    free(all);
    return found;
}

/* Wait until `log` holds `text` (true) or the run `pid` has ended (false). */
static bool wait_for_text(pid_t pid, const char *log, const char *text)
{
    int status = 0;
    while (!log_has(log, text)) {
        if (waitpid(pid, &status, WNOHANG) == pid) {
            return false;
        }
        sleep_s(0.005);
    }
    return true;
}

/* The count the summary line in `log` gives before `unit` (" spp (interrupted)", " passes
 * of"), or -1. */
static int summary_count(const char *log, const char *unit)
{
    size_t n = 0;
    char *all = read_all(log, &n);
    const char *at = all ? strstr(all, unit) : NULL;
    int count = -1;
    if (at) {
        const char *digits = at;
        while (digits > all && digits[-1] >= '0' && digits[-1] <= '9') {
            digits--;
        }
        count = digits < at ? atoi(digits) : -1;
    }
    free(all);
    return count;
}

static void make_dir(const char *path)
{
    char command[1024];
    snprintf(command, sizeof(command), "rm -rf %s && mkdir -p %s", path, path);
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
}

/* A tmpfs of `bytes` at `dir`, in a mount namespace of this test's process and its children
 * only, gone when they end. False where the test may not mount (not root, a container). */
static bool private_small_fs(const char *dir, size_t bytes)
{
    char size[64];
    snprintf(size, sizeof(size), "size=%zu", bytes);
    return unshare(CLONE_NEWNS) == 0 && mount(NULL, "/", NULL, MS_REC | MS_PRIVATE, NULL) == 0 &&
           mount("tristim-test", dir, "tmpfs", 0, size) == 0;
}

/* The checkpoint on a file system that is full: every save of the resumed run fails (a tmpfs
 * with room for one checkpoint, where the test may mount one; else a file size limit on the
 * run, the same write failure from the kernel's side), each a warning naming the cause. The
 * render goes on and writes its image, bit-identical to an uninterrupted render, exits 3 and
 * counts the failed saves; the checkpoint keeps its last good save byte for byte, and a resume
 * from it ends bit-identical too. */
Test(render_state, a_full_file_system_costs_the_checkpoint_not_the_render, .timeout = 120)
{
    char full[512], part[512], good[512], dir[512], state[600], log[512], run[4096];
    tmp(full, sizeof(full), "fullfs_full.exr");
    tmp(part, sizeof(part), "fullfs_part.exr");
    tmp(good, sizeof(good), "fullfs_good.st");
    tmp(log, sizeof(log), "fullfs.log");
    tu_tmp_path(dir, sizeof(dir), "fullfs_dir");
    make_dir(dir);
    const char *args = "--resolution 32x24 --threads 2 --quiet";
    bool killed = false;
    snprintf(run, sizeof(run), "render %s %s --spp 6 -o %s", SCENE, args, full);
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    snprintf(run, sizeof(run), "render %s %s --spp 2 -o %s --checkpoint %s", SCENE, args, part,
             good);
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    size_t good_length = 0;
    char *good_bytes = read_all(good, &good_length);
    cr_assert(good_bytes && good_length > 0);
    rlim_t file_limit = 0;
    const char *cause = strerror(ENOSPC);
    snprintf(state, sizeof(state), "%s/c.st", dir);
    if (private_small_fs(dir, good_length + good_length / 2)) {
        cr_log_info("checkpoint on a tmpfs of %zu bytes", good_length + good_length / 2);
    } else {
        file_limit = (rlim_t)good_length - 1;   /* the image is smaller */
        cause = strerror(EFBIG);
        cr_log_info("no mount here: files limited to %zu bytes", good_length - 1);
    }
    snprintf(run, sizeof(run), "cp %s %s", good, state);
    cr_assert_eq(tu_run(run, output, sizeof(output)), 0, "%s", output);
    remove(part);
    snprintf(run, sizeof(run), "render %s %s --spp 6 -o %s --resume %s --checkpoint %s "
             "--checkpoint-every 0", SCENE, args, part, state, state);
    cr_assert_eq(wait_cli(start_cli_logged(run, log, file_limit), &killed), 3,
                 "a failed save exits 3");
    cr_assert(log_has(log, "checkpoint not saved after 3 spp"), "no warning in the log");
    cr_assert(log_has(log, cause), "the warning does not name '%s'", cause);
    cr_assert(log_has(log, "6 spp in"), "the render did not go on to 6 spp");
    cr_assert(log_has(log, "4 checkpoint saves failed"), "the summary does not count them");
    assert_same_pixels(part, full, "a render with failed saves");
    size_t kept_length = 0;
    char *kept = read_all(state, &kept_length);
    cr_assert(kept && kept_length == good_length && memcmp(kept, good_bytes, good_length) == 0,
              "the last good checkpoint changed");
    snprintf(run, sizeof(run), "render %s %s --spp 6 -o %s --resume %s", SCENE, args, part,
             state);
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    assert_same_pixels(part, full, "a resume of the last good save");
    free(kept);
    free(good_bytes);
    if (file_limit == 0) {
        umount(dir);
    }
}

/* The checkpoint's directory removed in the middle of a render, then made again: the saves in
 * between fail with the cause named, the render goes on, the next save after the directory is
 * back succeeds; a stop then writes the image and the checkpoint of the last whole pass (exit
 * 143 even with failed saves), and a resume from it to more samples ends bit-identical to an
 * uninterrupted render of those samples. */
Test(render_state, a_removed_checkpoint_directory_is_retried, .timeout = 120)
{
    char dir[512], state[600], part[512], full[512], log[512], run[4096];
    tu_tmp_path(dir, sizeof(dir), "gone_dir");
    make_dir(dir);
    snprintf(state, sizeof(state), "%s/c.st", dir);
    tmp(part, sizeof(part), "gone_part.exr");
    tmp(full, sizeof(full), "gone_full.exr");
    tmp(log, sizeof(log), "gone.log");
    const char *args = "--resolution 16x12 --threads 2 --quiet";
    snprintf(run, sizeof(run), "render %s %s --spp 1000000 -o %s --checkpoint %s "
             "--checkpoint-every 0", SCENE, args, part, state);
    pid_t pid = start_cli_logged(run, log, 0);
    int status = 0;
    cr_assert(wait_for_save(pid, state, 0.0, &status), "the run ended before its first save");
    /* Renamed away first, in one step: `rm -rf` of the live directory races with the saves,
     * which keep making temporary files in it while rm empties it. */
    char gone[620];
    snprintf(gone, sizeof(gone), "%s.gone", dir);
    char command[1300];
    snprintf(command, sizeof(command), "rm -rf %s", gone);   /* a previous run's */
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    cr_assert_eq(rename(dir, gone), 0, "%s: %s", dir, strerror(errno));
    cr_assert_eq(tu_run(command, output, sizeof(output)), 0, "%s", output);
    cr_assert(wait_for_text(pid, log, "checkpoint not saved"), "the run ended: %d", status);
    cr_assert(log_has(log, "does not exist"), "the warning does not name the cause");
    make_dir(dir);
    cr_assert(wait_for_save(pid, state, 0.0, &status), "no save after the directory came back");
    kill(pid, SIGTERM);
    bool killed = false;
    cr_assert_eq(wait_cli(pid, &killed), 128 + SIGTERM, "a stopped render exits 143");
    cr_assert(log_has(log, "checkpoint saves failed") || log_has(log, "checkpoint save failed"),
              "the summary does not count the failed saves");
    int spp = summary_count(log, " spp (interrupted)");
    cr_assert_gt(spp, 0, "no sample count in the summary");
    snprintf(run, sizeof(run), "render %s %s --spp %d -o %s", SCENE, args, spp + 3, full);
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    snprintf(run, sizeof(run), "render %s %s --spp %d -o %s --resume %s", SCENE, args, spp + 3,
             part, state);
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    assert_same_pixels(part, full, "a resume after the directory came back");
    cr_log_info("checkpoint directory removed and made again: stopped at %d spp, resumed", spp);
}

/* Without a checkpoint, a stop in the middle of a photon pass that would take minutes is
 * answered at once (well under the bound), exits 143 and, with no whole pass, writes no image
 * and says so; a second signal ends the process. A stop after a few passes writes the image of
 * the last whole pass, bit-identical to a render of that many passes. */
Test(render_state, a_stop_in_a_long_photon_pass_is_answered_at_once, .timeout = 120)
{
    char out[512], log[512], full[512], run[4096];
    tmp(out, sizeof(out), "long_pass.exr");
    tmp(log, sizeof(log), "long_pass.log");
    tmp(full, sizeof(full), "long_pass_full.exr");
    const char *args = "--resolution 24x18 --integrator ppm --threads 2 --quiet";
    snprintf(run, sizeof(run), "render %s %s --passes 1 --photons 200000000 -o %s", SCENE, args,
             out);
    pid_t pid = start_cli_logged(run, log, 0);
    sleep_s(1.5);   /* into the photons */
    double t0 = now();
    kill(pid, SIGTERM);
    bool killed = false;
    cr_assert_eq(wait_cli(pid, &killed), 128 + SIGTERM, "a stopped render exits 143");
    double took = now() - t0;
    cr_assert_lt(took, 5.0, "SIGTERM took %.3f s", took);
    cr_log_info("SIGTERM in a pass of 200M photons answered in %.3f s", took);
    cr_assert(!tu_file_exists(out), "an image without a whole pass");
    cr_assert(log_has(log, "before the first whole pass: no image written"), "not said");
    /* A second signal, of either kind, ends the process at once (once the first one's handler
     * has run: two sent together may reach two threads while both are still handled). The
     * stop itself can be over before the second signal arrives (it exits 130 then), so the
     * pair is sent up to 8 times, the gap shrinking; one must end in the kill. */
    bool second_killed = false;
    double gap = 0.05;
    for (int attempt = 0; attempt < 8 && !second_killed; attempt++, gap *= 0.5) {
        pid = start_cli_logged(run, log, 0);
        sleep_s(1.0);
        kill(pid, SIGINT);
        sleep_s(gap);
        kill(pid, SIGTERM);
        int code = wait_cli(pid, &killed);
        cr_assert(killed || code == 128 + SIGINT, "exit %d after SIGINT and SIGTERM", code);
        second_killed = killed;
        cr_assert(!tu_file_exists(out));
    }
    cr_assert(second_killed, "a second signal did not end the process");

    snprintf(run, sizeof(run), "render %s %s --passes 0 --time 1000 --photons 5000 -o %s", SCENE,
             args, out);
    pid = start_cli_logged(run, log, 0);
    sleep_s(2.0);
    kill(pid, SIGTERM);
    cr_assert_eq(wait_cli(pid, &killed), 128 + SIGTERM);
    int passes = summary_count(log, " passes of");
    cr_assert_gt(passes, 0, "no whole pass in 2 s");
    snprintf(run, sizeof(run), "render %s %s --passes %d --photons 5000 -o %s", SCENE, args,
             passes, full);
    cr_assert_eq(wait_cli(start_cli(run), &killed), 0);
    assert_same_pixels(out, full, "a stop after whole passes");
    cr_log_info("stopped after %d whole passes: the image of %d passes", passes, passes);
}
