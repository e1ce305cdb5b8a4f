/* Range checks of the *_init functions, one table row per config field (internal). */
#ifndef EGRFW_CHECK_H
#define EGRFW_CHECK_H

#include <stdint.h>
#include "egrfw/types.h"

/* flags of a row */
#define EGRFW_LO_OPEN 1u   /* lo itself fails */
#define EGRFW_HI_OPEN 2u   /* hi itself fails */
#define EGRFW_U8 4u        /* the field is a uint8_t; lo, hi are its bounds themselves (unless a field) */
#define EGRFW_U16 8u       /* ... a uint16_t; lo, hi EGRFW_V_* */
#define EGRFW_S16 12u      /* ... an int16_t; lo, hi EGRFW_V_* */
#define EGRFW_TYPE 12u     /* the type bits: 0 a float (lo, hi EGRFW_V_*), EGRFW_U8, EGRFW_U16, EGRFW_S16 */
#define EGRFW_LO_FIELD 16u /* lo is another field of the same type: its offset / its size (EGRFW_AT) */
#define EGRFW_HI_FIELD 32u /* hi is another field of the same type (EGRFW_AT) */

/* The bounds a row names: indices into a table of constants (rows of 4 B, not 12). */
#define EGRFW_V_0 0u
#define EGRFW_V_1 1u
#define EGRFW_V_100 2u
#define EGRFW_V_50 3u
#define EGRFW_V_0_01 4u
#define EGRFW_V_1E_3 5u
#define EGRFW_V_1E3 6u
#define EGRFW_V_1E4 7u
#define EGRFW_V_BIG 8u   /* FLT_MAX: no upper bound (the value must still be finite) */
#define EGRFW_V_NBIG 9u  /* -FLT_MAX: no lower bound */
#define EGRFW_V_1E6 10u
#define EGRFW_V_10 11u
#define EGRFW_V_N1E3 12u /* -1e3 */
#define EGRFW_V_1E_4 13u
#define EGRFW_V_1E_6 14u
#define EGRFW_V_1E_7 15u
#define EGRFW_V_0_8 16u
#define EGRFW_V_2 17u
#define EGRFW_V_60 18u
#define EGRFW_V_N60 19u
#define EGRFW_V_200 20u
#define EGRFW_V_400 21u

/* A field as the bound of another row (EGRFW_LO_FIELD, EGRFW_HI_FIELD): its offset in units
 * of its size (a float at most 1020 B, a uint16_t 510 B into the config). */
#define EGRFW_AT(type, field, size) ((uint8_t)(offsetof(type, field) / (size)))

/* One field's check; a config's fields lie within its first 256 B (a larger offset does not
 * compile: -Woverflow). */
typedef struct {
    uint8_t off;          /* offsetof(config type, field) */
    uint8_t flags;        /* EGRFW_LO_OPEN | EGRFW_HI_OPEN | type | EGRFW_LO_FIELD | EGRFW_HI_FIELD */
    uint8_t lo;
    uint8_t hi;
} egrfw_range_t;

/* EGRFW_OK, or 1 + off of the first row whose field is not finite or outside lo..hi. */
int32_t egrfw_check_ranges(const void *cfg, const egrfw_range_t *rows, uint8_t n);

#define EGRFW_NROWS(rows) ((uint8_t)(sizeof(rows) / sizeof((rows)[0])))

#endif /* EGRFW_CHECK_H */
