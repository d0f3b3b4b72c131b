#include "numparse.h"

#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static bool is_yaml_special_float(const char *text)
{
    static const char *const forms[] = {
        ".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF", "-.inf", "-.Inf", "-.INF",
        ".nan", ".NaN", ".NAN",
    };
    for (size_t i = 0; i < ARRAY_LEN(forms); i++) {
        if (strcmp(text, forms[i]) == 0) {
            return true;
        }
    }
    return false;
}

NumScan num_scan(const char *text, double *out)
{
    if (is_yaml_special_float(text)) {
        return NUM_NOT_FINITE;
    }
    if (text[0] == '\0' || text[0] == ' ' || text[0] == '\t') {
        return NUM_NOT_NUMBER;
    }
    char *end = NULL;
    errno = 0;
    double value = strtod(text, &end);
    if (end == text || *end != '\0') {
        return NUM_NOT_NUMBER;
    }
    if (!isfinite(value)) {
        return NUM_NOT_FINITE;
    }
    if (fabs(value) > (double)FLT_MAX) {
        return NUM_TOO_LARGE;
    }
    *out = value;
    return NUM_OK;
}

bool num_is_decimal_integer(const char *text)
{
    const char *p = text + (text[0] == '-' || text[0] == '+');
    if (!*p) {
        return false;
    }
    for (; *p; p++) {
        if (*p < '0' || *p > '9') {
            return false;
        }
    }
    return true;
}

IntScan num_scan_integer(const char *text, int64_t lo, int64_t hi, int64_t *out)
{
    double d = 0.0;
    NumScan scan = num_scan(text, &d);
    if (scan == NUM_TOO_LARGE) {
        /* 1e39: beyond any integer limit; -1e39 is below it. */
        return text[0] == '-' ? INT_BELOW : INT_ABOVE;
    }
    if (scan != NUM_OK || d != floor(d)) {
        return INT_BELOW;
    }
    int64_t value = 0;
    bool too_big = false;
    if (num_is_decimal_integer(text)) {
        errno = 0;
        long long parsed = strtoll(text, NULL, 10);
        too_big = errno == ERANGE;
        value = parsed;
    } else if (fabs(d) >= 9.2e18) {
        too_big = true;
    } else {
        value = (int64_t)d;
    }
    if (too_big) {
        return d < 0.0 ? INT_BELOW : INT_ABOVE;
    }
    if (value > hi) {
        return INT_ABOVE;
    }
    if (value < lo) {
        return INT_BELOW;
    }
    *out = value;
    return INT_OK;
}

IntScan num_scan_u64(const char *text, uint64_t *out)
{
    if (num_is_decimal_integer(text) && text[0] != '-') {
        errno = 0;
        unsigned long long parsed = strtoull(text, NULL, 10);
        if (errno == ERANGE) {
            return INT_ABOVE;
        }
        *out = parsed;
        return INT_OK;
    }
    int64_t value = 0;
    IntScan scan = num_scan_integer(text, 0, INT64_MAX, &value);
    if (scan == INT_OK) {
        *out = (uint64_t)value;
    }
    return scan;
}
