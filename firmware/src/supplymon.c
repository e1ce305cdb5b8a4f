#include "egrfw/supplymon.h"
#include "egrfw_util.h"
#include "diag_util.h"
#include "egrfw_check.h"

#define SUP_OFF(f) ((uint16_t)offsetof(egrfw_supplymon_cfg_t, f))
#define SUP_AT(f) EGRFW_AT(egrfw_supplymon_cfg_t, f, 4u)

/* in the order of the hysteresis: under < under_resume < over_resume < over <= 60 V */
static const egrfw_range_t supplymon_ranges[] = {
    {SUP_OFF(under_V), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {SUP_OFF(under_resume_V), EGRFW_LO_OPEN | EGRFW_LO_FIELD, SUP_AT(under_V), EGRFW_V_BIG},
    {SUP_OFF(over_resume_V), EGRFW_LO_OPEN | EGRFW_LO_FIELD, SUP_AT(under_resume_V), EGRFW_V_BIG},
    {SUP_OFF(over_V), EGRFW_LO_OPEN | EGRFW_LO_FIELD, SUP_AT(over_resume_V), EGRFW_V_60},
    {SUP_OFF(perf_min_V), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {SUP_OFF(suppress_V), 0u, EGRFW_V_NBIG, EGRFW_V_BIG},
    {SUP_OFF(resume_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
};

int32_t egrfw_supplymon_init(egrfw_supplymon_t *m, const egrfw_supplymon_cfg_t *cfg)
{
    int32_t r = egrfw_check_ranges(cfg, supplymon_ranges, EGRFW_NROWS(supplymon_ranges));
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_debounce_init(&m->low, &cfg->low_deb), offsetof(egrfw_supplymon_cfg_t, low_deb));
    }
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_debounce_init(&m->high, &cfg->high_deb), offsetof(egrfw_supplymon_cfg_t, high_deb));
    }
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    egrfw_supplymon_reset(m);
    return EGRFW_OK;
}

void egrfw_supplymon_reset(egrfw_supplymon_t *m)
{
    egrfw_debounce_reset(&m->low);
    egrfw_debounce_reset(&m->high);
    m->in_range = 0u;
    m->suppress = 0u;
    m->powerup = m->cfg->powerup_n;
    m->suspend = 0u;
    m->perf_ok = 0u;
}

/* suspend outside the range at once; resume after resume_n samples inside the narrower one */
static void egrfw_supplymon_suspend(egrfw_supplymon_t *m, float v, uint8_t ok)
{
    const egrfw_supplymon_cfg_t *c = m->cfg;
    if (!ok || v < c->under_V || v > c->over_V) {
        m->suspend = 1u;
        m->in_range = 0u;
    } else if (m->suspend) {
        if (v >= c->under_resume_V && v <= c->over_resume_V) {
            m->in_range = egrfw_sat_inc16(m->in_range);
        } else {
            m->in_range = 0u;
        }
        if (m->in_range >= c->resume_n) {
            m->suspend = 0u;
            m->in_range = 0u;
        }
    }
}

static uint8_t egrfw_supplymon_sample(uint8_t ok, uint8_t fail, uint8_t pass)
{
    if (!ok) {
        return EGRFW_TEST_NONE;
    }
    if (fail) {
        return EGRFW_TEST_FAIL;
    }
    return pass ? EGRFW_TEST_PASS : EGRFW_TEST_NONE;
}

void egrfw_supplymon_step(egrfw_supplymon_t *m, float vbat_V)
{
    const egrfw_supplymon_cfg_t *c = m->cfg;
    const uint8_t ok = egrfw_isfinite(vbat_V);

    egrfw_supplymon_suspend(m, vbat_V, ok);
    (void)egrfw_debounce_step(&m->low, egrfw_supplymon_sample(ok, (uint8_t)(vbat_V < c->under_V),
                                                              (uint8_t)(vbat_V >= c->under_resume_V)));
    (void)egrfw_debounce_step(&m->high, egrfw_supplymon_sample(ok, (uint8_t)(vbat_V > c->over_V),
                                                               (uint8_t)(vbat_V <= c->over_resume_V)));
    if (!ok || vbat_V < c->suppress_V) {
        m->suppress = c->suppress_n;
    } else if (m->suppress > 0u) {
        m->suppress--;
    }
    if (m->powerup > 0u) {
        m->powerup--;
    }
    m->perf_ok = (uint8_t)(ok && !m->suspend && vbat_V >= c->perf_min_V && m->suppress == 0u && m->powerup == 0u);
}
