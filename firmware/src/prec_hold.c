#include "egrfw/prec_hold.h"
#include "egrfw_check.h"
#include "egrfw_util.h"

#define HOLD_OFF(f) ((uint16_t)offsetof(egrfw_prec_hold_cfg_t, f))

static const egrfw_range_t hold_ranges[] = {
    {HOLD_OFF(e_move_pct), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {HOLD_OFF(hold_band_pct), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {HOLD_OFF(settle_band_rel), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {HOLD_OFF(far_pct), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {HOLD_OFF(round_pct), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {HOLD_OFF(damping_rel), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {HOLD_OFF(settle_ticks), EGRFW_U8, 1u, 255u},
    {HOLD_OFF(hold_band_pct), EGRFW_HI_OPEN | EGRFW_HI_FIELD, EGRFW_V_0, EGRFW_AT(egrfw_prec_hold_cfg_t, e_move_pct, 4u)},
};

int32_t egrfw_prec_hold_init(egrfw_prec_hold_t *h, const egrfw_prec_hold_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, hold_ranges, EGRFW_NROWS(hold_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    h->cfg = cfg;
    egrfw_prec_hold_reset(h);
    return EGRFW_OK;
}

void egrfw_prec_hold_reset(egrfw_prec_hold_t *h)
{
    h->far = 0u;
}

uint8_t egrfw_prec_hold_settled(const egrfw_prec_hold_t *h, uint16_t still, float ae_pct)
{
    const egrfw_prec_hold_cfg_t *c = h->cfg;
    const unsigned weight = (ae_pct > c->settle_band_rel * c->hold_band_pct) ? 2u : 1u;
    return (uint8_t)(still * weight >= c->settle_ticks);
}

uint8_t egrfw_prec_hold_decide(egrfw_prec_hold_t *h, float ae_pct)
{
    const egrfw_prec_hold_cfg_t *c = h->cfg;
    if (ae_pct <= c->hold_band_pct + c->round_pct) {
        h->far = 0u;
        return EGRFW_PREC_HOLD;
    }
    return (ae_pct > c->e_move_pct) ? EGRFW_PREC_MOVE : EGRFW_PREC_PULSE;
}

uint8_t egrfw_prec_hold_step(egrfw_prec_hold_t *h, float ae_pct)
{
    const egrfw_prec_hold_cfg_t *c = h->cfg;
    if (!(ae_pct > c->hold_band_pct + c->far_pct)) {
        h->far = 0u;
    } else if (h->far < 0xFFFFu) {
        h->far++;
    } else {
        /* saturated */
    }
    return (uint8_t)(h->far >= c->settle_ticks);
}
