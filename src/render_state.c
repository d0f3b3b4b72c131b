#include "render_state.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "atomicfile.h"
#include "diag.h"
#include "rng.h"

/* File layout: MAGIC (16 bytes), byte order (u32), format version (u32); sections of a tag
 * (RENDER_STATE_TAG_LEN bytes), a u64 length and that many bytes; last the section "checksum"
 * holding rng_hash_bytes of every byte before it. */
static const char MAGIC[16] = "tristim state\n\0";
#define BYTE_ORDER_MARK 0x01020304u
/* The layout of the header and of the integrators' sections; a file of another format is refused
 * at its header. 2: the path counters as one record (path_counters.h), photon records stored
 * among them. */
#define FORMAT_VERSION 2u
#define HEADER_BYTES (sizeof(MAGIC) + 2 * sizeof(uint32_t))
#define SECTION_HEAD (RENDER_STATE_TAG_LEN + sizeof(uint64_t))
#define CHECKSUM_TAG "checksum"
#define IDENTITY_TAG "identity"
#define IDENTITY_MAX 8192

static bool reserve(RenderState *state, size_t more)
{
    if (state->failed) {
        return false;
    }
    if (state->length + more <= state->capacity) {
        return true;
    }
    size_t capacity = state->capacity ? state->capacity : 4096;
    while (capacity < state->length + more) {
        if (capacity > SIZE_MAX / 2) {
            state->failed = true;
            return false;
        }
        capacity *= 2;
    }
    unsigned char *grown = realloc(state->data, capacity);
    if (!grown) {
        state->failed = true;
        return false;
    }
    state->data = grown;
    state->capacity = capacity;
    return true;
}

static void append(RenderState *state, const void *data, size_t bytes)
{
    if (reserve(state, bytes)) {
        if (bytes > 0) {
            memcpy(state->data + state->length, data, bytes);
        }
        state->length += bytes;
    }
}

void render_state_init(RenderState *state)
{
    memset(state, 0, sizeof(*state));
    render_state_clear(state);
}

void render_state_free(RenderState *state)
{
    free(state->data);
    memset(state, 0, sizeof(*state));
}

void render_state_clear(RenderState *state)
{
    state->length = 0;
    state->failed = false;
    uint32_t order = BYTE_ORDER_MARK;
    uint32_t version = FORMAT_VERSION;
    append(state, MAGIC, sizeof(MAGIC));
    append(state, &order, sizeof(order));
    append(state, &version, sizeof(version));
}

void render_state_put(RenderState *state, const char *tag, const void *data, size_t bytes)
{
    ASSERT(strlen(tag) < RENDER_STATE_TAG_LEN);
    ASSERT(!render_state_find(state, tag, NULL));
    char head[RENDER_STATE_TAG_LEN];
    memset(head, 0, sizeof(head));
    memcpy(head, tag, strlen(tag));
    uint64_t length = (uint64_t)bytes;
    append(state, head, sizeof(head));
    append(state, &length, sizeof(length));
    append(state, data, bytes);
}

/* Walk the sections: the one at `*at` (its tag, data and length); false past the end or at a
 * section that does not fit. */
static bool next_section(const RenderState *state, size_t *at, const char **tag,
                         const unsigned char **data, size_t *bytes)
{
    if (*at + SECTION_HEAD > state->length) {
        return false;
    }
    uint64_t length;
    memcpy(&length, state->data + *at + RENDER_STATE_TAG_LEN, sizeof(length));
    if (length > state->length - *at - SECTION_HEAD ||
        state->data[*at + RENDER_STATE_TAG_LEN - 1] != '\0') {
        return false;
    }
    *tag = (const char *)state->data + *at;
    *data = state->data + *at + SECTION_HEAD;
    *bytes = (size_t)length;
    *at += SECTION_HEAD + (size_t)length;
    return true;
}

const void *render_state_find(const RenderState *state, const char *tag, size_t *bytes)
{
    size_t at = HEADER_BYTES;
    const char *name;
    const unsigned char *data;
    size_t length;
    while (next_section(state, &at, &name, &data, &length)) {
        if (strcmp(name, tag) == 0) {
            if (bytes) {
                *bytes = length;
            }
            return data;
        }
    }
    return NULL;
}

bool render_state_get(const RenderState *state, const char *tag, void *data, size_t bytes,
                      Diag *diag)
{
    size_t found = 0;
    const void *p = render_state_find(state, tag, &found);
    if (!p) {
        return diag_input(diag, NULL, "checkpoint: no '%s' section (written by another "
                          "integrator or build?)", tag);
    }
    if (found != bytes) {
        return diag_input(diag, NULL, "checkpoint: section '%s' holds %zu bytes, this render "
                          "keeps %zu", tag, found, bytes);
    }
    if (bytes > 0) {
        memcpy(data, p, bytes);
    }
    return true;
}

/* ---- identity ---------------------------------------------------------------------------- */


/* The identity text of a render. `full`: the build, the seed and the first sample (pass) too
 * (a checkpoint's); otherwise what every range of one sequence shares (the key's). Neither
 * holds the limits, nor render.ppm_lookup: its kinds give the same image bit for bit (as any
 * thread count does, which is no option at all), so a render resumes, and its ranges merge,
 * whichever lookup each part used. */
