#include "mesh_scan.h"

#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/types.h>

#include "diag.h"
#include "numparse.h"

/* Longest line the scan before Assimp reads whole; a longer OBJ statement is an error. */
#define MESH_SCAN_MAX_TEXT_LINE 4096

/* Most elements and properties a binary PLY header may declare (real files have a handful; a
 * fixed bound keeps the scan's state on the stack). */
#define MESH_SCAN_PLY_MAX_ELEMENTS 64
#define MESH_SCAN_PLY_MAX_PROPERTIES 256

/* One property of a PLY element as a binary body lays it out: a scalar of item_size bytes, or a
 * list: a count of count_size bytes, then that many items of item_size bytes. */
typedef struct PlyProperty {
    uint8_t count_size;    /* 0 for a scalar */
    bool count_signed;
    uint8_t item_size;
    char name[32];         /* for messages; truncated */
} PlyProperty;

/* One element of a PLY header: `count` instances of its properties, in header order. */
typedef struct PlyElement {
    uint64_t count;
    int first_property;    /* index into PlyLayout.properties */
    int property_count;
    char name[32];         /* for messages; truncated */
} PlyElement;

/* A PLY header as Assimp 5.2.5 reads it, built line by line (ply_header_line): the elements of a
 * binary body in the order the body holds them (check_binary_body walks it). */
typedef struct PlyLayout {
    PlyElement elements[MESH_SCAN_PLY_MAX_ELEMENTS];
    int element_count;
    PlyProperty properties[MESH_SCAN_PLY_MAX_PROPERTIES];
    int property_count;
    bool in_properties;    /* the line before was an element or property line */
    uint64_t vertex_line;  /* the line of the vertex element; 0 before it */
    uint64_t face_line;    /* the line of the face or tristrips element; 0 before it */
    bool big_endian;       /* format binary_big_endian */
    uint64_t cr_line;      /* the first '\r' not before a '\n' in the header: its line and
                              column; 0 if none */
    uint64_t cr_col;
} PlyLayout;

/* What the scan before Assimp has seen of the file so far (check_text). */
typedef struct TextScan {
    uint64_t offset;       /* bytes scanned */
    uint64_t line;         /* 1-based line of the current byte */
    uint64_t col;          /* 1-based column of the current byte */
    char head[MESH_SCAN_MAX_TEXT_LINE];  /* the current line's first bytes, NUL-terminated */
    size_t head_len;
    bool long_line;        /* the current line did not fit in head */
    unsigned char prev;    /* the byte before the current one (0 at the start) */
    bool comment;          /* an OBJ comment runs to the end of the line */
    bool obj;              /* read as OBJ: neither PLY nor named .dae */
    uint64_t counts[3];    /* OBJ: v, vt and vn statements so far */
    int v_numbers;         /* OBJ: 3 (or 4) or 6 numbers on every v line; 0 before the first */
    uint64_t v_line;       /* OBJ: the line of the first v statement */
    int error_col;         /* > 0 when the line just ended is refused: its 1-based column */
    char error[160];       /* what is wrong there */
    bool ply;              /* the file starts with "ply" */
    bool in_header;        /* PLY: before the end_header line */
    bool binary;           /* PLY: format binary_*: the body is not text */
    int formats;           /* PLY: format lines seen */
    bool bad_header_line;  /* PLY: a header line no PLY header holds */
    uint64_t file_size;    /* bytes in the file (stat) */
    bool bad_count;        /* PLY: an element count larger than the file could hold */
    PlyLayout layout;      /* PLY: the header so far */
} TextScan;

/* The words a PLY header line may start with (after the "ply" line). */
static bool is_ply_header_line(const char *line)
{
    static const char *const WORDS[] = {"format ", "comment", "obj_info", "element ",
                                        "property ", "end_header"};
    for (size_t i = 0; i < sizeof(WORDS) / sizeof(WORDS[0]); i++) {
        if (strncmp(line, WORDS[i], strlen(WORDS[i])) == 0) {
            return true;
        }
    }
    return false;
}

/* Tabs, line breaks and printable ASCII; in a comment also the bytes of UTF-8 (0x80 - 0xf4). */
static bool is_text_byte(unsigned char c, bool comment)
{
    return c == '\t' || c == '\n' || c == '\r' || (c >= 0x20 && c < 0x7f) ||
           (comment && c >= 0x80 && c <= 0xf4);
}

/* Refuse the line just ended at the token starting at `at` (scan->error holds what is wrong);
 * returns false. */
static bool scan_refuse(TextScan *scan, const char *at)
{
    scan->error_col = (int)(at - scan->head) + 1;
    return false;
}

/* The next token of an OBJ line or a PLY body line from *p into [*start, *start + *len): false
 * at the end of the line. Tokens are separated by spaces and tabs; a '\r' only ends a line
 * (check_text refuses it anywhere else in OBJ). A '#' is a token too: Assimp 5.2.5 reads on past
 * it in v and f lines. */
static bool next_token(const char **p, const char **start, size_t *len)
{
    const char *c = *p;
    while (*c == ' ' || *c == '\t') {
        c++;
    }
    *start = c;
    if (*c == '\0' || *c == '\r') {
        *p = c;
        return false;
    }
    while (*c && *c != ' ' && *c != '\t' && *c != '\r') {
        c++;
    }
    *len = (size_t)(c - *start);
    *p = c;
    return true;
}

