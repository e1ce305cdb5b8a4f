#include "egrfw/offmon.h"
#include "egrfw_util.h"
#include "diag_util.h"

int32_t egrfw_offmon_init(egrfw_offmon_t *m, const egrfw_offmon_cfg_t *cfg, float r_ohm)
{
    if (!egrfw_in_range(cfg->tol_rel, 0.0f, 10.0f)) {
        return EGRFW_BAD(egrfw_offmon_cfg_t, tol_rel);
    }
    if (!egrfw_is_pos(cfg->creep_V)) {
        return EGRFW_BAD(egrfw_offmon_cfg_t, creep_V);
    }
    /* r_ohm is the electrical monitor's, checked there; where R_nom max_A <= creep_V (a winding
     * of milliohms) no offset is visible: the monitor passes */
    if (!egrfw_in_range(cfg->max_A, 1.0e-3f, 1.0e3f)) {
        return EGRFW_BAD(egrfw_offmon_cfg_t, max_A);
    }
    if (!egrfw_in_range(cfg->ref_filt, 1.0e-6f, 1.0f)) {
        return EGRFW_BAD(egrfw_offmon_cfg_t, ref_filt);
    }
    if (cfg->ref_n < 1u) {
        return EGRFW_BAD(egrfw_offmon_cfg_t, ref_n);
    }
    if (cfg->judge_n < cfg->ref_n) {
        return EGRFW_BAD(egrfw_offmon_cfg_t, judge_n);
    }
    {
        const int32_t r = egrfw_sub_bad(egrfw_debounce_init(&m->deb, &cfg->deb), offsetof(egrfw_offmon_cfg_t, deb));
        if (r != EGRFW_OK) {
            return r;
        }
    }
    m->cfg = cfg;
    m->tol_ohm = cfg->tol_rel * r_ohm;
    m->max_V = cfg->max_A * r_ohm;
    egrfw_offmon_reset(m);
    return EGRFW_OK;
}

void egrfw_offmon_reset(egrfw_offmon_t *m)
{
    egrfw_debounce_reset(&m->deb);
    m->c_ref_V = 0.0f;
    m->i_ref_A = 0.0f;
    m->have_ref = 0u;
}

/* c between the reference and zero: a creeping valve coming to rest (its EMF decays), or the
 * resistance error at a smaller current; the reference follows at once */
static uint8_t egrfw_offmon_settles(const egrfw_offmon_t *m, float emf_V)
{
    return (uint8_t)(emf_V * (m->c_ref_V - emf_V) >= 0.0f);  /* same sign, |emf| <= |c_ref|, or 0 */
}

/* the change of c judged: beyond the resistance error and creep an offset, up to max_V */
static uint8_t egrfw_offmon_sample(const egrfw_offmon_t *m, float dc_V, float di_A)
{
    if (dc_V > m->max_V) {
        return EGRFW_TEST_NONE;
    }
    return (dc_V > m->tol_ohm * di_A + m->cfg->creep_V) ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS;
}

uint8_t egrfw_offmon_step(egrfw_offmon_t *m, float emf_V, float i_A, uint16_t still_n, uint8_t on)
{
    const egrfw_offmon_cfg_t *c = m->cfg;
    float dc, di;
    uint8_t sample;
    if (still_n < c->ref_n || !on || !egrfw_isfinite(emf_V) || !egrfw_isfinite(i_A)) {  /* no reference from a NaN */
        m->have_ref = 0u;
        egrfw_debounce_restart(&m->deb);
        return m->deb.result;
    }
    if (!m->have_ref || egrfw_offmon_settles(m, emf_V)) {
        m->c_ref_V = emf_V;
        m->i_ref_A = i_A;
        m->have_ref = 1u;
    }
    if (still_n < c->judge_n) {
        return m->deb.result;
    }
    dc = emf_V - m->c_ref_V;
    di = i_A - m->i_ref_A;
    sample = egrfw_offmon_sample(m, egrfw_absf(dc), egrfw_absf(di));
    if (sample != EGRFW_TEST_NONE) {  /* not after the motion of a valve with frozen counts */
        m->c_ref_V += c->ref_filt * dc;
        m->i_ref_A += c->ref_filt * di;
    }
    return egrfw_debounce_step(&m->deb, sample);
}
