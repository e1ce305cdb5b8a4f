#include "egrfw/clean.h"
#include "egrfw_util.h"
#include "egrfw_check.h"

#define CL_OFF(f) ((uint16_t)offsetof(egrfw_clean_cfg_t, f))

static const egrfw_range_t clean_ranges[] = {
    {CL_OFF(low_pct), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {CL_OFF(high_pct), EGRFW_LO_OPEN | EGRFW_LO_FIELD, EGRFW_AT(egrfw_clean_cfg_t, low_pct, 4u), EGRFW_V_BIG},
    {CL_OFF(dwell_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {CL_OFF(strokes), EGRFW_U8, 1u, 255u},
};

int32_t egrfw_clean_init(egrfw_clean_t *m, const egrfw_clean_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, clean_ranges, EGRFW_NROWS(clean_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    egrfw_clean_reset(m);
    return EGRFW_OK;
}

void egrfw_clean_reset(egrfw_clean_t *m)
{
    m->setpoint_pct = m->cfg->low_pct;
    m->timer = 0u;
    m->strokes_done = 0u;
    m->active = 0u;
    m->opening = 0u;
}

void egrfw_clean_request(egrfw_clean_t *m)
{
    if (!m->active) {
        m->active = 1u;
        m->opening = 1u;
        m->timer = 0u;
        m->strokes_done = 0u;
    }
}

void egrfw_clean_cancel(egrfw_clean_t *m)
{
    m->active = 0u;
}

uint8_t egrfw_clean_step(egrfw_clean_t *m)
{
    const egrfw_clean_cfg_t *c = m->cfg;
    if (!m->active) {
        return 0u;
    }
    m->setpoint_pct = m->opening ? c->high_pct : c->low_pct;
    m->timer++;
    if (m->timer >= c->dwell_n) {
        m->timer = 0u;
        if (!m->opening) {
            m->strokes_done++;
        }
        m->opening = (uint8_t)!m->opening;
        if (m->strokes_done >= c->strokes) {
            m->active = 0u;
        }
    }
    return 1u;
}