/* A '#' after the keyword of a v, vt, vn, f, l or p statement: Assimp 5.2.5 counts the numbers
 * after it and fails on its indices, so comments take lines of their own. Returns false. */
static bool obj_comment_refused(TextScan *scan, const char *at)
{
    snprintf(scan->error, sizeof(scan->error),
             "a comment after a statement (comments take lines of their own)");
    return scan_refuse(scan, at);
}

/* Skip the decimal digits at text[*i]; false when there are none. */
static bool skip_digits(const char *text, size_t *i)
{
    size_t first = *i;
    while (text[*i] >= '0' && text[*i] <= '9') {
        (*i)++;
    }
    return *i > first;
}

/* An OBJ number: [+-]digits[.digits][(e|E)[+-]digits], finite in single precision. Assimp counts
 * a token as a number by its first character (a digit or a sign) and converts it with its own
 * fast_atof, so ".5", "nan" and "0x1p3" are not numbers here. *value is set when true. */
static bool obj_number(const char *token, size_t len, double *value)
{
    char text[80];
    if (len >= sizeof(text)) {
        return false;
    }
    memcpy(text, token, len);
    text[len] = '\0';
    size_t i = text[0] == '+' || text[0] == '-';
    if (!skip_digits(text, &i)) {
        return false;
    }
    if (text[i] == '.') {
        i++;
        (void)skip_digits(text, &i);
    }
    if (text[i] == 'e' || text[i] == 'E') {
        i++;
        i += text[i] == '+' || text[i] == '-';
        if (!skip_digits(text, &i)) {
            return false;
        }
    }
    return i == len && num_scan(text, value) == NUM_OK;
}

/* A v, vt or vn statement (kind 0, 1, 2): Assimp 5.2.5 keeps a v line only with 3, 4 (x y z w)
 * or 6 (x y z r g b) numbers and drops any other silently (a heap corruption after
 * one-coordinate v lines and stray text; found by tests/fuzz/fuzz_mesh.c), reads 3 numbers for
 * vn even past the line's end, and reads its vertex colours by vertex index, past their end
 * unless every v line has them or none does. So what the references count is what it keeps. */
static bool obj_element(TextScan *scan, int kind, const char *p)
{
    static const char *const NAMES[3] = {"v", "vt", "vn"};
    static const char *const EXPECTED[3] = {"3, 4 or 6", "2 or 3", "3"};
    int n = 0;
    const char *token = NULL;
    size_t len = 0;
    double value = 0.0;
    double w = 1.0;
    const char *w_token = NULL;
    while (next_token(&p, &token, &len)) {
        if (token[0] == '#') {
            return obj_comment_refused(scan, token);
        }
        if (!obj_number(token, len, &value)) {
            snprintf(scan->error, sizeof(scan->error), "expected a finite number, got \"%.*s\"",
                     (int)(len < 40 ? len : 40), token);
            return scan_refuse(scan, token);
        }
        n += n < INT_MAX;
        if (n == 4) {
            w = value;
            w_token = token;
        }
    }
    bool count_ok = kind == 0 ? n == 3 || n == 4 || n == 6 : kind == 1 ? n == 2 || n == 3 : n == 3;
    if (!count_ok) {
        snprintf(scan->error, sizeof(scan->error), "expected %s numbers after \"%s\", got %d",
                 EXPECTED[kind], NAMES[kind], n);
        return scan_refuse(scan, token);
    }
    if (kind == 0 && n == 4 && w == 0.0) {
        snprintf(scan->error, sizeof(scan->error),
                 "expected a w other than 0 (it divides x, y and z), got \"%.*s\"",
                 (int)strcspn(w_token, " \t\r"), w_token);
        return scan_refuse(scan, w_token);
    }
    if (kind == 0) {
        int numbers = n == 6 ? 6 : 3;
        if (scan->v_numbers == 0) {
            scan->v_numbers = numbers;
            scan->v_line = scan->line;
        } else if (scan->v_numbers != numbers) {
            snprintf(scan->error, sizeof(scan->error),
                     "expected %s numbers after \"v\", as on line %llu (vertex colours on every "
                     "v line or on none)", scan->v_numbers == 6 ? "6" : "3 or 4",
                     (unsigned long long)scan->v_line);
            return scan_refuse(scan, scan->head);
        }
    }
    scan->counts[kind]++;
    return true;
}

/* One index of a corner, text[0, len): -?[1-9][0-9]*, referring to one of the `count` elements
 * given before it (1-based, or negative counting back from the last). */
static bool obj_index_ok(const char *text, size_t len, uint64_t count)
{
    size_t i = text[0] == '-';
    if (len <= i || len - i > 18 || text[i] < '1' || text[i] > '9') {
        return false;
    }
    uint64_t index = 0;
    for (size_t k = i; k < len; k++) {
        if (text[k] < '0' || text[k] > '9') {
            return false;
        }
        index = 10 * index + (uint64_t)(text[k] - '0');
    }
    return index <= count;
}

/* An f, l or p statement: each corner is v, v/vt, v//vn or v/vt/vn, all of one form, each index
 * referring to an element given before it (Assimp writes out of bounds otherwise: a heap
 * corruption after a face without vertices); a face has 3 corners or more, a line 2. */
