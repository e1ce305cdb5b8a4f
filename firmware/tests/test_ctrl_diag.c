/* The controller with its supervisor: each reaction applied, the output guard, non-finite
 * and implausible inputs, supply suspension and resume, end stops, save/restore across a
 * safe state. A small motor model (R-L, no back-EMF: a valve at rest or moved by the test)
 * gives the current the duty drives. */
#include "test_util.h"
#include "egrfw/egrfw.h"
#include <egrfw/dtc_table.h>

#define BIT(id) ((uint32_t)1u << (id))

static int egrfw_isfinite_test(float x)
{
    return (x - x) == 0.0f;
}

/* a learned breakaway different from the calibration */
static void egrfw_prec_brk_set_A_test(egrfw_prec_brk_t *b)
{
    egrfw_prec_brk_learned_t l = *egrfw_prec_brk_learned(b);
    l.open_A += 1.0f;
    assert_int_equal(egrfw_prec_brk_restore(b, &l), EGRFW_OK);
}

static egrfw_ctrl_cfg_t cfg;  /* the instance keeps a pointer to its config */

typedef struct {
    float i_A;        /* true current */
    float r_ohm;
    float l_H;
    uint8_t open;     /* 1: the motor circuit is open (no current) */
} motor_t;

static void motor_init(motor_t *m)
{
    m->i_A = 0.0f;
    m->r_ohm = 0.1f;
    m->l_H = 1.0e-4f;
    m->open = 0u;
}

/* one 50 us tick of the bridge at out (exact first-order step) */
static void motor_step(motor_t *m, const egrfw_outputs_t *out, float vbat_V)
{
    const float v = out->enable ? out->duty * vbat_V : 0.0f;
    const float a = expf(-50.0e-6f * m->r_ohm / m->l_H);
    if (m->open || (!out->enable && t_absf(m->i_A) < 1e-3f)) {
        m->i_A = 0.0f;
        return;
    }
    m->i_A = a * m->i_A + (1.0f - a) * v / m->r_ohm;
}

typedef struct {
    egrfw_ctrl_t c;
    motor_t m;
    egrfw_inputs_t in;
    egrfw_outputs_t out;
    float peak_A;     /* the largest |true current| */
} rig_t;

static void rig_init(rig_t *r, uint8_t mode, uint16_t adc)
{
    cfg.mode = mode;
    assert_int_equal(egrfw_ctrl_init(&r->c, &cfg), EGRFW_OK);
    motor_init(&r->m);
    r->in = t_still_at(adc);
    r->in.vbat_V = 13.5f;
    r->out.duty = 0.0f;
    r->out.enable = 0u;
    r->peak_A = 0.0f;
}

/* the sensor's noise: a few mA, never two readings alike in a row */
static float noise_A(void)
{
    static uint32_t x = 12345u;
    x = x * 1664525u + 1013904223u;
    return (float)((int32_t)(x >> 16) - 32768) * 3.0e-7f;
}

/* n ticks; the measured current is the true one and noise unless the test overrides it (cur_fixed) */
static void rig_run(rig_t *r, int n, const float *cur_fixed)
{
    int k;
    for (k = 0; k < n; k++) {
        r->in.current_A = cur_fixed ? *cur_fixed : r->m.i_A + noise_A();
        egrfw_ctrl_step(&r->c, &r->in, &r->out);
        assert_true(r->out.duty >= -1.0f && r->out.duty <= 1.0f);
        motor_step(&r->m, &r->out, r->in.vbat_V);
        if (t_absf(r->m.i_A) > r->peak_A) {
            r->peak_A = t_absf(r->m.i_A);
        }
    }
}

/* the defaults, with the power-up suppression of the performance monitors cut short */
static void cfg_fast(void)
{
    egrfw_ctrl_cfg_default(&cfg);
    cfg.diag.supply.powerup_n = 10u;
}

