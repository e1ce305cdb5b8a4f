#include "egrfw/proposed.h"
#include "egrfw_util.h"

int egrfw_proposed_init(egrfw_proposed_t *p, const egrfw_proposed_cfg_t *cfg)
{
    egrfw_pi_cfg_t pc;
    float ticks;
    if (!egrfw_is_nonneg(cfg->ki_min_A_per_pct_s) || !egrfw_is_nonneg(cfg->band_rel) ||
        !egrfw_is_nonneg(cfg->band_floor_pct) || !egrfw_is_nonneg(cfg->dwell_s) || !egrfw_is_pos(cfg->i_max_A) ||
        cfg->ff_mode > EGRFW_FF_DIRECTIONAL) {
        return EGRFW_ERR_PARAM;
    }
    if (cfg->ff_mode >= EGRFW_FF_SINGLE && egrfw_table_check(&cfg->ff_open) != EGRFW_OK) {
        return EGRFW_ERR_PARAM;
    }
    if (cfg->ff_mode == EGRFW_FF_DIRECTIONAL && egrfw_table_check(&cfg->ff_close) != EGRFW_OK) {
        return EGRFW_ERR_PARAM;
    }
    pc.kp = cfg->kp_A_per_pct;
    pc.ki = cfg->ki_A_per_pct_s;
    pc.ts = cfg->ts_s;
    pc.out_min = -cfg->i_max_A;
    pc.out_max = cfg->i_max_A;
    if (egrfw_pi_init(&p->pi, &pc) != EGRFW_OK) {
        return EGRFW_ERR_PARAM;
    }
    ticks = cfg->dwell_s / cfg->ts_s + 0.5f;
    if (!(ticks < 4.0e9f)) {
        return EGRFW_ERR_PARAM;
    }
    p->cfg = *cfg;
    p->dwell_ticks = (uint32_t)ticks;
    egrfw_proposed_reset(p);
    return EGRFW_OK;
}

void egrfw_proposed_reset(egrfw_proposed_t *p)
{
    egrfw_pi_reset(&p->pi);
    p->dwell_count = 0u;
    p->dwell_timer_s = 0.0f;
    p->e = 0.0f;
    p->band_pct = p->cfg.band_floor_pct;
    p->ki_eff = p->cfg.ki_A_per_pct_s;
    p->ff_A = 0.0f;
    p->i_ref = 0.0f;
    p->in_band = 0u;
    p->ff_closing = 0u;
}

/* egrfw_table_t's only member is an egrfw_table_cfg_t, so a pointer to the
 * table config may be converted to a pointer to the table (C99 6.7.2.1p13). */
static float egrfw_proposed_ff(egrfw_proposed_t *p, float ref_pct, float e)
{
    const egrfw_table_cfg_t *tab = &p->cfg.ff_open;
    if (p->cfg.ff_mode == EGRFW_FF_OFF) {
        return 0.0f;
    }
    if (p->cfg.ff_mode == EGRFW_FF_DIRECTIONAL) {
        if (e > 0.0f) {
            p->ff_closing = 0u;
        } else if (e < 0.0f) {
            p->ff_closing = 1u;
        } else {
            /* e == 0: keep the last choice */
        }
        if (p->ff_closing) {
            tab = &p->cfg.ff_close;
        }
    }
    return egrfw_table_eval((const egrfw_table_t *)(const void *)tab, ref_pct);
}

float egrfw_proposed_step(egrfw_proposed_t *p, float ref_pct, float pos_pct)
{
    const float imax = p->cfg.i_max_A;
    const float e = ref_pct - pos_pct;
    const float band = egrfw_maxf(p->cfg.band_rel * egrfw_absf(ref_pct), p->cfg.band_floor_pct);
    float ff;
    float u;

    if (egrfw_absf(e) <= band) {
        if (p->dwell_count < p->dwell_ticks) {
            p->dwell_count++;
        }
        p->in_band = 1u;
    } else {
        p->dwell_count = 0u;
        p->in_band = 0u;
    }
    p->ki_eff = (p->in_band && p->dwell_count >= p->dwell_ticks) ? p->cfg.ki_min_A_per_pct_s
                                                                  : p->cfg.ki_A_per_pct_s;
    p->dwell_timer_s = (float)p->dwell_count * p->cfg.ts_s;

    ff = egrfw_clampf(egrfw_proposed_ff(p, ref_pct, e), -imax, imax);
    u = egrfw_pi_step_ex(&p->pi, e, p->ki_eff, -imax - ff, imax - ff);

    p->e = e;
    p->band_pct = band;
    p->ff_A = ff;
    p->i_ref = egrfw_clampf(ff + u, -imax, imax);
    return p->i_ref;
}
