#include "egrfw/jammon.h"
#include "egrfw_util.h"
#include "egrfw_check.h"

#define JAM_OFF(f) ((uint16_t)offsetof(egrfw_jammon_cfg_t, f))

static const egrfw_range_t jammon_ranges[] = {
    {JAM_OFF(i_frac), 0u, EGRFW_V_1E_3, EGRFW_V_1},
    {JAM_OFF(back_frac), 0u, EGRFW_V_0, EGRFW_V_1},
    {JAM_OFF(move_counts), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {JAM_OFF(stall_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {JAM_OFF(push_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {JAM_OFF(retries), EGRFW_U8, 1u, 255u},
};

int32_t egrfw_jammon_init(egrfw_jammon_t *m, const egrfw_jammon_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, jammon_ranges, EGRFW_NROWS(jammon_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    egrfw_jammon_reset(m);
    return EGRFW_OK;
}

void egrfw_jammon_reset(egrfw_jammon_t *m)
{
    m->i_override_A = 0.0f;
    m->ref_adc = 0u;
    m->timer = 0u;
    m->dir = 1;
    m->phase = EGRFW_JAM_IDLE;
    m->tries = 0u;
    m->result = EGRFW_TEST_NONE;
}

/* counts moved from the stall position in direction dir (negative: backwards) */
static int32_t egrfw_jammon_moved(const egrfw_jammon_t *m, uint16_t adc)
{
    return ((int32_t)adc - (int32_t)m->ref_adc) * (int32_t)m->dir;
}

/* at the limit, pushing towards the setpoint, not into a learned stop */
static uint8_t egrfw_jammon_stalling(const egrfw_jammon_cfg_t *c, float i, float err, float i_lim, uint8_t into_stop)
{
    return (uint8_t)(egrfw_absf(i) >= c->i_frac * i_lim && i_lim > 0.0f && err * i > 0.0f && !into_stop);
}

static uint8_t egrfw_jammon_away(const egrfw_jammon_t *m, uint16_t adc)
{
    const int32_t d = egrfw_jammon_moved(m, adc);
    return (uint8_t)(d >= (int32_t)m->cfg->move_counts || d <= -(int32_t)m->cfg->move_counts);
}

static void egrfw_jammon_idle(egrfw_jammon_t *m, uint16_t adc, float i, float err, float i_lim, uint8_t into_stop)
{
    const egrfw_jammon_cfg_t *c = m->cfg;
    const int8_t dir = (i >= 0.0f) ? 1 : -1;
    if (!egrfw_jammon_stalling(c, i, err, i_lim, into_stop)) {
        m->timer = 0u;
        return;
    }
    if (dir != m->dir) {
        m->dir = dir;  /* a push the other way is a new stall */
        m->timer = 0u;
    }
    if (m->timer == 0u) {
        m->ref_adc = adc;  /* the stall begins here */
    } else if (egrfw_jammon_away(m, adc)) {
        m->timer = 0u;  /* moving at the limit: no stall */
        m->result = EGRFW_TEST_PASS;
        return;
    }
    m->timer++;
    if (m->timer >= c->stall_n) {
        m->phase = (c->back_n > 0u) ? EGRFW_JAM_BACK : EGRFW_JAM_PUSH;
        m->timer = 0u;
        m->tries = 0u;
    }
}

static void egrfw_jammon_retry(egrfw_jammon_t *m, uint16_t adc)
{
    const egrfw_jammon_cfg_t *c = m->cfg;
    if (m->phase == EGRFW_JAM_PUSH && egrfw_jammon_moved(m, adc) >= (int32_t)c->move_counts) {
        m->phase = EGRFW_JAM_IDLE;  /* freed */
        m->timer = 0u;
        m->result = EGRFW_TEST_PASS;
        return;
    }
    m->timer++;
    if (m->phase == EGRFW_JAM_BACK) {
        if (m->timer >= c->back_n) {
            m->phase = EGRFW_JAM_PUSH;
            m->timer = 0u;
        }
    } else if (m->timer >= c->push_n) {
        m->tries++;
        m->timer = 0u;
        m->phase = (c->back_n > 0u) ? EGRFW_JAM_BACK : EGRFW_JAM_PUSH;
        if (m->tries >= c->retries) {
            m->phase = EGRFW_JAM_IDLE;
            m->result = EGRFW_TEST_FAIL;
        }
    }
}

void egrfw_jammon_step(egrfw_jammon_t *m, uint16_t adc, float i_meas_A, float err_pct, float i_lim_A,
                       uint8_t into_stop, uint8_t enable)
{
    const float i_lim = egrfw_isfinite(i_lim_A) ? egrfw_maxf(i_lim_A, 0.0f) : 0.0f;
    if (!enable || !egrfw_isfinite(i_meas_A) || !egrfw_isfinite(err_pct) || m->result == EGRFW_TEST_FAIL) {
        m->phase = EGRFW_JAM_IDLE;  /* an interrupted retry starts over */
        m->timer = 0u;
    } else if (m->phase == EGRFW_JAM_IDLE) {
        egrfw_jammon_idle(m, adc, i_meas_A, err_pct, i_lim, into_stop);
    } else {
        egrfw_jammon_retry(m, adc);
    }
    /* the retry's current, for the phase this sample ends in */
    if (m->phase == EGRFW_JAM_BACK) {
        m->i_override_A = -(float)m->dir * m->cfg->back_frac * i_lim;
    } else if (m->phase == EGRFW_JAM_PUSH) {
        m->i_override_A = (float)m->dir * i_lim;
    } else {
        m->i_override_A = 0.0f;
    }
}