static bool obj_primitive(TextScan *scan, char keyword, const char *p)
{
    static const char *const ELEMENTS[3] = {"vertex", "texture coordinate", "normal"};
    int min_corners = keyword == 'f' ? 3 : keyword == 'l' ? 2 : 1;
    int corners = 0;
    int first_form = -1;
    const char *token = NULL;
    size_t len = 0;
    while (next_token(&p, &token, &len)) {
        if (token[0] == '#') {
            return obj_comment_refused(scan, token);
        }
        const char *part = token;
        const char *end = token + len;
        int form = 0;
        for (int k = 0; k < 3 && part <= end; k++) {
            const char *slash = memchr(part, '/', (size_t)(end - part));
            size_t part_len = (size_t)((slash ? slash : end) - part);
            bool empty_ok = k == 1 && slash != NULL;   /* v//vn */
            if (part_len == 0 && empty_ok) {
                part = slash + 1;
                continue;
            }
            if (part_len == 0 || (k == 2 && slash)) {
                form = -1;
                break;
            }
            if (!obj_index_ok(part, part_len, scan->counts[k])) {
                bool malformed = !obj_index_ok(part, part_len, UINT64_MAX);
                if (malformed) {
                    form = -1;
                    break;
                }
                snprintf(scan->error, sizeof(scan->error),
                         "\"%.*s\" refers to %s %.*s, but %llu %s given before it",
                         (int)(len < 40 ? len : 40), token, ELEMENTS[k], (int)part_len, part,
                         (unsigned long long)scan->counts[k],
                         scan->counts[k] == 1 ? "is" : "are");
                return scan_refuse(scan, token);
            }
            form |= 1 << k;
            if (!slash) {
                break;
            }
            part = slash + 1;
        }
        if (form < 0) {
            snprintf(scan->error, sizeof(scan->error),
                     "expected a corner v, v/vt, v//vn or v/vt/vn (indices 1-based, or negative "
                     "counting back), got \"%.*s\"", (int)(len < 40 ? len : 40), token);
            return scan_refuse(scan, token);
        }
        if (first_form < 0) {
            first_form = form;
        } else if (form != first_form) {
            snprintf(scan->error, sizeof(scan->error),
                     "expected every corner in the form of the first, got \"%.*s\"",
                     (int)(len < 40 ? len : 40), token);
            return scan_refuse(scan, token);
        }
        corners += corners < INT_MAX;
    }
    if (corners < min_corners) {
        snprintf(scan->error, sizeof(scan->error),
                 "expected at least %d corner%s after \"%c\", got %d", min_corners,
                 min_corners == 1 ? "" : "s", keyword, corners);
        return scan_refuse(scan, token);
    }
    return true;
}

/* An OBJ line: blank, a comment, or a statement starting at column 1 whose first word is one of
 * STATEMENTS. Assimp 5.2.5 picks a statement by its first letter, so any other word would be
 * read as one of these ("lod" as a line, "vtx" as a texture coordinate) or skipped with the
 * lines it owns (cstype ... end), and the counts the references rely on would differ. */
static bool obj_line(TextScan *scan)
{
    static const char *const STATEMENTS[] = {"v", "vt", "vn", "f", "l", "p", "g", "o", "s",
                                             "usemtl", "mtllib"};
    const char *p = scan->head;
    const char *word = NULL;
    size_t len = 0;
    if (!next_token(&p, &word, &len) || word[0] == '#') {
        return true;   /* blank or a comment: Assimp skips the line */
    }
    if (word != scan->head) {
        snprintf(scan->error, sizeof(scan->error),
                 "expected a statement at column 1, got \"%.*s\" after blanks",
                 (int)(len < 40 ? len : 40), word);
        return scan_refuse(scan, word);
    }
    if (scan->long_line) {
        snprintf(scan->error, sizeof(scan->error), "a statement longer than %d bytes",
                 MESH_SCAN_MAX_TEXT_LINE - 1);
        return scan_refuse(scan, word);
    }
    size_t known = 0;
    while (known < sizeof(STATEMENTS) / sizeof(STATEMENTS[0]) &&
           (strlen(STATEMENTS[known]) != len || strncmp(word, STATEMENTS[known], len) != 0)) {
        known++;
    }
    if (known == sizeof(STATEMENTS) / sizeof(STATEMENTS[0])) {
        snprintf(scan->error, sizeof(scan->error),
                 "unknown statement \"%.*s\" (expected v, vt, vn, f, l, p, g, o, s, usemtl, "
                 "mtllib or a # comment)", (int)(len < 40 ? len : 40), word);
        return scan_refuse(scan, word);
    }
    if (known < 3) {
        return obj_element(scan, (int)known, p);
    }
    if (known < 6) {
        return obj_primitive(scan, word[0], p);
    }
    return true;   /* names: Assimp reads the rest of the line */
}

/* A PLY "element NAME COUNT" line: every element takes at least one byte of the body, so a
 * count above the file's size is malformed (Assimp would try to allocate for it: a 50-digit
 * face count asked for 30 GB, and a 14-digit one followed by stray text ran for minutes; found
 * by tests/fuzz/fuzz_mesh.c). The count is the digits starting the third word, as Assimp's
 * header parser reads it, whatever follows them. */
static bool ply_count_ok(const char *line, uint64_t file_size)
{
    const char *c = line + strlen("element");
    for (int word = 0; word < 2; word++) {
        c += strspn(c, " \t");
        if (word == 0) {
            c += strcspn(c, " \t");
        }
    }
    uint64_t count = 0;
    for (; *c >= '0' && *c <= '9'; c++) {
        if (count > file_size) {
            return false;
        }
        count = 10 * count + (uint64_t)(*c - '0');
    }
    return count <= file_size;   /* no digits: not a count, Assimp's own parser reports it */
}

