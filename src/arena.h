/* arena: bump allocator for long-lived bulk data, and overflow-checked growable arrays.
 *
 * Contract: an Arena owns every block it hands out; arena_free releases them all at once (and is
 * a no-op on a zeroed Arena). Allocations are 16-byte aligned and zero-filled. An Arena is not
 * thread-safe. arena_alloc returns NULL on overflow or exhaustion and records the reason in the
 * Diag (a runtime error), so callers propagate instead of dereferencing NULL later.
 */
#ifndef SRC_ARENA_H
#define SRC_ARENA_H

#include "common.h"

struct Diag;

typedef struct ArenaBlock ArenaBlock;

typedef struct Arena {
    ArenaBlock *head;   /* most recent block, linked to older ones */
    size_t used;        /* bytes used in head */
    size_t capacity;    /* bytes available in head */
    size_t total;       /* bytes handed out over the arena's life, for statistics */
} Arena;

/* A zeroed Arena is ready to use; arena_init is the explicit form. */
void arena_init(Arena *arena);

/* Release every block. The arena is empty and reusable afterwards. */
void arena_free(Arena *arena);

/* `count * size` zeroed bytes, 16-aligned; NULL (and a Diag error) on overflow or OOM. */
void *arena_alloc(Arena *arena, size_t count, size_t size, struct Diag *diag);

/* A copy of the NUL-terminated `text` in the arena; NULL on OOM. */
char *arena_strdup(Arena *arena, const char *text, struct Diag *diag);

/* True when count * size does not overflow size_t; stores the product. */
bool arena_mul_ok(size_t count, size_t size, size_t *product);

/* Grow a malloc'd array so it holds at least `needed` elements of `elem_size` bytes: *items is
 * realloc'd (capacity doubles), new elements are zeroed. The caller owns *items and frees it
 * with free(). Returns false (Diag runtime error) on overflow or OOM, leaving *items valid. */
bool array_reserve(void **items, int *capacity, int needed, size_t elem_size, struct Diag *diag);

/* array_reserve without a Diag, for per-query scratch buffers whose caller reports the failure
 * itself: false on overflow (more than 2^30 elements) or OOM, leaving *items valid. */
bool array_grow(void **items, int *capacity, int64_t needed, size_t elem_size);

#endif