static void test_healthy_run_sets_no_dtc(void **state)
{
    static rig_t r;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 40.0f);
    rig_run(&r, 20000, NULL);
    assert_int_equal(r.c.diag.fail_now, 0u);
    assert_int_equal(r.c.tlm.reaction, EGRFW_REACT_RUN);
    ASSERT_NEAR(r.c.tlm.i_lim_A, 20.0f, 0.0f);
    assert_int_equal(r.out.enable, 1u);
    assert_int_equal(egrfw_ctrl_dtc(&r.c, EGRFW_DTC_MOTOR_OPEN)->status & EGRFW_DTC_TFSLC, 0u);
    assert_null(egrfw_ctrl_dtc(&r.c, EGRFW_DTC_COUNT));
}

/* an open motor circuit: P0403, reaction OFF latched, bridge off; a clear lifts it */
static void test_off_reaction_motor_open(void **state)
{
    static rig_t r;
    const egrfw_dtc_entry_t *e;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 60.0f);  /* the valve does not follow: the position stays */
    r.m.open = 1u;
    rig_run(&r, 400, NULL);
    assert_int_equal(r.out.enable, 0u);
    assert_int_equal(r.c.tlm.reaction, EGRFW_REACT_OFF);
    assert_true(r.c.flags & EGRFW_FLAG_SAFE_STATE);
    assert_true(r.c.tlm.dtc_failed & BIT(EGRFW_DTC_MOTOR_OPEN));
    e = egrfw_ctrl_dtc(&r.c, EGRFW_DTC_MOTOR_OPEN);
    assert_true(e->status & EGRFW_DTC_TF);
    assert_true(e->ff.t_s > 0.0f && e->ff.t_s < 0.02f);
    ASSERT_NEAR(e->ff.setpoint_pct, 60.0f, 0.0f);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_MOTOR_OPEN), 0x0403u);
    r.m.open = 0u;
    rig_run(&r, 400, NULL);
    assert_int_equal(r.out.enable, 0u);  /* latched for the operation cycle */
    egrfw_ctrl_clear_dtc(&r.c, EGRFW_DTC_ALL);  /* the monitor's failed result stands: reported afresh */
    assert_int_equal(egrfw_ctrl_dtc(&r.c, EGRFW_DTC_MOTOR_OPEN)->status, EGRFW_DTC_CLEARED);
    rig_run(&r, 20, NULL);
    assert_int_equal(r.out.enable, 0u);
    assert_true(egrfw_ctrl_dtc(&r.c, EGRFW_DTC_MOTOR_OPEN)->status & EGRFW_DTC_TF);
    /* a new operation cycle: the monitors start over, the bridge runs */
    egrfw_ctrl_new_cycle(&r.c, 1u);
    rig_run(&r, 20, NULL);
    assert_int_equal(r.out.enable, 1u);
}

/* a position-sensor fault: the reading is not used, P0406, bridge off, flag set */
static void test_pos_sensor_fault(void **state)
{
    static rig_t r;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PRECISION, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 40.0f);
    rig_run(&r, 2000, NULL);
    r.in.pos_adc = 1023u;
    rig_run(&r, 10, NULL);
    ASSERT_NEAR(r.c.pos_pct, 40.0f, 0.05f);  /* the bad reading is not used */
    rig_run(&r, 60, NULL);                   /* within 3 ms */
    assert_int_equal(r.out.enable, 0u);
    assert_true(r.c.flags & EGRFW_FLAG_POS_SENSOR_FAULT);
    assert_true(r.c.diag.fail_now & BIT(EGRFW_DTC_POS_HIGH));
    egrfw_ctrl_clear_flags(&r.c, EGRFW_FLAG_POS_SENSOR_FAULT);
    rig_run(&r, 1, NULL);
    assert_true(r.c.flags & EGRFW_FLAG_POS_SENSOR_FAULT);  /* follows the latched DTC */
    r.in.pos_adc = 412u;
    egrfw_ctrl_clear_dtc(&r.c, EGRFW_DTC_POS_HIGH);
    assert_int_equal(r.c.flags & EGRFW_FLAG_POS_SENSOR_FAULT, 0u);
}