/* Largest integer an ASCII PLY body may hold. Assimp 5.2.5 reserves room for a list's items as
 * soon as it reads the count, whatever the count's declared type (a 26-digit corner count ran it
 * out of memory; found by tests/fuzz/fuzz_mesh.c), so no integer, nor the integer part of a
 * number, may exceed the file's size in bytes or 2^24, whichever is larger: counts and indices
 * need no more, integral coordinates up to 2^24 pass in any file. */
static bool ply_body_line(TextScan *scan)
{
    if (scan->long_line) {
        snprintf(scan->error, sizeof(scan->error), "a body line longer than %d bytes",
                 MESH_SCAN_MAX_TEXT_LINE - 1);
        return scan_refuse(scan, scan->head);
    }
    uint64_t limit = scan->file_size > (1u << 24) ? scan->file_size : (1u << 24);
    const char *p = scan->head;
    const char *token = NULL;
    size_t len = 0;
    while (next_token(&p, &token, &len)) {
        uint64_t value = 0;
        for (size_t i = token[0] == '+' || token[0] == '-'; i < len; i++) {
            if (token[i] < '0' || token[i] > '9') {
                break;
            }
            value = 10 * value + (uint64_t)(token[i] - '0');
            if (value > limit) {
                snprintf(scan->error, sizeof(scan->error),
                         "expected a number below %llu (the file's size, or 2^24), got \"%.*s\"",
                         (unsigned long long)limit + 1, (int)(len < 40 ? len : 40), token);
                return scan_refuse(scan, token);
            }
        }
    }
    return true;
}

/* A PLY scalar type as Assimp 5.2.5 names it (PLY::Property::ParseDataType), with its size in
 * a binary body. */
typedef struct PlyType {
    const char *name;
    uint8_t size;          /* bytes */
    bool is_signed;
    bool is_integer;
} PlyType;

/* The type named text[0, len), or NULL for a name Assimp does not know. */
static const PlyType *ply_type(const char *text, size_t len)
{
    static const PlyType TYPES[] = {
        {"char", 1, true, true},     {"int8", 1, true, true},      {"uchar", 1, false, true},
        {"uint8", 1, false, true},   {"short", 2, true, true},     {"int16", 2, true, true},
        {"ushort", 2, false, true},  {"uint16", 2, false, true},   {"int", 4, true, true},
        {"int32", 4, true, true},    {"uint", 4, false, true},     {"uint32", 4, false, true},
        {"float", 4, true, false},   {"float32", 4, true, false},  {"double", 8, true, false},
        {"float64", 8, true, false}, {"double64", 8, true, false},
    };
    for (size_t i = 0; i < sizeof(TYPES) / sizeof(TYPES[0]); i++) {
        if (strlen(TYPES[i].name) == len && strncmp(text, TYPES[i].name, len) == 0) {
            return &TYPES[i];
        }
    }
    return NULL;
}

/* A PLY "property list COUNT_TYPE ITEM_TYPE NAME" line: the count's type is an integer type
 * (Assimp would convert a float count to an allocation size). */
static bool ply_list_ok(TextScan *scan)
{
    const char *type = scan->head + strlen("property list");
    type += strspn(type, " \t");
    size_t len = strcspn(type, " \t");
    const PlyType *count_type = ply_type(type, len);
    if (count_type && count_type->is_integer) {
        return true;
    }
    snprintf(scan->error, sizeof(scan->error),
             "expected an integer type for the list's count (char, uchar, short, ushort, int, "
             "uint, int8 ... uint32), got \"%.*s\"", (int)(len < 40 ? len : 40), type);
    return scan_refuse(scan, type);
}

/* Copy text[0, len) into name (32 bytes), truncated. */
static void copy_name(char name[32], const char *text, size_t len)
{
    size_t n = len < 31 ? len : 31;
    memcpy(name, text, n);
    name[n] = '\0';
}

/* *value = the decimal digits text[0, len); false when there are none, another byte, or a
 * value above 2^32 - 1 (Assimp reads counts as unsigned int). */
static bool ply_count_word(const char *text, size_t len, uint64_t *value)
{
    *value = 0;
    for (size_t i = 0; i < len; i++) {
        if (text[i] < '0' || text[i] > '9') {
            return false;
        }
        *value = 10 * *value + (uint64_t)(text[i] - '0');
        if (*value > UINT32_MAX) {
            return false;
        }
    }
    return len > 0;
}

/* The value of the digits starting text[0, len) (0 if none), saturating at 2^32. */
static uint64_t leading_count(const char *text, size_t len)
{
    uint64_t value = 0;
    for (size_t i = 0; i < len && text[i] >= '0' && text[i] <= '9'; i++) {
        value = value > UINT32_MAX ? value : 10 * value + (uint64_t)(text[i] - '0');
    }
    return value > UINT32_MAX ? (uint64_t)UINT32_MAX + 1 : value;
}

/* A PLY "element NAME COUNT" line. In any PLY, one element holds the vertices and one the faces
 * (face or tristrips): Assimp 5.2.5 sizes its vertex and face arrays by the first such element
 * and writes a later one's instances into them unchecked (a heap overflow, seen under
 * valgrind). And for an element it does not know (it knows vertex, face, tristrips, edge and
 * material) it reads the count from the name, the digits starting it (so usually 0), which must
 * be the declared count: otherwise it reads the body without that element's instances, or
 * reserves room for as many as the name's digits say (an 80-digit name asked for 64 GB; found
 * by tests/fuzz/fuzz_mesh.c). In a binary PLY the line is also what the body layout needs: a
 * count of decimal digits below 2^32 (Assimp reads it as an unsigned int). */
