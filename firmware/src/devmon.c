#include "egrfw/devmon.h"
#include "egrfw_check.h"
#include "egrfw_util.h"
#include "diag_util.h"

#define DEV_OFF(f) ((uint16_t)offsetof(egrfw_devmon_cfg_t, f))

static const egrfw_range_t dev_ranges[] = {
    {DEV_OFF(err_pct), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {DEV_OFF(progress_pct), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {DEV_OFF(step_pct), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {DEV_OFF(move_n_per_pct), 0u, EGRFW_V_0, EGRFW_V_1E3},
};

int32_t egrfw_devmon_init(egrfw_devmon_t *m, const egrfw_devmon_cfg_t *cfg)
{
    int32_t r = egrfw_check_ranges(cfg, dev_ranges, EGRFW_NROWS(dev_ranges));
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_debounce_init(&m->deb, &cfg->deb), offsetof(egrfw_devmon_cfg_t, deb));
    }
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    egrfw_devmon_reset(m);
    return EGRFW_OK;
}

void egrfw_devmon_reset(egrfw_devmon_t *m)
{
    egrfw_debounce_reset(&m->deb);
    m->sp_last = 0.0f;
    m->best_pct = 0.0f;
    m->allow = 0u;
    m->started = 0u;
}

/* a setpoint change (accumulated) beyond step_pct allows move_n_per_pct per % of it; a
 * step larger than err_pct with no move in progress is a new move: move_n more and the
 * deviation clock starts over. A ramp (small changes) adds its own part only, so a valve
 * that stops following it is still caught. */
static void egrfw_devmon_move(egrfw_devmon_t *m, float sp, float e)
{
    const egrfw_devmon_cfg_t *c = m->cfg;
    /* bounded: the difference of two huge setpoints is inf, and inf * 0 a NaN to convert */
    const float d = egrfw_minf(egrfw_absf(sp - m->sp_last), 1.0e6f);
    if (!m->started || d > c->step_pct) {
        const uint8_t fresh = (uint8_t)(!m->started || (m->allow == 0u && d > c->err_pct));
        const float n = (float)m->allow + (fresh ? (float)c->move_n : 0.0f) + d * c->move_n_per_pct;
        m->allow = (n >= 65535.0f) ? 65535u : (uint16_t)n;
        m->sp_last = sp;
        m->best_pct = e;
        m->started = 1u;
        if (fresh) {
            egrfw_debounce_restart(&m->deb);
        }
    }
}

static uint8_t egrfw_devmon_sample(egrfw_devmon_t *m, float e)
{
    const egrfw_devmon_cfg_t *c = m->cfg;
    if (m->allow > 0u) {
        m->allow--;
        m->best_pct = egrfw_minf(m->best_pct, e);
        return EGRFW_TEST_NONE;
    }
    if (e <= c->err_pct) {
        m->best_pct = e;
        return EGRFW_TEST_PASS;
    }
    if (e < m->best_pct - c->progress_pct) {
        m->best_pct = e;
        m->allow = c->progress_n;
        egrfw_debounce_restart(&m->deb);  /* moving: the deviation clock starts over */
        return EGRFW_TEST_NONE;
    }
    return EGRFW_TEST_FAIL;
}

void egrfw_devmon_step(egrfw_devmon_t *m, float setpoint_pct, float pos_pct, uint8_t enable)
{
    float e;
    uint8_t sample = EGRFW_TEST_NONE;
    if (!egrfw_isfinite(setpoint_pct) || !egrfw_isfinite(pos_pct)) {
        return;
    }
    e = egrfw_minf(egrfw_absf(setpoint_pct - pos_pct), 1.0e6f);
    egrfw_devmon_move(m, setpoint_pct, e);
    if (enable) {
        sample = egrfw_devmon_sample(m, e);
    } else {
        m->best_pct = e;  /* the clock starts when the monitor is enabled */
    }
    (void)egrfw_debounce_step(&m->deb, sample);
}