/* the guard: a non-finite or implausible input turns the bridge off in that very tick; the
 * next good tick runs again (integrators clean) */
static void test_guard_nonfinite_and_range(void **state)
{
    static rig_t r;
    const float bad_i[4] = {NAN, 3.0e38f, -150.0f, INFINITY};
    const float bad_v[3] = {NAN, -1.0f, 60.0f};
    int k;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 45.0f);
    rig_run(&r, 200, NULL);
    for (k = 0; k < 4; k++) {
        rig_run(&r, 1, &bad_i[k]);
        assert_int_equal(r.out.enable, 0u);
        ASSERT_NEAR(r.out.duty, 0.0f, 0.0f);
        assert_true(r.c.flags & EGRFW_FLAG_CURRENT_INVALID);
        assert_true(r.c.flags & EGRFW_FLAG_SAFE_STATE);
        assert_true(egrfw_isfinite_test(egrfw_current_loop_integ(&r.c.cl)));
        rig_run(&r, 1, NULL);
        assert_int_equal(r.out.enable, 1u);
    }
    for (k = 0; k < 3; k++) {
        r.in.vbat_V = bad_v[k];
        rig_run(&r, 1, NULL);
        assert_int_equal(r.out.enable, 0u);
        assert_true(r.c.flags & EGRFW_FLAG_VBAT_INVALID);
        r.in.vbat_V = 13.5f;
        rig_run(&r, 1, NULL);
    }
    /* 1 ms of non-finite samples: P0606 (the internal monitor), bridge off */
    for (k = 0; k < 30; k++) {
        rig_run(&r, 1, &bad_i[0]);
    }
    assert_true(r.c.diag.fail_now & BIT(EGRFW_DTC_INTERNAL));
}

/* a non-finite state that got past the checks: the guard turns the bridge off, the loops start over */
static void test_guard_state(void **state)
{
    static rig_t r;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 45.0f);
    rig_run(&r, 20, NULL);
    egrfw_current_loop_preset(&r.c.cl, NAN);
    rig_run(&r, 1, NULL);
    assert_int_equal(r.out.enable, 0u);
    assert_true(r.c.flags & EGRFW_FLAG_STATE_INVALID);
    ASSERT_NEAR(egrfw_current_loop_integ(&r.c.cl), 0.0f, 0.0f);
    rig_run(&r, 1, NULL);
    assert_int_equal(r.out.enable, 1u);
}

/* supply below 5 V: suspended (bridge off, loops frozen), resumes at 5.5 V after 10 ms */
static void test_supply_suspend_resume(void **state)
{
    static rig_t r;
    float integ;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 45.0f);
    rig_run(&r, 2000, NULL);
    r.in.vbat_V = 6.0f;  /* a crank: control goes on */
    rig_run(&r, 200, NULL);
    assert_int_equal(r.out.enable, 1u);
    r.in.vbat_V = 4.0f;
    rig_run(&r, 11, NULL);  /* the supply is judged once a frame, the reaction follows in the next tick */
    assert_int_equal(r.out.enable, 0u);
    assert_int_equal(r.c.tlm.reaction, EGRFW_REACT_SUSPEND);
    assert_true(r.c.flags & EGRFW_FLAG_SUSPENDED);
    ASSERT_NEAR(r.c.tlm.i_lim_A, 0.0f, 0.0f);
    integ = r.c.prop.pi.integ;
    rig_run(&r, 2000, NULL);
    ASSERT_NEAR(r.c.prop.pi.integ, integ, 0.0f);  /* frozen */
    r.in.vbat_V = 0.0f;                            /* 0 V: still off */
    rig_run(&r, 200, NULL);
    assert_int_equal(r.out.enable, 0u);
    r.in.vbat_V = 5.3f;                            /* inside the hysteresis: still suspended */
    rig_run(&r, 1000, NULL);
    assert_int_equal(r.out.enable, 0u);
    r.in.vbat_V = 13.5f;
    rig_run(&r, 150, NULL);
    assert_int_equal(r.out.enable, 0u);            /* 7.5 ms: not yet */
    rig_run(&r, 100, NULL);
    assert_int_equal(r.out.enable, 1u);
    assert_int_equal(r.c.flags & EGRFW_FLAG_SUSPENDED, 0u);
    r.peak_A = 0.0f;
    rig_run(&r, 2000, NULL);
    assert_true(r.peak_A <= 22.0f);
    /* over-voltage suspends too */
    r.in.vbat_V = 18.0f;
    rig_run(&r, 20, NULL);
    assert_int_equal(r.out.enable, 0u);
}

