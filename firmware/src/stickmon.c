#include "egrfw/stickmon.h"
#include "egrfw_util.h"
#include "diag_util.h"
#include "egrfw_check.h"

#define STK_OFF(f) ((uint16_t)offsetof(egrfw_stickmon_cfg_t, f))

static const egrfw_range_t stickmon_ranges[] = {
    {STK_OFF(brk_nom_A), 0u, EGRFW_V_1E_3, EGRFW_V_1E3},
    {STK_OFF(warn_ratio), EGRFW_LO_OPEN, EGRFW_V_1, EGRFW_V_10},
    {STK_OFF(heal_ratio), EGRFW_HI_OPEN | EGRFW_HI_FIELD, EGRFW_V_0, EGRFW_AT(egrfw_stickmon_cfg_t, warn_ratio, 4u)},
    {STK_OFF(learn), 0u, EGRFW_V_1E_6, EGRFW_V_1},
    {STK_OFF(brk_min_A), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {STK_OFF(still_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_1E6},
    {STK_OFF(lag_n), EGRFW_U8, 0u, EGRFW_STICK_HIST - 3u},  /* lag_n + 2 < EGRFW_STICK_HIST */
};

int32_t egrfw_stickmon_init(egrfw_stickmon_t *m, const egrfw_stickmon_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, stickmon_ranges, EGRFW_NROWS(stickmon_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    /* the still spell covers the samples a breakaway reads (lag_n back and two before), so
     * none of them can be an unusable sample's placeholder */
    if (cfg->still_n < (uint16_t)(cfg->lag_n + 3u)) {
        return EGRFW_BAD(egrfw_stickmon_cfg_t, still_n);
    }
    m->cfg = cfg;
    m->learned.brk_A[0] = cfg->brk_nom_A;
    m->learned.brk_A[1] = cfg->brk_nom_A;
    egrfw_stickmon_reset(m);
    return EGRFW_OK;
}

void egrfw_stickmon_reset(egrfw_stickmon_t *m)
{
    uint8_t k;
    for (k = 0u; k < EGRFW_STICK_HIST; k++) {
        m->hist[k] = 0.0f;
    }
    m->still = 0u;
    m->last_adc = 0u;
    m->head = 0u;
    m->have_last = 0u;
    m->result = EGRFW_TEST_NONE;
    m->drift = 0u;
}

/* a motion start after a still spell: learn the breakaway of its direction */
static void egrfw_stickmon_learn(egrfw_stickmon_t *m, uint8_t opening)
{
    const egrfw_stickmon_cfg_t *c = m->cfg;
    /* head is the slot of this sample; lag_n back from it (the ring is a power of two) */
    const float net = m->hist[(uint8_t)(m->head + EGRFW_STICK_HIST - c->lag_n) & (EGRFW_STICK_HIST - 1u)];
    const float before = m->hist[(uint8_t)((uint32_t)m->head + (uint32_t)EGRFW_STICK_HIST - (uint32_t)c->lag_n - 2u) & (EGRFW_STICK_HIST - 1u)];
    const float brk = opening ? net : -net;
    float *b = &m->learned.brk_A[opening ? 0 : 1];
    /* a breakaway is a slow ramp that the valve gives way to: a current that moved by more
     * than brk_min_A over the two samples before is a controller's step, the valve long gone */
    if (brk >= c->brk_min_A && egrfw_absf(net - before) <= c->brk_min_A) {
        *b = egrfw_clampf(*b + c->learn * (brk - *b), 0.0f, 10.0f * c->brk_nom_A);
    }
}

static void egrfw_stickmon_judge(egrfw_stickmon_t *m)
{
    const egrfw_stickmon_cfg_t *c = m->cfg;
    const float brk = egrfw_maxf(m->learned.brk_A[0], m->learned.brk_A[1]);
    if (m->drift || brk > c->warn_ratio * c->brk_nom_A) {
        m->result = EGRFW_TEST_FAIL;
    } else if (brk < c->heal_ratio * c->brk_nom_A) {
        m->result = EGRFW_TEST_PASS;
    }
}

void egrfw_stickmon_step(egrfw_stickmon_t *m, uint16_t adc, float i_meas_A, float spring_A, uint8_t enable)
{
    const uint8_t ok = (uint8_t)(enable && egrfw_isfinite(i_meas_A) && egrfw_isfinite(spring_A));
    m->hist[m->head] = ok ? egrfw_clampf(i_meas_A - spring_A, -1.0e4f, 1.0e4f) : 0.0f;
    if (m->have_last && adc != m->last_adc) {
        if (ok && m->still >= m->cfg->still_n) {
            egrfw_stickmon_learn(m, (uint8_t)(adc > m->last_adc));
        }
        m->still = 0u;
    } else {
        m->still = egrfw_sat_inc16(m->still);
    }
    if (!ok) {
        m->still = 0u;  /* a breakaway needs a still spell seen whole */
    } else {
        egrfw_stickmon_judge(m);
    }
    m->head = (uint8_t)((m->head + 1u) & (EGRFW_STICK_HIST - 1u));
    m->last_adc = adc;
    m->have_last = 1u;
}

void egrfw_stickmon_save(const egrfw_stickmon_t *m, egrfw_stickmon_nvm_t *nvm)
{
    *nvm = m->learned;
}

int32_t egrfw_stickmon_restore(egrfw_stickmon_t *m, const egrfw_stickmon_nvm_t *nvm)
{
    uint8_t k;
    for (k = 0u; k < 2u; k++) {
        if (!egrfw_in_range(nvm->brk_A[k], 0.0f, 10.0f * m->cfg->brk_nom_A)) {
            return (int32_t)(1u + offsetof(egrfw_stickmon_nvm_t, brk_A) + k * sizeof(float));
        }
    }
    m->learned = *nvm;
    return EGRFW_OK;
}