static bool ply_element(TextScan *scan)
{
    static const char *const KNOWN[] = {"vertex", "face", "tristrips", "edge", "material"};
    PlyLayout *ply = &scan->layout;
    const char *p = scan->head + strlen("element");
    const char *name = NULL;
    size_t name_len = 0;
    const char *count = NULL;
    size_t count_len = 0;
    bool has_name = next_token(&p, &name, &name_len);
    bool has_count = has_name && next_token(&p, &count, &count_len);
    bool known = false;
    for (size_t i = 0; has_name && i < sizeof(KNOWN) / sizeof(KNOWN[0]); i++) {
        known = known || (strlen(KNOWN[i]) == name_len && strncmp(name, KNOWN[i], name_len) == 0);
    }
    if (known) {
        bool vertex = name[0] == 'v';
        bool face = name[0] == 'f' || name[0] == 't';   /* face or tristrips */
        uint64_t *first = vertex ? &ply->vertex_line : face ? &ply->face_line : NULL;
        if (first && *first > 0) {
            snprintf(scan->error, sizeof(scan->error),
                     "a second %s element (the first is on line %llu; Assimp would write this "
                     "one's instances into the first one's arrays)",
                     vertex ? "vertex" : "face or tristrips", (unsigned long long)*first);
            return scan_refuse(scan, name);
        }
        if (first) {
            *first = scan->line;
        }
    }
    uint64_t declared = has_count ? leading_count(count, count_len) : 0;
    uint64_t read = has_name ? leading_count(name, name_len) : 0;
    if (has_name && !known && read != declared) {
        snprintf(scan->error, sizeof(scan->error),
                 "element \"%.*s\" declares %llu instances, but Assimp reads %s%llu for an "
                 "element it does not know (vertex, face, tristrips, edge, material)",
                 (int)(name_len < 32 ? name_len : 32), name, (unsigned long long)declared,
                 read > UINT32_MAX ? "over " : "",
                 (unsigned long long)(read > UINT32_MAX ? UINT32_MAX : read));
        return scan_refuse(scan, has_count ? count : name);
    }
    if (!scan->binary) {
        return true;
    }
    if (!has_count || !ply_count_word(count, count_len, &declared)) {
        snprintf(scan->error, sizeof(scan->error),
                 "expected \"element NAME COUNT\", COUNT below 2^32 in decimal digits, got "
                 "\"%.60s\"", scan->head);
        return scan_refuse(scan, has_count ? count : scan->head);
    }
    if (ply->element_count == MESH_SCAN_PLY_MAX_ELEMENTS) {
        snprintf(scan->error, sizeof(scan->error), "more than %d elements in a binary PLY header",
                 MESH_SCAN_PLY_MAX_ELEMENTS);
        return scan_refuse(scan, scan->head);
    }
    PlyElement *element = &ply->elements[ply->element_count++];
    element->count = declared;
    element->first_property = ply->property_count;
    element->property_count = 0;
    copy_name(element->name, name, name_len);
    return true;
}

/* A "property TYPE NAME" or "property list COUNT_TYPE ITEM_TYPE NAME" line of a binary PLY: a
 * type Assimp knows (it drops a property of another type, and would read the body without it),
 * a name, and the line right after its element's line or another property line (Assimp ends an
 * element's properties at any other line, a comment too, and drops the properties after it). */
static bool ply_property(TextScan *scan)
{
    PlyLayout *ply = &scan->layout;
    if (!ply->in_properties) {
        snprintf(scan->error, sizeof(scan->error),
                 "a property line that does not follow its element line or another property "
                 "line (Assimp drops it after a comment, obj_info or blank line)");
        return scan_refuse(scan, scan->head);
    }
    const char *p = scan->head + strlen("property");
    const char *word = NULL;
    size_t len = 0;
    PlyProperty prop = {0, false, 0, ""};
    bool has_word = next_token(&p, &word, &len);
    bool list = has_word && len == 4 && strncmp(word, "list", 4) == 0;
    for (int k = 0; k < (list ? 2 : 1); k++) {
        if (list) {
            has_word = next_token(&p, &word, &len);
        }
        const PlyType *type = has_word ? ply_type(word, len) : NULL;
        if (!type) {
            snprintf(scan->error, sizeof(scan->error),
                     "expected a PLY type (char, uchar, short, ushort, int, uint, float, double or "
                     "int8 ... float64), got \"%.*s\"", has_word ? (int)(len < 40 ? len : 40) : 0,
                     word);
            return scan_refuse(scan, word);
        }
        if (list && k == 0) {
            prop.count_size = type->size;
            prop.count_signed = type->is_signed;
        } else {
            prop.item_size = type->size;
        }
    }
    if (!next_token(&p, &word, &len)) {
        snprintf(scan->error, sizeof(scan->error), "expected a property name after its type");
        return scan_refuse(scan, word);
    }
    copy_name(prop.name, word, len);
    if (ply->element_count == 0 || ply->property_count == MESH_SCAN_PLY_MAX_PROPERTIES) {
        snprintf(scan->error, sizeof(scan->error),
                 "more than %d properties in a binary PLY header", MESH_SCAN_PLY_MAX_PROPERTIES);
        return scan_refuse(scan, scan->head);
    }
    ply->properties[ply->property_count++] = prop;
    ply->elements[ply->element_count - 1].property_count++;
    return true;
}

