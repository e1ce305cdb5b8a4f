#include "egrfw/prec_pulse.h"
#include "egrfw_check.h"
#include "egrfw_util.h"
#include "prec_math.h"

#define PU_OFF(f) ((uint16_t)offsetof(egrfw_prec_pulse_cfg_t, f))
#define PU_AT(f, size) EGRFW_AT(egrfw_prec_pulse_cfg_t, f, size)

static const egrfw_range_t pulse_ranges[] = {
    {PU_OFF(min_A), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {PU_OFF(max_A), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {PU_OFF(up_A), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {PU_OFF(down_A), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {PU_OFF(k_min), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {PU_OFF(k_max), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {PU_OFF(moved_min_pct), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {PU_OFF(miss_k_rel), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1},
    {PU_OFF(secant_min_rel), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_1},
    {PU_OFF(secant_max_rel), 0u, EGRFW_V_1, EGRFW_V_BIG},
    {PU_OFF(w_min_ticks), EGRFW_U8, 1u, 30u},
    {PU_OFF(w_max_ticks), EGRFW_U8, 1u, 127u},
    /* the limits that depend on another field: each names the second of the pair */
    {PU_OFF(init_A), EGRFW_LO_FIELD | EGRFW_HI_FIELD, PU_AT(min_A, 4u), PU_AT(max_A, 4u)},
    {PU_OFF(k_max), EGRFW_LO_FIELD, PU_AT(k_min, 4u), EGRFW_V_BIG},
    {PU_OFF(k_init), EGRFW_LO_FIELD | EGRFW_HI_FIELD, PU_AT(k_min, 4u), PU_AT(k_max, 4u)},
    {PU_OFF(w_max_ticks), EGRFW_U8 | EGRFW_LO_FIELD, PU_AT(w_min_ticks, 1u), 127u},
};

int32_t egrfw_prec_pulse_init(egrfw_prec_pulse_t *u, const egrfw_prec_pulse_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, pulse_ranges, EGRFW_NROWS(pulse_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    u->cfg = cfg;
    egrfw_prec_pulse_forget(u);
    egrfw_prec_pulse_reset(u);
    return EGRFW_OK;
}

void egrfw_prec_pulse_reset(egrfw_prec_pulse_t *u)
{
    u->y0_pct = 0.0f;
    u->e0_pct = 0.0f;
    u->width = u->cfg->w_min_ticks;
    u->dir = EGRFW_DIR_OPEN;
    u->pending = 0u;
    u->misses = 0u;
}

void egrfw_prec_pulse_forget(egrfw_prec_pulse_t *u)
{
    u->learned.open_A = u->cfg->init_A;
    u->learned.close_A = u->cfg->init_A;
    u->learned.k_open = u->cfg->k_init;
    u->learned.k_close = u->cfg->k_init;
}

int32_t egrfw_prec_pulse_restore(egrfw_prec_pulse_t *u, const egrfw_prec_pulse_learned_t *l)
{
    const egrfw_prec_pulse_cfg_t *c = u->cfg;
    if (!egrfw_in_range(l->open_A, c->min_A, c->max_A)) {
        return EGRFW_BAD(egrfw_prec_pulse_learned_t, open_A);
    }
    if (!egrfw_in_range(l->close_A, c->min_A, c->max_A)) {
        return EGRFW_BAD(egrfw_prec_pulse_learned_t, close_A);
    }
    if (!egrfw_in_range(l->k_open, c->k_min, c->k_max)) {
        return EGRFW_BAD(egrfw_prec_pulse_learned_t, k_open);
    }
    if (!egrfw_in_range(l->k_close, c->k_min, c->k_max)) {
        return EGRFW_BAD(egrfw_prec_pulse_learned_t, k_close);
    }
    u->learned = *l;
    return EGRFW_OK;
}

float egrfw_prec_pulse_plan(egrfw_prec_pulse_t *u, uint8_t dir, float ae_pct, float pos_pct, float brk_A,
                            uint8_t *width)
{
    const egrfw_prec_pulse_cfg_t *c = u->cfg;
    const float w = egrfw_clampf(egrfw_prec_sqrtf(ae_pct / egrfw_prec_pulse_k(u, dir)), (float)c->w_min_ticks,
                                 (float)c->w_max_ticks);
    u->dir = dir;
    u->y0_pct = pos_pct;
    u->e0_pct = ae_pct;
    u->width = (uint8_t)(w + 0.5f);
    u->pending = 1u;
    *width = u->width;
    return brk_A + egrfw_prec_pulse_A(u, dir);
}

/* A pulse that moved no count: widen (k down); at the widest, or saturated, raise P_dir. */
static void egrfw_prec_pulse_missed(egrfw_prec_pulse_t *u, float *pa, float *pk, uint8_t saturated)
{
    const egrfw_prec_pulse_cfg_t *c = u->cfg;
    *pk *= c->miss_k_rel;
    if (u->width >= c->w_max_ticks || saturated) {
        *pa += c->up_A * (float)(1u + u->misses);
    }
    if (u->misses < c->misses_max) {
        u->misses++;
    }
}

/* A pulse that moved: k becomes what it did; the narrowest throwing past the band lowers P_dir. */
static void egrfw_prec_pulse_moved(egrfw_prec_pulse_t *u, float *pa, float *pk, float moved, float band_pct)
{
    const egrfw_prec_pulse_cfg_t *c = u->cfg;
    const float w = (float)u->width;
    *pk = egrfw_clampf(moved / (w * w), c->secant_min_rel * *pk, c->secant_max_rel * *pk);
    if (moved > u->e0_pct + band_pct && u->width <= c->w_min_ticks) {
        *pa -= c->down_A;
    }
    u->misses = 0u;
}

void egrfw_prec_pulse_learn(egrfw_prec_pulse_t *u, float pos_pct, uint8_t saturated, float band_pct)
{
    const egrfw_prec_pulse_cfg_t *c = u->cfg;
    const uint8_t close = (uint8_t)(u->dir == EGRFW_DIR_CLOSE);
    float *pa = close ? &u->learned.close_A : &u->learned.open_A;
    float *pk = close ? &u->learned.k_close : &u->learned.k_open;
    float moved;
    if (!u->pending) {
        return;
    }
    moved = close ? (u->y0_pct - pos_pct) : (pos_pct - u->y0_pct);
    if (moved < c->moved_min_pct) {
        egrfw_prec_pulse_missed(u, pa, pk, saturated);
    } else {
        egrfw_prec_pulse_moved(u, pa, pk, moved, band_pct);
    }
    *pk = egrfw_clampf(*pk, c->k_min, c->k_max);
    *pa = egrfw_clampf(*pa, c->min_A, c->max_A);
    u->pending = 0u;
}
