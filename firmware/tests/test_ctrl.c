#include "test_util.h"
#include "egrfw/egrfw.h"
#include <egrfw/dtc_table.h>



#define CT(f) EGRFW_BAD(egrfw_ctrl_cfg_t, f)

static egrfw_ctrl_cfg_t cfg;  /* the instance keeps a pointer to its config */
static egrfw_ctrl_cfg_t cfg_quiet;

/* These tests feed no current for the duty (no motor): the defaults with the supervisor's
 * open-load and current-sensor tests off (test_ctrl_diag.c runs the whole supervisor against a motor model). */
static void quiet(egrfw_ctrl_cfg_t *k)
{
    egrfw_ctrl_cfg_default(k);
    k->diag.elec.open_deb.fail_at = 32767;
    k->diag.elec.open_sat_deb.fail_at = 32767;
    k->diag.elec.sensor_deb.fail_at = 32767;
    k->diag.off.deb.fail_at = 32767;  /* the stub plant reads no current */
    k->diag.elec.frozen_V = 1.0e30f;  /* no frozen-reading evidence either */
}

static void init_default(egrfw_ctrl_t *c)
{
    quiet(&cfg_quiet);
    assert_int_equal(egrfw_ctrl_init(c, &cfg_quiet), EGRFW_OK);
}

static int32_t init_ctrl(const void *c)
{
    static egrfw_ctrl_t k;
    return egrfw_ctrl_init(&k, (const egrfw_ctrl_cfg_t *)c);
}

/* the top level's own fields, each named; the blocks' failures named inside egrfw_ctrl_cfg_t */
static void test_init_validation(void **state)
{
    const t_bound_t rows[] = {
        {offsetof(egrfw_ctrl_cfg_t, mode), 0.0f, (float)(EGRFW_MODE_COUNT - 1), T_U8, 0, 0},
        {offsetof(egrfw_ctrl_cfg_t, setpoint_min_pct), -10.0f, 100.0f, T_HI_OPEN, 0, CT(setpoint_max_pct)},
        {offsetof(egrfw_ctrl_cfg_t, setpoint_max_pct), 0.0f, 110.0f, T_LO_OPEN, CT(setpoint_max_pct), 0},
        {offsetof(egrfw_ctrl_cfg_t, diag_phase), 1.0f, 9.0f, T_U8, 0, 0},
        {offsetof(egrfw_ctrl_cfg_t, i_range_A), 20.0f, 1000.0f, T_LO_OPEN, 0, 0},
        {offsetof(egrfw_ctrl_cfg_t, vbat_range_V), 16.8f, 100.0f, 0, 0, 0},
        {offsetof(egrfw_ctrl_cfg_t, open_hold_A), 0.0f, 20.0f, 0, 0, 0},
        {offsetof(egrfw_ctrl_cfg_t, stop_band_pct), 0.0f, 1.0f, 0, 0, 0},
    };
    egrfw_ctrl_t c;
    (void)state;
    t_bounds(init_ctrl, &egrfw_ctrl_defaults, sizeof egrfw_ctrl_defaults, rows, sizeof rows / sizeof rows[0], 0);
    egrfw_ctrl_cfg_default(&cfg);
    cfg.pos_divider = 0u;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(pos_divider));
    cfg.pos_divider = 20u;  /* 1 kHz but controllers configured for 2 kHz */
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(cascade.ts_s));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.adc_at_100pct = cfg.adc_at_0pct;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(adc_at_100pct));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.diag.pos.adc_min = 1000u;
    cfg.diag.pos.adc_max = 1000u;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(diag.pos.adc_max));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.current_loop.ts_s = 0.0f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(current_loop.ts_s));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.cascade.w_max_radps = 0.0f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(cascade.w_max_radps));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.proposed.band_rel = -1.0f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(proposed.band_rel));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.precision.hold.hold_band_pct = 2.0f;  /* not below e_move_pct */
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(precision.hold.hold_band_pct));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.precision.hw.ts_s = 1.0e-3f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(precision.hw.ts_s));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.proposed.ts_s = 0.4e-3f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(proposed.ts_s));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.precision.hw.fast_ts_s = 0.1e-3f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(precision.hw.fast_ts_s));
    /* periods match within 1e-3 relative */
    egrfw_ctrl_cfg_default(&cfg);
    cfg.proposed.ts_s = 0.5e-3f * 1.0009f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    cfg.proposed.ts_s = 0.5e-3f * 1.0011f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(proposed.ts_s));
}

/* the cascade reads the proposed block's opening table when its feed-forward is on: checked then */
static void test_init_checks_the_cascade_table(void **state)
{
    egrfw_ctrl_t c;
    (void)state;
    egrfw_ctrl_cfg_default(&cfg);
    cfg.proposed.ff_open.n = 255u;  /* proposed's ff_mode 0: the proposed block does not read it */
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    cfg.cascade.ff_enable = 1u;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(proposed.ff_open.n));
    cfg.proposed.ff_open.n = 1u;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
}

/* Steps up to and including the next tick that reads the position. */
static void step_until_read(egrfw_ctrl_t *c, const egrfw_inputs_t *in, egrfw_outputs_t *out)
{
    int k;
    for (k = 0; k < 256 && !egrfw_ctrl_reads_position(c); k++) {
        egrfw_ctrl_step(c, in, out);
    }
    assert_true(egrfw_ctrl_reads_position(c));
    egrfw_ctrl_step(c, in, out);
}

static void test_adc_scaling(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    int k;
    (void)state;
    init_default(&c);
    assert_true(egrfw_ctrl_reads_position(&c));
    egrfw_ctrl_step(&c, &in, &out);
    ASSERT_NEAR(c.pos_pct, 50.0f, 1e-5f);
    /* read on the position task's ticks only: the next pos_divider - 1 ticks keep it */
    in.pos_adc = 12u;
    for (k = 1; k < (int)c.cfg->pos_divider; k++) {
        assert_false(egrfw_ctrl_reads_position(&c));
        egrfw_ctrl_step(&c, &in, &out);
        ASSERT_NEAR(c.pos_pct, 50.0f, 1e-5f);
    }
    assert_true(egrfw_ctrl_reads_position(&c));
    egrfw_ctrl_step(&c, &in, &out);
    ASSERT_NEAR(c.pos_pct, 0.0f, 1e-6f);
    in.pos_adc = 1012u;
    step_until_read(&c, &in, &out);
    ASSERT_NEAR(c.pos_pct, 100.0f, 1e-4f);
}

static void test_setpoint_clamping(void **state)
{
    egrfw_ctrl_t c;
    (void)state;
    init_default(&c);
    egrfw_ctrl_set_setpoint(&c, 42.0f);
    ASSERT_NEAR(c.setpoint_pct, 42.0f, 0.0f);
    assert_int_equal(c.flags & EGRFW_FLAG_SETPOINT_CLAMPED, 0);
    egrfw_ctrl_set_setpoint(&c, 150.0f);
    ASSERT_NEAR(c.setpoint_pct, 100.0f, 0.0f);
    assert_true(c.flags & EGRFW_FLAG_SETPOINT_CLAMPED);
    egrfw_ctrl_clear_flags(&c, EGRFW_FLAG_SETPOINT_CLAMPED);
    assert_int_equal(c.flags & EGRFW_FLAG_SETPOINT_CLAMPED, 0);
    egrfw_ctrl_set_setpoint(&c, -5.0f);
    ASSERT_NEAR(c.setpoint_pct, 0.0f, 0.0f);
    assert_true(c.flags & EGRFW_FLAG_SETPOINT_CLAMPED);
}