/* A "format ..." line: a binary body is little or big endian, as its word says (Assimp reads
 * any other binary_* word as little endian). */
static bool ply_format_ok(TextScan *scan)
{
    const char *p = scan->head + strlen("format");
    const char *word = NULL;
    size_t len = 0;
    (void)next_token(&p, &word, &len);
    if (len == 20 && strncmp(word, "binary_little_endian", 20) == 0) {
        return true;
    }
    if (len == 17 && strncmp(word, "binary_big_endian", 17) == 0) {
        scan->layout.big_endian = true;
        return true;
    }
    snprintf(scan->error, sizeof(scan->error),
             "expected a format ascii, binary_little_endian or binary_big_endian, got \"%.*s\"",
             (int)(len < 40 ? len : 40), word);
    return scan_refuse(scan, word);
}

/* One line of a PLY header (the "ply" line included): it may end the header, and its format,
 * element and property lines build scan->layout (ply_format_ok, ply_element, ply_list_ok,
 * ply_property). */
static void ply_header_line(TextScan *scan)
{
    PlyLayout *ply = &scan->layout;
    size_t n = scan->head_len;
    if (n > 0 && scan->head[n - 1] == '\r') {
        scan->head[--n] = '\0';
    }
    const char *cr = memchr(scan->head, '\r', n);
    if (cr && ply->cr_line == 0) {
        ply->cr_line = scan->line;
        ply->cr_col = (uint64_t)(cr - scan->head) + 1;
    }
    bool listed = false;
    if (strcmp(scan->head, "end_header") == 0) {
        scan->in_header = false;
    } else if (scan->line > 1 && !is_ply_header_line(scan->head)) {
        scan->bad_header_line = true;
    } else if (strncmp(scan->head, "format ", 7) == 0) {
        scan->formats++;
        scan->binary = strncmp(scan->head, "format binary", 13) == 0;
        if (scan->binary && scan->error_col == 0) {
            (void)ply_format_ok(scan);
        }
    } else if (strncmp(scan->head, "element ", 8) == 0) {
        scan->bad_count = scan->bad_count || !ply_count_ok(scan->head, scan->file_size);
        listed = true;
        if (!scan->bad_count && scan->error_col == 0) {
            (void)ply_element(scan);
        }
    } else if (strncmp(scan->head, "property ", 9) == 0) {
        listed = true;
        if (strncmp(scan->head, "property list ", 14) == 0 && scan->error_col == 0) {
            (void)ply_list_ok(scan);
        }
        if (scan->binary && scan->error_col == 0) {
            (void)ply_property(scan);
        }
    }
    ply->in_properties = listed;
}

/* The end of a line: a PLY header line may end the header or declare a binary body, its list
 * properties and ASCII body lines are checked (ply_list_ok, ply_body_line), and so are OBJ
 * lines (obj_line). */
static void end_line(TextScan *scan)
{
    if (scan->obj && scan->error_col == 0) {
        (void)obj_line(scan);
    }
    if (scan->ply && !scan->in_header && !scan->binary && scan->error_col == 0) {
        (void)ply_body_line(scan);
    }
    if (scan->ply && scan->in_header) {
        ply_header_line(scan);
    }
    scan->line++;
    scan->col = 0;
    scan->head_len = 0;
    scan->head[0] = '\0';
    scan->long_line = false;
    scan->comment = false;
}

/* The verdicts end_line leaves on the line just ended (OBJ statements, PLY lists, element counts
 * and body numbers). */
static bool line_ok(const TextScan *scan, const char *path, const SrcLoc *loc, Diag *diag)
{
    unsigned long long line = (unsigned long long)(scan->line - 1);
    if (scan->error_col > 0) {
        return diag_input(diag, loc, "cannot load mesh '%s': %s:%llu:%d: %s", path, path, line,
                          scan->error_col, scan->error);
    }
    if (scan->bad_count) {
        return diag_input(diag, loc,
                          "cannot load mesh '%s': line %llu declares more elements than the "
                          "file's %llu bytes could hold", path, line,
                          (unsigned long long)scan->file_size);
    }
    return true;
}

/* OBJ: a '\r' other than before a '\n' ends a line for Assimp but not for this scan, and a '\\'
 * before a line's end joins the next line to it (Assimp's line continuation, even in a comment),
 * so neither may occur. Called with c the current byte, or -1 at the end of the file. */
static bool obj_breaks_ok(const TextScan *scan, int c, const char *path, const SrcLoc *loc,
                          Diag *diag)
{
    unsigned long long line = (unsigned long long)scan->line;
    unsigned long long col = (unsigned long long)scan->col;
    if (scan->prev == '\r' && c != '\n') {
        return diag_input(diag, loc, "cannot load mesh '%s': %s:%llu:%llu: a carriage return "
                          "not followed by a line feed", path, path, line, col - (c >= 0));
    }
    if (scan->prev == '\\' && (c == '\n' || c == '\r' || c < 0)) {
        return diag_input(diag, loc, "cannot load mesh '%s': %s:%llu:%llu: a '\\' at the end "
                          "of a line (OBJ line continuation is not supported)", path, path, line,
                          col - (c >= 0));
    }
    return true;
}

/* A binary PLY body read a block at a time (check_binary_body). */
typedef struct BodyReader {
    FILE *file;
    uint64_t block_start;  /* file offset of block[0] */
    size_t block_len;
    unsigned char block[4096];
} BodyReader;

