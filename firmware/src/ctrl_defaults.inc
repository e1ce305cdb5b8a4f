/* The defaults for the default valve (docs/DESIGN.md sections 1, 2): the initializer of an
 * egrfw_ctrl_cfg_t, included where such an object is defined (ctrl_defaults.c, and the
 * target image's calibration). Unnamed fields and table entries are 0. */
{
    .mode = EGRFW_MODE_PROPOSED,
    .adc_at_0pct = 12u,
    .adc_at_100pct = 1012u,
    .pos_divider = 10u,
    .diag_phase = 5u,           /* the supervisor's first frame part half a frame after the position task (its parts: ticks 5 to 8 and 1) */
    .setpoint_min_pct = 0.0f,
    .setpoint_max_pct = 100.0f,
    .i_range_A = 100.0f,        /* the current sensor's range */
    .vbat_range_V = 40.0f,      /* the supply divider's range */
    .open_hold_A = 7.5f,        /* the spring at the open stop (6.5 A) and 1 A */
    .stop_band_pct = 0.05f,     /* half a count */
    .diag =
#include "diag_defaults.inc"
    ,
    .current_loop = {
        .kp_V_per_A = 0.1e-3f * (2.0f * 3.14159265f * 500.0f),  /* L wc, wc = 500 Hz */
        .ki_V_per_As = 0.10f * (2.0f * 3.14159265f * 500.0f),   /* R wc */
        .ts_s = 50.0e-6f,
        .i_max_A = 20.0f,
        .vbat_min_V = 6.0f,
        .over_A = 2.0f,
        .over_unwind = 0.25f,
    },
    .cascade = {
        .kp_pos_radps_per_pct = 3.2f,
        .w_max_radps = 52.36f,  /* 500 rpm */
        .kp_spd_A_per_radps = 0.13f,
        .ki_spd_A_per_rad = 8.3f,
        .i_max_A = 20.0f,
        .ts_s = 0.5e-3f,
        .ff_enable = 0u,
    },
    .proposed = {
        .kp_A_per_pct = 3.0f,
        .ki_A_per_pct_s = 5.0f,
        .ki_min_A_per_pct_s = 0.0f,
        .band_rel = 0.05f,
        .band_floor_pct = 0.5f,
        .dwell_s = 0.2f,
        .ff_mode = EGRFW_FF_OFF,
        .i_max_A = 20.0f,
        .ts_s = 0.5e-3f,
        .ff_open = {.n = 0u},
        .ff_close = {.n = 0u},
    },
    .precision = {
        .hw = {
            .ts_s = 0.5e-3f,
            .fast_ts_s = 50.0e-6f,
            .i_max_A = 20.0f,
            .L_H = 1.0e-4f,
            .R_ohm = 0.1f,
        },
        .speed = {
            .v_filt = 0.8f,
            .stop_samples = 2u,        /* counts unchanged for 1 ms: stopped (or slower than 0.1 %/ms) */
        },
        .emf = {
            .filt = 0.15f,             /* ~0.3 ms */
            .speed_pct_s_per_V = 83.1f,  /* the default valve: max d%/dtheta / kt */
        },
        .approach = {
            .a_brake_pct_s2 = 8.0e4f,
            .ab_frac = 0.22f,
            .v_max_pct_s = 2000.0f,
            .a_far_gain = 4.0f,
            .e_knee_pct = 5.0f,
            .kv_A_per_pct_s = 0.03f,
            .coulomb_A = 0.8f,
            .blend_rel = 0.2f,
            .blend_pct_s = 1.0f,
            .kin_min = 0.1f,
        },
        .breakaway = {
            .open_A = 10.7f,
            .close_A = 10.7f,
            .ramp_A_per_s = 2000.0f,
            .margin_A = 0.3f,
            .margin_s = 2.0e-3f,
            .min_rel = 0.5f,
            .preload_max_rel = 2.0f,
        },
        .inertia = {
            .jk_A_per_pct_s2 = 3.3e-5f,  /* the default valve; the host tools set it from the valve file */
            .learn = 0.5f,
            .acc_v_pct_s = 300.0f,
            .i_net_min_A = 3.0f,
            .v_min_pct_s = 50.0f,
            .min_rel = 0.7f,
            .max_rel = 4.0f,
        },
        .lag = {
            .lag_s = 1.6e-3f,          /* sensor lag + half a position period + 0.35 ms margin */
            .learn = 0.5f,
            .off_s = 0.15e-3f,
            .max_rel = 2.0f,
            .n_min = 10u,
            .n_max = 200u,
        },
        .pulse = {
            .init_A = 0.5f,
            .min_A = -4.0f,
            .max_A = 10.0f,
            .up_A = 0.5f,
            .down_A = 0.3f,
            .k_init = 0.005f,
            .k_min = 1.0e-5f,
            .k_max = 10.0f,
            .moved_min_pct = 0.05f,
            .miss_k_rel = 0.4f,
            .secant_min_rel = 0.25f,
            .secant_max_rel = 4.0f,
            .w_min_ticks = 4u,
            .w_max_ticks = 60u,
            .misses_max = 4u,
        },
        .hold = {
            .e_move_pct = 0.8f,
            .hold_band_pct = 0.1f,
            .settle_band_rel = 2.5f,
            .far_pct = 0.1f,
            .round_pct = 1.0e-3f,
            .damping_rel = 2.0f,
            .settle_ticks = 8u,
        },
        .ff_open = {.n = 1u},
        .ff_close = {.n = 1u},
        .kin = {.n = 1u, .y = {1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f,
                               1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f,
                               1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f}},
        .adapt = {
            .rate = 0.2f,              /* per band: a few motion starts follow a change */
            .level_rate = 0.15f,       /* per direction: ~7 motion starts (a few minutes of driving) */
            .brk_lo_rel = 0.6f,
            .brk_hi_rel = 1.12f,       /* the drift bound: the default valve stops opening at x1.24 */
            .heal_rel = 1.05f,
            .spring_max_A = 0.5f,      /* within the hold's friction band */
            .jump_max_A = 8.0f,        /* the MOVE's step to the law's current (>= 10 A) is no breakaway */
            .sample_min_rel = 0.3f,
            .still_n = 20u,            /* 10 ms standing */
            .lag_n = 3u,               /* the counts show a breakaway ~1.5 ms late */
            .window_n = 4u,
        },
    },
    .etb = {  /* rusEFI's defaults (egrfw_etb_pid_cfg_default), 500 Hz = every 4th position task */
        .ts_s = 2.0e-3f,
        .divider = 4u,
        .kp_pct_per_pct = 1.0f,
        .ki_pct_per_pct_s = 10.0f,
        .kd_pct_s_per_pct = 0.05f,
        .offset_pct = 0.0f,
        .out_min_pct = -100.0f,
        .out_max_pct = 100.0f,
        .iterm_min_pct = -30.0f,
        .iterm_max_pct = 30.0f,
        .duty_max = 0.9f,
        .vbat_comp = 1u,
        .vbat_ref_V = 12.0f,
        .vbat_min_V = 6.0f,
        .vbat_max_V = 20.0f,
        .bias_x_pct = {0.0f, 14.285714f, 28.571429f, 42.857143f, 57.142857f, 71.428571f, 85.714286f, 100.0f},
        .autotune = 0u,
        .tune_target_pct = 50.0f,
        .tune_amp_pct = 20.0f,
        .tune_alpha = 0.05f,
        .tune_kp_per_ku = 0.35f,
        .tune_ki_per_ku_hz = 0.25f,
        .tune_kd_per_ku_s = 0.08f,
        .i_max_A = 20.0f,
        .R_ohm = 0.1f,
        .L_H = 1.0e-4f,
        .clamp_ts_s = 50.0e-6f,
        .clamp_gain = 0.5f,
    },
}