/* derating: a hot winding model lowers i_lim_A, and every mode's reference stays within it */
static void test_derate_limits_every_mode(void **state)
{
    static rig_t r;
    uint8_t mode;
    (void)state;
    for (mode = EGRFW_MODE_CURRENT; mode < EGRFW_MODE_COUNT; mode++) {
        cfg_fast();
        cfg.diag.winding.tau_s = 0.02f;  /* heats within tens of ms */
        cfg.diag.winding.t_derate_C = 125.0f;
        cfg.diag.winding.t_trip_C = 400.0f;
        rig_init(&r, mode, 412u);
        egrfw_ctrl_set_current_ref(&r.c, 18.0f);
        egrfw_ctrl_set_setpoint(&r.c, 90.0f);  /* the valve stays: the controllers push */
        rig_run(&r, 4000, NULL);
        if (mode == EGRFW_MODE_PRECISION && r.c.tlm.reaction != EGRFW_REACT_DERATE) {
            continue;  /* precision may rest between moves */
        }
        assert_int_equal(r.c.tlm.reaction, EGRFW_REACT_DERATE);
        assert_true(r.c.tlm.i_lim_A < 20.0f && r.c.tlm.i_lim_A >= cfg.diag.winding.i_floor_A);
        assert_true(t_absf(r.c.tlm.current_ref_A) <= r.c.tlm.i_lim_A);
        assert_true(r.c.tlm.t_winding_C > 125.0f);
    }
}

/* precision's pulses go through the current limit */
static void test_pulse_within_limit(void **state)
{
    static rig_t r;
    int k;
    uint8_t pulsed = 0u;
    const float i_hi = 21.9f;
    (void)state;
    cfg_fast();
    cfg.diag.elec.open_deb.fail_at = 32767;  /* the measured current is forced below */
    cfg.diag.elec.sensor_deb.fail_at = 32767;
    cfg.diag.elec.short_deb.fail_at = 32767;
    rig_init(&r, EGRFW_MODE_PRECISION, 512u);
    egrfw_ctrl_set_setpoint(&r.c, 50.3f);  /* a small error: pulses */
    for (k = 0; k < 4000; k++) {
        rig_run(&r, 1, &i_hi);
        if (egrfw_prec_gen_running(&r.c.prec.gen) && r.out.enable) {
            pulsed = 1u;
            /* no more than brings the current from 21.9 A to 1.1 i_lim */
            assert_true(r.out.duty <= (0.1f * i_hi + 2.0f * (22.0f - i_hi)) / 13.5f + 1e-6f);
        }
    }
    assert_true(pulsed);
}

/* jam: the current at the limit without motion: the freeing retry (RETRY, its own current
 * reference), then P042E and the bridge off */
static void test_retry_then_jam(void **state)
{
    static rig_t r;
    int k;
    uint8_t retried = 0u;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 80.0f);  /* the valve never moves */
    for (k = 0; k < 20000 && (k < 10 || r.out.enable); k++) {
        rig_run(&r, 1, NULL);
        if (r.c.tlm.reaction == EGRFW_REACT_RETRY) {
            retried = 1u;
            ASSERT_NEAR(egrfw_current_loop_ref(&r.c.cl), r.c.diag.out.i_override_A, 0.0f);
        }
    }
    assert_true(retried);
    assert_int_equal(r.out.enable, 0u);
    assert_true(r.c.diag.fail_now & BIT(EGRFW_DTC_JAM_CLOSED));
    assert_true(r.peak_A <= 22.0f);
}