static void test_setpoint_nan_keeps_previous(void **state)
{
    egrfw_ctrl_t c;
    (void)state;
    init_default(&c);
    egrfw_ctrl_set_setpoint(&c, 33.0f);
    assert_int_equal(c.flags & EGRFW_FLAG_SETPOINT_INVALID, 0);
    egrfw_ctrl_set_setpoint(&c, t_nanf());
    ASSERT_NEAR(c.setpoint_pct, 33.0f, 0.0f);
    assert_true(c.flags & EGRFW_FLAG_SETPOINT_INVALID);
    egrfw_ctrl_clear_flags(&c, EGRFW_FLAG_SETPOINT_INVALID);
    egrfw_ctrl_set_setpoint(&c, t_inff());
    ASSERT_NEAR(c.setpoint_pct, 33.0f, 0.0f);
    assert_true(c.flags & EGRFW_FLAG_SETPOINT_INVALID);
}

static void test_sensor_fault_latched(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    uint16_t bad[2] = {1023u, 0u};
    int b;
    int k;
    (void)state;
    for (b = 0; b < 2; b++) {
        init_default(&c);
        egrfw_ctrl_set_setpoint(&c, 80.0f);
        in.pos_adc = 512u;
        egrfw_ctrl_step(&c, &in, &out);
        assert_int_equal(out.enable, 1);
        assert_true(out.duty > 0.0f);
        in.pos_adc = bad[b];
        step_until_read(&c, &in, &out); /* the reading is not used; the supervisor debounces it */
        for (k = 0; k < 40; k++) {
            egrfw_ctrl_step(&c, &in, &out);
        }
        ASSERT_NEAR(out.duty, 0.0f, 0.0f);
        assert_int_equal(out.enable, 0);
        assert_true(c.flags & EGRFW_FLAG_POS_SENSOR_FAULT);
        /* latched: valid readings do not release it, clear_flags neither */
        in.pos_adc = 512u;
        egrfw_ctrl_clear_flags(&c, 0xFFFFFFFFu);
        egrfw_ctrl_step(&c, &in, &out);
        ASSERT_NEAR(out.duty, 0.0f, 0.0f);
        assert_int_equal(out.enable, 0);
        assert_true(c.flags & EGRFW_FLAG_POS_SENSOR_FAULT);
        /* only reset clears it */
        egrfw_ctrl_reset(&c);
        assert_int_equal(c.flags & EGRFW_FLAG_POS_SENSOR_FAULT, 0);
        egrfw_ctrl_set_setpoint(&c, 80.0f);
        egrfw_ctrl_step(&c, &in, &out);
        assert_int_equal(out.enable, 1);
    }
}

static void test_nan_current_vbat_safe_state(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    (void)state;
    init_default(&c);
    egrfw_ctrl_set_setpoint(&c, 80.0f);
    in.current_A = t_nanf();
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 0);
    ASSERT_NEAR(out.duty, 0.0f, 0.0f);
    assert_true(c.flags & EGRFW_FLAG_CURRENT_INVALID);
    assert_true(c.flags & EGRFW_FLAG_SAFE_STATE);
    in.current_A = 0.0f;
    in.vbat_V = t_nanf();
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 0);
    assert_true(c.flags & EGRFW_FLAG_VBAT_INVALID);
    /* recovers when the measurements are valid again (not latched) */
    in.vbat_V = 12.0f;
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 1);
    assert_int_equal(c.flags & EGRFW_FLAG_SAFE_STATE, 0);
}

static void test_position_task_divider(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(412u); /* 40 % */
    egrfw_outputs_t out;
    uint32_t k;
    float last = 0.0f;
    (void)state;
    init_default(&c);
    egrfw_ctrl_set_setpoint(&c, 43.0f); /* e = 3 % > band 2.15 %: integrator runs, i_ref changes every run */
    for (k = 1u; k <= 100u; k++) {
        egrfw_ctrl_step(&c, &in, &out);
        assert_int_equal(c.pos_task_count, (k + 9u) / 10u);
        if ((k - 1u) % 10u == 0u) {
            assert_true(c.i_ref_pos_A != last);
            /* fresh i_ref used by the current loop in the same tick */
            ASSERT_NEAR(c.tlm.current_ref_A, c.prop.i_ref, 0.0f);
        } else {
            ASSERT_NEAR(c.i_ref_pos_A, last, 0.0f);
        }
        last = c.i_ref_pos_A;
    }
    assert_int_equal(c.tick, 100);
    /* 10 position runs: i_ref = 3*3 + 10*(5*3*0.5e-3) */
    ASSERT_NEAR(c.tlm.current_ref_A, 9.075f, 1e-4f);
}

static void test_current_mode(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    (void)state;
    init_default(&c);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_CURRENT), EGRFW_OK);
    egrfw_ctrl_set_current_ref(&c, 5.0f);
    egrfw_ctrl_step(&c, &in, &out);
    ASSERT_NEAR(c.tlm.current_ref_A, 5.0f, 0.0f);
    assert_int_equal(c.pos_task_count, 0);
    assert_true(out.duty > 0.0f);
    egrfw_ctrl_set_current_ref(&c, t_nanf());
    assert_true(c.flags & EGRFW_FLAG_CURRENT_REF_INVALID);
    ASSERT_NEAR(c.i_ref_ext_A, 5.0f, 0.0f);
    egrfw_ctrl_set_current_ref(&c, -50.0f);
    assert_true(c.flags & EGRFW_FLAG_CURRENT_REF_CLAMPED);
    ASSERT_NEAR(c.i_ref_ext_A, -20.0f, 0.0f);
    assert_int_equal(egrfw_ctrl_set_mode(&c, 7u), EGRFW_ERR_MODE);
    /* mode OFF: bridge disabled */
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_OFF), EGRFW_OK);
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 0);
    ASSERT_NEAR(out.duty, 0.0f, 0.0f);
}

static void test_conventional_needs_speed(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(412u);
    egrfw_outputs_t out;
    (void)state;
    init_default(&c);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_CONVENTIONAL), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&c, 50.0f);
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 1);
    /* e = 10 %: w_ref = 32 rad/s, i_ref = 0.13*32 + 8.3*32*0.5e-3 */
    ASSERT_NEAR(c.cas.w_ref_radps, 32.0f, 1e-3f);
    ASSERT_NEAR(c.tlm.current_ref_A, 0.13f * 32.0f + 8.3f * 32.0f * 0.5e-3f, 1e-3f);
    in.speed_valid = 0u;
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 0);
    assert_true(c.flags & EGRFW_FLAG_SPEED_INVALID);
}

