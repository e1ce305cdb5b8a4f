#include "egrfw/pi.h"
#include "egrfw_util.h"

int egrfw_pi_init(egrfw_pi_t *pi, const egrfw_pi_cfg_t *cfg)
{
    /* a negative gain is positive feedback */
    if (!egrfw_is_nonneg(cfg->kp) || !egrfw_is_nonneg(cfg->ki) || !egrfw_is_pos(cfg->ts) ||
        !egrfw_isfinite(cfg->out_min) || !egrfw_isfinite(cfg->out_max) || !(cfg->out_min < cfg->out_max)) {
        return EGRFW_ERR_PARAM;
    }
    pi->cfg = *cfg;
    egrfw_pi_reset(pi);
    return EGRFW_OK;
}

void egrfw_pi_reset(egrfw_pi_t *pi)
{
    pi->integ = 0.0f;
    pi->u = 0.0f;
    pi->u_raw = 0.0f;
    pi->saturated = 0u;
}

float egrfw_pi_step_ex(egrfw_pi_t *pi, float e, float ki, float out_min, float out_max)
{
    const float p = pi->cfg.kp * e;
    const float kits = ki * pi->cfg.ts;  /* does not wait for e */
    float integ = pi->integ;
    float u = p + integ;  /* ki == 0: integrator frozen */

    if (ki != 0.0f) {
        const float cand = integ + kits * e;
        uint8_t redo = 1u;
        /* p + cand as (kp + ki ts) e + integ: two operations after e, not three
         * (the 20 kHz current loop's critical path) */
        u = (pi->cfg.kp + kits) * e + integ;
        /* conditional integration: integrate at most up to the saturation
         * edge, never further into saturation (the integrator is not reduced
         * by this rule either) */
        if (u > out_max && e > 0.0f) {
            integ = egrfw_maxf(integ, out_max - p);
        } else if (u < out_min && e < 0.0f) {
            integ = (integ < out_min - p) ? integ : (out_min - p);
        } else {
            integ = cand;
            redo = (uint8_t)(cand > out_max || cand < out_min);
        }
        /* the integrator alone never exceeds the output range; u stands when
         * neither rule changed the integrator (the usual case) */
        if (redo) {
            integ = egrfw_clampf(integ, out_min, out_max);
            u = p + integ;
        }
        pi->integ = integ;
    }
    pi->u_raw = u;
    pi->saturated = (uint8_t)((u > out_max) || (u < out_min));
    u = egrfw_clampf(u, out_min, out_max);
    pi->u = u;
    return u;
}

float egrfw_pi_step(egrfw_pi_t *pi, float e)
{
    return egrfw_pi_step_ex(pi, e, pi->cfg.ki, pi->cfg.out_min, pi->cfg.out_max);
}