/* end stops: parked on the closed stop (no current), held on the open stop (no pulses) */
static void test_end_stops(void **state)
{
    static rig_t r;
    uint32_t pulses;
    (void)state;
    cfg_fast();
    cfg.precision.ff_open.y[0] = 6.5f;  /* the spring's current: what holds between pulses */
    cfg.precision.ff_close.y[0] = 6.0f;
    rig_init(&r, EGRFW_MODE_PRECISION, 12u);
    egrfw_ctrl_set_setpoint(&r.c, 0.0f);
    rig_run(&r, 1000, NULL);
    assert_true(r.c.diag.stop.learned.closed_valid);
    assert_int_equal(r.c.stop, EGRFW_STOP_CLOSED);
    ASSERT_NEAR(r.c.i_ref_pos_A, 0.0f, 0.0f);
    assert_true(t_absf(r.m.i_A) < 0.1f);
    /* the open stop, read 4 counts low */
    egrfw_ctrl_set_setpoint(&r.c, 100.0f);
    while (r.in.pos_adc < 1008u) {  /* the valve opens at 2000 %/s */
        r.in.pos_adc = (uint16_t)(r.in.pos_adc + 1u);
        rig_run(&r, 1, NULL);
    }
    rig_run(&r, 2000, NULL);
    assert_true(r.c.diag.stop.learned.open_valid);
    assert_int_equal(r.c.stop, EGRFW_STOP_OPEN);
    pulses = r.c.prec.pulses;
    rig_run(&r, 4000, NULL);
    assert_int_equal(r.c.prec.pulses, pulses);
    ASSERT_NEAR(r.c.tlm.current_ref_A, cfg.open_hold_A, 0.0f);
    ASSERT_NEAR(r.m.i_A, cfg.open_hold_A, 0.5f);
    /* off the stop: the controller again */
    egrfw_ctrl_set_setpoint(&r.c, 50.0f);
    rig_run(&r, 20, NULL);
    assert_int_equal(r.c.stop, EGRFW_STOP_NONE);
}

/* the cleaning routine owns the setpoint while it runs */
static void test_cleaning_setpoint(void **state)
{
    static rig_t r;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 40.0f);
    rig_run(&r, 100, NULL);
    egrfw_diag_request_cleaning(&r.c.diag);
    rig_run(&r, 40, NULL);
    assert_true(r.c.diag.out.clean_active);
    ASSERT_NEAR(r.c.prop.e, r.c.diag.out.setpoint_pct - r.c.pos_pct, 1e-4f);
}

/* what precision and the supervisor learned survives safe-state ticks, and goes through the NVM */
static void test_save_restore_across_safe_state(void **state)
{
    static rig_t r;
    static rig_t r2;
    static egrfw_nvm_t nvm;
    static egrfw_nvm_t bad;
    const float nan = NAN;
    float brk;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PRECISION, 12u);
    rig_run(&r, 1000, NULL);  /* closed stop learned */
    egrfw_prec_brk_set_A_test(&r.c.prec.brk);
    brk = egrfw_prec_brk_A(&r.c.prec.brk, EGRFW_DIR_OPEN);
    r.m.open = 1u;
    egrfw_ctrl_set_setpoint(&r.c, 50.0f);
    rig_run(&r, 400, NULL);  /* P0403 */
    r.m.open = 0u;
    rig_run(&r, 5, &nan);    /* and some non-finite ticks */
    ASSERT_NEAR(egrfw_prec_brk_A(&r.c.prec.brk, EGRFW_DIR_OPEN), brk, 0.0f);
    assert_true(r.c.diag.stop.learned.closed_valid);
    egrfw_ctrl_save(&r.c, &nvm);
    rig_init(&r2, EGRFW_MODE_PRECISION, 12u);
    assert_int_equal(egrfw_ctrl_restore(&r2.c, &nvm), EGRFW_OK);
    assert_true(egrfw_ctrl_dtc(&r2.c, EGRFW_DTC_MOTOR_OPEN)->status & EGRFW_DTC_TFSLC);
    assert_true(r2.c.diag.stop.learned.closed_valid);
    ASSERT_NEAR(egrfw_prec_brk_A(&r2.c.prec.brk, EGRFW_DIR_OPEN), brk, 0.0f);
    /* a bad supervisor part is refused and named */
    bad = nvm;
    bad.diag.stops.closed_adc = NAN;
    assert_int_equal(egrfw_ctrl_restore(&r2.c, &bad),
                     EGRFW_BAD(egrfw_nvm_t, diag.stops.closed_adc));
}