/* The `size` bytes (at most 8) at file offset `at`, which the caller knows lie within the file;
 * false on a read error (or a file that shrank since it was measured). */
static bool body_bytes(BodyReader *reader, uint64_t at, size_t size, unsigned char *out)
{
    if (at < reader->block_start || at + size > reader->block_start + reader->block_len) {
        if (fseeko(reader->file, (off_t)at, SEEK_SET) != 0) {
            return false;
        }
        reader->block_start = at;
        reader->block_len = fread(reader->block, 1, sizeof(reader->block), reader->file);
        if (reader->block_len < size) {
            return false;
        }
    }
    memcpy(out, reader->block + (at - reader->block_start), size);
    return true;
}

/* The integer of `size` bytes (at most 4) in the body's byte order. */
static int64_t body_integer(const unsigned char *bytes, size_t size, bool is_signed,
                            bool big_endian)
{
    uint64_t value = 0;
    for (size_t i = 0; i < size; i++) {
        value = value << 8 | bytes[big_endian ? i : size - 1 - i];
    }
    uint64_t sign = (uint64_t)1 << (8 * size - 1);
    return is_signed && (value & sign) ? (int64_t)value - (int64_t)(2 * sign) : (int64_t)value;
}

/* Refuse a binary PLY body at file offset `at`; returns false. */
static bool body_refuse(const char *path, const SrcLoc *loc, Diag *diag, uint64_t at,
                        const char *fmt, ...)
{
    char what[200];
    va_list args;
    va_start(args, fmt);
    vsnprintf(what, sizeof(what), fmt, args);
    va_end(args);
    return diag_input(diag, loc, "cannot load mesh '%s': %s: byte offset %llu: %s", path, path,
                      (unsigned long long)at, what);
}

/* The body of a binary PLY, from scan->offset to the end of the file, against its header
 * (scan->layout). Assimp 5.2.5 reads it without bounds of its own: a list's count is an
 * allocation size (a negative one becomes 2^32 - 1), and at the file's end it reads on through
 * whatever its buffer holds instead of failing. So every element's instances, in header order,
 * must fit: each list count non-negative and its items within the bytes left. The body must
 * also end where the header says: Assimp ignores trailing bytes, but a body that does not end
 * there is one the header does not describe (an element Assimp counts otherwise, an exporter
 * that wrote something else), so its numbers would be misread. Vertex coordinates are not
 * checked here: mesh.c refuses non-finite ones before any post-processing reads them. */
static bool check_binary_body(const TextScan *scan, FILE *file, const char *path,
                              const SrcLoc *loc, Diag *diag)
{
    const PlyLayout *ply = &scan->layout;
    if (ply->cr_line > 0) {
        /* Assimp ends a header line there (and reads the rest as another), this scan does not. */
        return diag_input(diag, loc, "cannot load mesh '%s': %s:%llu:%llu: a carriage return "
                          "not followed by a line feed in the header of a binary PLY", path, path,
                          (unsigned long long)ply->cr_line, (unsigned long long)ply->cr_col);
    }
    BodyReader reader = {file, 0, 0, {0}};
    const uint64_t end = scan->file_size;
    uint64_t at = scan->offset;
    for (int e = 0; e < ply->element_count; e++) {
        const PlyElement *element = &ply->elements[e];
        const PlyProperty *props = ply->properties + element->first_property;
        uint64_t row = 0;   /* bytes an instance takes when it holds no list */
        bool lists = false;
        for (int k = 0; k < element->property_count; k++) {
            row += props[k].item_size;
            lists = lists || props[k].count_size > 0;
        }
        if (element->property_count == 0) {
            continue;
        }
        if (!lists && element->count > (end - at) / row) {
            uint64_t whole = (end - at) / row;
            return body_refuse(path, loc, diag, at + whole * row,
                               "the file ends inside %s %llu of %llu (%llu bytes each), before "
                               "the header's end", element->name, (unsigned long long)whole,
                               (unsigned long long)element->count, (unsigned long long)row);
        }
        if (!lists) {
            at += element->count * row;
            continue;
        }
        for (uint64_t i = 0; i < element->count; i++) {
            for (int k = 0; k < element->property_count; k++) {
                const PlyProperty *prop = &props[k];
                uint64_t items = 1;
                if (prop->count_size > 0 && prop->count_size <= end - at) {
                    unsigned char bytes[4];
                    if (!body_bytes(&reader, at, prop->count_size, bytes)) {
                        return diag_runtime(diag, loc, "cannot read mesh '%s': read error",
                                            path);
                    }
                    int64_t count = body_integer(bytes, prop->count_size, prop->count_signed,
                                                 ply->big_endian);
                    if (count < 0) {
                        return body_refuse(path, loc, diag, at,
                                           "list '%s' of %s %llu has %lld items, expected 0 or "
                                           "more", prop->name, element->name,
                                           (unsigned long long)i, (long long)count);
                    }
                    at += prop->count_size;
                    if ((uint64_t)count > (end - at) / prop->item_size) {
                        return body_refuse(path, loc, diag, at - prop->count_size,
                                           "list '%s' of %s %llu has %lld items of %u bytes, "
                                           "but the file holds %llu more bytes", prop->name,
                                           element->name, (unsigned long long)i,
                                           (long long)count, (unsigned)prop->item_size,
                                           (unsigned long long)(end - at));
                    }
                    items = (uint64_t)count;
                } else if (prop->count_size > 0 || prop->item_size > end - at) {
                    return body_refuse(path, loc, diag, at,
                                       "the file ends inside %s %llu of %llu (property '%s'), "
                                       "before the header's end", element->name,
                                       (unsigned long long)i, (unsigned long long)element->count,
                                       prop->name);
                }
                at += items * prop->item_size;
            }
        }
    }
    if (at != end) {
        return body_refuse(path, loc, diag, at,
                           "%llu bytes after the last element the header declares (expected "
                           "the file to end there)", (unsigned long long)(end - at));
    }
    return true;
}

