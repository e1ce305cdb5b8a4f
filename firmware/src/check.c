#include "egrfw_check.h"
#include "egrfw_util.h"

static const float egrfw_check_bound[] = {0.0f,    1.0f,   100.0f,  50.0f,   0.01f,  1.0e-3f, 1.0e3f, 1.0e4f,
                                          3.4028235e38f,   -3.4028235e38f,   1.0e6f, 10.0f,   -1.0e3f,
                                          1.0e-4f, 1.0e-6f, 1.0e-7f, 0.8f,   2.0f,    60.0f,  -60.0f,  200.0f,
                                          400.0f};

/* a field as a float (every type converts exactly) */
static float egrfw_check_field(const uint8_t *cfg, uint16_t off, uint8_t type)
{
    const void *at = cfg + off;
    if (type == EGRFW_U8) {
        return (float)*(const uint8_t *)at;
    }
    if (type == EGRFW_U16) {
        return (float)*(const uint16_t *)at;
    }
    if (type == EGRFW_S16) {
        return (float)*(const int16_t *)at;
    }
    return *(const float *)at;
}

/* a bound: another field (its offset in units of its size), a uint8_t's own value, or a constant */
static float egrfw_check_bound_of(const uint8_t *cfg, uint8_t type, uint8_t b, uint8_t field)
{
    if (field) {
        const uint16_t size = (type == EGRFW_U8) ? 1u : ((type == 0u) ? 4u : 2u);
        return egrfw_check_field(cfg, (uint16_t)(b * size), type);
    }
    return (type == EGRFW_U8) ? (float)b : egrfw_check_bound[b];
}

static uint8_t egrfw_row_ok(const uint8_t *cfg, const egrfw_range_t *r)
{
    const uint8_t type = (uint8_t)(r->flags & EGRFW_TYPE);
    const float v = egrfw_check_field(cfg, r->off, type);
    const float lo = egrfw_check_bound_of(cfg, type, r->lo, (uint8_t)((r->flags & EGRFW_LO_FIELD) != 0u));
    const float hi = egrfw_check_bound_of(cfg, type, r->hi, (uint8_t)((r->flags & EGRFW_HI_FIELD) != 0u));
    const uint8_t lo_ok = ((r->flags & EGRFW_LO_OPEN) != 0u) ? (uint8_t)(v > lo) : (uint8_t)(v >= lo);
    const uint8_t hi_ok = ((r->flags & EGRFW_HI_OPEN) != 0u) ? (uint8_t)(v < hi) : (uint8_t)(v <= hi);
    return (uint8_t)(egrfw_isfinite(v) && lo_ok && hi_ok);
}

int32_t egrfw_check_ranges(const void *cfg, const egrfw_range_t *rows, uint8_t n)
{
    uint8_t k;
    for (k = 0u; k < n; k++) {
        if (!egrfw_row_ok((const uint8_t *)cfg, &rows[k])) {
            return (int32_t)(1 + (int32_t)rows[k].off);
        }
    }
    return EGRFW_OK;
}
