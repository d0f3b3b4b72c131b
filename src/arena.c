#include "arena.h"

#include <stdlib.h>
#include <string.h>

#include "diag.h"

#define ARENA_MIN_BLOCK ((size_t)64 * 1024)
#define ARENA_ALIGN ((size_t)16)

struct ArenaBlock {
    ArenaBlock *prev;
    size_t capacity;
};

/* Data starts this many bytes after the block header; malloc's result is 16-aligned on every
 * supported ABI, so data is too. */
#define ARENA_HEADER ((sizeof(ArenaBlock) + ARENA_ALIGN - 1) & ~(ARENA_ALIGN - 1))

static unsigned char *block_data(ArenaBlock *block)
{
    return (unsigned char *)block + ARENA_HEADER;
}

void arena_init(Arena *arena)
{
    memset(arena, 0, sizeof(*arena));
}

void arena_free(Arena *arena)
{
    ArenaBlock *block = arena->head;
    while (block) {
        ArenaBlock *prev = block->prev;
        free(block);
        block = prev;
    }
    arena_init(arena);
}

bool arena_mul_ok(size_t count, size_t size, size_t *product)
{
    if (size != 0 && count > SIZE_MAX / size) {
        return false;
    }
    *product = count * size;
    return true;
}

void *arena_alloc(Arena *arena, size_t count, size_t size, Diag *diag)
{
    size_t bytes;
    if (!arena_mul_ok(count, size, &bytes) || bytes > SIZE_MAX - 2 * ARENA_ALIGN) {
        diag_runtime(diag, NULL, "allocation of %zu x %zu bytes overflows", count, size);
        return NULL;
    }
    bytes = (bytes + ARENA_ALIGN - 1) & ~(ARENA_ALIGN - 1);
    if (bytes == 0) {
        bytes = ARENA_ALIGN;
    }
    if (!arena->head || arena->capacity - arena->used < bytes) {
        size_t capacity = bytes > ARENA_MIN_BLOCK ? bytes : ARENA_MIN_BLOCK;
        ArenaBlock *block = malloc(ARENA_HEADER + capacity);
        if (!block) {
            diag_runtime(diag, NULL, "out of memory (%zu bytes)", capacity);
            return NULL;
        }
        block->prev = arena->head;
        block->capacity = capacity;
        arena->head = block;
        arena->used = 0;
        arena->capacity = capacity;
    }
    void *result = block_data(arena->head) + arena->used;
    arena->used += bytes;
    arena->total += bytes;
    memset(result, 0, bytes);
    return result;
}

char *arena_strdup(Arena *arena, const char *text, Diag *diag)
{
    size_t len = strlen(text);
    char *copy = arena_alloc(arena, len + 1, 1, diag);
    if (copy) {
        memcpy(copy, text, len + 1);
    }
    return copy;
}

bool array_grow(void **items, int *capacity, int64_t needed, size_t elem_size)
{
    if (needed <= *capacity) {
        return true;
    }
    if (needed > INT32_MAX / 2) {
        return false;
    }
    int new_capacity = *capacity > 0 ? *capacity : 8;
    while (new_capacity < needed) {
        new_capacity *= 2;
    }
    size_t bytes;
    if (!arena_mul_ok((size_t)new_capacity, elem_size, &bytes)) {
        return false;
    }
    void *grown = realloc(*items, bytes);
    if (!grown) {
        return false;
    }
    memset((unsigned char *)grown + (size_t)*capacity * elem_size, 0,
           (size_t)(new_capacity - *capacity) * elem_size);
    *items = grown;
    *capacity = new_capacity;
    return true;
}

bool array_reserve(void **items, int *capacity, int needed, size_t elem_size, Diag *diag)
{
    if (needed <= *capacity || array_grow(items, capacity, needed, elem_size)) {
        return true;
    }
    if (needed > INT32_MAX / 2) {
        return diag_runtime(diag, NULL, "too many elements (%d)", needed);
    }
    return diag_runtime(diag, NULL, "out of memory (%d elements of %zu bytes)", needed,
                        elem_size);
}