/* a NaN setpoint: the last valid one kept; U0401 after 0.1 s of it, the valve keeps running */
static void test_setpoint_invalid_dtc(void **state)
{
    static rig_t r;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 40.0f);
    rig_run(&r, 100, NULL);
    egrfw_ctrl_set_setpoint(&r.c, NAN);  /* once: it stays invalid until a valid one comes */
    rig_run(&r, 1900, NULL);
    assert_int_equal(r.c.diag.fail_now & BIT(EGRFW_DTC_SETPOINT), 0u);
    rig_run(&r, 200, NULL);
    assert_true(r.c.diag.fail_now & BIT(EGRFW_DTC_SETPOINT));
    assert_int_equal(r.out.enable, 1u);
    ASSERT_NEAR(r.c.setpoint_pct, 40.0f, 0.0f);
    egrfw_ctrl_set_setpoint(&r.c, 45.0f);
    rig_run(&r, 2100, NULL);  /* heals as it failed: counted down over 0.1 s */
    assert_int_equal(r.c.diag.fail_now & BIT(EGRFW_DTC_SETPOINT), 0u);
}

/* a shorted bridge: readings beyond the plausible range on every other tick; the monitors
 * see them at its edge and the over-current trip (P0490) turns the bridge off */
static void test_short_reads_beyond_range(void **state)
{
    static rig_t r;
    int k;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 45.0f);
    rig_run(&r, 200, NULL);
    for (k = 0; k < 200 && (k < 2 || r.out.enable || r.c.tlm.reaction != EGRFW_REACT_OFF); k++) {
        const float i = r.out.enable ? 300.0f : -40.0f;
        rig_run(&r, 1, &i);
    }
    assert_int_equal(r.c.tlm.reaction, EGRFW_REACT_OFF);
    assert_true(r.c.diag.fail_now & BIT(EGRFW_DTC_OVERCURRENT));
    assert_int_equal(r.c.diag.fail_now & BIT(EGRFW_DTC_INTERNAL), 0u);
    assert_true(k < 60);  /* within 3 ms */
}

/* a non-finite state every tick: the guard turns the bridge off each time, and the internal
 * monitor (which sees the guard's finding in the next tick) qualifies P0606 within ~1 ms */
static void test_guard_state_repeated_is_internal(void **state)
{
    static rig_t r;
    int k;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    egrfw_ctrl_set_setpoint(&r.c, 45.0f);
    rig_run(&r, 200, NULL);
    for (k = 0; k < 40 && (r.c.diag.fail_now & BIT(EGRFW_DTC_INTERNAL)) == 0u; k++) {
        egrfw_current_loop_preset(&r.c.cl, NAN);
        rig_run(&r, 1, NULL);
        assert_int_equal(r.out.enable, 0u);
    }
    assert_true(k > 10 && k < 40);
    assert_true(r.c.diag.fail_now & BIT(EGRFW_DTC_INTERNAL));
}

/* the supervisor's frame parts: the default frame's ticks 5 (inputs), 7 (end stops) and 1
 * (electrical step); a frame with no more ticks than parts has them all in tick diag_phase */
