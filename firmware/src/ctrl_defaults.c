/* Default configuration for the default valve (docs/DESIGN.md section 1/2).
 * Separate translation unit: dropped by --gc-sections when unused. */
#include "egrfw/ctrl.h"

void egrfw_ctrl_cfg_default(egrfw_ctrl_cfg_t *cfg)
{
    const float wc = 2.0f * 3.14159265f * 500.0f;  /* current-loop bandwidth, rad/s */
    uint8_t k;

    cfg->mode = EGRFW_MODE_PROPOSED;
    cfg->adc_at_0pct = 12u;
    cfg->adc_at_100pct = 1012u;
    cfg->adc_valid_min = 6u;
    cfg->adc_valid_max = 1018u;
    cfg->pos_divider = 10u;
    cfg->setpoint_min_pct = 0.0f;
    cfg->setpoint_max_pct = 100.0f;

    cfg->current_loop.kp_V_per_A = 0.1e-3f * wc;   /* L*wc */
    cfg->current_loop.ki_V_per_As = 0.10f * wc;    /* R*wc */
    cfg->current_loop.ts_s = 50.0e-6f;
    cfg->current_loop.i_max_A = 20.0f;
    cfg->current_loop.over_A = 2.0f;
    cfg->current_loop.vbat_min_V = 6.0f;

    cfg->cascade.kp_pos_radps_per_pct = 3.2f;
    cfg->cascade.w_max_radps = 52.36f;             /* 500 rpm */
    cfg->cascade.kp_spd_A_per_radps = 0.13f;
    cfg->cascade.ki_spd_A_per_rad = 8.3f;
    cfg->cascade.i_max_A = 20.0f;
    cfg->cascade.ts_s = 0.5e-3f;
    cfg->cascade.ff_enable = 0u;

    cfg->proposed.kp_A_per_pct = 3.0f;
    cfg->proposed.ki_A_per_pct_s = 5.0f;
    cfg->proposed.ki_min_A_per_pct_s = 0.0f;
    cfg->proposed.band_rel = 0.05f;
    cfg->proposed.band_floor_pct = 0.5f;
    cfg->proposed.dwell_s = 0.2f;
    cfg->proposed.ff_mode = EGRFW_FF_OFF;
    cfg->proposed.i_max_A = 20.0f;
    cfg->proposed.ts_s = 0.5e-3f;
    cfg->proposed.ff_open.n = 0u;
    cfg->proposed.ff_close.n = 0u;

    cfg->precision.ts_s = 0.5e-3f;
    cfg->precision.fast_ts_s = 50.0e-6f;
    cfg->precision.i_max_A = 20.0f;
    cfg->precision.L_H = 1.0e-4f;
    cfg->precision.R_ohm = 0.1f;
    cfg->precision.emf_filt = 0.15f;   /* back-EMF observer, ~0.3 ms */
    cfg->precision.jk_learn = 0.5f;
    cfg->precision.emf_pct_s_per_V = 83.1f;  /* the default valve: max d%/dtheta / kt */
    cfg->precision.pulse_k_init = 0.005f;
    cfg->precision.pulse_w_max = 60u;
    cfg->precision.lag_s = 1.6e-3f;    /* sensor lag + half a position period + 0.35 ms margin */
    cfg->precision.lag_learn = 0.5f;   /* sensor lag learned from the EMF speed, per move */
    cfg->precision.lag_off_s = 0.15e-3f;
    cfg->precision.brk_open_A = 10.7f;
    cfg->precision.brk_close_A = 10.7f;
    cfg->precision.coulomb_A = 0.8f;
    cfg->precision.a_brake_pct_s2 = 8.0e4f;  /* 6e4 before the lag was learned */
    cfg->precision.ab_frac = 0.22f;      /* of (i_max +- spring) / learned inertia (0.15: -5 points) */
    cfg->precision.acc_v_pct_s = 300.0f;
    cfg->precision.jk_A_per_pct_s2 = 3.3e-5f;  /* the default valve; set from the valve file by the host tools */
    cfg->precision.v_max_pct_s = 2000.0f;
    cfg->precision.a_far_gain = 4.0f;
    cfg->precision.e_knee_pct = 5.0f;
    cfg->precision.kv_A_per_pct_s = 0.03f;
    cfg->precision.v_filt = 0.8f;
    cfg->precision.e_move_pct = 0.8f;
    cfg->precision.hold_band_pct = 0.1f;
    cfg->precision.pulse_init_A = 0.5f;
    cfg->precision.pulse_min_A = -4.0f;
    cfg->precision.pulse_max_A = 10.0f;
    cfg->precision.pulse_up_A = 0.5f;
    cfg->precision.pulse_down_A = 0.3f;
    cfg->precision.brk_ramp_A_per_s = 2000.0f;
    cfg->precision.pulse_ticks = 4u;
    cfg->precision.settle_ticks = 8u;
    cfg->precision.ff_open.n = 1u;
    cfg->precision.ff_close.n = 1u;
    cfg->precision.kin.n = 1u;
    for (k = 0u; k < EGRFW_TABLE_MAX; k++) {
        cfg->precision.ff_open.x[k] = 0.0f;
        cfg->precision.ff_open.y[k] = 0.0f;
        cfg->precision.ff_close.x[k] = 0.0f;
        cfg->precision.ff_close.y[k] = 0.0f;
        cfg->precision.kin.x[k] = 0.0f;
        cfg->precision.kin.y[k] = 1.0f;
        cfg->proposed.ff_open.x[k] = 0.0f;
        cfg->proposed.ff_open.y[k] = 0.0f;
        cfg->proposed.ff_close.x[k] = 0.0f;
        cfg->proposed.ff_close.y[k] = 0.0f;
    }
}
