#include "egrfw/posmon.h"
#include "egrfw_util.h"
#include "diag_util.h"
#include "egrfw_check.h"

#define PM_OFF(f) ((uint16_t)offsetof(egrfw_posmon_cfg_t, f))

static const egrfw_range_t posmon_ranges[] = {
    {PM_OFF(adc_max), EGRFW_U16 | EGRFW_LO_FIELD | EGRFW_LO_OPEN, EGRFW_AT(egrfw_posmon_cfg_t, adc_min, 2u), EGRFW_V_1E6},
    {PM_OFF(jump_counts), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {PM_OFF(still_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {PM_OFF(stuck_pct), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {PM_OFF(pct_per_Vs_min), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {PM_OFF(stuck_i_min_A), 0u, EGRFW_V_0, EGRFW_V_BIG},
};

static int32_t egrfw_posmon_debouncers(egrfw_posmon_t *m, const egrfw_posmon_cfg_t *cfg)
{
    int32_t r = egrfw_sub_bad(egrfw_debounce_init(&m->low, &cfg->range_deb), offsetof(egrfw_posmon_cfg_t, range_deb));
    if (r == EGRFW_OK) {
        (void)egrfw_debounce_init(&m->high, &cfg->range_deb);
        r = egrfw_sub_bad(egrfw_debounce_init(&m->stuck, &cfg->stuck_deb), offsetof(egrfw_posmon_cfg_t, stuck_deb));
    }
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_window_init(&m->low_win, &cfg->range_win), offsetof(egrfw_posmon_cfg_t, range_win));
    }
    if (r == EGRFW_OK) {
        (void)egrfw_window_init(&m->high_win, &cfg->range_win);
        r = egrfw_sub_bad(egrfw_window_init(&m->jump, &cfg->jump_win), offsetof(egrfw_posmon_cfg_t, jump_win));
    }
    return r;
}

int32_t egrfw_posmon_init(egrfw_posmon_t *m, const egrfw_posmon_cfg_t *cfg)
{
    int32_t r = egrfw_check_ranges(cfg, posmon_ranges, EGRFW_NROWS(posmon_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    r = egrfw_posmon_debouncers(m, cfg);
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    egrfw_posmon_reset(m);
    return EGRFW_OK;
}

void egrfw_posmon_reset(egrfw_posmon_t *m)
{
    egrfw_debounce_reset(&m->low);
    egrfw_debounce_reset(&m->high);
    egrfw_debounce_reset(&m->stuck);
    egrfw_window_reset(&m->low_win);
    egrfw_window_reset(&m->high_win);
    egrfw_window_reset(&m->jump);
    m->travel_pct = 0.0f;
    m->last_adc = 0u;
    m->still = 0u;
    m->have_last = 0u;
}

/* stuck and jump tests of an in-range sample that follows an in-range one */
static void egrfw_posmon_motion(egrfw_posmon_t *m, uint16_t adc, float emf_lo_Vs, float i_abs_A,
                                uint8_t stuck_enable)
{
    const egrfw_posmon_cfg_t *c = m->cfg;
    const uint16_t d = (adc > m->last_adc) ? (uint16_t)(adc - m->last_adc) : (uint16_t)(m->last_adc - adc);
    const uint8_t stuck_on = (uint8_t)(stuck_enable && i_abs_A >= c->stuck_i_min_A);
    uint8_t stuck_sample = EGRFW_TEST_NONE;

    (void)egrfw_window_step(&m->jump, (d > c->jump_counts) ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS);
    if (d != 0u) {
        m->travel_pct = 0.0f;
        m->still = 0u;
        stuck_sample = stuck_on ? EGRFW_TEST_PASS : EGRFW_TEST_NONE;  /* the sensor follows */
    } else {
        m->still = egrfw_sat_inc16(m->still);
        if (stuck_on && egrfw_isfinite(emf_lo_Vs) && emf_lo_Vs > 0.0f) {
            m->travel_pct = egrfw_minf(m->travel_pct + emf_lo_Vs * c->pct_per_Vs_min, 2.0f * c->stuck_pct);
        }
        if (m->travel_pct > c->stuck_pct) {
            stuck_sample = EGRFW_TEST_FAIL;
        }
    }
    (void)egrfw_debounce_step(&m->stuck, stuck_sample);
}

void egrfw_posmon_step(egrfw_posmon_t *m, uint16_t adc, float emf_lo_Vs, float i_abs_A, uint8_t stuck_enable)
{
    const egrfw_posmon_cfg_t *c = m->cfg;
    const uint8_t low = (uint8_t)(adc < c->adc_min);
    const uint8_t high = (uint8_t)(adc > c->adc_max);

    (void)egrfw_debounce_step(&m->low, low ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS);
    (void)egrfw_debounce_step(&m->high, high ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS);
    (void)egrfw_window_step(&m->low_win, low ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS);
    (void)egrfw_window_step(&m->high_win, high ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS);
    if (low || high) {
        m->have_last = 0u;
        m->still = 0u;
        m->travel_pct = 0.0f;
        return;
    }
    if (m->have_last) {
        egrfw_posmon_motion(m, adc, emf_lo_Vs, i_abs_A, stuck_enable);
    }
    m->last_adc = adc;
    m->have_last = 1u;
}

uint8_t egrfw_posmon_still(const egrfw_posmon_t *m)
{
    return (uint8_t)(m->still >= m->cfg->still_n);
}

static uint8_t egrfw_posmon_either(uint8_t counter, uint8_t window)
{
    if (counter == EGRFW_TEST_FAIL || window == EGRFW_TEST_FAIL) {
        return EGRFW_TEST_FAIL;
    }
    return (counter == EGRFW_TEST_PASS && window == EGRFW_TEST_PASS) ? EGRFW_TEST_PASS : EGRFW_TEST_NONE;
}

uint8_t egrfw_posmon_low(const egrfw_posmon_t *m)
{
    return egrfw_posmon_either(m->low.result, m->low_win.result);
}

uint8_t egrfw_posmon_high(const egrfw_posmon_t *m)
{
    return egrfw_posmon_either(m->high.result, m->high_win.result);
}
