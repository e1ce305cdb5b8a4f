#include "egrfw/endstop.h"
#include "egrfw_util.h"
#include "diag_util.h"
#include "egrfw_check.h"

#define ES_OFF(f) ((uint16_t)offsetof(egrfw_endstop_cfg_t, f))
#define ES_AT(f, size) EGRFW_AT(egrfw_endstop_cfg_t, f, size)

/* the learning limits in order: closed_min <= closed_max < open_min <= open_max */
static const egrfw_range_t endstop_ranges[] = {
    {ES_OFF(closed_max), EGRFW_U16 | EGRFW_LO_FIELD, ES_AT(closed_min, 2u), EGRFW_V_1E6},
    {ES_OFF(open_min), EGRFW_U16 | EGRFW_LO_FIELD | EGRFW_LO_OPEN, ES_AT(closed_max, 2u), EGRFW_V_1E6},
    {ES_OFF(open_max), EGRFW_U16 | EGRFW_LO_FIELD, ES_AT(open_min, 2u), EGRFW_V_1E6},
    {ES_OFF(still_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {ES_OFF(park_pct), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {ES_OFF(open_pct), EGRFW_LO_OPEN | EGRFW_LO_FIELD, ES_AT(park_pct, 4u), EGRFW_V_BIG},
    {ES_OFF(park_max_A), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {ES_OFF(hold_min_A), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {ES_OFF(learn), 0u, EGRFW_V_1E_6, EGRFW_V_1},
};

int32_t egrfw_endstop_init(egrfw_endstop_t *m, const egrfw_endstop_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, endstop_ranges, EGRFW_NROWS(endstop_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    m->learned.closed_adc = 0.0f;
    m->learned.open_adc = 0.0f;
    m->learned.closed_valid = 0u;
    m->learned.open_valid = 0u;
    egrfw_endstop_reset(m);
    return EGRFW_OK;
}

void egrfw_endstop_reset(egrfw_endstop_t *m)
{
    m->still = 0u;
    m->last_adc = 0u;
    m->have_last = 0u;
    m->closed_result = EGRFW_TEST_NONE;
    m->open_result = EGRFW_TEST_NONE;
    m->at_closed = 0u;
    m->at_open = 0u;
}

#define EGRFW_STOP_NONE 0u
#define EGRFW_STOP_CLOSED 1u
#define EGRFW_STOP_OPEN 2u

/* which stop a still valve rests at, by the setpoint and the current */
static uint8_t egrfw_endstop_resting(const egrfw_endstop_cfg_t *c, uint16_t still, uint16_t adc, float sp, float i,
                                     uint8_t on)
{
    if (still < c->still_n || !egrfw_isfinite(i)) {
        return EGRFW_STOP_NONE;
    }
    if (sp <= c->park_pct && (!on || i <= c->park_max_A)) {
        return EGRFW_STOP_CLOSED;
    }
    /* the open stop: beyond the closed window, and still for 4 still_n (a valve held at its
     * breakaway at the start of a move is not at the open stop) */
    return (sp >= c->open_pct && on && i >= c->hold_min_A && adc > c->closed_max && still >= 4u * c->still_n)
               ? EGRFW_STOP_OPEN
               : EGRFW_STOP_NONE;
}

/* a reading at a stop: learned inside its limits, a failed learn outside */
static uint8_t egrfw_endstop_learn(float *stop, uint8_t *valid, uint16_t adc, uint16_t lo, uint16_t hi, float w)
{
    if (adc < lo || adc > hi) {
        return EGRFW_TEST_FAIL;
    }
    *stop = *valid ? *stop + w * ((float)adc - *stop) : (float)adc;
    *valid = 1u;
    return EGRFW_TEST_PASS;
}

static uint8_t egrfw_endstop_near(float stop, uint8_t valid, uint16_t adc, uint16_t band)
{
    return (uint8_t)(valid && egrfw_absf((float)adc - stop) <= (float)band);
}

void egrfw_endstop_step(egrfw_endstop_t *m, uint16_t adc, float setpoint_pct, float i_meas_A, uint8_t bridge_on,
                        uint8_t enable)
{
    const egrfw_endstop_cfg_t *c = m->cfg;
    egrfw_endstop_nvm_t *l = &m->learned;
    uint8_t at;

    m->still = (m->have_last && adc == m->last_adc && enable) ? egrfw_sat_inc16(m->still) : 0u;
    m->last_adc = adc;
    m->have_last = 1u;
    at = egrfw_endstop_resting(c, enable ? m->still : 0u, adc, setpoint_pct, i_meas_A, bridge_on);
    if (at == EGRFW_STOP_CLOSED) {
        m->closed_result = egrfw_endstop_learn(&l->closed_adc, &l->closed_valid, adc, c->closed_min, c->closed_max,
                                               c->learn);
    } else if (at == EGRFW_STOP_OPEN) {
        m->open_result = egrfw_endstop_learn(&l->open_adc, &l->open_valid, adc, c->open_min, c->open_max, c->learn);
    }
    m->at_closed = (uint8_t)(enable && egrfw_endstop_near(l->closed_adc, l->closed_valid, adc, c->band_counts));
    m->at_open = (uint8_t)(enable && egrfw_endstop_near(l->open_adc, l->open_valid, adc, c->band_counts));
}

void egrfw_endstop_save(const egrfw_endstop_t *m, egrfw_endstop_nvm_t *nvm)
{
    *nvm = m->learned;
}

int32_t egrfw_endstop_restore(egrfw_endstop_t *m, const egrfw_endstop_nvm_t *nvm)
{
    const egrfw_endstop_cfg_t *c = m->cfg;
    if (nvm->closed_valid > 1u) {
        return EGRFW_BAD(egrfw_endstop_nvm_t, closed_valid);
    }
    if (nvm->open_valid > 1u) {
        return EGRFW_BAD(egrfw_endstop_nvm_t, open_valid);
    }
    if (!egrfw_isfinite(nvm->closed_adc) ||
        (nvm->closed_valid && !egrfw_in_range(nvm->closed_adc, (float)c->closed_min, (float)c->closed_max))) {
        return EGRFW_BAD(egrfw_endstop_nvm_t, closed_adc);
    }
    if (!egrfw_isfinite(nvm->open_adc) ||
        (nvm->open_valid && !egrfw_in_range(nvm->open_adc, (float)c->open_min, (float)c->open_max))) {
        return EGRFW_BAD(egrfw_endstop_nvm_t, open_adc);
    }
    m->learned = *nvm;
    return EGRFW_OK;
}
