/* Internal helpers (not part of the public API, not parsed by cffi). */
#ifndef EGRFW_UTIL_H
#define EGRFW_UTIL_H

#include <math.h>
#include <stdint.h>

/* 1 if x is neither NaN nor +-inf (no libm needed). */
static inline uint8_t egrfw_isfinite(float x)
{
    float d = x - x;  /* NaN for NaN and inf, 0 otherwise */
    return (uint8_t)(d == d);
}

/* Parameter checks of the *_init functions: finite and in range (NaN fails). */
static inline uint8_t egrfw_is_pos(float x)
{
    return (uint8_t)(egrfw_isfinite(x) && x > 0.0f);
}

static inline uint8_t egrfw_is_nonneg(float x)
{
    return (uint8_t)(egrfw_isfinite(x) && x >= 0.0f);
}

static inline uint8_t egrfw_in_range(float x, float lo, float hi)
{
    return (uint8_t)(egrfw_isfinite(x) && x >= lo && x <= hi);
}

static inline float egrfw_clampf(float x, float lo, float hi)
{
    if (x > hi) {
        return hi;
    }
    if (x < lo) {
        return lo;
    }
    return x;
}

/* |x|: fabsf, one VABS.F32 on the target (a compare-and-negate takes four instructions
 * and 14 B); -0 and a NaN come out with the sign cleared, which no comparison sees. */
static inline float egrfw_absf(float x)
{
    return fabsf(x);
}

static inline float egrfw_minf(float a, float b)
{
    return (a < b) ? a : b;
}

static inline float egrfw_maxf(float a, float b)
{
    return (a > b) ? a : b;
}

#endif /* EGRFW_UTIL_H */
