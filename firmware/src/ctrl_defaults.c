/* Default configuration for the default valve (DESIGN.md section 1/2).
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
    for (k = 0u; k < EGRFW_TABLE_MAX; k++) {
        cfg->proposed.ff_open.x[k] = 0.0f;
        cfg->proposed.ff_open.y[k] = 0.0f;
        cfg->proposed.ff_close.x[k] = 0.0f;
        cfg->proposed.ff_close.y[k] = 0.0f;
    }
}