static void identity_text(const RenderOptions *options, uint64_t scene_hash, uint64_t build_hash,
                          bool full, char *out, size_t cap)
{
    size_t used = 0;
    out[0] = '\0';
    str_appendf(out, cap, &used, "version %s\n", TRISTIM_VERSION);
    if (full) {
        str_appendf(out, cap, &used, "build %016llx\n", (unsigned long long)build_hash);
    }
    str_appendf(out, cap, &used, "scene %016llx\n", (unsigned long long)scene_hash);
    for (int id = 0; id < OPTION_COUNT; id++) {
        bool limit = id == OPT_SPP || id == OPT_PASSES || id == OPT_TIME;
        bool range = id == OPT_SEED || id == OPT_FIRST_SAMPLE || id == OPT_FIRST_PASS;
        bool same_image = id == OPT_PPM_LOOKUP;
        if (limit || same_image || (range && !full) ||
            !options_applies(options->integrator, (OptionId)id)) {
            continue;
        }
        char value[256];
        options_format_exact(options, (OptionId)id, value, sizeof(value));
        str_appendf(out, cap, &used, "%s %s\n", options_field((OptionId)id)->scene_path, value);
    }
    ASSERT(used < cap);
}

void render_state_put_identity(RenderState *state, const RenderOptions *options,
                               uint64_t scene_hash, uint64_t build_hash)
{
    char text[IDENTITY_MAX];
    identity_text(options, scene_hash, build_hash, true, text, sizeof(text));
    render_state_put(state, IDENTITY_TAG, text, strlen(text));
}

void render_state_key(const RenderOptions *options, uint64_t scene_hash, char out[17])
{
    char text[IDENTITY_MAX];
    identity_text(options, scene_hash, 0, false, text, sizeof(text));
    snprintf(out, 17, "%016llx",
             (unsigned long long)rng_hash_bytes(RNG_HASH_START, text, strlen(text)));
}

uint64_t render_state_program_hash(void)
{
    FILE *f = fopen("/proc/self/exe", "rb");
    if (!f) {
        return 0;
    }
    uint64_t h = RNG_HASH_START;
    unsigned char buffer[65536];
    size_t got;
    while ((got = fread(buffer, 1, sizeof(buffer), f)) > 0) {
        h = rng_hash_bytes(h, buffer, got);
    }
    bool ok = !ferror(f);
    fclose(f);
    return ok ? h : 0;
}

/* The first line where `have` (length have_len, from the file) and `want` differ, as "key" and
 * the two values. False when they are equal. */
static bool first_difference(const char *have, size_t have_len, const char *want, char *key,
                             char *was, char *now, size_t cap)
{
    size_t i = 0;
    size_t j = 0;
    size_t want_len = strlen(want);
    while (i < have_len || j < want_len) {
        size_t a = i;
        size_t b = j;
        while (a < have_len && have[a] != '\n') {
            a++;
        }
        while (b < want_len && want[b] != '\n') {
            b++;
        }
        if (a - i != b - j || memcmp(have + i, want + j, a - i) != 0) {
            /* The key is the text up to the first space of the expected line. */
            const char *space = memchr(want + j, ' ', b - j);
            size_t key_len = space ? (size_t)(space - (want + j)) : b - j;
            snprintf(key, cap, "%.*s", (int)key_len, want + j);
            const char *have_space = memchr(have + i, ' ', a - i);
            size_t have_key = have_space ? (size_t)(have_space - (have + i)) : a - i;
            if (have_key != key_len || memcmp(have + i, want + j, key_len) != 0) {
                snprintf(was, cap, "(%.*s)", (int)(a - i), have + i);
            } else {
                snprintf(was, cap, "%.*s", (int)(a - i - have_key - (have_space ? 1 : 0)),
                         have + i + have_key + (have_space ? 1 : 0));
            }
            snprintf(now, cap, "%.*s", (int)(b - j - key_len - (space ? 1 : 0)),
                     want + j + key_len + (space ? 1 : 0));
            return true;
        }
        i = a + (a < have_len);
        j = b + (b < want_len);
    }
    return false;
}

static bool check_identity(const RenderState *state, const char *path,
                           const RenderOptions *options, uint64_t scene_hash, uint64_t build_hash,
                           Diag *diag)
{
    SrcLoc at = srcloc_file(path);
    size_t have_len = 0;
    const char *have = render_state_find(state, IDENTITY_TAG, &have_len);
    if (!have) {
        return diag_input(diag, &at, "not a tristim checkpoint (no identity section)");
    }
    char want[IDENTITY_MAX];
    identity_text(options, scene_hash, build_hash, true, want, sizeof(want));
    char key[256];
    char was[256];
    char now[256];
    if (!first_difference(have, have_len, want, key, was, now, sizeof(key))) {
        return true;
    }
    if (strcmp(key, "build") == 0 || strcmp(key, "version") == 0) {
        return diag_input(diag, &at, "checkpoint written by another build of tristim (%s %s, "
                          "this program %s): resume it with the program that wrote it, since "
                          "another build may round differently", key, was, now);
    }
    if (strcmp(key, "scene") == 0) {
        return diag_input(diag, &at, "checkpoint of another scene: the scene file's contents "
                          "differ from the ones it was made with");
    }
    return diag_input(diag, &at, "checkpoint made with %s %s, this render has %s: a resume "
                      "needs the options of the render it continues (only spp, passes and "
                      "time may change)", key, was, now);
}

