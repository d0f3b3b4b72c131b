/* render_state: a render's resumable state — the checkpoint file of --checkpoint and --resume —
 * and the identity that says which render a state (or an EXR range) belongs to.
 *
 * Contract: a RenderState is a growable byte buffer owned by its holder (render_state_init /
 * render_state_free) holding tagged sections, each written whole by render_state_put and read
 * back whole by render_state_get. The first section is the identity: the build
 * (RenderHooks.build_hash), the scene file's hash (Scene.source_hash) and every option that
 * shapes the image (options_format_exact; the limits spp, passes and time are not part of it,
 * so a resumed render may run longer or shorter, nor is ppm_lookup, whose kinds give the same
 * image bit for bit), one `key value` line each. A file is the buffer plus a checksum, written
 * atomically (render_state_write); render_state_load accepts a file only when its checksum
 * holds and its identity equals the render's, so a truncated or damaged file, another scene,
 * other options or another build is an input error naming what differs, before anything is
 * rendered. The sections' layout is the integrators' (integrator.h, pt.c, ppm.c): the loop's
 * counters, the film's sums, photon mapping's per-pixel statistics. Byte order and type sizes
 * are the machine's (a file names its byte order and is refused elsewhere). Not thread-safe; no
 * state of its own.
 */
#ifndef SRC_RENDER_STATE_H
#define SRC_RENDER_STATE_H

#include "common.h"
#include "options.h"

struct Diag;

#define RENDER_STATE_TAG_LEN 16   /* a section's tag, NUL-padded */

typedef struct RenderState {
    unsigned char *data;        /* header, then sections: tag, u64 length, bytes */
    size_t length, capacity;
    bool failed;                /* an allocation failed: render_state_write reports it */
} RenderState;

/* An empty state holding only the file header. */
void render_state_init(RenderState *state);
void render_state_free(RenderState *state);

/* Back to the header, keeping the memory (a state rebuilt after every pass). */
void render_state_clear(RenderState *state);

/* Append a section. `tag` is at most RENDER_STATE_TAG_LEN - 1 characters; a tag is put once.
 * An allocation failure is kept in `failed`. */
void render_state_put(RenderState *state, const char *tag, const void *data, size_t bytes);

/* Append the identity section of a render with `options` of the scene file with `scene_hash`
 * by the build `build_hash` (the first section of every state). */
void render_state_put_identity(RenderState *state, const RenderOptions *options,
                               uint64_t scene_hash, uint64_t build_hash);

/* The bytes of section `tag` (borrowed, valid until the state changes) and their count, or
 * NULL when there is none. */
const void *render_state_find(const RenderState *state, const char *tag, size_t *bytes);

/* Copy section `tag` into data[0..bytes). Input error, naming the section, when it is missing
 * or holds another number of bytes. */
bool render_state_get(const RenderState *state, const char *tag, void *data, size_t bytes,
                      struct Diag *diag);

/* Write the state and its checksum to `path` atomically. Runtime error on failure (I/O, or an
 * earlier allocation failure). */
bool render_state_write(const RenderState *state, const char *path, struct Diag *diag);

/* Read the file at `path` into `state` (initialised here; freed again on failure) and check it
 * for a render with `options`, `scene_hash` and `build_hash` (as render_state_put_identity):
 * input errors for a missing, truncated, damaged or foreign file
 * and for an identity that differs (naming the first difference). */
bool render_state_load(RenderState *state, const char *path, const RenderOptions *options,
                       uint64_t scene_hash, uint64_t build_hash, struct Diag *diag);

/* A hash of the running program's executable (/proc/self/exe; 0 when it cannot be read): the
 * build a checkpoint records (RenderHooks.build_hash), as it resumes only in the build that
 * wrote it. */
uint64_t render_state_program_hash(void);

/* The sequence a render's samples (passes) belong to, as 16 hex digits: a hash of the identity
 * without the build, the seed and the first sample (pass). Renders with equal keys differ only
 * in their seed and range (and in what never changes an image: ppm_lookup, the threads), so
 * their ranges can be merged (render_meta.h). */
void render_state_key(const RenderOptions *options, uint64_t scene_hash, char out[17]);

#endif