static void test_telemetry_proposed(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u); /* 50 % */
    egrfw_outputs_t out;
    int k;
    (void)state;
    init_default(&c);
    egrfw_ctrl_set_setpoint(&c, 51.0f); /* in band (2.55 %) */
    for (k = 0; k < 10 * 400; k++) {
        egrfw_ctrl_step(&c, &in, &out);
    }
    assert_int_equal(c.tlm.in_band, 1);
    ASSERT_NEAR(c.tlm.ki_eff, 0.0f, 0.0f);
    assert_int_equal(c.mode, EGRFW_MODE_PROPOSED);
    ASSERT_NEAR(c.duty, out.duty, 0.0f);
}

/* what a step publishes: the setpoint, the position read, the current loop's reference, the
 * duty written and the flags every tick; the position task's channels at its rate */
static void test_telemetry_channels(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(412u);  /* 40 % */
    egrfw_outputs_t out;
    const egrfw_telemetry_t *t;
    (void)state;
    init_default(&c);
    t = egrfw_ctrl_telemetry(&c);
    assert_int_equal(t->mode, EGRFW_MODE_PROPOSED);
    assert_int_equal(t->enable, 0u);
    ASSERT_NEAR(t->ki_eff, 5.0f, 0.0f);
    egrfw_ctrl_set_setpoint(&c, 43.0f);
    ASSERT_NEAR(t->setpoint_fw_pct, 43.0f, 0.0f);
    egrfw_ctrl_step(&c, &in, &out);
    ASSERT_NEAR(t->pos_fw_pct, 40.0f, 1e-5f);
    ASSERT_NEAR(t->duty, out.duty, 0.0f);
    assert_int_equal(t->enable, 1u);
    ASSERT_NEAR(t->i_ref_pos_A, c.i_ref_pos_A, 0.0f);
    ASSERT_NEAR(t->current_ref_A, c.i_ref_pos_A, 0.0f);
    ASSERT_NEAR(t->ff_A, 0.0f, 0.0f);  /* the default proposed config has no feed-forward */
    assert_int_equal(t->in_band, 0u);
    /* a bad sample: bridge off, reference 0, the flag set; the position loop keeps its state */
    in.current_A = t_nanf();
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(t->enable, 0u);
    ASSERT_NEAR(t->duty, 0.0f, 0.0f);
    ASSERT_NEAR(t->current_ref_A, 0.0f, 0.0f);
    ASSERT_NEAR(t->i_ref_pos_A, c.i_ref_pos_A, 0.0f);
    assert_true(t->flags & EGRFW_FLAG_SAFE_STATE);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_PRECISION), EGRFW_OK);
    assert_int_equal(t->mode, EGRFW_MODE_PRECISION);
}

/* precision through the top level: its phase and learned values in the telemetry, the back-EMF
 * fed into the current loop while it moves, a pulse bypassing the current loop */
static void test_precision_mode(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);  /* 50 % */
    egrfw_outputs_t out;
    const egrfw_telemetry_t *t;
    int k;
    uint8_t pulsed = 0u;
    (void)state;
    quiet(&cfg);
    cfg.mode = EGRFW_MODE_PRECISION;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    t = egrfw_ctrl_telemetry(&c);
    ASSERT_NEAR(t->prec_brk_open_A, cfg.precision.breakaway.open_A, 0.0f);
    ASSERT_NEAR(t->prec_lag_s, cfg.precision.lag.lag_s, 0.0f);
    ASSERT_NEAR(t->prec_jk_A_per_pct_s2, cfg.precision.inertia.jk_A_per_pct_s2, 0.0f);
    ASSERT_NEAR(t->prec_pulse_open_A, cfg.precision.pulse.init_A, 0.0f);
    ASSERT_NEAR(t->prec_pulse_close_A, cfg.precision.pulse.init_A, 0.0f);
    ASSERT_NEAR(t->prec_brk_close_A, cfg.precision.breakaway.close_A, 0.0f);
    egrfw_ctrl_set_setpoint(&c, 80.0f);
    for (k = 0; k < 200; k++) {
        egrfw_ctrl_step(&c, &in, &out);  /* stuck at 50 %: MOVE, preloaded, EMF observer on */
    }
    assert_int_equal(t->prec_phase, EGRFW_PREC_MOVE);
    assert_true(egrfw_precision_emf_running(&c.prec));
    assert_true(t->current_ref_A > 0.0f);
    ASSERT_NEAR(t->ff_A, egrfw_precision_ff(&c.prec), 0.0f);
    egrfw_ctrl_set_setpoint(&c, 50.3f);  /* a small error: a pulse */
    for (k = 0; k < 400; k++) {
        egrfw_ctrl_step(&c, &in, &out);
        if (egrfw_prec_gen_running(&c.prec.gen)) {
            pulsed = 1u;
            assert_true(out.duty > -1.0f && out.duty <= 1.0f);
        }
    }
    assert_true(pulsed);
    assert_true(t->prec_pulses > 0u);
    egrfw_ctrl_set_setpoint(&c, 50.0f);
    for (k = 0; k < 400; k++) {
        egrfw_ctrl_step(&c, &in, &out);
    }
    assert_int_equal(t->prec_phase, EGRFW_PREC_HOLD);
    assert_int_equal(t->in_band, 1u);
}

/* etb_pid as a mode: its timing checked against the position task's; its PID every 4th
 * position task (500 Hz), its duty through the current clamp every tick: on a stalled
 * motor (RL at 20 kHz) the true current stays within i_max + 10 %; its telemetry; safe state */
static void test_etb_pid_mode(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);  /* 50 % */
    egrfw_outputs_t out;
    const egrfw_telemetry_t *t;
    float i = 0.0f, peak = 0.0f, last = 0.0f;
    int k, changes = 0, limited = 0;
    (void)state;
    egrfw_ctrl_cfg_default(&cfg);
    cfg.etb.ts_s = 1.0e-3f;  /* not 4 position tasks */
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(etb.ts_s));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.etb.clamp_ts_s = 0.5e-3f;  /* not the tick */
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(etb.clamp_ts_s));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.etb.kp_pct_per_pct = -1.0f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(etb.kp_pct_per_pct));
    egrfw_ctrl_cfg_default(&cfg);
    cfg.mode = EGRFW_MODE_ETB_PID;
    cfg.etb.kp_pct_per_pct = 50.0f;
    cfg.etb.bias_duty_pct[3] = 4.0f;
    cfg.etb.bias_duty_pct[4] = 4.0f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    t = egrfw_ctrl_telemetry(&c);
    assert_int_equal(t->mode, EGRFW_MODE_ETB_PID);
    egrfw_ctrl_set_setpoint(&c, 51.0f);
    for (k = 0; k < 4000; k++) {  /* 0.2 s, stuck at 50 % */
        int j;
        in.current_A = i;
        egrfw_ctrl_step(&c, &in, &out);
        assert_int_equal(out.enable, 1u);
        for (j = 0; j < 10; j++) {
            i += 5.0e-6f * (out.duty * 12.0f - 0.1f * i) / 1.0e-4f;
        }
        peak = fmaxf(peak, fabsf(i));
        if (k > 0 && c.etb.duty != last) {
            changes++;
            assert_int_equal(k % 40, 0);  /* 500 Hz */
        }
        last = c.etb.duty;
        limited += t->etb_limiting;
        assert_int_equal(t->etb_limiting, c.etb.limiting);  /* in every tick, not only the PID's */
        ASSERT_NEAR(out.duty, c.etb.duty_out, 0.0f);
    }
    assert_true(changes > 0);
    assert_true(peak <= 1.1f * cfg.etb.i_max_A);
    ASSERT_NEAR(i, cfg.etb.i_max_A, 0.3f);
    assert_true(limited > 3000);
    ASSERT_NEAR(t->duty, out.duty, 0.0f);
    ASSERT_NEAR(t->current_ref_A, 0.0f, 0.0f);  /* no current loop */
    ASSERT_NEAR(t->etb_bias_pct, 4.0f, 1e-5f);
    assert_true(t->etb_iterm_pct > 0.0f);
    in.vbat_V = 0.0f / 0.0f;  /* a bad sample: bridge off, the PID keeps its state */
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 0u);
    assert_true(c.etb.iterm_pct > 0.0f);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_OFF), EGRFW_OK);  /* off: the PID starts afresh */
    egrfw_ctrl_step(&c, &in, &out);
    ASSERT_NEAR(c.etb.iterm_pct, 0.0f, 0.0f);
    ASSERT_NEAR(t->etb_iterm_pct, 0.0f, 0.0f);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_ETB_PID), EGRFW_OK);
    egrfw_ctrl_reset(&c);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_PROPOSED), EGRFW_OK);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_ETB_PID), EGRFW_OK);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_COUNT), EGRFW_ERR_MODE);
}

