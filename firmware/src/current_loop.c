#include "egrfw/current_loop.h"
#include "egrfw_util.h"

int egrfw_current_loop_init(egrfw_current_loop_t *cl, const egrfw_current_loop_cfg_t *cfg)
{
    egrfw_pi_cfg_t pc;
    if (!egrfw_is_pos(cfg->i_max_A) || !egrfw_is_pos(cfg->vbat_min_V) || !egrfw_is_nonneg(cfg->over_A)) {
        return EGRFW_ERR_PARAM;
    }
    pc.kp = cfg->kp_V_per_A;
    pc.ki = cfg->ki_V_per_As;
    pc.ts = cfg->ts_s;
    pc.out_min = -cfg->vbat_min_V;  /* actual limits are +-vbat per step */
    pc.out_max = cfg->vbat_min_V;
    if (egrfw_pi_init(&cl->pi, &pc) != EGRFW_OK) {
        return EGRFW_ERR_PARAM;
    }
    cl->cfg = *cfg;
    cl->i_over2_A2 = (cfg->i_max_A + cfg->over_A) * (cfg->i_max_A + cfg->over_A);
    egrfw_current_loop_reset(cl);
    return EGRFW_OK;
}

void egrfw_current_loop_reset(egrfw_current_loop_t *cl)
{
    egrfw_pi_reset(&cl->pi);
    cl->i_ref_A = 0.0f;
    cl->v_cmd_V = 0.0f;
    cl->duty = 0.0f;
}

float egrfw_current_loop_step(egrfw_current_loop_t *cl, float i_ref_A, float i_meas_A, float vbat_V)
{
    const float vb = egrfw_maxf(vbat_V, cl->cfg.vbat_min_V);  /* NaN vbat -> vbat_min */
    const float i_ref = egrfw_clampf(i_ref_A, -cl->cfg.i_max_A, cl->cfg.i_max_A);
    float v;
    /* only an integrator that drives the current further out (a stall); while braking at
     * speed it holds the back-EMF against the current, and cutting it would raise |i| */
    if (i_meas_A * i_meas_A > cl->i_over2_A2 && cl->pi.integ * i_meas_A > 0.0f) {
        cl->pi.integ *= 0.25f;
    }
    v = egrfw_pi_step_ex(&cl->pi, i_ref - i_meas_A, cl->cfg.ki_V_per_As, -vb, vb);
    /* The 20 kHz loop's critical path is i_meas -> duty: times 1/vb, not / vb
     * (the division waits only on the battery voltage), and from the PI output
     * before its +-vb limits with selects at them, not a second clamp; at the
     * limits the duty is exactly +-1 (vb * (1/vb) rounds below 1 for some vb),
     * inside them within an ulp of v / vb */
    const float u = cl->pi.u_raw;
    const float duty = (u >= vb) ? 1.0f : ((u <= -vb) ? -1.0f : u * (1.0f / vb));

    cl->i_ref_A = i_ref;
    cl->v_cmd_V = v;
    cl->duty = duty;
    return duty;
}

void egrfw_current_loop_feed(egrfw_current_loop_t *cl, float dv_V)
{
    cl->pi.integ += dv_V;
}
