/* scene_yaml: the scene-file loader (format v1) on libyaml's document API.
 *
 * This is the only file that includes libyaml. The whole file is parsed into a node graph first;
 * a pre-pass rejects alias cycles and absurd nesting, then a schema-driven walk fills the Scene.
 * Every error names the scene position (libyaml's 0-based marks + 1) and the YAML path of the
 * offending node, e.g. `objects[2].radius`. The walk never follows the graph generically, so
 * shared (aliased) subtrees cost no more than writing them out.
 */
#include "scene.h"

#include <errno.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <yaml.h>

#include "diag.h"
#include "mesh.h"
#include "numparse.h"
#include "rng.h"
#include "spectra_builtin.h"
#include "table.h"

#define SCENE_FORMAT_VERSION 1
#define SCENE_MAX_NESTING 64                     /* YAML collection depth */
#define SCENE_MAX_ALIAS_DEPTH 64                 /* chained spectrum names */
#define SCENE_MAX_FILE_BYTES ((size_t)256 << 20) /* scene file size */
#define YPATH_LEN 256                            /* YAML path text, truncated beyond */
#define FILE_PATH_LEN 4096

/* A `spectra:` entry; resolved on first use so entries may name each other in any order. */
typedef struct NamedSpectrum {
    const char *name;            /* key text, owned by the YAML document */
    yaml_node_t *value;
    int index;                   /* scene spectrum, -1 until resolved */
    bool resolving;              /* on the current resolution chain (cycle detection) */
} NamedSpectrum;

typedef struct Loader {
    Scene *scene;
    yaml_document_t *doc;
    const char *file;            /* scene path (scene arena), for SrcLocs */
    const char *scene_dir;       /* directory of the scene file with trailing '/', or "" */
    const char *data_dir;
    Diag *diag;
    NamedSpectrum *named;
    int named_count;
    int *chain;                  /* indices into named of the entries being resolved */
    int chain_len;
    int *builtin_index;          /* scene spectrum per spectra_builtins entry, -1 = not loaded */
    struct KeyRef *material_keys; /* materials sorted by name, built on the first lookup */
} Loader;

/* ---- nodes, locations, messages -------------------------------------------------------------- */

static int mark_to_int(size_t zero_based)
{
    return zero_based >= (size_t)INT_MAX ? INT_MAX : (int)zero_based + 1;
}

static SrcLoc loc_of(const Loader *ld, const yaml_node_t *node)
{
    SrcLoc loc = {ld->file, mark_to_int(node->start_mark.line),
                  mark_to_int(node->start_mark.column)};
    return loc;
}

static yaml_node_t *node_get(const Loader *ld, int id)
{
    return yaml_document_get_node(ld->doc, id);
}

static bool is_scalar(const yaml_node_t *n) { return n->type == YAML_SCALAR_NODE; }
static bool is_map(const yaml_node_t *n) { return n->type == YAML_MAPPING_NODE; }
static bool is_seq(const yaml_node_t *n) { return n->type == YAML_SEQUENCE_NODE; }

static const char *scalar_text(const yaml_node_t *n)
{
    return (const char *)n->data.scalar.value;
}

static bool is_plain(const yaml_node_t *n)
{
    return n->data.scalar.style == YAML_PLAIN_SCALAR_STYLE;
}

static int seq_len(const yaml_node_t *n)
{
    return (int)(n->data.sequence.items.top - n->data.sequence.items.start);
}

static yaml_node_t *seq_item(const Loader *ld, const yaml_node_t *n, int i)
{
    return node_get(ld, n->data.sequence.items.start[i]);
}

static int map_len(const yaml_node_t *n)
{
    return (int)(n->data.mapping.pairs.top - n->data.mapping.pairs.start);
}

static yaml_node_t *map_key(const Loader *ld, const yaml_node_t *n, int i)
{
    return node_get(ld, n->data.mapping.pairs.start[i].key);
}

static yaml_node_t *map_value(const Loader *ld, const yaml_node_t *n, int i)
{
    return node_get(ld, n->data.mapping.pairs.start[i].value);
}

/* Value of the first pair whose scalar key is `key`, or NULL. */
static yaml_node_t *map_find(const Loader *ld, const yaml_node_t *map, const char *key)
{
    for (int i = 0; i < map_len(map); i++) {
        const yaml_node_t *k = map_key(ld, map, i);
        if (k && is_scalar(k) && strcmp(scalar_text(k), key) == 0) {
            return map_value(ld, map, i);
        }
    }
    return NULL;
}

/* A path that does not fit ends in "..." (messages stay readable, never overflow). */
static const char *mark_truncated(char *buf, int written)
{
    if (written < 0 || written >= YPATH_LEN) {
        memcpy(buf + YPATH_LEN - 4, "...", 4);
    }
    return buf;
}

static const char *join_key(char *buf, const char *parent, const char *key)
{
    return mark_truncated(buf, snprintf(buf, YPATH_LEN, "%s%s%s", parent, parent[0] ? "." : "",
                                        key));
}

static const char *join_index(char *buf, const char *parent, int index)
{
    return mark_truncated(buf, snprintf(buf, YPATH_LEN, "%s[%d]", parent, index));
}