/* learned values survive a safe-state tick and a mode change, are saved and restored, forgotten */
static void test_learned_values_and_nvm(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(12u);  /* 0 % */
    egrfw_outputs_t out;
    egrfw_nvm_t nvm;
    egrfw_nvm_t bad;
    float learned;
    int k;
    (void)state;
    quiet(&cfg);
    cfg.mode = EGRFW_MODE_PRECISION;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&c, 50.0f);
    for (k = 0; k < 60; k++) {
        egrfw_ctrl_step(&c, &in, &out);  /* stuck: the preload ramps */
    }
    in.pos_adc = 15u;  /* moved */
    for (k = 0; k < 10; k++) {
        egrfw_ctrl_step(&c, &in, &out);
    }
    learned = egrfw_prec_brk_A(&c.prec.brk, EGRFW_DIR_OPEN);
    assert_true(learned != cfg.precision.breakaway.open_A);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->prec_brk_open_A, learned, 0.0f);
    in.vbat_V = t_nanf();  /* one safe-state tick */
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 0u);
    ASSERT_NEAR(egrfw_prec_brk_A(&c.prec.brk, EGRFW_DIR_OPEN), learned, 0.0f);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_PROPOSED), EGRFW_OK);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_PRECISION), EGRFW_OK);
    egrfw_ctrl_reset(&c);
    ASSERT_NEAR(egrfw_prec_brk_A(&c.prec.brk, EGRFW_DIR_OPEN), learned, 0.0f);
    egrfw_ctrl_save(&c, &nvm);
    ASSERT_NEAR(nvm.precision.breakaway.open_A, learned, 0.0f);
    egrfw_ctrl_forget(&c);
    ASSERT_NEAR(egrfw_prec_brk_A(&c.prec.brk, EGRFW_DIR_OPEN), cfg.precision.breakaway.open_A, 0.0f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->prec_brk_open_A, cfg.precision.breakaway.open_A, 0.0f);
    assert_int_equal(egrfw_ctrl_restore(&c, &nvm), EGRFW_OK);
    ASSERT_NEAR(egrfw_prec_brk_A(&c.prec.brk, EGRFW_DIR_OPEN), learned, 0.0f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->prec_brk_open_A, learned, 0.0f);
    bad = nvm;
    bad.precision.lag.lag_s = t_inff();
    assert_int_equal(egrfw_ctrl_restore(&c, &bad), EGRFW_BAD(egrfw_nvm_t, precision.lag.lag_s));
}

/* the adaptation's learned values survive a power cycle (save, a fresh init, restore); a
 * corrupted value is refused with its field, nothing of that part taken; at its drift bound
 * the sticking monitor is told */
static void test_adaptation_power_cycle(void **state)
{
    egrfw_ctrl_t c;
    egrfw_ctrl_t after;
    egrfw_inputs_t in = t_still_at(412u);
    egrfw_outputs_t out;
    egrfw_nvm_t nvm;
    egrfw_nvm_t again;
    egrfw_nvm_t bad;
    float o;
    int k;
    (void)state;
    quiet(&cfg);
    cfg.mode = EGRFW_MODE_PRECISION;
    o = cfg.precision.breakaway.open_A;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_save(&c, &nvm);
    ASSERT_NEAR(nvm.precision.adapt.brk_A[0][1], cfg.precision.breakaway.open_A, 0.0f);
    nvm.precision.adapt.brk_A[0][1] = 1.1f * cfg.precision.breakaway.open_A;
    nvm.precision.adapt.brk_A[1][1] = 0.9f * cfg.precision.breakaway.close_A;
    nvm.precision.adapt.level_A[EGRFW_DIR_OPEN] = 1.1f * cfg.precision.breakaway.open_A;
    assert_int_equal(egrfw_ctrl_restore(&c, &nvm), EGRFW_OK);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->prec_adapt_open_A, 1.1f * cfg.precision.breakaway.open_A, 0.0f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->prec_adapt_close_A, cfg.precision.breakaway.close_A, 0.0f);
    egrfw_ctrl_save(&c, &nvm);
    /* power cycle: a fresh controller starts from the calibration, the NVM brings it back */
    assert_int_equal(egrfw_ctrl_init(&after, &cfg), EGRFW_OK);
    ASSERT_NEAR(after.prec.adapt.learned.brk_A[0][1], o, 0.0f);
    assert_int_equal(egrfw_ctrl_restore(&after, &nvm), EGRFW_OK);
    egrfw_ctrl_save(&after, &again);
    assert_memory_equal(&again.precision.adapt, &nvm.precision.adapt, sizeof nvm.precision.adapt);
    /* the spring correction of band 1 (25..50 %): ((1.1 - 1) o - (0.9 - 1) c) / 2, bounded */
    ASSERT_NEAR(egrfw_prec_adapt_spring(&after.prec.adapt, 1u),
                fminf(0.5f * (0.1f * o + 0.1f * cfg.precision.breakaway.close_A),
                           cfg.precision.adapt.spring_max_A), 1e-5f);
    bad = nvm;
    bad.precision.adapt.brk_A[1][2] = t_nanf();
    assert_int_equal(egrfw_ctrl_restore(&after, &bad),
                     (int32_t)(1u + offsetof(egrfw_nvm_t, precision.adapt.brk_A) + (EGRFW_ADAPT_BANDS + 2u) * sizeof(float)));
    bad.precision.adapt.brk_A[1][2] = cfg.precision.breakaway.close_A;
    bad.precision.adapt.brk_A[0][0] = 2.0f * o;  /* beyond the bound: no value the learner reaches */
    bad.precision.adapt.brk_A[0][1] = o;
    assert_int_equal(egrfw_ctrl_restore(&after, &bad), EGRFW_BAD(egrfw_nvm_t, precision.adapt.brk_A));
    ASSERT_NEAR(after.prec.adapt.learned.brk_A[0][1], 1.1f * o, 0.0f);  /* kept */
    /* both levels at the drift bound: the sticking monitor's input */
    bad.precision.adapt.brk_A[0][0] = o;
    bad.precision.adapt.level_A[EGRFW_DIR_OPEN] = cfg.precision.adapt.brk_hi_rel * o;
    bad.precision.adapt.level_A[EGRFW_DIR_CLOSE] = cfg.precision.adapt.brk_hi_rel * cfg.precision.breakaway.close_A;
    assert_int_equal(egrfw_ctrl_restore(&after, &bad), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&after, 50.0f);
    assert_int_equal(after.diag.stick.drift, 0u);
    for (k = 0; k < 20; k++) {
        egrfw_ctrl_step(&after, &in, &out);
    }
    assert_int_equal(after.diag.stick.drift, 1u);
    assert_int_equal(egrfw_precision_drift(&after.prec), 1u);
}