/* ---- files ------------------------------------------------------------------------------- */

bool render_state_write(const RenderState *state, const char *path, Diag *diag)
{
    if (state->failed) {
        return diag_runtime(diag, NULL, "out of memory for the checkpoint");
    }
    char head[RENDER_STATE_TAG_LEN];
    memset(head, 0, sizeof(head));
    memcpy(head, CHECKSUM_TAG, strlen(CHECKSUM_TAG));
    uint64_t length = sizeof(uint64_t);
    uint64_t checksum = rng_hash_bytes(RNG_HASH_START, state->data, state->length);
    AtomicFile file;
    if (!atomic_begin(&file, path, diag)) {
        return false;
    }
    /* The cause of the first call that fails: a full disk often shows only when the buffer
     * is flushed, at fclose. */
    errno = 0;
    FILE *f = fopen(file.temp_path, "wb");
    bool ok = f && fwrite(state->data, 1, state->length, f) == state->length &&
              fwrite(head, 1, sizeof(head), f) == sizeof(head) &&
              fwrite(&length, sizeof(length), 1, f) == 1 &&
              fwrite(&checksum, sizeof(checksum), 1, f) == 1;
    int cause = errno;
    if (f && fclose(f) != 0 && ok) {
        ok = false;
        cause = errno;
    }
    if (!ok) {
        atomic_abort(&file);
        return diag_runtime(diag, NULL, "cannot write the checkpoint '%s': %s", path,
                            cause ? strerror(cause) : "write failed");
    }
    return atomic_commit(&file, diag);
}

static bool read_file(RenderState *state, const char *path, Diag *diag)
{
    SrcLoc at = srcloc_file(path);
    FILE *f = fopen(path, "rb");
    if (!f) {
        return diag_input(diag, &at, "cannot open the checkpoint: %s", strerror(errno));
    }
    state->length = 0;
    unsigned char buffer[65536];
    size_t got;
    while ((got = fread(buffer, 1, sizeof(buffer), f)) > 0) {
        append(state, buffer, got);
    }
    bool read_error = ferror(f) != 0;
    fclose(f);
    if (read_error) {
        return diag_input(diag, &at, "cannot read the checkpoint");
    }
    if (state->failed) {
        return diag_runtime(diag, NULL, "out of memory reading the checkpoint '%s'", path);
    }
    return true;
}

bool render_state_load(RenderState *state, const char *path, const RenderOptions *options,
                       uint64_t scene_hash, uint64_t build_hash, Diag *diag)
{
    memset(state, 0, sizeof(*state));
    SrcLoc at = srcloc_file(path);
    if (!read_file(state, path, diag)) {
        render_state_free(state);
        return false;
    }
    uint32_t order = 0;
    uint32_t version = 0;
    bool ok = state->length >= HEADER_BYTES && memcmp(state->data, MAGIC, sizeof(MAGIC)) == 0;
    if (ok) {
        memcpy(&order, state->data + sizeof(MAGIC), sizeof(order));
        memcpy(&version, state->data + sizeof(MAGIC) + sizeof(order), sizeof(version));
    }
    if (!ok) {
        diag_input(diag, &at, "not a tristim checkpoint (or truncated before its header)");
    } else if (order != BYTE_ORDER_MARK || version != FORMAT_VERSION) {
        ok = diag_input(diag, &at, "checkpoint of another format or byte order (format %u)",
                        (unsigned)version);
    }
    /* Every section must fit, the last being the checksum over everything before it. */
    size_t pos = HEADER_BYTES;
    size_t before = pos;
    const char *tag = NULL;
    const unsigned char *data = NULL;
    size_t bytes = 0;
    while (ok && next_section(state, &pos, &tag, &data, &bytes)) {
        if (strcmp(tag, CHECKSUM_TAG) == 0) {
            break;
        }
        before = pos;
    }
    if (ok) {
        uint64_t checksum = 0;
        bool complete = tag && strcmp(tag, CHECKSUM_TAG) == 0 && bytes == sizeof(checksum) &&
                        pos == state->length;
        if (complete) {
            memcpy(&checksum, data, sizeof(checksum));
        }
        if (!complete || checksum != rng_hash_bytes(RNG_HASH_START, state->data, before)) {
            ok = diag_input(diag, &at, "checkpoint truncated or damaged (%s): it cannot be "
                            "resumed; start again without --resume",
                            complete ? "checksum mismatch" : "incomplete");
        }
        state->length = before;
    }
    ok = ok && check_identity(state, path, options, scene_hash, build_hash, diag);
    if (!ok) {
        render_state_free(state);
    }
    return ok;
}
