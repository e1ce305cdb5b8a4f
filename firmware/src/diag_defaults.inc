/* The supervisor's defaults for the default valve (valves/default.toml) at a 20 kHz tick and
 * a 2 kHz position task: the initializer of an egrfw_diag_cfg_t, included where such an
 * object is defined (diag_defaults.c, and the controller's defaults ctrl_defaults.inc). */
{
    .pos = {
        .adc_min = 6u,                  /* the stroke reads 12..1012 */
        .adc_max = 1018u,
        .jump_counts = 25u,             /* 5000 %/s; the valve tops out near 1300 %/s at 16 V */
        .still_n = 10u,                 /* 5 ms */
        .stuck_pct = 1.0f,
        .pct_per_Vs_min = 28.0f,        /* 83.1 %/(V s) at the crank's smallest gain, sin 20 deg */
        .stuck_i_min_A = 1.0f,
        .range_deb = {1, 1, 3, -20},    /* inc, dec, fail_at, pass_at: 1.5 ms */
        .range_win = {200u, 10u, 1u},   /* window, fail, pass: 10 bad samples in 0.1 s */
        .stuck_deb = {1, 1, 2, -10},
        .jump_win = {200u, 1u, 0u},     /* one impossible jump */
    },
    .elec = {
        .r_ohm = 0.10f,
        .l_H = 1.0e-4f,
        .rl_tol = 0.5f,                 /* production +-20 % and the winding up to ~140 degC above its calibration (copper +0.39 %/K) */
        .band_A = 0.5f,
        .filt = 0.1f,                   /* ~0.5 ms */
        .open_expect_A = 3.0f,
        .open_max_A = 0.5f,
        .sat_duty = 0.95f,
        .short_min_A = 3.0f,
        .short_ratio = 3.0f,
        .frozen_V = 0.5f,
        .oc_A = 30.0f,                  /* 1.5 i_max; the controller keeps the true current far below */
        .emf_band_V = 0.5f,
        .frozen_n = 4u,                 /* 0.2 ms */
        .off_n = 100u,                  /* 5 ms: the current has decayed */
        .open_deb = {1, 1, 40, -40},    /* 2 ms */
        .open_sat_deb = {1, 1, 200, -20},  /* 10 ms */
        .short_deb = {1, 1, 40, -40},
        .sensor_deb = {1, 1, 100, -100},  /* 5 ms of residual (a valve creeping after a pulse fools it for ~1 ms); a frozen reading counts 25 times */
        .oc_deb = {1, 1, 10, -100},     /* 0.5 ms */
    },
    .off = {
        .tol_ohm = 0.05f,                /* elec's rl_tol r_ohm */
        .creep_V = 0.3f,                /* a valve at rest: 0; slipping below one count after a move: ~0.3 V at most */
        .max_V = 2.0f,                  /* an offset up to i_max */
        .ref_filt = 0.002f,             /* 0.25 s: the winding's R drifts slower */
        .ref_n = 2u,                    /* 1 ms */
        .judge_n = 10u,                 /* 5 ms, as pos.still_n */
        .deb = {1, 1, 16, -16},         /* 8 ms: a valve starting to move shows a count by then (1 ms lag) */
    },
    .supply = {
        .under_V = 5.0f,                /* an ISO 16750-2 level-2 crank (6.5 V +-1 V for 10 s) keeps control */
        .under_resume_V = 5.5f,         /* the valve must run from 9 V and holds down to 5.5 V (a stall takes 55 A there) */
        .over_V = 16.8f,                /* ... to 16 V; a jump start (24 V) suspends */
        .over_resume_V = 16.2f,
        .perf_min_V = 10.0f,
        .suppress_V = 7.0f,
        .resume_n = 20u,                /* 10 ms */
        .suppress_n = 4000u,            /* 2 s */
        .powerup_n = 4000u,
        .low_deb = {1, 1, 24000, -20},  /* 12 s: longer than any ISO 16750-2 starting profile */
        .high_deb = {1, 1, 2000, -20},  /* 1 s */
    },
    .winding = {
        .r_ohm = 0.10f,
        .rth_K_per_W = 5.0f,
        .tau_s = 60.0f,
        .t_amb_C = 120.0f,              /* next to the exhaust */
        .t_derate_C = 160.0f,
        .t_trip_C = 180.0f,             /* insulation class H */
        .i_floor_A = 8.0f,              /* holds 152 degC; 11 A would hold 180 */
    },
    .bridge = {
        .r_ohm = 0.02f,                 /* two 10 mohm switches */
        .rth_K_per_W = 20.0f,
        .tau_s = 10.0f,
        .t_amb_C = 120.0f,
        .t_derate_C = 150.0f,
        .t_trip_C = 165.0f,
        .i_floor_A = 8.0f,
    },
    .dev = {
        .err_pct = 5.0f,
        .progress_pct = 0.5f,
        .step_pct = 0.5f,
        .move_n_per_pct = 4.0f,         /* 2 ms per % of the step */
        .move_n = 400u,                 /* 0.2 s */
        .progress_n = 400u,
        .deb = {1, 1, 400, -40},        /* 0.2 s without progress */
    },
    .jam = {
        .i_frac = 0.9f,
        .back_frac = 0.5f,
        .move_counts = 3u,
        .stall_n = 100u,                /* 50 ms at the limit without motion */
        .back_n = 40u,
        .push_n = 100u,
        .retries = 3u,                  /* the jam is declared about 0.26 s into the stall */
    },
    .stick = {
        .brk_nom_A = 10.7f,             /* the valve's calibrated breakaway */
        .warn_ratio = 1.5f,             /* production spread is +-30 % */
        .heal_ratio = 1.3f,
        .learn = 0.3f,
        .brk_min_A = 2.0f,
        .still_n = 20u,
        .lag_n = 2u,                    /* the 1 ms sensor lag */
    },
    .stop = {
        .closed_min = 6u,
        .closed_max = 40u,              /* the stop reads 12; soot or drift beyond 2.8 % fails the learn */
        .open_min = 980u,
        .open_max = 1018u,
        .still_n = 20u,
        .band_counts = 5u,
        .park_pct = 0.5f,
        .open_pct = 99.5f,
        .park_max_A = 2.0f,
        .hold_min_A = 1.0f,
        .learn = 0.2f,
    },
    .clean = {
        .low_pct = 0.0f,
        .high_pct = 100.0f,
        .dwell_n = 300u,                /* 0.15 s: a full stroke takes about as long */
        .strokes = 3u,
    },
    .dtc = {
        .confirm_cycles = 2u,
        .wir_off_cycles = 3u,
        .aging_cycles = 40u,
    },
    .internal_deb = {1, 1, 20, -20},    /* 1 ms of non-finite values */
    .setpoint_deb = {1, 1, 2000, -20},  /* 0.1 s of an invalid setpoint */
}
