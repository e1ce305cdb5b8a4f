#include "egrfw/table.h"
#include "egrfw_util.h"

int egrfw_table_check(const egrfw_table_cfg_t *cfg)
{
    uint8_t k;
    if (cfg->n < 1u || cfg->n > EGRFW_TABLE_MAX) {
        return EGRFW_ERR_PARAM;
    }
    for (k = 0u; k < cfg->n; k++) {
        if (!egrfw_isfinite(cfg->x[k]) || !egrfw_isfinite(cfg->y[k])) {
            return EGRFW_ERR_PARAM;
        }
        if (k > 0u && !(cfg->x[k] > cfg->x[k - 1u])) {
            return EGRFW_ERR_PARAM;
        }
    }
    return EGRFW_OK;
}

int egrfw_table_init(egrfw_table_t *t, const egrfw_table_cfg_t *cfg)
{
    if (egrfw_table_check(cfg) != EGRFW_OK) {
        t->cfg.n = 0u;
        return EGRFW_ERR_PARAM;
    }
    t->cfg = *cfg;
    return EGRFW_OK;
}

void egrfw_table_reset(egrfw_table_t *t)
{
    (void)t;
}

float egrfw_table_eval(const egrfw_table_t *t, float x)
{
    const egrfw_table_cfg_t *c = &t->cfg;
    uint8_t lo = 0u;
    uint8_t hi;

    if (c->n == 0u) {
        return 0.0f;
    }
    hi = (uint8_t)(c->n - 1u);
    if (!(x > c->x[0])) {  /* also catches NaN */
        return c->y[0];
    }
    if (x >= c->x[hi]) {
        return c->y[hi];
    }
    /* binary search for x[lo] <= x < x[hi], hi = lo + 1 */
    while ((uint8_t)(hi - lo) > 1u) {
        const uint8_t mid = (uint8_t)((lo + hi) / 2u);
        if (x >= c->x[mid]) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return c->y[lo] + (c->y[hi] - c->y[lo]) * (x - c->x[lo]) / (c->x[hi] - c->x[lo]);
}