/* the conventional cascade's spring feed-forward: the proposed block's opening table */
static void test_conventional_feedforward(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(412u);
    egrfw_outputs_t out;
    (void)state;
    egrfw_ctrl_cfg_default(&cfg);
    cfg.mode = EGRFW_MODE_CONVENTIONAL;
    cfg.cascade.ff_enable = 1u;
    cfg.proposed.ff_open.n = 2u;
    cfg.proposed.ff_open.x[1] = 100.0f;
    cfg.proposed.ff_open.y[0] = 2.0f;
    cfg.proposed.ff_open.y[1] = 6.0f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&c, 40.0f);  /* at the target: the feed-forward alone */
    egrfw_ctrl_step(&c, &in, &out);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ff_A, 3.6f, 1e-5f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->i_ref_pos_A, 3.6f, 1e-5f);
}

/* clear_flags clears the event flags */
static void test_clear_flags(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    (void)state;
    init_default(&c);
    in.speed_valid = 0u;
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_CONVENTIONAL), EGRFW_OK);
    egrfw_ctrl_step(&c, &in, &out);
    assert_true(c.flags & EGRFW_FLAG_SPEED_INVALID);
    in.speed_valid = 1u;
    egrfw_ctrl_clear_flags(&c, EGRFW_FLAG_SPEED_INVALID);
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(c.flags & EGRFW_FLAG_SPEED_INVALID, 0u);
}

static void run_n(egrfw_ctrl_t *c, const egrfw_inputs_t *in, egrfw_outputs_t *out, int n)
{
    for (int k = 0; k < n; k++) {
        egrfw_ctrl_step(c, in, out);
    }
}

/* reset from a dirty state: the state just after init (explicit values: init runs the same reset) */
static void test_reset_from_a_dirty_state(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    const egrfw_telemetry_t *t;
    (void)state;
    init_default(&c);
    t = egrfw_ctrl_telemetry(&c);
    egrfw_ctrl_set_setpoint(&c, 70.0f);
    egrfw_ctrl_set_current_ref(&c, 5.0f);
    run_n(&c, &in, &out, 200);
    assert_int_equal(out.enable, 1u);
    assert_true(t->i_ref_pos_A != 0.0f && t->duty != 0.0f && t->current_ref_A != 0.0f);
    egrfw_ctrl_set_setpoint(&c, 50.0f);  /* at the position: in the band */
    run_n(&c, &in, &out, 2000);
    assert_int_equal(t->in_band, 1u);
    egrfw_ctrl_set_setpoint(&c, t_nanf());
    egrfw_ctrl_reset(&c);
    ASSERT_NEAR(c.pos_pct, 0.0f, 0.0f);
    ASSERT_NEAR(c.setpoint_pct, 0.0f, 0.0f);
    ASSERT_NEAR(c.i_ref_ext_A, 0.0f, 0.0f);
    ASSERT_NEAR(c.i_ref_pos_A, 0.0f, 0.0f);
    ASSERT_NEAR(c.ff_A, 0.0f, 0.0f);
    ASSERT_NEAR(c.duty, 0.0f, 0.0f);
    assert_int_equal(c.flags, 0u);
    assert_int_equal(c.enabled, 0u);
    assert_int_equal(c.suspended, 0u);
    assert_int_equal(c.sp_invalid, 0u);
    assert_int_equal(c.stop, EGRFW_STOP_NONE);
    ASSERT_NEAR(t->duty, 0.0f, 0.0f);
    assert_int_equal(t->enable, 0u);
    ASSERT_NEAR(t->current_ref_A, 0.0f, 0.0f);
    ASSERT_NEAR(t->i_ref_pos_A, 0.0f, 0.0f);
    ASSERT_NEAR(t->ff_A, 0.0f, 0.0f);
    assert_int_equal(t->in_band, 0u);
    ASSERT_NEAR(t->setpoint_fw_pct, 0.0f, 0.0f);
    ASSERT_NEAR(t->pos_fw_pct, 0.0f, 0.0f);
    assert_int_equal(t->dtc_confirmed, c.diag.confirmed);
    ASSERT_NEAR(t->t_winding_C, cfg_quiet.diag.winding.t_amb_C, 0.0f);
    ASSERT_NEAR(t->t_bridge_C, cfg_quiet.diag.bridge.t_amb_C, 0.0f);
    /* and it runs as after init: the supervisor's temperatures published every tick */
    egrfw_ctrl_set_current_ref(&c, 10.0f);
    in.current_A = 10.0f;
    run_n(&c, &in, &out, 2000);
    ASSERT_NEAR(t->t_bridge_C, c.diag.bridge.t_C, 0.0f);
    assert_true(t->t_bridge_C > cfg_quiet.diag.bridge.t_amb_C);
}

/* n ticks of the position controller's reference (and with_duty: plus the duty) */
static void trace_of(egrfw_ctrl_t *c, const egrfw_inputs_t *in, float *out_i, int n, int with_duty)
{
    egrfw_outputs_t out;
    for (int k = 0; k < n; k++) {
        egrfw_ctrl_step(c, in, &out);
        out_i[k] = egrfw_ctrl_telemetry(c)->i_ref_pos_A + (with_duty ? out.duty : 0.0f);
    }
}

static void trace(egrfw_ctrl_t *c, const egrfw_inputs_t *in, float *out_i, int n)
{
    trace_of(c, in, out_i, n, 1);
}