/* Assimp 5.2.5 mishandles some malformed files beyond what a caller can recover from: its PLY
 * reader never returns on a header without an `end_header` line, and its OBJ reader corrupted
 * the heap after lines holding NUL and 0xff bytes (found by tests/fuzz/fuzz_mesh.c). So only
 * text reaches it as text: OBJ files, PLY headers and every body but the binary body of a
 * .ply file hold tabs, line breaks and printable ASCII (OBJ comments UTF-8 too), and a PLY
 * header holds one format line and only header lines, and ends with an `end_header` line (its
 * reader corrupted the heap after a header with two format lines and stray text). A file that
 * is neither PLY nor named .dae (Collada) is scanned as OBJ, statement by statement (obj_line),
 * because Assimp gives the OBJ reader any file it takes for one. */
static bool check_text(FILE *file, uint64_t file_size, const char *path, const SrcLoc *loc,
                       Diag *diag)
{
    /* Assimp picks the reader by the file's extension: a binary body reaches the PLY reader
     * only when the name ends in .ply. */
    size_t path_len = strlen(path);
    bool ply_name = path_len >= 4 && strcasecmp(path + path_len - 4, ".ply") == 0;
    bool dae_name = path_len >= 4 && strcasecmp(path + path_len - 4, ".dae") == 0;
    TextScan scan;
    memset(&scan, 0, sizeof(scan));
    scan.line = 1;
    scan.file_size = file_size;
    scan.obj = !dae_name;
    unsigned char block[4096];
    size_t got;
    while ((got = fread(block, 1, sizeof(block), file)) > 0) {
        for (size_t i = 0; i < got; i++, scan.offset++) {
            unsigned char c = block[i];
            scan.col++;
            if (scan.offset == 2) {
                scan.ply = scan.head_len == 2 && memcmp(scan.head, "pl", 2) == 0 && c == 'y';
                scan.in_header = scan.ply;
                scan.obj = !scan.ply && !dae_name;
            }
            if (scan.ply && !scan.in_header && scan.binary && ply_name) {
                return check_binary_body(&scan, file, path, loc, diag);
            }
            scan.comment = scan.comment || (!scan.ply && c == '#');
            if (!is_text_byte(c, scan.comment)) {
                return diag_input(diag, loc,
                                  "cannot load mesh '%s': line %llu holds byte 0x%02x, expected "
                                  "text (%s)",
                                  path, (unsigned long long)scan.line, c,
                                  scan.ply ? "a PLY header or ASCII body" : "OBJ");
            }
            if (scan.obj && !obj_breaks_ok(&scan, c, path, loc, diag)) {
                return false;
            }
            scan.prev = c;
            if (c == '\n') {
                end_line(&scan);
                if (!line_ok(&scan, path, loc, diag)) {
                    return false;
                }
                if (scan.bad_header_line || scan.formats > 1) {
                    return diag_input(diag, loc,
                                      "cannot load mesh '%s': line %llu is not a PLY header "
                                      "line (expected format, comment, obj_info, element, "
                                      "property or end_header, one format line)",
                                      path, (unsigned long long)(scan.line - 1));
                }
            } else if (scan.head_len + 1 < sizeof(scan.head)) {
                scan.head[scan.head_len++] = (char)c;
                scan.head[scan.head_len] = '\0';
            } else {
                scan.long_line = true;
            }
        }
    }
    if (ferror(file)) {
        return diag_input(diag, loc, "cannot read mesh '%s': read error", path);
    }
    if (scan.obj && !obj_breaks_ok(&scan, -1, path, loc, diag)) {
        return false;
    }
    end_line(&scan);
    if (!line_ok(&scan, path, loc, diag)) {
        return false;
    }
    if (scan.ply && scan.formats != 1) {
        return diag_input(diag, loc, "cannot load mesh '%s': PLY header without a format line",
                          path);
    }
    if (scan.ply && scan.in_header) {
        return diag_input(diag, loc, "cannot load mesh '%s': PLY header without an "
                          "'end_header' line", path);
    }
    if (scan.ply && scan.binary && ply_name) {
        return check_binary_body(&scan, file, path, loc, diag);   /* the body is empty */
    }
    return true;
}

bool mesh_scan_check(const char *path, const SrcLoc *loc, Diag *diag)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        return diag_input(diag, loc, "cannot read mesh '%s': %s", path, strerror(errno));
    }
    if (S_ISDIR(st.st_mode)) {
        return diag_input(diag, loc, "cannot read mesh '%s': %s", path, strerror(EISDIR));
    }
    FILE *file = fopen(path, "rb");
    if (!file) {
        return diag_input(diag, loc, "cannot read mesh '%s': %s", path, strerror(errno));
    }
    bool ok = check_text(file, (uint64_t)st.st_size, path, loc, diag);
    fclose(file);
    return ok;
}
