#include "egrfw/cascade.h"
#include "egrfw_util.h"

int egrfw_cascade_init(egrfw_cascade_t *c, const egrfw_cascade_cfg_t *cfg)
{
    egrfw_pi_cfg_t pc;
    if (!egrfw_is_nonneg(cfg->kp_pos_radps_per_pct) || !egrfw_is_pos(cfg->w_max_radps) ||
        !egrfw_is_pos(cfg->i_max_A) || cfg->ff_enable > 1u) {
        return EGRFW_ERR_PARAM;
    }
    pc.kp = cfg->kp_spd_A_per_radps;
    pc.ki = cfg->ki_spd_A_per_rad;
    pc.ts = cfg->ts_s;
    pc.out_min = -cfg->i_max_A;
    pc.out_max = cfg->i_max_A;
    if (egrfw_pi_init(&c->spd_pi, &pc) != EGRFW_OK) {
        return EGRFW_ERR_PARAM;
    }
    c->cfg = *cfg;
    egrfw_cascade_reset(c);
    return EGRFW_OK;
}

void egrfw_cascade_reset(egrfw_cascade_t *c)
{
    egrfw_pi_reset(&c->spd_pi);
    c->e_pct = 0.0f;
    c->w_ref_radps = 0.0f;
    c->i_ref_A = 0.0f;
}

float egrfw_cascade_step(egrfw_cascade_t *c, float ref_pct, float pos_pct, float speed_radps, float ff_A)
{
    const float imax = c->cfg.i_max_A;
    const float e = ref_pct - pos_pct;
    const float w_ref = egrfw_clampf(c->cfg.kp_pos_radps_per_pct * e, -c->cfg.w_max_radps,
                                     c->cfg.w_max_radps);
    const float ff = c->cfg.ff_enable ? egrfw_clampf(ff_A, -imax, imax) : 0.0f;
    const float u = egrfw_pi_step_ex(&c->spd_pi, w_ref - speed_radps, c->cfg.ki_spd_A_per_rad,
                                     -imax - ff, imax - ff);
    const float i_ref = egrfw_clampf(ff + u, -imax, imax);

    c->e_pct = e;
    c->w_ref_radps = w_ref;
    c->i_ref_A = i_ref;
    return i_ref;
}