/* a mode change restarts the controllers: away and back, a controller runs as a fresh one */
static void test_mode_change_restarts_the_controllers(void **state)
{
    const uint8_t modes[3] = {EGRFW_MODE_PROPOSED, EGRFW_MODE_CONVENTIONAL, EGRFW_MODE_PRECISION};
    egrfw_inputs_t in = t_still_at(412u);  /* stuck at 40 % */
    const float sp = 41.0f;  /* 1 % short: the integrators wind (a large error saturates them) */
    float a[60], b[60];
    (void)state;
    for (int m = 0; m < 3; m++) {
        egrfw_ctrl_t c, fresh;
        egrfw_outputs_t out;
        quiet(&cfg);
        cfg.mode = modes[m];
        cfg.cascade.ff_enable = 1u;
        cfg.proposed.ff_open.n = 2u;
        cfg.proposed.ff_open.x[1] = 100.0f;
        cfg.proposed.ff_open.y[0] = 2.0f;
        cfg.proposed.ff_open.y[1] = 6.0f;
        assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
        assert_int_equal(egrfw_ctrl_init(&fresh, &cfg), EGRFW_OK);
        egrfw_ctrl_set_setpoint(&c, sp);
        run_n(&c, &in, &out, 300);  /* integrators wound up, precision in its move */
        assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_CURRENT), EGRFW_OK);
        ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->i_ref_pos_A, 0.0f, 0.0f);
        ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ff_A, 0.0f, 0.0f);
        ASSERT_NEAR(c.duty, 0.0f, 0.0f);
        egrfw_ctrl_forget(&c);  /* precision's learning apart */
        assert_int_equal(egrfw_ctrl_set_mode(&c, modes[m]), EGRFW_OK);
        egrfw_ctrl_set_setpoint(&fresh, sp);
        while (!egrfw_ctrl_reads_position(&c)) {
            egrfw_ctrl_step(&c, &in, &out);
        }
        trace(&c, &in, a, 60);
        trace(&fresh, &in, b, 60);
        for (int k = 0; k < 60; k++) {
            if (a[k] != b[k]) {
                print_error("mode %d tick %d: %g != %g\n", (int)modes[m], k, (double)a[k], (double)b[k]);
                fail();
            }
        }
    }
}

/* on the limits themselves: no clamping */
static void test_setpoint_and_current_ref_edges(void **state)
{
    egrfw_ctrl_t c;
    const float imax = egrfw_ctrl_defaults.current_loop.i_max_A;
    (void)state;
    init_default(&c);
    egrfw_ctrl_set_setpoint(&c, 100.0f);
    egrfw_ctrl_set_setpoint(&c, 0.0f);
    assert_int_equal(c.flags & EGRFW_FLAG_SETPOINT_CLAMPED, 0u);
    egrfw_ctrl_set_current_ref(&c, imax);
    ASSERT_NEAR(c.i_ref_ext_A, imax, 0.0f);
    egrfw_ctrl_set_current_ref(&c, -imax);
    ASSERT_NEAR(c.i_ref_ext_A, -imax, 0.0f);
    assert_int_equal(c.flags & EGRFW_FLAG_CURRENT_REF_CLAMPED, 0u);
    egrfw_ctrl_set_current_ref(&c, imax + 0.01f);
    assert_true(c.flags & EGRFW_FLAG_CURRENT_REF_CLAMPED);
}

/* 0 V is a plausible supply reading (a dead battery): suspension, not an invalid input */
static void test_zero_volts_is_plausible(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    (void)state;
    init_default(&c);
    in.vbat_V = 0.0f;
    run_n(&c, &in, &out, 2 * (int)c.cfg->pos_divider);  /* the supply is judged once a frame */
    assert_int_equal(c.flags & EGRFW_FLAG_VBAT_INVALID, 0u);
    assert_true(c.flags & EGRFW_FLAG_SUSPENDED);
    in.vbat_V = -0.01f;
    egrfw_ctrl_step(&c, &in, &out);
    assert_true(c.flags & EGRFW_FLAG_VBAT_INVALID);
}

/* OFF mode: the bridge off, a safe state only if an input is bad */
static void test_off_mode_safe_state_only_on_bad_input(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    (void)state;
    init_default(&c);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_OFF), EGRFW_OK);
    run_n(&c, &in, &out, 20);
    assert_int_equal(out.enable, 0u);
    assert_int_equal(c.flags & EGRFW_FLAG_SAFE_STATE, 0u);
    in.current_A = t_nanf();
    egrfw_ctrl_step(&c, &in, &out);
    assert_true(c.flags & EGRFW_FLAG_SAFE_STATE);
    /* a bad sample while running: the bridge off for that tick, the last duty 0 */
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_CURRENT), EGRFW_OK);
    egrfw_ctrl_set_current_ref(&c, 5.0f);
    in.current_A = 0.0f;
    run_n(&c, &in, &out, 20);
    assert_true(c.duty != 0.0f);
    in.current_A = t_nanf();
    out.duty = 0.7f;
    egrfw_ctrl_step(&c, &in, &out);
    assert_int_equal(out.enable, 0u);
    ASSERT_NEAR(out.duty, 0.0f, 0.0f);
    ASSERT_NEAR(c.duty, 0.0f, 0.0f);
}

/* a reading at the sensor's range limits is a position; one beyond is not taken */
static void test_position_at_the_sensor_range_edges(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    (void)state;
    init_default(&c);
    step_until_read(&c, &in, &out);
    in.pos_adc = c.cfg->diag.pos.adc_min;
    step_until_read(&c, &in, &out);
    ASSERT_NEAR(c.pos_pct, ((float)c.cfg->diag.pos.adc_min - 12.0f) * c.pct_per_count, 1e-5f);
    in.pos_adc = c.cfg->diag.pos.adc_max;
    step_until_read(&c, &in, &out);
    ASSERT_NEAR(c.pos_pct, ((float)c.cfg->diag.pos.adc_max - 12.0f) * c.pct_per_count, 1e-4f);
    in.pos_adc = (uint16_t)(c.cfg->diag.pos.adc_max + 1u);
    step_until_read(&c, &in, &out);
    ASSERT_NEAR(c.pos_pct, ((float)c.cfg->diag.pos.adc_max - 12.0f) * c.pct_per_count, 1e-4f);
}

/* suspension: no duty whatever the caller's struct held; on resume the current loop starts afresh */
static void test_suspension_and_resume(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    float first[10];
    int k, n = 0;
    (void)state;
    init_default(&c);
    assert_int_equal(egrfw_ctrl_set_mode(&c, EGRFW_MODE_CURRENT), EGRFW_OK);
    egrfw_ctrl_set_current_ref(&c, 5.0f);
    for (k = 0; k < 10; k++) {
        egrfw_ctrl_step(&c, &in, &out);
        first[k] = egrfw_current_loop_integ(&c.cl);
    }
    run_n(&c, &in, &out, 100);
    in.vbat_V = 3.0f;
    run_n(&c, &in, &out, 2 * (int)c.cfg->pos_divider);  /* the supply is judged once a frame */
    for (k = 0; k < 50; k++) {
        out.duty = 0.7f;
        out.enable = 1u;
        egrfw_ctrl_step(&c, &in, &out);
        assert_true(c.flags & EGRFW_FLAG_SUSPENDED);
        ASSERT_NEAR(out.duty, 0.0f, 0.0f);
        assert_int_equal(out.enable, 0u);
        ASSERT_NEAR(c.duty, 0.0f, 0.0f);  /* the last duty: 0 while off */
    }
    in.vbat_V = 12.0f;
    while ((c.flags & EGRFW_FLAG_SUSPENDED) != 0u || n == 0) {
        egrfw_ctrl_step(&c, &in, &out);
        n++;
        assert_true(n < 10000);
    }
    assert_true(out.enable);
    ASSERT_NEAR(egrfw_current_loop_integ(&c.cl), first[0], 0.0f);
    for (k = 1; k < 10; k++) {
        egrfw_ctrl_step(&c, &in, &out);
        ASSERT_NEAR(egrfw_current_loop_integ(&c.cl), first[k], 0.0f);
    }
}