static void test_frame_schedule(void **state)
{
    static rig_t r;
    int k;
    (void)state;
    cfg_fast();
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    cfg.diag.supply.powerup_n = 100u;
    cfg.precision.ff_open.y[0] = 2.0f;  /* a spring of 3 A, both directions' mean */
    cfg.precision.ff_close.y[0] = 4.0f;
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    for (k = 0; k < 30; k++) {
        const uint8_t n = r.c.div_count;  /* the frame's tick of this step */
        const uint8_t stopped = r.c.diag.stop.have_last;
        const uint16_t powerup = r.c.diag.supply.powerup;
        const float spring = r.c.spring_A;
        rig_run(&r, 1, NULL);
        assert_true((r.c.diag.supply.powerup != powerup) == (n == 5u));  /* the supply's samples */
        assert_true((r.c.spring_A != spring) == (n == 2u && k < 10));  /* the valve stays: once */
        ASSERT_NEAR(r.c.spring_A, (k >= 2) ? 3.0f : 0.0f, 0.0f);
        if (n == 1u) {
            assert_int_equal(r.c.diag.elec.count, 0u);  /* stepped, the sums start over */
        } else {
            assert_int_not_equal(r.c.diag.elec.count, 0u);
        }
        assert_true((r.c.diag.i2_n == 0u) == (n == 5u));
        assert_true(r.c.diag.stop.have_last == (uint8_t)(stopped || n == 7u));
    }
    cfg_fast();
    cfg.pos_divider = 5u;  /* 4 kHz: the controllers' periods with it */
    cfg.diag_phase = 2u;
    cfg.cascade.ts_s = 5.0f * cfg.current_loop.ts_s;
    cfg.proposed.ts_s = cfg.cascade.ts_s;
    cfg.precision.hw.ts_s = cfg.cascade.ts_s;
    cfg.etb.ts_s = (float)cfg.etb.divider * cfg.cascade.ts_s;
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    for (k = 0; k < 20; k++) {
        const uint8_t n = r.c.div_count;
        rig_run(&r, 1, NULL);
        assert_true((r.c.diag.elec.count == 0u) == (n == 2u));
        assert_true((r.c.diag.i2_n == 0u) == (n == 2u));
        assert_true(r.c.diag.stop.have_last == (uint8_t)(k >= 2));
    }
    /* a 20-tick frame (1 kHz): ticks 5 to 8 and 10, the ticks past the table worked out */
    cfg_fast();
    cfg.pos_divider = 20u;
    cfg.cascade.ts_s = 20.0f * cfg.current_loop.ts_s;
    cfg.proposed.ts_s = cfg.cascade.ts_s;
    cfg.precision.hw.ts_s = cfg.cascade.ts_s;
    cfg.etb.ts_s = (float)cfg.etb.divider * cfg.cascade.ts_s;
    rig_init(&r, EGRFW_MODE_PROPOSED, 412u);
    for (k = 0; k < 60; k++) {
        const uint8_t n = r.c.div_count;
        rig_run(&r, 1, NULL);
        assert_true((r.c.diag.elec.count == 0u) == (n == 10u));
        assert_true((r.c.diag.i2_n == 0u) == (n == 5u));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_healthy_run_sets_no_dtc),
        cmocka_unit_test(test_off_reaction_motor_open),
        cmocka_unit_test(test_pos_sensor_fault),
        cmocka_unit_test(test_guard_nonfinite_and_range),
        cmocka_unit_test(test_guard_state),
        cmocka_unit_test(test_guard_state_repeated_is_internal),
        cmocka_unit_test(test_frame_schedule),
        cmocka_unit_test(test_supply_suspend_resume),
        cmocka_unit_test(test_derate_limits_every_mode),
        cmocka_unit_test(test_pulse_within_limit),
        cmocka_unit_test(test_retry_then_jam),
        cmocka_unit_test(test_end_stops),
        cmocka_unit_test(test_cleaning_setpoint),
        cmocka_unit_test(test_save_restore_across_safe_state),
        cmocka_unit_test(test_setpoint_invalid_dtc),
        cmocka_unit_test(test_short_reads_beyond_range),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
