/* egrfw/table.h - 1-D lookup table, linear interpolation, clamped at the ends. */
#ifndef EGRFW_TABLE_H
#define EGRFW_TABLE_H

#include <stdint.h>
#include "egrfw/types.h"

#define EGRFW_TABLE_MAX 32

typedef struct {
    uint8_t n;                   /* number of points, 1..EGRFW_TABLE_MAX */
    float x[EGRFW_TABLE_MAX];    /* breakpoints, strictly increasing */
    float y[EGRFW_TABLE_MAX];    /* values */
} egrfw_table_cfg_t;

typedef struct {
    egrfw_table_cfg_t cfg;       /* validated copy */
} egrfw_table_t;

/* Checks a table config: 1 <= n <= EGRFW_TABLE_MAX, finite values, x strictly
 * increasing. Returns EGRFW_OK or EGRFW_ERR_PARAM. */
int egrfw_table_check(const egrfw_table_cfg_t *cfg);
/* Validates and copies. On error the table is set to n = 0 (evaluates to 0). */
int egrfw_table_init(egrfw_table_t *t, const egrfw_table_cfg_t *cfg);
void egrfw_table_reset(egrfw_table_t *t);  /* stateless: no-op */
float egrfw_table_eval(const egrfw_table_t *t, float x);

#endif /* EGRFW_TABLE_H */