/* the telemetry of the DTC memory follows a clear and a new operation cycle at once */
static void test_dtc_telemetry_follows_the_memory(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(0u);  /* the position signal low */
    egrfw_outputs_t out;
    const egrfw_telemetry_t *t;
    const uint32_t low = (uint32_t)1u << EGRFW_DTC_POS_LOW;
    (void)state;
    init_default(&c);
    t = egrfw_ctrl_telemetry(&c);
    run_n(&c, &in, &out, 200);
    assert_true(c.flags & EGRFW_FLAG_POS_SENSOR_FAULT);
    egrfw_ctrl_new_cycle(&c, 1u);
    assert_int_equal(c.flags & EGRFW_FLAG_POS_SENSOR_FAULT, 0u);
    run_n(&c, &in, &out, 200);  /* the second failed cycle confirms it */
    assert_true(c.diag.confirmed & low);
    assert_true(t->dtc_confirmed & low);
    egrfw_ctrl_clear_dtc(&c, EGRFW_DTC_POS_LOW);
    assert_int_equal(t->dtc_confirmed & low, 0u);
    run_n(&c, &in, &out, 200);
    egrfw_ctrl_new_cycle(&c, 1u);
    run_n(&c, &in, &out, 200);
    assert_true(t->dtc_confirmed & low);
    /* a memory restored from NVM shows at once */
    {
        egrfw_nvm_t nvm;
        egrfw_ctrl_t d;
        egrfw_ctrl_save(&c, &nvm);
        init_default(&d);
        assert_int_equal(egrfw_ctrl_restore(&d, &nvm), EGRFW_OK);
        assert_true(egrfw_ctrl_telemetry(&d)->dtc_confirmed & low);
        /* and a new cycle that ages it out shows at once too */
        nvm.diag.dtc.entry[EGRFW_DTC_POS_LOW].status = (uint8_t)(EGRFW_DTC_CDTC | EGRFW_DTC_TFSLC);
        nvm.diag.dtc.entry[EGRFW_DTC_POS_LOW].aging = (uint8_t)(cfg_quiet.diag.dtc.aging_cycles - 1u);
        nvm.diag.dtc.entry[EGRFW_DTC_POS_LOW].pass_cycles = 0u;
        assert_int_equal(egrfw_ctrl_restore(&d, &nvm), EGRFW_OK);
        egrfw_ctrl_new_cycle(&d, 1u);
        assert_int_equal(egrfw_ctrl_telemetry(&d)->dtc_confirmed & low, 0u);
    }
}

/* an erratic position sensor (jumps faster than the valve) is a position-sensor fault */
static void test_erratic_position_is_a_sensor_fault(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(500u);
    egrfw_outputs_t out;
    int k;
    (void)state;
    init_default(&c);
    for (k = 0; k < 400 && (c.flags & EGRFW_FLAG_POS_SENSOR_FAULT) == 0u; k++) {
        in.pos_adc = ((k / 10) % 2) ? 500u : 600u;
        egrfw_ctrl_step(&c, &in, &out);
    }
    assert_true(c.diag.latched & ((uint32_t)1u << EGRFW_DTC_POS_ERRATIC));
    assert_true(c.flags & EGRFW_FLAG_POS_SENSOR_FAULT);
}

/* the telemetry's feed-forward is the active controller's own */
static void test_feedforward_telemetry_is_the_controllers(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(512u);
    egrfw_outputs_t out;
    (void)state;
    quiet(&cfg);
    cfg.mode = EGRFW_MODE_PRECISION;
    cfg.precision.ff_open.n = 2u;
    cfg.precision.ff_open.x[1] = 100.0f;
    cfg.precision.ff_open.y[0] = 2.0f;
    cfg.precision.ff_open.y[1] = 6.0f;
    cfg.precision.ff_close = cfg.precision.ff_open;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&c, 60.0f);
    run_n(&c, &in, &out, 100);
    assert_true(egrfw_precision_ff(&c.prec) != 0.0f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ff_A, egrfw_precision_ff(&c.prec), 0.0f);
    quiet(&cfg);
    cfg.proposed.ff_mode = 1u;  /* the opening table */
    cfg.proposed.ff_open.n = 2u;
    cfg.proposed.ff_open.x[1] = 100.0f;
    cfg.proposed.ff_open.y[0] = 2.0f;
    cfg.proposed.ff_open.y[1] = 6.0f;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&c, 60.0f);
    run_n(&c, &in, &out, 100);
    assert_true(egrfw_proposed_ff(&c.prop) != 0.0f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ff_A, egrfw_proposed_ff(&c.prop), 0.0f);
    /* the cascade without its feed-forward: none */
    cfg.mode = EGRFW_MODE_CONVENTIONAL;
    cfg.cascade.ff_enable = 0u;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_set_setpoint(&c, 60.0f);
    run_n(&c, &in, &out, 100);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ff_A, 0.0f, 0.0f);
}

/* a setpoint on a stop (within stop_band_pct of it, or beyond) with the valve there holds
 * it: the learned stop when there is one; just beyond the band the controller runs */
static void test_end_stop_bands(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(20u);
    egrfw_outputs_t out;
    egrfw_nvm_t nvm;
    float sp;
    (void)state;
    init_default(&c);
    egrfw_ctrl_save(&c, &nvm);
    nvm.diag.stops.closed_adc = 20.0f;  /* learned 8 counts above the calibration's 12 */
    nvm.diag.stops.closed_valid = 1u;
    nvm.diag.stops.open_adc = 1000.0f;  /* 12 below the calibration's 1012 */
    nvm.diag.stops.open_valid = 1u;
    assert_int_equal(egrfw_ctrl_restore(&c, &nvm), EGRFW_OK);
    sp = (20.0f - 12.0f) * c.pct_per_count + c.cfg->stop_band_pct;
    egrfw_ctrl_set_setpoint(&c, sp);
    step_until_read(&c, &in, &out);
    assert_int_equal(c.stop, EGRFW_STOP_CLOSED);
    egrfw_ctrl_set_setpoint(&c, sp + 0.05f);
    step_until_read(&c, &in, &out);
    assert_int_equal(c.stop, EGRFW_STOP_NONE);
    in.pos_adc = 1000u;
    sp = (1000.0f - 12.0f) * c.pct_per_count - c.cfg->stop_band_pct;
    egrfw_ctrl_set_setpoint(&c, sp);
    step_until_read(&c, &in, &out);
    assert_int_equal(c.stop, EGRFW_STOP_OPEN);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->i_ref_pos_A, c.cfg->open_hold_A, 0.0f);
    ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ff_A, 0.0f, 0.0f);
    egrfw_ctrl_set_setpoint(&c, sp - 0.05f);
    step_until_read(&c, &in, &out);
    assert_int_equal(c.stop, EGRFW_STOP_NONE);
}

/* leaving an end stop, the controllers start afresh too (and hold no feed-forward on it);
 * the valve stays at the closed stop (a reading that jumped would be a sensor fault) */