/* Record an input error at `node`: `file:line:col: error: path: text` (no path at top level). */
static bool fail(const Loader *ld, const yaml_node_t *node, const char *path, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static bool fail(const Loader *ld, const yaml_node_t *node, const char *path, const char *fmt, ...)
{
    char text[DIAG_MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof(text), fmt, ap);
    va_end(ap);
    SrcLoc loc = loc_of(ld, node);
    if (path[0]) {
        return diag_input(ld->diag, &loc, "%s: %s", path, text);
    }
    return diag_input(ld->diag, &loc, "%s", text);
}

/* Take over what another module reported into `inner` for the node at `loc`: an error located
 * exactly there gets the YAML path inserted; one located elsewhere (inside a data file) is kept
 * verbatim. Warnings are copied. Returns whether `inner` is free of errors. */
static bool forward(const Loader *ld, const Diag *inner, const SrcLoc *loc, const char *path)
{
    Diag *d = ld->diag;
    int stored = imin(inner->warning_count, DIAG_MAX_WARNINGS);
    for (int i = 0; i < stored; i++) {
        if (d->warning_count < DIAG_MAX_WARNINGS) {
            memcpy(d->warnings[d->warning_count], inner->warnings[i], DIAG_MSG_LEN);
        }
        d->warning_count++;
    }
    d->warning_count += inner->warning_count - stored;
    if (!diag_has_error(inner)) {
        return true;
    }
    char prefix[FILE_PATH_LEN + 64];
    snprintf(prefix, sizeof(prefix), "%s:%d:%d: error: ", loc->file, loc->line, loc->col);
    size_t prefix_len = strlen(prefix);
    if (strncmp(inner->error, prefix, prefix_len) == 0) {
        const char *rest = inner->error + prefix_len;
        if (inner->kind == DIAG_RUNTIME) {
            return diag_runtime(d, loc, "%s: %s", path, rest);
        }
        return diag_input(d, loc, "%s: %s", path, rest);
    }
    if (!diag_has_error(d)) {
        d->kind = inner->kind;
        memcpy(d->error, inner->error, sizeof(d->error));
    }
    return false;
}

/* ---- scalars --------------------------------------------------------------------------------- */

/* A short description of a node for "got ..." : -1, "abc", a quoted string "1.0", a mapping. */
static const char *describe(const yaml_node_t *node, char *buf, size_t cap)
{
    if (is_map(node)) {
        return "a mapping";
    }
    if (is_seq(node)) {
        return "a sequence";
    }
    const char *text = scalar_text(node);
    if (is_plain(node) && text[0] == '\0') {
        return "nothing";
    }
    char clean[48];
    size_t n = 0;
    for (; text[n] && n < 40; n++) {
        unsigned char c = (unsigned char)text[n];
        clean[n] = c < 0x20 || c == 0x7f ? '?' : (char)c;
    }
    clean[n] = '\0';
    const char *more = text[n] ? "..." : "";
    double ignored;
    NumScan scan = num_scan(text, &ignored);
    if (is_plain(node) && scan != NUM_NOT_NUMBER) {
        snprintf(buf, cap, "%s%s", clean, more);
    } else if (!is_plain(node) && scan == NUM_OK) {
        snprintf(buf, cap, "a quoted string \"%s%s\"", clean, more);
    } else {
        snprintf(buf, cap, "\"%s%s\"", clean, more);
    }
    return buf;
}

/* Constraints on a number; text tables give the "expected ..." wording. */
typedef enum NumRule {
    RULE_ANY,
    RULE_POSITIVE,
    RULE_NONNEGATIVE,
    RULE_OPEN_UNIT,     /* (0, 1) */
    RULE_FOV,           /* (0, 180) degrees */
    RULE_COUNT
} NumRule;

static const char *const rule_one[RULE_COUNT] = {
    "a number", "a number > 0", "a number >= 0", "a number in (0, 1)", "a number in (0, 180)",
};
static const char *const rule_many[RULE_COUNT] = {
    "numbers", "numbers > 0", "numbers >= 0", "numbers in (0, 1)", "numbers in (0, 180)",
};

static bool rule_ok(NumRule rule, double v)
{
    switch (rule) {
    case RULE_ANY:
        return true;
    case RULE_POSITIVE:
        return v > 0.0;
    case RULE_NONNEGATIVE:
        return v >= 0.0;
    case RULE_OPEN_UNIT:
        return v > 0.0 && v < 1.0;
    case RULE_FOV:
        return v > 0.0 && v < 180.0;
    case RULE_COUNT:
        break;
    }
    ASSERT(!"bad rule");
    return false;
}

/* A plain scalar holding a finite number that satisfies `rule`. */
static bool get_number(const Loader *ld, const yaml_node_t *node, const char *path, NumRule rule,
                       double *out)
{
    char got[96];
    double value = 0.0;
    NumScan scan = is_scalar(node) && is_plain(node) ? num_scan(scalar_text(node), &value)
                                                     : NUM_NOT_NUMBER;
    if (scan == NUM_NOT_FINITE) {
        return fail(ld, node, path, "expected a finite number, got %s",
                    describe(node, got, sizeof(got)));
    }
    if (scan == NUM_TOO_LARGE) {
        return fail(ld, node, path, "expected a number of magnitude at most %g, got %s",
                    (double)FLT_MAX, describe(node, got, sizeof(got)));
    }
    if (scan != NUM_OK || !rule_ok(rule, value)) {
        return fail(ld, node, path, "expected %s, got %s", rule_one[rule],
                    describe(node, got, sizeof(got)));
    }
    *out = value;
    return true;
}

static bool get_float(const Loader *ld, const yaml_node_t *node, const char *path, NumRule rule,
                      float *out)
{
    double value;
    if (!get_number(ld, node, path, rule, &value)) {
        return false;
    }
    *out = (float)value;
    return true;
}

/* A plain scalar holding an integer in [lo, hi] (see numparse.h). */
static bool get_integer(const Loader *ld, const yaml_node_t *node, const char *path, int64_t lo,
                        int64_t hi, int64_t *out)
{
    IntScan scan = is_scalar(node) && is_plain(node)
                       ? num_scan_integer(scalar_text(node), lo, hi, out)
                       : INT_BELOW;
    if (scan == INT_OK) {
        return true;
    }
    char got[96];
    if (scan == INT_ABOVE) {
        return fail(ld, node, path, "expected an integer in [%lld, %lld], got %s", (long long)lo,
                    (long long)hi, describe(node, got, sizeof(got)));
    }
    return fail(ld, node, path, "expected an integer >= %lld, got %s", (long long)lo,
                describe(node, got, sizeof(got)));
}

static bool get_int(const Loader *ld, const yaml_node_t *node, const char *path, int lo,
                    int *out)
{
    int64_t value;
    if (!get_integer(ld, node, path, lo, INT_MAX, &value)) {
        return false;
    }
    *out = (int)value;
    return true;
}

/* A non-empty scalar of any style (names, paths). */
static bool get_string(const Loader *ld, const yaml_node_t *node, const char *path,
                       const char *what, const char **out)
{
    if (!is_scalar(node) || scalar_text(node)[0] == '\0') {
        char got[96];
        return fail(ld, node, path, "expected %s, got %s", what, describe(node, got, sizeof(got)));
    }
    *out = scalar_text(node);
    return true;
}

/* A scalar naming one of `names`; *out is its index. */
static bool get_choice(const Loader *ld, const yaml_node_t *node, const char *path,
                       const char *what, const char *const *names, int count, int *out)
{
    char expected[96];
    snprintf(expected, sizeof(expected), "%s name", what);
    const char *text = NULL;
    if (!get_string(ld, node, path, expected, &text)) {
        return false;
    }
    for (int i = 0; i < count; i++) {
        if (strcmp(text, names[i]) == 0) {
            *out = i;
            return true;
        }
    }
    char hint[512];
    diag_suggest(hint, sizeof(hint), text, names, count, "expected one of");
    return fail(ld, node, path, "unknown %s '%s'%s", what, text, hint);
}

static void format_vec(char *buf, size_t cap, Vec3 v)
{
    snprintf(buf, cap, "[%g, %g, %g]", (double)v.x, (double)v.y, (double)v.z);
}

static const char *describe_count(const yaml_node_t *node, char *buf, size_t cap)
{
    if (!is_seq(node)) {
        return describe(node, buf, cap);
    }
    int n = seq_len(node);
    snprintf(buf, cap, "%d item%s", n, n == 1 ? "" : "s");
    return buf;
}

/* A sequence of exactly 3 numbers, each satisfying `rule`. */
static bool get_vec3(const Loader *ld, const yaml_node_t *node, const char *path, NumRule rule,
                     Vec3 *out)
{
    if (!is_seq(node) || seq_len(node) != 3) {
        char got[96];
        return fail(ld, node, path, "expected a sequence of 3 %s, got %s", rule_many[rule],
                    describe_count(node, got, sizeof(got)));
    }
    float c[3];
    for (int i = 0; i < 3; i++) {
        char sub[YPATH_LEN];
        if (!get_float(ld, seq_item(ld, node, i), join_index(sub, path, i), rule, &c[i])) {
            return false;
        }
    }
    *out = v3(c[0], c[1], c[2]);
    return true;
}

/* ---- mappings -------------------------------------------------------------------------------- */

typedef struct KeyRef {
    const char *text;
    int index;                   /* position in the mapping (or material index) */
} KeyRef;

static int compare_keys(const void *a, const void *b)
{
    const KeyRef *x = a;
    const KeyRef *y = b;
    int c = strcmp(x->text, y->text);
    return c ? c : (x->index > y->index) - (x->index < y->index);
}

static int compare_names_only(const void *a, const void *b)
{
    return strcmp(((const KeyRef *)a)->text, ((const KeyRef *)b)->text);
}

/* Index of the first pair (in document order) whose key repeats an earlier one, or -1; *first
 * is then the earlier one. Sorting keeps large mappings (thousands of materials) fast. */
static int find_duplicate(const Loader *ld, const yaml_node_t *map, int *first, bool *oom)
{
    int n = map_len(map);
    *oom = false;
    if (n < 2) {
        return -1;
    }
    KeyRef *keys = malloc((size_t)n * sizeof(*keys));
    if (!keys) {
        *oom = true;
        return -1;
    }
    for (int i = 0; i < n; i++) {
        keys[i].text = scalar_text(map_key(ld, map, i));
        keys[i].index = i;
    }
    qsort(keys, (size_t)n, sizeof(*keys), compare_keys);
    int repeat = -1;
    for (int i = 1; i < n; i++) {
        bool same_as_previous = strcmp(keys[i].text, keys[i - 1].text) == 0;
        bool second_of_group = same_as_previous &&
                               (i == 1 || strcmp(keys[i - 1].text, keys[i - 2].text) != 0);
        if (second_of_group && (repeat < 0 || keys[i].index < repeat)) {
            repeat = keys[i].index;
            *first = keys[i - 1].index;
        }
    }
    free(keys);
    return repeat;
}

/* `node` is a mapping whose keys are non-empty scalars, without duplicates, and (when `allowed`
 * is non-NULL) each one of `allowed`. */
static bool check_map(const Loader *ld, const yaml_node_t *node, const char *path,
                      const char *const *allowed, int allowed_count)
{
    char got[96];
    if (!is_map(node)) {
        return fail(ld, node, path, "expected a mapping, got %s", describe(node, got, sizeof(got)));
    }
    for (int i = 0; i < map_len(node); i++) {
        const yaml_node_t *key = map_key(ld, node, i);
        if (!is_scalar(key) || scalar_text(key)[0] == '\0') {
            return fail(ld, key, path, "expected a key name, got %s",
                        describe(key, got, sizeof(got)));
        }
        const char *text = scalar_text(key);
        if (allowed) {
            bool known = false;
            for (int a = 0; a < allowed_count && !known; a++) {
                known = strcmp(text, allowed[a]) == 0;
            }
            if (!known) {
                char hint[512];
                diag_suggest(hint, sizeof(hint), text, allowed, allowed_count, "expected one of");
                return fail(ld, key, path, "unknown key '%s'%s", text, hint);
            }
        }
    }
    int first = -1;
    bool oom = false;
    int repeat = find_duplicate(ld, node, &first, &oom);
    if (oom) {
        return diag_runtime(ld->diag, NULL, "out of memory");
    }
    if (repeat >= 0) {
        const yaml_node_t *key = map_key(ld, node, repeat);
        SrcLoc earlier = loc_of(ld, map_key(ld, node, first));
        return fail(ld, key, path, "duplicate key '%s' (first given at %d:%d)", scalar_text(key),
                    earlier.line, earlier.col);
    }
    return true;
}

/* The value of required key `key`, or NULL after reporting it missing. */
static yaml_node_t *require_key(const Loader *ld, const yaml_node_t *map, const char *path,
                                const char *key)
{
    yaml_node_t *value = map_find(ld, map, key);
    if (!value) {
        fail(ld, map, path, "missing required key '%s'", key);
    }
    return value;
}

/* The `type` of a typed mapping (material, object, light). When `type` is missing, keys are
 * first checked against `all_keys` so that a misspelt `type` gets a hint. */
static bool get_type(const Loader *ld, const yaml_node_t *map, const char *path,
                     const char *const *all_keys, int all_count, const char *what,
                     const char *const *names, int count, int *out)
{
    if (!check_map(ld, map, path, NULL, 0)) {
        return false;
    }
    const yaml_node_t *type = map_find(ld, map, "type");
    if (!type) {
        return check_map(ld, map, path, all_keys, all_count) &&
               fail(ld, map, path, "missing required key 'type'");
    }
    char sub[YPATH_LEN];
    return get_choice(ld, type, join_key(sub, path, "type"), what, names, count, out);
}

/* ---- spectra --------------------------------------------------------------------------------- */

static bool parse_spectrum(Loader *ld, const yaml_node_t *node, const char *path,
                           const char *name, int *out);

static bool add_spectrum(Loader *ld, const yaml_node_t *node, const char *name, const Curve *curve,
                         bool normalize, int *out)
{
    SceneSpectrum s;
    memset(&s, 0, sizeof(s));
    s.name = NULL;
    if (name) {
        s.name = arena_strdup(&ld->scene->arena, name, ld->diag);
        if (!s.name) {
            return false;
        }
    }
    s.curve = *curve;
    s.normalize_luminance = normalize;
    s.loc = loc_of(ld, node);
    int index = scene_add_spectrum(ld->scene, &s, ld->diag);
    if (index < 0) {
        return false;
    }
    *out = index;
    return true;
}

static bool resolve_named(Loader *ld, int entry, const yaml_node_t *from, const char *from_path,
                          int *out)
{
    NamedSpectrum *e = &ld->named[entry];
    if (e->index >= 0) {
        *out = e->index;
        return true;
    }
    if (e->resolving) {
        char chain[512] = "";
        int start = 0;
        while (start < ld->chain_len && ld->chain[start] != entry) {
            start++;
        }
        for (int i = start; i < ld->chain_len; i++) {
            size_t used = strlen(chain);
            snprintf(chain + used, sizeof(chain) - used, "%s -> ", ld->named[ld->chain[i]].name);
        }
        size_t used = strlen(chain);
        snprintf(chain + used, sizeof(chain) - used, "%s", e->name);
        return fail(ld, from, from_path, "spectrum names form a cycle: %s", chain);
    }
    if (ld->chain_len >= SCENE_MAX_ALIAS_DEPTH) {
        return fail(ld, from, from_path, "spectrum names refer to each other more than %d deep",
                    SCENE_MAX_ALIAS_DEPTH);
    }
    e->resolving = true;
    ld->chain[ld->chain_len++] = entry;
    char path[YPATH_LEN];
    int index = -1;
    bool ok = parse_spectrum(ld, e->value, join_key(path, "spectra", e->name), e->name, &index);
    ld->chain_len--;
    e->resolving = false;
    if (!ok) {
        return false;
    }
    e->index = index;
    *out = index;
    return true;
}

/* A spectrum by name: the scene's `spectra:` keys first, then the built-ins. */
static bool resolve_name(Loader *ld, const yaml_node_t *from, const char *path, const char *name,
                         int *out)
{
    for (int i = 0; i < ld->named_count; i++) {
        if (strcmp(ld->named[i].name, name) == 0) {
            return resolve_named(ld, i, from, path, out);
        }
    }
    const BuiltinSpectrum *builtin = spectra_builtin_find(name);
    if (builtin) {
        int b = (int)(builtin - spectra_builtins);
        ASSERT(b >= 0 && b < spectra_builtin_count);
        if (ld->builtin_index[b] >= 0) {
            *out = ld->builtin_index[b];
            return true;
        }
        SrcLoc loc = loc_of(ld, from);
        Curve curve;
        Diag inner;
        diag_init(&inner);
        bool ok = spectra_builtin_load(builtin, ld->data_dir, &loc, &ld->scene->arena, &curve,
                                       &inner);
        if (!forward(ld, &inner, &loc, path) || !ok) {
            return false;
        }
        if (!add_spectrum(ld, from, builtin->name, &curve, builtin->illuminant, out)) {
            return false;
        }
        ld->builtin_index[b] = *out;
        return true;
    }
    int count = ld->named_count + spectra_builtin_count;
    const char **names = malloc((size_t)count * sizeof(*names));
    if (!names) {
        return diag_runtime(ld->diag, NULL, "out of memory");
    }
    for (int i = 0; i < ld->named_count; i++) {
        names[i] = ld->named[i].name;
    }
    for (int i = 0; i < spectra_builtin_count; i++) {
        names[ld->named_count + i] = spectra_builtins[i].name;
    }
    char hint[600];
    diag_suggest(hint, sizeof(hint), name, names, count, "known spectra");
    free(names);
    return fail(ld, from, path, "unknown spectrum '%s'%s", name, hint);
}

static bool parse_samples(Loader *ld, const yaml_node_t *node, const char *path, Curve *curve)
{
    char got[96];
    if (!is_seq(node)) {
        return fail(ld, node, path, "expected a sequence of [wavelength, value] pairs, got %s",
                    describe(node, got, sizeof(got)));
    }
    int n = seq_len(node);
    if (n == 0) {
        return fail(ld, node, path, "expected at least one [wavelength, value] pair, got none");
    }
    float *lambda = arena_alloc(&ld->scene->arena, (size_t)n, sizeof(float), ld->diag);
    float *values = arena_alloc(&ld->scene->arena, (size_t)n, sizeof(float), ld->diag);
    if (!lambda || !values) {
        return false;
    }
    for (int i = 0; i < n; i++) {
        const yaml_node_t *pair = seq_item(ld, node, i);
        char item_path[YPATH_LEN];
        char sub[YPATH_LEN];
        join_index(item_path, path, i);
        if (!is_seq(pair) || seq_len(pair) != 2) {
            return fail(ld, pair, item_path, "expected a [wavelength, value] pair, got %s",
                        describe_count(pair, got, sizeof(got)));
        }
        const yaml_node_t *l_node = seq_item(ld, pair, 0);
        if (!get_float(ld, l_node, join_index(sub, item_path, 0), RULE_POSITIVE, &lambda[i]) ||
            !get_float(ld, seq_item(ld, pair, 1), join_index(sub, item_path, 1), RULE_ANY,
                       &values[i])) {
            return false;
        }
        if (i > 0 && !(lambda[i] > lambda[i - 1])) {
            return fail(ld, l_node, join_index(sub, item_path, 0),
                        "wavelengths must increase strictly, got %g after %g", (double)lambda[i],
                        (double)lambda[i - 1]);
        }
    }
    *curve = curve_piecewise(lambda, values, n);
    return true;
}

/* Try `path` relative to the scene's directory (absolute paths as they are); returns false when
 * the result does not fit. */
static bool scene_relative(const Loader *ld, const char *path, char *out, size_t cap)
{
    int n = path[0] == '/' ? snprintf(out, cap, "%s", path)
                           : snprintf(out, cap, "%s%s", ld->scene_dir, path);
    return n >= 0 && (size_t)n < cap;
}

static bool parse_file_spectrum(Loader *ld, const yaml_node_t *map, const char *path,
                                Curve *curve)
{
    char file_path[YPATH_LEN];
    char column_path[YPATH_LEN];
    join_key(file_path, path, "file");
    join_key(column_path, path, "column");
    const yaml_node_t *file_node = map_find(ld, map, "file");
    const yaml_node_t *column_node = map_find(ld, map, "column");
    const char *file = NULL;
    const char *column = NULL;
    if (!get_string(ld, file_node, file_path, "a file name", &file) ||
        (column_node && !get_string(ld, column_node, column_path, "a column name", &column))) {
        return false;
    }
    char first[FILE_PATH_LEN];
    char second[FILE_PATH_LEN];
    bool has_second = file[0] != '/';
    if (!scene_relative(ld, file, first, sizeof(first)) ||
        (has_second && snprintf(second, sizeof(second), "%s/%s", ld->data_dir, file) >=
                           (int)sizeof(second))) {
        return fail(ld, file_node, file_path, "file path too long");
    }
    const char *chosen = first;
    if (access(first, F_OK) != 0) {
        int first_errno = errno;
        if (has_second && access(second, F_OK) == 0) {
            chosen = second;
        } else if (has_second) {
            return fail(ld, file_node, file_path, "cannot read '%s': %s (also tried '%s')", first,
                        strerror(first_errno), second);
        } else {
            return fail(ld, file_node, file_path, "cannot read '%s': %s", first,
                        strerror(first_errno));
        }
    }
    Arena scratch;
    arena_init(&scratch);
    Table table;
    Diag inner;
    diag_init(&inner);
    SrcLoc file_loc = loc_of(ld, file_node);
    bool ok = table_load(chosen, &file_loc, &scratch, &table, &inner);
    ok = forward(ld, &inner, &file_loc, file_path) && ok;
    int col = -1;
    if (ok && column) {
        col = table_find_column(&table, column);
        if (col == 0) {
            ok = fail(ld, column_node, column_path,
                      "column '%s' holds the wavelengths of '%s'; choose a value column", column,
                      chosen);
        } else if (col < 0) {
            char hint[600];
            diag_suggest(hint, sizeof(hint), column, table.names + 1, table.columns - 1, "columns");
            ok = fail(ld, column_node, column_path, "unknown column '%s' in '%s'%s", column,
                      chosen, hint);
        }
    } else if (ok && table.columns != 2) {
        char list[600] = "";
        diag_join_list(list, sizeof(list), table.names + 1, table.columns - 1);
        ok = fail(ld, file_node, file_path,
                  "'%s' has %d value columns; choose one with 'column:' (%s)", chosen,
                  table.columns - 1, list);
    } else if (ok) {
        col = 1;
    }
    float *lambda = NULL;
    float *values = NULL;
    ok = ok && table_extract(&table, col, &ld->scene->arena, &lambda, &values, ld->diag);
    if (ok) {
        *curve = curve_piecewise(lambda, values, table.rows);
    }
    arena_free(&scratch);
    return ok;
}

/* A sequence of 1..CURVE_SELLMEIER_TERMS finite numbers. */
static bool get_terms(const Loader *ld, const yaml_node_t *node, const char *path, int expected,
                      double *terms, int *count)
{
    char got[96];
    int n = is_seq(node) ? seq_len(node) : -1;
    if (expected > 0 && n != expected) {
        return fail(ld, node, path, "expected %d number%s to match B, got %s", expected,
                    expected == 1 ? "" : "s", describe_count(node, got, sizeof(got)));
    }
    if (n < 1 || n > CURVE_SELLMEIER_TERMS) {
        return fail(ld, node, path, "expected a sequence of 1 to %d numbers, got %s",
                    CURVE_SELLMEIER_TERMS, describe_count(node, got, sizeof(got)));
    }
    for (int i = 0; i < n; i++) {
        char sub[YPATH_LEN];
        if (!get_number(ld, seq_item(ld, node, i), join_index(sub, path, i), RULE_ANY, &terms[i])) {
            return false;
        }
    }
    *count = n;
    return true;
}

static bool parse_sellmeier(Loader *ld, const yaml_node_t *node, const char *path, Curve *curve)
{
    static const char *const keys[] = {"B", "C"};
    if (!check_map(ld, node, path, keys, 2)) {
        return false;
    }
    const yaml_node_t *b = require_key(ld, node, path, "B");
    const yaml_node_t *c = b ? require_key(ld, node, path, "C") : NULL;
    if (!c) {
        return false;
    }
    *curve = curve_constant(0.0f);
    curve->kind = CURVE_SELLMEIER;
    int nb = 0;
    int nc = 0;
    char sub[YPATH_LEN];
    return get_terms(ld, b, join_key(sub, path, "B"), 0, curve->sellmeier_b, &nb) &&
           get_terms(ld, c, join_key(sub, path, "C"), nb, curve->sellmeier_c, &nc);
}

static bool parse_cauchy(Loader *ld, const yaml_node_t *node, const char *path, Curve *curve)
{
    static const char *const keys[] = {"A", "B"};
    if (!check_map(ld, node, path, keys, 2)) {
        return false;
    }
    const yaml_node_t *a = require_key(ld, node, path, "A");
    const yaml_node_t *b = a ? require_key(ld, node, path, "B") : NULL;
    if (!b) {
        return false;
    }
    *curve = curve_constant(0.0f);
    curve->kind = CURVE_CAUCHY;
    char sub[YPATH_LEN];
    return get_number(ld, a, join_key(sub, path, "A"), RULE_ANY, &curve->cauchy_a) &&
           get_number(ld, b, join_key(sub, path, "B"), RULE_ANY, &curve->cauchy_b);
}

static bool parse_spectrum_map(Loader *ld, const yaml_node_t *node, const char *path,
                               const char *name, int *out)
{
    static const char *const keys[] = {"constant", "samples", "file", "column", "sellmeier",
                                       "cauchy"};
    static const char *const forms = "constant, samples, file, sellmeier or cauchy";
    if (!check_map(ld, node, path, keys, (int)ARRAY_LEN(keys))) {
        return false;
    }
    const char *kind = NULL;
    const yaml_node_t *kind_value = NULL;
    for (int i = 0; i < map_len(node); i++) {
        const yaml_node_t *key = map_key(ld, node, i);
        const char *text = scalar_text(key);
        if (strcmp(text, "column") == 0) {
            continue;
        }
        if (kind) {
            return fail(ld, key, path, "a spectrum takes exactly one of %s, got both '%s' and '%s'",
                        forms, kind, text);
        }
        kind = text;
        kind_value = map_value(ld, node, i);
    }
    if (!kind) {
        return fail(ld, node, path, "expected one of %s in the spectrum mapping", forms);
    }
    for (int i = 0; i < map_len(node); i++) {
        const yaml_node_t *key = map_key(ld, node, i);
        if (strcmp(scalar_text(key), "column") == 0 && strcmp(kind, "file") != 0) {
            return fail(ld, key, path, "'column' goes with 'file', not with '%s'", kind);
        }
    }
    char sub[YPATH_LEN];
    join_key(sub, path, kind);
    Curve curve;
    bool ok;
    if (strcmp(kind, "constant") == 0) {
        float value = 0.0f;
        ok = get_float(ld, kind_value, sub, RULE_ANY, &value);
        curve = curve_constant(value);
    } else if (strcmp(kind, "samples") == 0) {
        ok = parse_samples(ld, kind_value, sub, &curve);
    } else if (strcmp(kind, "file") == 0) {
        ok = parse_file_spectrum(ld, node, path, &curve);
    } else if (strcmp(kind, "sellmeier") == 0) {
        ok = parse_sellmeier(ld, kind_value, sub, &curve);
    } else {
        ok = parse_cauchy(ld, kind_value, sub, &curve);
    }
    return ok && add_spectrum(ld, node, name, &curve, false, out);
}

/* SPECTRUM: a name, a plain number (same as {constant: x}) or a mapping. `name` names a new
 * curve defined here (a `spectra:` key) and is NULL for inline spectra. */
static bool parse_spectrum(Loader *ld, const yaml_node_t *node, const char *path,
                           const char *name, int *out)
{
    char got[96];
    if (is_map(node)) {
        return parse_spectrum_map(ld, node, path, name, out);
    }
    const char *text = is_scalar(node) ? scalar_text(node) : "";
    if (!is_scalar(node) || text[0] == '\0') {
        return fail(ld, node, path,
                    "expected a spectrum (a name, a number or a mapping such as "
                    "{constant: 0.5}), got %s", describe(node, got, sizeof(got)));
    }
    if (is_plain(node)) {
        double value = 0.0;
        NumScan scan = num_scan(text, &value);
        if (scan != NUM_NOT_NUMBER) {
            /* A number (get_float reports the non-finite and too-large ones). */
            float constant = 0.0f;
            if (!get_float(ld, node, path, RULE_ANY, &constant)) {
                return false;
            }
            Curve curve = curve_constant(constant);
            return add_spectrum(ld, node, name, &curve, false, out);
        }
    }
    return resolve_name(ld, node, path, text, out);
}

/* The optional (or required) spectrum under `key` of `map`; absent optional -> index -1. */
static bool get_spectrum_ref(Loader *ld, const yaml_node_t *map, const char *path,
                             const char *key, bool required, SpectrumRef *ref)
{
    ref->spectrum = -1;
    const yaml_node_t *value = map_find(ld, map, key);
    if (!value) {
        return !required || fail(ld, map, path, "missing required key '%s'", key);
    }
    char sub[YPATH_LEN];
    ref->loc = loc_of(ld, value);
    return parse_spectrum(ld, value, join_key(sub, path, key), NULL, &ref->spectrum);
}

static bool parse_spectra(Loader *ld, const yaml_node_t *node)
{
    if (!check_map(ld, node, "spectra", NULL, 0)) {
        return false;
    }
    int n = map_len(node);
    if (n == 0) {
        return true;
    }
    ld->named = calloc((size_t)n, sizeof(*ld->named));
    ld->chain = calloc((size_t)n, sizeof(*ld->chain));
    if (!ld->named || !ld->chain) {
        return diag_runtime(ld->diag, NULL, "out of memory");
    }
    for (int i = 0; i < n; i++) {
        ld->named[i].name = scalar_text(map_key(ld, node, i));
        ld->named[i].value = map_value(ld, node, i);
        ld->named[i].index = -1;
    }
    ld->named_count = n;
    for (int i = 0; i < n; i++) {
        char path[YPATH_LEN];
        int index;
        if (!resolve_named(ld, i, ld->named[i].value, join_key(path, "spectra", ld->named[i].name),
                           &index)) {
            return false;
        }
    }
    return true;
}

/* One option value from a YAML node, through the options table's parser (the command line uses
 * the same one). A range is a sequence of two numbers, a resolution of two integers; numbers
 * must be plain scalars (a quoted '0.5' is a string). Errors point at the part that is wrong. */
static bool parse_option(Loader *ld, const yaml_node_t *value, const char *path,
                         const OptionField *field, OptionSet *set)
{
    bool pair = field->type == OPTION_RANGE || field->type == OPTION_RESOLUTION;
    bool numeric = field->type != OPTION_CHOICE && field->type != OPTION_WAVELENGTHS;
    const yaml_node_t *items[2] = {value, NULL};
    int count = 1;
    char got[96];
    char expected[256];
    if (pair) {
        if (!is_seq(value) || seq_len(value) != 2) {
            return fail(ld, value, path, "expected a sequence of 2 %s, got %s",
                        field->type == OPTION_RANGE ? "numbers [lo, hi] in nm"
                                                    : "integers [width, height]",
                        describe_count(value, got, sizeof(got)));
        }
        items[0] = seq_item(ld, value, 0);
        items[1] = seq_item(ld, value, 1);
        count = 2;
    }
    const char *parts[2] = {NULL, NULL};
    for (int i = 0; i < count; i++) {
        const yaml_node_t *item = items[i];
        if (!is_scalar(item) || (numeric && !is_plain(item))) {
            char sub[YPATH_LEN];
            options_expected(field, pair ? i : -1, expected, sizeof(expected));
            return fail(ld, item, pair ? join_index(sub, path, i) : path, "expected %s, got %s",
                        expected, describe(item, got, sizeof(got)));
        }
        parts[i] = scalar_text(item);
    }
    OptionOrigin origin = {OPTION_FROM_SCENE, loc_of(ld, value)};
    OptionError error;
    if (options_parse(set, field, parts, count, &origin, &error)) {
        return true;
    }
    const yaml_node_t *at = error.part >= 0 ? items[error.part] : value;
    char sub[YPATH_LEN];
    const char *where = error.part >= 0 ? join_index(sub, path, error.part) : path;
    if (error.is_expectation) {
        return fail(ld, at, where, "expected %s, got %s", error.text,
                    describe(at, got, sizeof(got)));
    }
    return fail(ld, at, where, "%s", error.text);
}

/* ---- camera ---------------------------------------------------------------------------------- */

/* camera.resolution: [width, height], with the limits --resolution has (the options table's),
 * into the scene's render settings; 640 x 480, located at the camera, when it is not given. */
static bool parse_resolution(Loader *ld, const yaml_node_t *camera, const yaml_node_t *node)
{
    OptionSet *set = &ld->scene->render;
    if (node) {
        return parse_option(ld, node, "camera.resolution", options_field(OPT_RESOLUTION), set);
    }
    set->given[OPT_RESOLUTION] = true;
    set->values.width = 640;
    set->values.height = 480;
    set->values.origin[OPT_RESOLUTION] = (OptionOrigin){OPTION_FROM_SCENE, loc_of(ld, camera)};
    return true;
}

/* |a x b| <= eps |a| |b|: parallel or one of them zero. */
static bool nearly_parallel(Vec3 a, Vec3 b)
{
    double cross = (double)v3_length(v3_cross(a, b));
    return !(cross > 1e-6 * (double)v3_length(a) * (double)v3_length(b));
}

static bool parse_camera(Loader *ld, const yaml_node_t *node)
{
    static const char *const keys[] = {"location", "look_at", "sky", "angle", "resolution"};
    const char *path = "camera";
    if (!check_map(ld, node, path, keys, (int)ARRAY_LEN(keys))) {
        return false;
    }
    SceneCamera *cam = &ld->scene->camera;
    cam->loc = loc_of(ld, node);
    cam->sky = v3(0.0f, 1.0f, 0.0f);
    cam->angle_deg = 40.0f;
    const yaml_node_t *location = require_key(ld, node, path, "location");
    const yaml_node_t *look_at = location ? require_key(ld, node, path, "look_at") : NULL;
    if (!look_at) {
        return false;
    }
    const yaml_node_t *sky = map_find(ld, node, "sky");
    const yaml_node_t *angle = map_find(ld, node, "angle");
    const yaml_node_t *resolution = map_find(ld, node, "resolution");
    if (!get_vec3(ld, location, "camera.location", RULE_ANY, &cam->location) ||
        !get_vec3(ld, look_at, "camera.look_at", RULE_ANY, &cam->look_at) ||
        (sky && !get_vec3(ld, sky, "camera.sky", RULE_ANY, &cam->sky)) ||
        (angle && !get_float(ld, angle, "camera.angle", RULE_FOV, &cam->angle_deg)) ||
        !parse_resolution(ld, node, resolution)) {
        return false;
    }
    char a[96];
    char b[96];
    Vec3 dir = v3_sub(cam->look_at, cam->location);
    if (dir.x == 0.0f && dir.y == 0.0f && dir.z == 0.0f) {
        format_vec(a, sizeof(a), cam->location);
        return fail(ld, look_at, "camera.look_at",
                    "look_at equals location %s, so there is no view direction", a);
    }
    if (!v3_is_finite(dir)) {
        return fail(ld, look_at, "camera.look_at", "look_at is too far from location");
    }
    if (nearly_parallel(dir, cam->sky)) {
        format_vec(a, sizeof(a), cam->sky);
        format_vec(b, sizeof(b), dir);
        if (sky) {
            return fail(ld, sky, "camera.sky", "sky %s is parallel to the view direction %s", a,
                        b);
        }
        return fail(ld, node, path,
                    "the default sky %s is parallel to the view direction %s; give 'sky'", a, b);
    }
    return true;
}

/* ---- materials ------------------------------------------------------------------------------- */

static bool parse_material(Loader *ld, const yaml_node_t *key, const yaml_node_t *node,
                           const char *path)
{
    static const char *const all_keys[] = {"type", "reflectance", "ior", "eta", "k", "film_ior",
                                           "thickness", "substrate_eta", "substrate_k"};
    static const char *const diffuse[] = {"type", "reflectance"};
    static const char *const dielectric[] = {"type", "ior"};
    static const char *const conductor[] = {"type", "eta", "k"};
    static const char *const thin_film[] = {"type", "film_ior", "thickness", "substrate_eta",
                                            "substrate_k"};
    int kind = 0;
    if (!get_type(ld, node, path, all_keys, (int)ARRAY_LEN(all_keys), "material type",
                  material_kind_names, MAT_KIND_COUNT, &kind)) {
        return false;
    }
    Material m;
    memset(&m, 0, sizeof(m));
    m.kind = (MaterialKind)kind;
    m.name = arena_strdup(&ld->scene->arena, scalar_text(key), ld->diag);
    m.loc = loc_of(ld, key);
    m.reflectance.spectrum = m.ior.spectrum = m.eta.spectrum = m.k.spectrum = -1;
    m.film_ior.spectrum = m.substrate_eta.spectrum = m.substrate_k.spectrum = -1;
    if (!m.name) {
        return false;
    }
    bool ok = false;
    switch (m.kind) {
    case MAT_DIFFUSE:
        ok = check_map(ld, node, path, diffuse, (int)ARRAY_LEN(diffuse)) &&
             get_spectrum_ref(ld, node, path, "reflectance", true, &m.reflectance);
        break;
    case MAT_DIELECTRIC:
        ok = check_map(ld, node, path, dielectric, (int)ARRAY_LEN(dielectric)) &&
             get_spectrum_ref(ld, node, path, "ior", true, &m.ior);
        break;
    case MAT_CONDUCTOR:
        ok = check_map(ld, node, path, conductor, (int)ARRAY_LEN(conductor)) &&
             get_spectrum_ref(ld, node, path, "eta", true, &m.eta) &&
             get_spectrum_ref(ld, node, path, "k", true, &m.k);
        break;
    case MAT_THIN_FILM: {
        ok = check_map(ld, node, path, thin_film, (int)ARRAY_LEN(thin_film)) &&
             get_spectrum_ref(ld, node, path, "film_ior", true, &m.film_ior);
        const yaml_node_t *thickness = ok ? require_key(ld, node, path, "thickness") : NULL;
        char sub[YPATH_LEN];
        ok = thickness &&
             get_float(ld, thickness, join_key(sub, path, "thickness"), RULE_NONNEGATIVE,
                       &m.thickness_nm) &&
             get_spectrum_ref(ld, node, path, "substrate_eta", true, &m.substrate_eta) &&
             get_spectrum_ref(ld, node, path, "substrate_k", false, &m.substrate_k);
        if (ok && m.substrate_k.spectrum < 0) {
            /* A dielectric substrate: k = 0, located at the material. */
            Curve zero = curve_constant(0.0f);
            m.substrate_k.loc = loc_of(ld, node);
            ok = add_spectrum(ld, node, NULL, &zero, false, &m.substrate_k.spectrum);
        }
        break;
    }
    case MAT_KIND_COUNT:
        ASSERT(!"bad material kind");
        break;
    }
    return ok && scene_add_material(ld->scene, &m, ld->diag) >= 0;
}

static bool parse_materials(Loader *ld, const yaml_node_t *node)
{
    if (!check_map(ld, node, "materials", NULL, 0)) {
        return false;
    }
    for (int i = 0; i < map_len(node); i++) {
        const yaml_node_t *key = map_key(ld, node, i);
        char path[YPATH_LEN];
        if (!parse_material(ld, key, map_value(ld, node, i),
                            join_key(path, "materials", scalar_text(key)))) {
            return false;
        }
    }
    return true;
}

/* ---- shapes, objects, lights ----------------------------------------------------------------- */

static bool parse_mesh(Loader *ld, const yaml_node_t *map, const char *path, Shape *shape)
{
    char sub[YPATH_LEN];
    const yaml_node_t *file_node = require_key(ld, map, path, "file");
    const char *file = NULL;
    if (!file_node || !get_string(ld, file_node, join_key(sub, path, "file"), "a file name",
                                  &file)) {
        return false;
    }
    char file_path[YPATH_LEN];
    join_key(file_path, path, "file");
    char resolved[FILE_PATH_LEN];
    if (!scene_relative(ld, file, resolved, sizeof(resolved))) {
        return fail(ld, file_node, file_path, "file path too long");
    }
    Vec3 scale = v3(1.0f, 1.0f, 1.0f);
    Vec3 rotate = v3(0.0f, 0.0f, 0.0f);
    Vec3 translate = v3(0.0f, 0.0f, 0.0f);
    const yaml_node_t *scale_node = map_find(ld, map, "scale");
    const yaml_node_t *rotate_node = map_find(ld, map, "rotate");
    const yaml_node_t *translate_node = map_find(ld, map, "translate");
    if (scale_node) {
        join_key(sub, path, "scale");
        if (is_seq(scale_node)) {
            if (!get_vec3(ld, scale_node, sub, RULE_POSITIVE, &scale)) {
                return false;
            }
        } else if (is_scalar(scale_node)) {
            float s;
            if (!get_float(ld, scale_node, sub, RULE_POSITIVE, &s)) {
                return false;
            }
            scale = v3(s, s, s);
        } else {
            return fail(ld, scale_node, sub,
                        "expected a number > 0 or a sequence of 3 numbers > 0, got a mapping");
        }
    }
    if ((rotate_node &&
         !get_vec3(ld, rotate_node, join_key(sub, path, "rotate"), RULE_ANY, &rotate)) ||
        (translate_node &&
         !get_vec3(ld, translate_node, join_key(sub, path, "translate"), RULE_ANY, &translate))) {
        return false;
    }
    /* world_from_object = T Rz Ry Rx S: scale, then rotate about x, y, z, then translate. */
    Xform s = xform_scale(scale);
    Xform rx = xform_rotate_axis(0, rotate.x);
    Xform ry = xform_rotate_axis(1, rotate.y);
    Xform rz = xform_rotate_axis(2, rotate.z);
    Xform t = xform_translate(translate);
    Xform a = xform_compose(&rx, &s);
    Xform b = xform_compose(&ry, &a);
    Xform c = xform_compose(&rz, &b);
    Xform world_from_object = xform_compose(&t, &c);
    /* shading: smooth (default: vertex normals) or flat (face normals, e.g. a cut gem). */
    static const char *const shading_names[] = {"smooth", "flat"};
    int shading = 0;
    const yaml_node_t *shading_node = map_find(ld, map, "shading");
    if (shading_node && !get_choice(ld, shading_node, join_key(sub, path, "shading"),
                                    "mesh shading", shading_names, 2, &shading)) {
        return false;
    }
    Mesh mesh;
    memset(&mesh, 0, sizeof(mesh));
    SrcLoc file_loc = loc_of(ld, file_node);
    Diag inner;
    diag_init(&inner);
    bool ok = mesh_load(resolved, &file_loc, &world_from_object, &ld->scene->arena, &mesh, &inner);
    if (!forward(ld, &inner, &file_loc, file_path) || !ok) {
        return false;
    }
    if (shading == 1) {
        mesh.normals = NULL;   /* computed, but unused: they stay in the arena */
    }
    if (!mesh.path) {
        mesh.path = arena_strdup(&ld->scene->arena, resolved, ld->diag);
        if (!mesh.path) {
            return false;
        }
    }
    shape->mesh = scene_add_mesh(ld->scene, &mesh, ld->diag);
    return shape->mesh >= 0;
}

/* The geometry keys of a shape (the caller has checked the key set). */
static bool parse_shape(Loader *ld, const yaml_node_t *map, const char *path, ShapeKind kind,
                        Shape *shape)
{
    char sub[YPATH_LEN];
    char a[96];
    char b[96];
    memset(shape, 0, sizeof(*shape));
    shape->kind = kind;
    shape->mesh = -1;
    switch (kind) {
    case SHAPE_SPHERE: {
        const yaml_node_t *center = require_key(ld, map, path, "center");
        const yaml_node_t *radius = center ? require_key(ld, map, path, "radius") : NULL;
        return radius &&
               get_vec3(ld, center, join_key(sub, path, "center"), RULE_ANY, &shape->center) &&
               get_float(ld, radius, join_key(sub, path, "radius"), RULE_POSITIVE,
                         &shape->radius);
    }
    case SHAPE_QUAD: {
        const yaml_node_t *corner = require_key(ld, map, path, "corner");
        const yaml_node_t *u = corner ? require_key(ld, map, path, "u") : NULL;
        const yaml_node_t *v = u ? require_key(ld, map, path, "v") : NULL;
        if (!v || !get_vec3(ld, corner, join_key(sub, path, "corner"), RULE_ANY, &shape->corner) ||
            !get_vec3(ld, u, join_key(sub, path, "u"), RULE_ANY, &shape->u) ||
            !get_vec3(ld, v, join_key(sub, path, "v"), RULE_ANY, &shape->v)) {
            return false;
        }
        Vec3 n = v3_cross(shape->u, shape->v);
        if (!v3_is_finite(n) || nearly_parallel(shape->u, shape->v)) {
            format_vec(a, sizeof(a), shape->u);
            format_vec(b, sizeof(b), shape->v);
            return fail(ld, map, path,
                        "degenerate quad: u %s and v %s are parallel or zero (u x v = 0)", a, b);
        }
        return true;
    }
    case SHAPE_BOX: {
        const yaml_node_t *min = require_key(ld, map, path, "min");
        const yaml_node_t *max = min ? require_key(ld, map, path, "max") : NULL;
        if (!max || !get_vec3(ld, min, join_key(sub, path, "min"), RULE_ANY, &shape->box_min) ||
            !get_vec3(ld, max, join_key(sub, path, "max"), RULE_ANY, &shape->box_max)) {
            return false;
        }
        const float lo[3] = {shape->box_min.x, shape->box_min.y, shape->box_min.z};
        const float hi[3] = {shape->box_max.x, shape->box_max.y, shape->box_max.z};
        for (int i = 0; i < 3; i++) {
            if (!(lo[i] < hi[i])) {
                static const char axis[3] = {'x', 'y', 'z'};
                return fail(ld, max, join_key(sub, path, "max"),
                            "box max must exceed min on every axis, got %c: max %g <= min %g",
                            axis[i], (double)hi[i], (double)lo[i]);
            }
        }
        return true;
    }
    case SHAPE_MESH:
        return parse_mesh(ld, map, path, shape);
    case SHAPE_KIND_COUNT:
        break;
    }
    ASSERT(!"bad shape kind");
    return false;
}

static bool find_material(Loader *ld, const yaml_node_t *node, const char *path, int *out)
{
    const char *name = NULL;
    if (!get_string(ld, node, path, "a material name", &name)) {
        return false;
    }
    const Scene *scene = ld->scene;
    int count = scene->material_count;
    if (count > 0 && !ld->material_keys) {
        ld->material_keys = malloc((size_t)count * sizeof(*ld->material_keys));
        if (!ld->material_keys) {
            return diag_runtime(ld->diag, NULL, "out of memory");
        }
        for (int i = 0; i < count; i++) {
            ld->material_keys[i].text = scene->materials[i].name;
            ld->material_keys[i].index = i;
        }
        qsort(ld->material_keys, (size_t)count, sizeof(*ld->material_keys), compare_keys);
    }
    KeyRef probe = {name, -1};
    const KeyRef *found = count > 0 ? bsearch(&probe, ld->material_keys, (size_t)count,
                                              sizeof(probe), compare_names_only)
                                    : NULL;
    if (found) {
        *out = found->index;
        return true;
    }
    if (count <= 0) {
        return fail(ld, node, path, "unknown material '%s' (the scene defines no materials)",
                    name);
    }
    const char **names = malloc((size_t)count * sizeof(*names));
    if (!names) {
        return diag_runtime(ld->diag, NULL, "out of memory");
    }
    for (int i = 0; i < count; i++) {
        names[i] = scene->materials[i].name;
    }
    char hint[600];
    diag_suggest(hint, sizeof(hint), name, names, count, "materials");
    free(names);
    return fail(ld, node, path, "unknown material '%s'%s", name, hint);
}

static bool parse_object(Loader *ld, const yaml_node_t *node, const char *path)
{
    static const char *const all_keys[] = {"type", "center", "radius", "corner", "u", "v",
                                           "min", "max", "file", "scale", "rotate", "translate",
                                           "shading", "material"};
    static const char *const sphere[] = {"type", "center", "radius", "material"};
    static const char *const quad[] = {"type", "corner", "u", "v", "material"};
    static const char *const box[] = {"type", "min", "max", "material"};
    static const char *const mesh[] = {"type", "file", "scale", "rotate", "translate",
                                       "shading", "material"};
    static const char *const *const keys[SHAPE_KIND_COUNT] = {
        [SHAPE_SPHERE] = sphere, [SHAPE_QUAD] = quad, [SHAPE_BOX] = box, [SHAPE_MESH] = mesh};
    static const int key_counts[SHAPE_KIND_COUNT] = {
        [SHAPE_SPHERE] = (int)ARRAY_LEN(sphere), [SHAPE_QUAD] = (int)ARRAY_LEN(quad),
        [SHAPE_BOX] = (int)ARRAY_LEN(box), [SHAPE_MESH] = (int)ARRAY_LEN(mesh)};
    int kind = 0;
    if (!get_type(ld, node, path, all_keys, (int)ARRAY_LEN(all_keys), "object type",
                  shape_kind_names, SHAPE_KIND_COUNT, &kind) ||
        !check_map(ld, node, path, keys[kind], key_counts[kind])) {
        return false;
    }
    Object object;
    memset(&object, 0, sizeof(object));
    object.loc = loc_of(ld, node);
    object.material = -1;
    if (!parse_shape(ld, node, path, (ShapeKind)kind, &object.shape)) {
        return false;
    }
    const yaml_node_t *material = require_key(ld, node, path, "material");
    char sub[YPATH_LEN];
    return material &&
           find_material(ld, material, join_key(sub, path, "material"), &object.material) &&
           scene_add_object(ld->scene, &object, ld->diag) >= 0;
}

static bool parse_light(Loader *ld, const yaml_node_t *node, const char *path)
{
    static const char *const all_keys[] = {"type", "corner", "u", "v", "center", "radius",
                                           "emission", "scale"};
    static const char *const types[] = {"quad", "sphere"};
    static const char *const quad[] = {"type", "corner", "u", "v", "emission", "scale"};
    static const char *const sphere[] = {"type", "center", "radius", "emission", "scale"};
    int type = 0;
    if (!get_type(ld, node, path, all_keys, (int)ARRAY_LEN(all_keys), "light type", types, 2,
                  &type)) {
        return false;
    }
    bool is_quad = type == 0;
    if (!check_map(ld, node, path, is_quad ? quad : sphere,
                   is_quad ? (int)ARRAY_LEN(quad) : (int)ARRAY_LEN(sphere))) {
        return false;
    }
    Light light;
    memset(&light, 0, sizeof(light));
    light.loc = loc_of(ld, node);
    light.scale = 1.0f;
    if (!parse_shape(ld, node, path, is_quad ? SHAPE_QUAD : SHAPE_SPHERE, &light.shape) ||
        !get_spectrum_ref(ld, node, path, "emission", true, &light.emission)) {
        return false;
    }
    const yaml_node_t *scale = map_find(ld, node, "scale");
    char sub[YPATH_LEN];
    return (!scale ||
            get_float(ld, scale, join_key(sub, path, "scale"), RULE_NONNEGATIVE, &light.scale)) &&
           scene_add_light(ld->scene, &light, ld->diag) >= 0;
}

/* A sequence section (`objects`, `lights`), each item parsed by `item`. */
static bool parse_list(Loader *ld, const yaml_node_t *node, const char *section,
                       bool (*item)(Loader *, const yaml_node_t *, const char *))
{
    if (!is_seq(node)) {
        char got[96];
        return fail(ld, node, section, "expected a sequence, got %s",
                    describe(node, got, sizeof(got)));
    }
    for (int i = 0; i < seq_len(node); i++) {
        char path[YPATH_LEN];
        if (!item(ld, seq_item(ld, node, i), join_index(path, section, i))) {
            return false;
        }
    }
    return true;
}

/* ---- background, regions, render, format ----------------------------------------------------- */

static bool parse_background(Loader *ld, const yaml_node_t *node)
{
    static const char *const keys[] = {"emission", "scale"};
    const char *path = "background";
    Background *bg = &ld->scene->background;
    if (!check_map(ld, node, path, keys, 2) ||
        !get_spectrum_ref(ld, node, path, "emission", true, &bg->emission)) {
        return false;
    }
    bg->scale = 1.0f;
    const yaml_node_t *scale = map_find(ld, node, "scale");
    return !scale || get_float(ld, scale, "background.scale", RULE_NONNEGATIVE, &bg->scale);
}

static bool parse_regions(Loader *ld, const yaml_node_t *node)
{
    if (!check_map(ld, node, "regions", NULL, 0)) {
        return false;
    }
    int width = ld->scene->render.values.width;
    int height = ld->scene->render.values.height;
    for (int i = 0; i < map_len(node); i++) {
        const yaml_node_t *key = map_key(ld, node, i);
        const yaml_node_t *value = map_value(ld, node, i);
        char path[YPATH_LEN];
        join_key(path, "regions", scalar_text(key));
        if (!is_seq(value) || seq_len(value) != 4) {
            char got[96];
            return fail(ld, value, path, "expected a sequence of 4 integers [x0, y0, x1, y1], "
                        "got %s", describe_count(value, got, sizeof(got)));
        }
        int c[4];
        for (int j = 0; j < 4; j++) {
            char sub[YPATH_LEN];
            if (!get_int(ld, seq_item(ld, value, j), join_index(sub, path, j), 0, &c[j])) {
                return false;
            }
        }
        if (c[0] >= c[2] || c[1] >= c[3]) {
            return fail(ld, value, path, "region [%d, %d, %d, %d] is empty (need x0 < x1 and "
                        "y0 < y1)", c[0], c[1], c[2], c[3]);
        }
        if (c[2] > width || c[3] > height) {
            return fail(ld, value, path, "region [%d, %d, %d, %d] extends outside the %d x %d "
                        "image (need x1 <= %d and y1 <= %d)", c[0], c[1], c[2], c[3], width,
                        height, width, height);
        }
        Region region;
        memset(&region, 0, sizeof(region));
        region.name = arena_strdup(&ld->scene->arena, scalar_text(key), ld->diag);
        region.x0 = c[0];
        region.y0 = c[1];
        region.x1 = c[2];
        region.y1 = c[3];
        region.loc = loc_of(ld, key);
        if (!region.name || scene_add_region(ld->scene, &region, ld->diag) < 0) {
            return false;
        }
    }
    return true;
}

static bool parse_render(Loader *ld, const yaml_node_t *node)
{
    const char *keys[OPTION_COUNT];
    int key_count = options_keys(keys);
    const char *path = "render";
    if (!check_map(ld, node, path, keys, key_count)) {
        return false;
    }
    for (int i = 0; i < map_len(node); i++) {
        const char *key = scalar_text(map_key(ld, node, i));
        char sub[YPATH_LEN];
        join_key(sub, path, key);
        const OptionField *field = options_find_key(key);
        ASSERT(field != NULL);
        if (!parse_option(ld, map_value(ld, node, i), sub, field, &ld->scene->render)) {
            return false;
        }
    }
    return true;
}

static bool parse_format(const Loader *ld, const yaml_node_t *node)
{
    char got[96];
    double value = 0.0;
    if (!is_scalar(node) || !is_plain(node) || num_scan(scalar_text(node), &value) != NUM_OK) {
        return fail(ld, node, "format", "expected the format number %d, got %s",
                    SCENE_FORMAT_VERSION, describe(node, got, sizeof(got)));
    }
    if (value != (double)SCENE_FORMAT_VERSION) {
        return fail(ld, node, "format", "unsupported format %s (this version reads format %d)",
                    scalar_text(node), SCENE_FORMAT_VERSION);
    }
    return true;
}

/* ---- the document ---------------------------------------------------------------------------- */

enum { NODE_WHITE = 0, NODE_GREY, NODE_BLACK };

/* Depth-first walk marking nodes grey while their children are visited: reaching a grey node
 * again means an alias points into its own ancestors (a cycle). Each node is walked once, so
 * aliases that fan out cost nothing extra. */
static bool check_graph(const Loader *ld, unsigned char *state, int id, const char *path,
                        int depth)
{
    yaml_node_t *node = node_get(ld, id);
    if (!node) {
        return true;
    }
    if (depth > SCENE_MAX_NESTING) {
        return fail(ld, node, path, "nesting deeper than %d levels", SCENE_MAX_NESTING);
    }
    state[id - 1] = NODE_GREY;
    int count = is_seq(node) ? seq_len(node) : is_map(node) ? 2 * map_len(node) : 0;
    for (int i = 0; i < count; i++) {
        int child;
        char sub[YPATH_LEN];
        if (is_seq(node)) {
            child = node->data.sequence.items.start[i];
            join_index(sub, path, i);
        } else {
            const yaml_node_pair_t *pair = &node->data.mapping.pairs.start[i / 2];
            const yaml_node_t *key = node_get(ld, pair->key);
            child = i % 2 ? pair->value : pair->key;
            if (i % 2 && key && is_scalar(key)) {
                join_key(sub, path, scalar_text(key));
            } else {
                snprintf(sub, sizeof(sub), "%s", path);
            }
        }
        yaml_node_t *child_node = node_get(ld, child);
        if (!child_node) {
            continue;
        }
        if (state[child - 1] == NODE_GREY) {
            return fail(ld, child_node, sub,
                        "alias refers to a node that contains it (a cycle; anchored here)");
        }
        if (state[child - 1] == NODE_WHITE &&
            !check_graph(ld, state, child, sub, depth + 1)) {
            return false;
        }
    }
    state[id - 1] = NODE_BLACK;
    return true;
}

static bool parse_root(Loader *ld, const yaml_node_t *root)
{
    static const char *const keys[] = {"format", "camera", "background", "spectra", "materials",
                                       "objects", "lights", "regions", "render"};
    if (!check_map(ld, root, "", keys, (int)ARRAY_LEN(keys))) {
        return false;
    }
    const yaml_node_t *format = map_find(ld, root, "format");
    if (format && !parse_format(ld, format)) {
        return false;
    }
    const yaml_node_t *camera = require_key(ld, root, "", "camera");
    if (!camera || !parse_camera(ld, camera)) {
        return false;
    }
    const yaml_node_t *node;
    if (((node = map_find(ld, root, "spectra")) && !parse_spectra(ld, node)) ||
        ((node = map_find(ld, root, "materials")) && !parse_materials(ld, node)) ||
        ((node = map_find(ld, root, "objects")) &&
         !parse_list(ld, node, "objects", parse_object)) ||
        ((node = map_find(ld, root, "lights")) && !parse_list(ld, node, "lights", parse_light)) ||
        ((node = map_find(ld, root, "background")) && !parse_background(ld, node)) ||
        ((node = map_find(ld, root, "regions")) && !parse_regions(ld, node)) ||
        ((node = map_find(ld, root, "render")) && !parse_render(ld, node))) {
        return false;
    }
    RenderOptions resolved;
    options_resolve(&ld->scene->render, &resolved);
    if (!scene_check_range(ld->scene, resolved.range_lo, resolved.range_hi, ld->diag)) {
        return false;
    }
    const Scene *scene = ld->scene;
    bool *used = calloc((size_t)imax(scene->material_count, 1), sizeof(*used));
    if (!used) {
        return diag_runtime(ld->diag, NULL, "out of memory");
    }
    for (int o = 0; o < scene->object_count; o++) {
        used[scene->objects[o].material] = true;
    }
    for (int m = 0; m < scene->material_count; m++) {
        if (!used[m]) {
            const Material *mat = &scene->materials[m];
            diag_warn(ld->diag, &mat->loc, "materials.%s: material '%s' is never used", mat->name,
                      mat->name);
        }
    }
    free(used);
    return true;
}

/* The whole file in a malloc'd, NUL-terminated buffer. */
static bool read_scene_file(const char *path, char **text, size_t *len, Diag *diag)
{
    SrcLoc at = srcloc_file(path);
    FILE *file = fopen(path, "rb");
    if (!file) {
        return diag_input(diag, &at, "cannot read scene: %s", strerror(errno));
    }
    size_t cap = 4096;
    size_t used = 0;
    char *buf = malloc(cap);
    bool ok = buf != NULL;
    if (!ok) {
        diag_runtime(diag, &at, "out of memory");
    }
    while (ok) {
        if (used + 1 >= cap) {
            if (cap >= SCENE_MAX_FILE_BYTES) {
                ok = diag_input(diag, &at, "cannot read scene: larger than %zu MiB",
                                SCENE_MAX_FILE_BYTES >> 20);
                break;
            }
            char *grown = realloc(buf, cap * 2);
            if (!grown) {
                ok = diag_runtime(diag, &at, "out of memory");
                break;
            }
            buf = grown;
            cap *= 2;
        }
        size_t got = fread(buf + used, 1, cap - 1 - used, file);
        used += got;
        if (got == 0) {
            if (ferror(file)) {
                ok = diag_input(diag, &at, "cannot read scene: %s", strerror(errno));
            }
            break;
        }
    }
    fclose(file);
    if (!ok) {
        free(buf);
        return false;
    }
    buf[used] = '\0';
    *text = buf;
    *len = used;
    return true;
}

/* libyaml's scanner takes time quadratic in the flow nesting depth (10^5 nested brackets take
 * most of a minute), so flow nesting deeper than check_graph accepts is rejected before parsing.
 * Brackets in comments are skipped; brackets inside scalars are counted, which could only turn
 * more than SCENE_MAX_NESTING unclosed brackets in strings into an error. */
static bool check_flow_depth(const char *file, const char *text, size_t len, Diag *diag)
{
    int depth = 0;
    int line = 1;
    int col = 1;
    bool comment = false;
    for (size_t i = 0; i < len; i++, col++) {
        char c = text[i];
        if (c == '\n') {
            line++;
            col = 0;
            comment = false;
        } else if (comment) {
            continue;
        } else if (c == '#' && (i == 0 || text[i - 1] == ' ' || text[i - 1] == '\t' ||
                                text[i - 1] == '\n')) {
            comment = true;
        } else if (c == '[' || c == '{') {
            if (++depth > SCENE_MAX_NESTING) {
                SrcLoc at = {file, line, col};
                return diag_input(diag, &at, "nesting deeper than %d levels", SCENE_MAX_NESTING);
            }
        } else if ((c == ']' || c == '}') && depth > 0) {
            depth--;
        }
    }
    return true;
}

/* Report a libyaml parse failure as `file:line:col: error: problem (context at L:C)`. */
static bool yaml_failure(const yaml_parser_t *ps, const char *file, const char *text, size_t len,
                         Diag *diag)
{
    if (ps->error == YAML_MEMORY_ERROR) {
        SrcLoc at = srcloc_file(file);
        return diag_runtime(diag, &at, "out of memory while parsing YAML");
    }
    SrcLoc loc = {file, mark_to_int(ps->problem_mark.line), mark_to_int(ps->problem_mark.column)};
    const char *problem = ps->problem ? ps->problem : "YAML error";
    if (ps->error == YAML_READER_ERROR) {
        /* Reader errors carry a byte offset instead of a mark. */
        size_t offset = ps->problem_offset < len ? ps->problem_offset : len;
        int line = 1;
        int col = 1;
        for (size_t i = 0; i < offset; i++) {
            if (text[i] == '\n') {
                line++;
                col = 1;
            } else {
                col++;
            }
        }
        loc.line = line;
        loc.col = col;
        if (ps->problem_value != -1) {
            return diag_input(diag, &loc, "%s (byte 0x%02x)", problem,
                              (unsigned)ps->problem_value & 0xffu);
        }
        return diag_input(diag, &loc, "%s", problem);
    }
    if (ps->context) {
        return diag_input(diag, &loc, "%s (%s at %d:%d)", problem, ps->context,
                          mark_to_int(ps->context_mark.line),
                          mark_to_int(ps->context_mark.column));
    }
    return diag_input(diag, &loc, "%s", problem);
}

/* Directory part of `path` with its trailing '/', or "" (in the scene arena). */
static const char *directory_of(Arena *arena, const char *path, Diag *diag)
{
    const char *slash = strrchr(path, '/');
    size_t n = slash ? (size_t)(slash - path) + 1 : 0;
    char *dir = arena_alloc(arena, n + 1, 1, diag);
    if (dir) {
        memcpy(dir, path, n);
        dir[n] = '\0';
    }
    return dir;
}

/* Parse the single document of the file and fill `scene`. */
static bool load_document(Loader *ld, yaml_parser_t *ps, const char *text, size_t len)
{
    yaml_document_t doc;
    if (!yaml_parser_load(ps, &doc)) {
        return yaml_failure(ps, ld->file, text, len, ld->diag);
    }
    ld->doc = &doc;
    bool ok = true;
    const yaml_node_t *root = yaml_document_get_root_node(&doc);
    if (!root) {
        SrcLoc at = srcloc_file(ld->file);
        ok = diag_input(ld->diag, &at, "the scene file is empty (expected a mapping with at "
                        "least 'camera')");
    }
    if (ok) {
        yaml_document_t next;
        if (!yaml_parser_load(ps, &next)) {
            ok = yaml_failure(ps, ld->file, text, len, ld->diag);
        } else {
            if (yaml_document_get_root_node(&next)) {
                SrcLoc at = {ld->file, mark_to_int(next.start_mark.line),
                             mark_to_int(next.start_mark.column)};
                ok = diag_input(ld->diag, &at, "a scene file holds one YAML document, found a "
                                "second one");
            }
            yaml_document_delete(&next);
        }
    }
    if (ok) {
        size_t nodes = (size_t)(doc.nodes.top - doc.nodes.start);
        unsigned char *state = calloc(nodes ? nodes : 1, 1);
        if (!state) {
            ok = diag_runtime(ld->diag, NULL, "out of memory");
        } else {
            ok = check_graph(ld, state, 1, "", 0);
            free(state);
        }
    }
    ok = ok && parse_root(ld, root);
    free(ld->named);
    free(ld->chain);
    free(ld->material_keys);
    ld->named = NULL;
    ld->chain = NULL;
    ld->material_keys = NULL;
    ld->named_count = 0;
    ld->doc = NULL;
    yaml_document_delete(&doc);
    return ok;
}

Scene *scene_load(const char *path, const char *data_dir, Diag *diag)
{
    char *text = NULL;
    size_t len = 0;
    if (!read_scene_file(path, &text, &len, diag)) {
        return NULL;
    }
    Scene *scene = scene_load_text(path, text, len, data_dir, diag);
    free(text);
    return scene;
}

Scene *scene_load_text(const char *path, const char *text, size_t len, const char *data_dir,
                       Diag *diag)
{
    if (len > SCENE_MAX_FILE_BYTES) {
        SrcLoc at = srcloc_file(path);
        diag_input(diag, &at, "cannot read scene: larger than %zu MiB",
                   SCENE_MAX_FILE_BYTES >> 20);
        return NULL;
    }
    Scene *scene = scene_create(diag);
    if (!scene) {
        return NULL;
    }
    Loader ld;
    memset(&ld, 0, sizeof(ld));
    ld.scene = scene;
    ld.data_dir = data_dir;
    ld.diag = diag;
    ld.builtin_index = malloc((size_t)imax(spectra_builtin_count, 1) * sizeof(int));
    if (!ld.builtin_index) {
        diag_runtime(diag, NULL, "out of memory");
        scene_destroy(scene);
        return NULL;
    }
    for (int i = 0; i < spectra_builtin_count; i++) {
        ld.builtin_index[i] = -1;
    }
    scene->path = arena_strdup(&scene->arena, path, diag);
    scene->source_hash = rng_hash_bytes(RNG_HASH_START, text, len);
    ld.file = scene->path;
    ld.scene_dir = scene->path ? directory_of(&scene->arena, scene->path, diag) : NULL;
    bool ok = ld.scene_dir != NULL;
    yaml_parser_t ps;
    if (ok && !yaml_parser_initialize(&ps)) {
        ok = diag_runtime(diag, NULL, "cannot initialise the YAML parser");
    } else if (ok) {
        yaml_parser_set_input_string(&ps, (const unsigned char *)text, len);
        ok = check_flow_depth(ld.file, text, len, diag) && load_document(&ld, &ps, text, len);
        yaml_parser_delete(&ps);
    }
    free(ld.builtin_index);
    if (!ok) {
        scene_destroy(scene);
        return NULL;
    }
    return scene;
}