static void test_end_stop_restarts_the_controllers(void **state)
{
    const uint8_t modes[3] = {EGRFW_MODE_PROPOSED, EGRFW_MODE_CONVENTIONAL, EGRFW_MODE_PRECISION};
    float a[60], b[60];
    (void)state;
    for (int m = 0; m < 3; m++) {
        egrfw_ctrl_t c, fresh;
        egrfw_outputs_t out;
        egrfw_inputs_t in = t_still_at(12u);
        quiet(&cfg);
        cfg.mode = modes[m];
        cfg.cascade.ff_enable = 1u;
        cfg.proposed.ff_mode = 1u;
        cfg.proposed.ff_open.n = 2u;
        cfg.proposed.ff_open.x[1] = 100.0f;
        cfg.proposed.ff_open.y[0] = 2.0f;
        cfg.proposed.ff_open.y[1] = 6.0f;
        assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
        assert_int_equal(egrfw_ctrl_init(&fresh, &cfg), EGRFW_OK);
        egrfw_ctrl_set_setpoint(&c, 1.0f);  /* 1 % above the stuck valve: the integrators wind */
        run_n(&c, &in, &out, 300);
        egrfw_ctrl_set_setpoint(&c, 0.0f);  /* on the closed stop, the valve there */
        step_until_read(&c, &in, &out);
        assert_int_equal(c.stop, EGRFW_STOP_CLOSED);
        ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->ff_A, 0.0f, 0.0f);
        ASSERT_NEAR(egrfw_ctrl_telemetry(&c)->i_ref_pos_A, 0.0f, 0.0f);
        egrfw_ctrl_forget(&c);
        egrfw_ctrl_set_setpoint(&c, 1.0f);
        while (!egrfw_ctrl_reads_position(&c)) {
            egrfw_ctrl_step(&c, &in, &out);
        }
        egrfw_ctrl_set_setpoint(&fresh, 1.0f);
        trace_of(&c, &in, a, 60, 0);  /* the current loop runs on through a stop */
        trace_of(&fresh, &in, b, 60, 0);
        for (int k = 0; k < 60; k++) {
            if (a[k] != b[k]) {
                print_error("mode %d tick %d: %g != %g\n", (int)modes[m], k, (double)a[k], (double)b[k]);
                fail();
            }
        }
    }
}

/* a reset in the middle of a frame publishes the DTC memory as it is */
static void test_reset_publishes_the_dtc_memory(void **state)
{
    egrfw_ctrl_t c;
    egrfw_inputs_t in = t_still_at(0u);
    egrfw_outputs_t out;
    const uint32_t low = (uint32_t)1u << EGRFW_DTC_POS_LOW;
    int k;
    (void)state;
    init_default(&c);
    run_n(&c, &in, &out, 200);
    egrfw_ctrl_new_cycle(&c, 1u);
    for (k = 0; k < 400 && (c.diag.confirmed & low) == 0u; k++) {
        egrfw_ctrl_step(&c, &in, &out);
    }
    assert_true(c.diag.confirmed & low);
    egrfw_ctrl_reset(&c);
    assert_int_equal(egrfw_ctrl_telemetry(&c)->dtc_confirmed, c.diag.confirmed);
}

/* the frame: the position task every pos_divider ticks; pos_divider 1 (every tick) needs
 * diag_phase 0, any other pos_divider a phase from 1 */
static void test_frame_edges(void **state)
{
    egrfw_ctrl_t c;
    (void)state;
    egrfw_ctrl_cfg_default(&cfg);
    cfg.pos_divider = 1u;
    cfg.diag_phase = 0u;
    cfg.cascade.ts_s = cfg.current_loop.ts_s;
    cfg.proposed.ts_s = cfg.current_loop.ts_s;
    cfg.precision.hw.ts_s = cfg.current_loop.ts_s;
    cfg.etb.ts_s = (float)cfg.etb.divider * cfg.current_loop.ts_s;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
    egrfw_ctrl_cfg_default(&cfg);
    cfg.pos_divider = 2u;
    cfg.diag_phase = 0u;
    cfg.cascade.ts_s = 2.0f * cfg.current_loop.ts_s;
    cfg.proposed.ts_s = 2.0f * cfg.current_loop.ts_s;
    cfg.precision.hw.ts_s = 2.0f * cfg.current_loop.ts_s;
    cfg.etb.ts_s = 2.0f * (float)cfg.etb.divider * cfg.current_loop.ts_s;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), CT(diag_phase));
    cfg.diag_phase = 1u;
    assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
}

/* the supervisor's position part runs once a frame, whatever its phase: a signal-low
 * fault (range_deb fail_at samples) takes fail_at frames, give or take the frame the
 * phase puts the part in */
static void test_position_part_once_a_frame_at_any_phase(void **state)
{
    const uint8_t phases[5] = {1u, 5u, 7u, 8u, 9u};
    (void)state;
    for (int j = 0; j < 5; j++) {
        egrfw_ctrl_t c;
        egrfw_inputs_t in = t_still_at(0u);
        egrfw_outputs_t out;
        int k;
        quiet(&cfg);
        cfg.diag_phase = phases[j];
        assert_int_equal(egrfw_ctrl_init(&c, &cfg), EGRFW_OK);
        for (k = 0; k < 1000 && (c.flags & EGRFW_FLAG_POS_SENSOR_FAULT) == 0u; k++) {
            egrfw_ctrl_step(&c, &in, &out);
        }
        assert_true(k >= (cfg.diag.pos.range_deb.fail_at - 1) * (int)cfg.pos_divider);
        assert_true(k < (cfg.diag.pos.range_deb.fail_at + 1) * (int)cfg.pos_divider);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_init_validation),
        cmocka_unit_test(test_adc_scaling),
        cmocka_unit_test(test_setpoint_clamping),
        cmocka_unit_test(test_setpoint_nan_keeps_previous),
        cmocka_unit_test(test_sensor_fault_latched),
        cmocka_unit_test(test_nan_current_vbat_safe_state),
        cmocka_unit_test(test_position_task_divider),
        cmocka_unit_test(test_current_mode),
        cmocka_unit_test(test_conventional_needs_speed),
        cmocka_unit_test(test_telemetry_proposed),
        cmocka_unit_test(test_init_checks_the_cascade_table),
        cmocka_unit_test(test_telemetry_channels),
        cmocka_unit_test(test_precision_mode),
        cmocka_unit_test(test_etb_pid_mode),
        cmocka_unit_test(test_learned_values_and_nvm),
        cmocka_unit_test(test_adaptation_power_cycle),
        cmocka_unit_test(test_conventional_feedforward),
        cmocka_unit_test(test_clear_flags),
        cmocka_unit_test(test_reset_from_a_dirty_state),
        cmocka_unit_test(test_mode_change_restarts_the_controllers),
        cmocka_unit_test(test_setpoint_and_current_ref_edges),
        cmocka_unit_test(test_zero_volts_is_plausible),
        cmocka_unit_test(test_off_mode_safe_state_only_on_bad_input),
        cmocka_unit_test(test_position_at_the_sensor_range_edges),
        cmocka_unit_test(test_suspension_and_resume),
        cmocka_unit_test(test_dtc_telemetry_follows_the_memory),
        cmocka_unit_test(test_erratic_position_is_a_sensor_fault),
        cmocka_unit_test(test_feedforward_telemetry_is_the_controllers),
        cmocka_unit_test(test_end_stop_bands),
        cmocka_unit_test(test_end_stop_restarts_the_controllers),
        cmocka_unit_test(test_reset_publishes_the_dtc_memory),
        cmocka_unit_test(test_frame_edges),
        cmocka_unit_test(test_position_part_once_a_frame_at_any_phase),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
