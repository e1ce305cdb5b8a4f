#include <math.h>
#include <string.h>
#include "test_util.h"
#include "diag_test_util.h"
#include "egrfw/diag.h"
#include <egrfw/dtc_table.h>

#define TS 50.0e-6f
#define POS_TS 0.5e-3f
#define SECOND 20000
#define WARM (SECOND / 5)  /* past the power-up suppression */
/* the supervisor's frame parts of tick k: all of them in the first tick of each 10-tick frame */
#define FRAME_PARTS(k) ((uint8_t)(((k) % 10u == 0u) ? EGRFW_DIAG_PARTS : 0u))

typedef struct {
    egrfw_diag_cfg_t cfg;
    egrfw_diag_t d;
    egrfw_diag_obs_t o;
    float r_ohm;      /* the true resistance */
    float i_true;     /* the true current of a still valve, A */
    float v;          /* the voltage the "controller" applies, V */
    float offset;     /* the current sensor's offset, A */
    uint32_t tick;
    uint32_t rng;
} rig_t;

/* the defaults with faster clocks, so the tests run in little simulated time (the
 * blocks' own tests pin the default timings) */
static void rig_init(rig_t *r)
{
    memset(r, 0, sizeof(*r));  /* padding too: the NVM images are compared byte by byte */
    egrfw_diag_cfg_default(&r->cfg);
    r->cfg.supply.under_V = 8.0f;  /* the thresholds these tests were written for (the defaults: 5 / 5.5 V) */
    r->cfg.supply.under_resume_V = 8.5f;
    r->cfg.winding.tau_s = 10.0f;
    r->cfg.bridge.tau_s = 3.0f;
    r->cfg.supply.powerup_n = 200u;   /* 0.1 s */
    r->cfg.supply.suppress_n = 200u;
    assert_int_equal(egrfw_diag_init(&r->d, &r->cfg, 20.0f, TS, POS_TS), EGRFW_OK);
    memset(&r->o, 0, sizeof(r->o));
    r->o.vbat_V = 12.0f;
    r->o.setpoint_pct = 50.0f;
    r->o.pos_pct = 50.0f;
    r->o.pos_adc = 512u;
    r->o.spring_A = 4.0f;
    r->o.bridge_on = 1u;
    r->o.active = 1u;
    r->r_ohm = 0.1f;
    r->i_true = 0.0f;
    r->v = 0.4f;  /* holding 4 A against the spring */
    r->tick = 0u;
    r->rng = 7u;
}

/* one tick of a valve that stays where it is, the sensor with a little noise */
static void rig_tick(rig_t *r)
{
    const float a = t_exp_neg(TS * r->r_ohm / 1.0e-4f);
    r->rng = r->rng * 1664525u + 1013904223u;
    /* the controller obeys the limit */
    const float v = t_minf(r->v, r->d.out.i_lim_A * r->r_ohm);
    r->o.v_applied_V = r->o.bridge_on ? v : 0.0f;
    r->i_true = a * r->i_true + (1.0f - a) * r->o.v_applied_V / r->r_ohm;
    r->o.i_meas_A = r->i_true + r->offset + 0.05f * ((float)(r->rng >> 8) * (1.0f / 8388608.0f) - 1.0f);
    r->o.i_ref_A = r->i_true;
    r->o.parts = FRAME_PARTS(r->tick);  /* every part in the frame's first tick */
    egrfw_diag_step(&r->d, &r->o);
    /* the controller obeys: bridge off in the safe state and while suspended */
    r->o.bridge_on = (uint8_t)(r->d.out.reaction < EGRFW_REACT_SUSPEND);
    r->tick++;
}

static void rig_run(rig_t *r, int ticks)
{
    for (int k = 0; k < ticks; k++) {
        rig_tick(r);
    }
}

static uint8_t status(const rig_t *r, uint8_t id)
{
    return egrfw_dtc_status(&r->d.dtc, id);
}

static uint8_t status_of(const egrfw_diag_t *d, uint8_t id)
{
    return egrfw_dtc_status(&d->dtc, id);
}

static void assert_no_dtc(const rig_t *r)
{
    for (uint8_t k = 0u; k < EGRFW_DTC_COUNT; k++) {
        if ((status(r, k) & (EGRFW_DTC_TFSLC | EGRFW_DTC_TF)) != 0u) {
            print_error("DTC %u (P%04X) set: status 0x%02x\n", k, egrfw_dtc_code(k), status(r, k));
            fail();
        }
    }
}

static void test_diag_init_names_the_field(void **state)
{
    egrfw_diag_cfg_t c;
    egrfw_diag_t d;
    (void)state;
    egrfw_diag_cfg_default(&c);
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, POS_TS), EGRFW_OK);
#define CHECK(field, value, code)                                        \
    do {                                                                 \
        egrfw_diag_cfg_default(&c);                                      \
        c.field = (value);                                               \
        assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, POS_TS), (code)); \
    } while (0)
#define BAD(field) EGRFW_BAD(egrfw_diag_cfg_t, field)
    CHECK(pos.still_n, 0u, BAD(pos.still_n));
    CHECK(elec.oc_A, 0.0f, BAD(elec.oc_A));
    CHECK(off.creep_V, 0.0f, BAD(off.creep_V));
    CHECK(supply.resume_n, 0u, BAD(supply.resume_n));
    CHECK(winding.tau_s, 0.0f, BAD(winding.tau_s));
    CHECK(bridge.r_ohm, 0.0f, BAD(bridge.r_ohm));
    CHECK(dev.err_pct, 0.0f, BAD(dev.err_pct));
    CHECK(jam.retries, 0u, BAD(jam.retries));
    CHECK(stick.learn, 0.0f, BAD(stick.learn));
    CHECK(stop.still_n, 0u, BAD(stop.still_n));
    CHECK(clean.strokes, 0u, BAD(clean.strokes));
    CHECK(dtc.aging_cycles, 0u, BAD(dtc.aging_cycles));
    CHECK(internal_deb.inc, 0, BAD(internal_deb.inc));
    CHECK(setpoint_deb.dec, 0, BAD(setpoint_deb.dec));
    CHECK(jam.stall_n, 0u, BAD(jam.stall_n));
#undef CHECK
    /* the arguments, named by the field they fail against */
    egrfw_diag_cfg_default(&c);
    assert_int_equal(egrfw_diag_init(&d, &c, 5.0f, TS, POS_TS), BAD(winding.i_floor_A));  /* below the floor */
    assert_int_equal(egrfw_diag_init(&d, &c, (float)NAN, TS, POS_TS), BAD(winding.i_floor_A));
    assert_int_equal(egrfw_diag_init(&d, &c, 2000.0f, TS, POS_TS), BAD(winding.i_floor_A));
    c.bridge.i_floor_A = 9.0f;
    c.winding.i_floor_A = 7.0f;
    assert_int_equal(egrfw_diag_init(&d, &c, 8.0f, TS, POS_TS), BAD(bridge.i_floor_A));
    egrfw_diag_cfg_default(&c);
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, 0.0f, POS_TS), BAD(elec.l_H));
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, (float)NAN), BAD(winding.tau_s));
#undef BAD
}

static void test_diag_healthy_hold_sets_nothing(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    rig_run(&r, SECOND / 2);  /* the deviation test completes after the first move's allowance */
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);
    ASSERT_NEAR(r.d.out.i_lim_A, 20.0f, 0.0f);
    assert_no_dtc(&r);
    /* the tests that can complete on a still valve did */
    assert_int_equal(status(&r, EGRFW_DTC_POS_LOW), 0);
    assert_int_equal(status(&r, EGRFW_DTC_MOTOR_SHORT), 0);
    assert_int_equal(status(&r, EGRFW_DTC_DEVIATION), 0);
    assert_true((status(&r, EGRFW_DTC_JAM_CLOSED) & EGRFW_DTC_TNCTOC) != 0u);  /* no stall, no verdict */
}

static void test_diag_position_sensor_open_is_latched_safe_state(void **state)
{
    rig_t r;
    int k;
    const egrfw_dtc_entry_t *e;
    (void)state;
    rig_init(&r);
    rig_run(&r, SECOND / 5);
    r.o.pos_adc = 0u;  /* wire open: the ADC reads 0 */
    for (k = 0; k < 200 && r.d.out.reaction != EGRFW_REACT_OFF; k++) {
        rig_tick(&r);
    }
    assert_true(k <= 30);  /* 3 position samples: 1.5 ms */
    ASSERT_NEAR(r.d.out.i_lim_A, 0.0f, 0.0f);
    e = &r.d.dtc.mem.entry[EGRFW_DTC_POS_LOW];
    assert_int_equal(e->status, EGRFW_DTC_TF | EGRFW_DTC_TFTOC | EGRFW_DTC_PDTC | EGRFW_DTC_TFSLC);
    ASSERT_NEAR(e->ff.t_s, 0.2f + (float)k * TS, 2.0e-3f);
    ASSERT_NEAR(e->ff.setpoint_pct, 50.0f, 0.0f);
    ASSERT_NEAR(e->ff.vbat_V, 12.0f, 0.0f);
    assert_true(e->ff.t_winding_C > 120.0f && e->ff.t_winding_C < 122.0f);  /* 4 A for 1 s */
    /* the wire recovers: the DTC heals, the safe state holds until the next cycle */
    r.o.pos_adc = 512u;
    rig_run(&r, SECOND / 10);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    assert_true((status(&r, EGRFW_DTC_POS_LOW) & EGRFW_DTC_TF) == 0u);
    egrfw_diag_new_cycle(&r.d, 0u);
    r.o.bridge_on = 1u;
    rig_run(&r, 100);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);
    assert_true((status(&r, EGRFW_DTC_POS_LOW) & EGRFW_DTC_PDTC) != 0u);  /* pending from the last cycle */
    /* a clear request lifts a latched reaction too */
    r.o.pos_adc = 2000u;
    rig_run(&r, 100);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    r.o.pos_adc = 512u;
    rig_run(&r, SECOND / 4);  /* healed: the counter and the intermittent window */
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    assert_true((status(&r, EGRFW_DTC_POS_HIGH) & EGRFW_DTC_TF) == 0u);
    /* cleared while the fault is still there: reported again at once */
    r.o.pos_adc = 2000u;
    rig_run(&r, 100);
    egrfw_diag_clear(&r.d, EGRFW_DTC_POS_HIGH);
    assert_int_equal(status(&r, EGRFW_DTC_POS_HIGH), EGRFW_DTC_CLEARED);
    rig_run(&r, 1);
    assert_true((status(&r, EGRFW_DTC_POS_HIGH) & EGRFW_DTC_TF) != 0u);
    r.o.pos_adc = 512u;
    rig_run(&r, SECOND / 4);
    egrfw_diag_clear(&r.d, EGRFW_DTC_ALL);
    r.o.bridge_on = 1u;
    rig_run(&r, 10);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);
    assert_int_equal(status(&r, EGRFW_DTC_POS_HIGH), 0);  /* cleared, and passed again since */
}

static void test_diag_crank_dip_suspends_and_resumes_without_dtc(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    r.o.vbat_V = 4.5f;
    rig_run(&r, SECOND / 20);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_SUSPEND);
    ASSERT_NEAR(r.d.out.i_lim_A, 0.0f, 0.0f);
    r.o.vbat_V = 6.5f;
    rig_run(&r, SECOND / 5);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_SUSPEND);
    r.o.vbat_V = 12.0f;
    rig_run(&r, SECOND / 50);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);  /* back after 10 ms: not latched */
    assert_false(r.d.supply.perf_ok);                      /* performance monitors wait */
    rig_run(&r, SECOND / 10);
    assert_true(r.d.supply.perf_ok);
    assert_no_dtc(&r);
}

static void test_diag_thermal_derating(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    r.cfg.winding.tau_s = 0.6f;
    r.cfg.bridge.tau_s = 0.2f;
    assert_int_equal(egrfw_diag_init(&r.d, &r.cfg, 20.0f, TS, POS_TS), EGRFW_OK);
    /* a valve held at 18 A (against a stop, say): the bridge would settle at 250 degC, the
     * winding at 282; the controller follows the derated limit and neither trips */
    r.v = 1.8f;
    for (int k = 0; k < 40; k++) {
        rig_run(&r, SECOND / 40);
        assert_int_not_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    }
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_DERATE);
    assert_true(r.d.out.i_lim_A < 18.0f && r.d.out.i_lim_A > r.cfg.bridge.i_floor_A);
    assert_true(r.d.bridge.t_C > r.cfg.bridge.t_derate_C && r.d.bridge.t_C < r.cfg.bridge.t_trip_C);
    assert_true(r.d.winding.t_C < r.cfg.winding.t_trip_C);
    assert_no_dtc(&r);
    r.v = 0.2f;
    rig_run(&r, SECOND / 2);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);
    ASSERT_NEAR(r.d.out.i_lim_A, 20.0f, 0.0f);
}

static void test_diag_jam_retry_then_safe_state(void **state)
{
    rig_t r;
    int k, retry = 0;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    /* the controller pushes open at the limit, the valve does not move */
    r.o.setpoint_pct = 80.0f;
    r.v = 1.95f;  /* 19.5 A */
    for (k = 0; k < SECOND && r.d.out.reaction != EGRFW_REACT_OFF; k++) {
        rig_tick(&r);
        if (r.d.out.reaction == EGRFW_REACT_RETRY) {
            retry++;
            assert_true(t_absf(r.d.out.i_override_A) <= r.d.out.i_lim_A);
        }
    }
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    assert_true(k < SECOND / 2);  /* within 500 ms */
    assert_true(retry > 0);
    rig_tick(&r);  /* a part's result reaches the DTC memory in the next tick */
    assert_true((status(&r, EGRFW_DTC_JAM_CLOSED) & EGRFW_DTC_TF) != 0u);
    assert_true((status(&r, EGRFW_DTC_JAM_OPEN) & EGRFW_DTC_TF) == 0u);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_JAM_CLOSED), 0x042E);
    /* the deviation monitor saw the same valve: it is blocked now, not a second fault */
    ASSERT_NEAR(r.d.out.i_override_A, 0.0f, 0.0f);
}

static void test_diag_deviation_blocked_by_a_circuit_fault(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    r.o.setpoint_pct = 60.0f;  /* the valve stays at 50 % */
    rig_run(&r, SECOND / 2);
    assert_true((status(&r, EGRFW_DTC_DEVIATION) & EGRFW_DTC_TF) != 0u);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);  /* reported, control goes on */
    /* the same with the motor circuit open: the open circuit is the fault, not the deviation */
    rig_init(&r);
    rig_run(&r, SECOND / 2);
    r.r_ohm = 1.0e6f;
    r.v = 2.0f;
    rig_run(&r, SECOND / 100);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    assert_true((status(&r, EGRFW_DTC_MOTOR_OPEN) & EGRFW_DTC_TF) != 0u);
    r.o.setpoint_pct = 60.0f;
    rig_run(&r, SECOND / 2);
    assert_int_equal(status(&r, EGRFW_DTC_DEVIATION), 0);  /* passed before, no verdict since */
}

static void test_diag_internal_and_setpoint(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    rig_run(&r, 100);
    r.o.nonfinite = 1u;
    rig_run(&r, 19);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);  /* one glitch is the tick's, not a DTC */
    rig_run(&r, 1);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    assert_true((status(&r, EGRFW_DTC_INTERNAL) & EGRFW_DTC_TF) != 0u);
    r.o.nonfinite = 0u;
    rig_run(&r, 40);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);  /* not latched */
    r.o.setpoint_invalid = 1u;
    rig_run(&r, SECOND / 10);
    assert_true((status(&r, EGRFW_DTC_SETPOINT) & EGRFW_DTC_TF) != 0u);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);  /* the last valid setpoint holds */
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_SETPOINT), 0xC401);
}

static void test_diag_cleaning(void **state)
{
    rig_t r;
    int seen_open = 0;
    (void)state;
    rig_init(&r);
    r.cfg.clean.dwell_n = 50u;  /* 25 ms at each end */
    rig_run(&r, 100);
    egrfw_diag_request_cleaning(&r.d);
    for (int k = 0; k < SECOND / 5; k++) {
        rig_tick(&r);
        if (r.d.out.clean_active && r.d.out.setpoint_pct > 99.0f) {
            seen_open = 1;
        }
    }
    assert_true(seen_open);
    assert_false(r.d.out.clean_active);  /* 3 strokes of 50 ms: done */
    /* a fault reaction cancels it */
    egrfw_diag_request_cleaning(&r.d);
    rig_run(&r, 100);
    assert_true(r.d.out.clean_active);
    r.o.vbat_V = 5.0f;
    rig_run(&r, 20);
    assert_false(r.d.out.clean_active);
}

static void test_diag_save_restore(void **state)
{
    rig_t r, s;
    egrfw_diag_nvm_t nvm, bad;
    (void)state;
    memset(&nvm, 0, sizeof(nvm));
    rig_init(&r);
    /* learn the closed stop, and fail a DTC */
    r.o.setpoint_pct = 0.0f;
    r.o.pos_adc = 12u;
    r.v = 0.0f;
    rig_run(&r, 1000);
    assert_int_equal(r.d.stop.learned.closed_valid, 1);
    r.o.pos_adc = 0u;
    rig_run(&r, 100);
    egrfw_diag_save(&r.d, &nvm);
    assert_true((status(&r, EGRFW_DTC_LEARN_CLOSED) & EGRFW_DTC_TNCTOC) == 0u);  /* learned: passed */
    nvm.stick.brk_A[0] = 2.5f;  /* a learned breakaway */
    rig_init(&s);
    assert_int_equal(egrfw_diag_restore(&s.d, &nvm), EGRFW_OK);
    assert_memory_equal(&s.d.dtc.mem, &r.d.dtc.mem, sizeof(s.d.dtc.mem));
    ASSERT_NEAR(s.d.stick.learned.brk_A[0], 2.5f, 0.0f);
    ASSERT_NEAR(s.d.stop.learned.closed_adc, 12.0f, 0.0f);
    /* the next power-up: the new cycle starts from the restored memory */
    egrfw_diag_new_cycle(&s.d, 1u);
    assert_true((status(&s, EGRFW_DTC_POS_LOW) & (EGRFW_DTC_PDTC | EGRFW_DTC_TF)) == EGRFW_DTC_PDTC);
    /* bad parts are named and nothing is restored */
    rig_init(&s);
    bad = nvm;
    bad.stops.closed_valid = 3u;
    assert_int_equal(egrfw_diag_restore(&s.d, &bad),
                     (int32_t)(EGRFW_BAD(egrfw_endstop_nvm_t, closed_valid) + offsetof(egrfw_diag_nvm_t, stops)));
    bad = nvm;
    bad.stick.brk_A[0] = (float)NAN;
    assert_int_equal(egrfw_diag_restore(&s.d, &bad),
                     (int32_t)(1 + offsetof(egrfw_stickmon_nvm_t, brk_A) + offsetof(egrfw_diag_nvm_t, stick)));
    bad = nvm;
    bad.dtc.entry[0].status = EGRFW_DTC_TF;
    assert_int_equal(egrfw_diag_restore(&s.d, &bad),
                     (int32_t)(EGRFW_BAD(egrfw_dtc_entry_t, status) + offsetof(egrfw_dtc_nvm_t, entry) +
                               offsetof(egrfw_diag_nvm_t, dtc)));
    assert_int_equal(s.d.stop.learned.closed_valid, 0);
    assert_int_equal(status(&s, EGRFW_DTC_POS_LOW), EGRFW_DTC_CLEARED);
}

static void test_diag_edges(void **state)
{
    rig_t r;
    const egrfw_freeze_frame_t *ff;
    (void)state;
    rig_init(&r);
    /* non-finite observations: the tick is the controller's; the freeze frame stays finite */
    r.o.nonfinite = 1u;
    r.o.i_meas_A = (float)NAN;
    r.o.vbat_V = (float)NAN;
    r.o.setpoint_pct = (float)INFINITY;
    r.o.pos_pct = (float)NAN;
    for (int k = 0; k < 40; k++) {
        r.o.parts = FRAME_PARTS(k);
        egrfw_diag_step(&r.d, &r.o);
    }
    ff = &r.d.dtc.mem.entry[EGRFW_DTC_INTERNAL].ff;
    assert_true((status(&r, EGRFW_DTC_INTERNAL) & EGRFW_DTC_TF) != 0u);
    assert_true(isfinite(ff->current_A) && isfinite(ff->vbat_V) && isfinite(ff->setpoint_pct) && isfinite(ff->pos_pct));
    ASSERT_NEAR(ff->current_A, 0.0f, 0.0f);  /* a value that is not finite is stored as 0 */
    ASSERT_NEAR(ff->vbat_V, 0.0f, 0.0f);
    ASSERT_NEAR(ff->setpoint_pct, 0.0f, 0.0f);
    ASSERT_NEAR(ff->pos_pct, 0.0f, 0.0f);
    assert_true(ff->t_bridge_C == r.d.bridge.t_C && ff->t_winding_C == r.d.winding.t_C);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
    /* the supply suspension under a more severe reaction does not lower it */
    assert_true(r.d.supply.suspend);
    /* clearing one DTC leaves the others */
    r.o.nonfinite = 0u;
    egrfw_diag_clear(&r.d, EGRFW_DTC_POS_LOW);
    assert_true((status(&r, EGRFW_DTC_INTERNAL) & EGRFW_DTC_TF) != 0u);
    /* no position task for a while: the thermal model gets the mean of the ticks between */
    rig_init(&r);
    r.o.parts = 0u;
    for (int k = 0; k < 1000; k++) {
        r.o.i_meas_A = 5.0f;
        r.o.v_applied_V = 0.5f;
        egrfw_diag_step(&r.d, &r.o);
    }
    assert_int_equal(r.d.i2_n, 1000u);
    ASSERT_NEAR(r.d.i2_sum_A2, 25000.0f, 1.0f);
    r.o.parts = EGRFW_DIAG_PARTS;
    egrfw_diag_step(&r.d, &r.o);
    assert_int_equal(r.d.i2_n, 0u);
    assert_true(r.d.winding.t_C > r.cfg.winding.t_amb_C);
    /* two position ticks in a row: the second sees no current samples, a zero mean */
    egrfw_diag_step(&r.d, &r.o);
    assert_true(isfinite(r.d.winding.t_C));
}

static void test_diag_jam_open_and_current_mode(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    /* closing at the limit against a valve that does not move: stuck open */
    r.o.setpoint_pct = 10.0f;
    r.v = -1.95f;
    rig_run(&r, SECOND / 2);
    assert_true((status(&r, EGRFW_DTC_JAM_OPEN) & EGRFW_DTC_TF) != 0u);
    assert_true((status(&r, EGRFW_DTC_JAM_CLOSED) & EGRFW_DTC_TF) == 0u);
    /* in mode CURRENT (no position controller) there is no jam or deviation monitor */
    rig_init(&r);
    r.o.active = 0u;
    rig_run(&r, WARM);
    r.o.setpoint_pct = 80.0f;
    r.v = 1.95f;
    rig_run(&r, SECOND / 2);
    assert_true(r.d.out.reaction <= EGRFW_REACT_DERATE);  /* the bridge warms up, nothing else */
    assert_no_dtc(&r);
    /* a supply dip during the freeing retry suspends it */
    rig_init(&r);
    rig_run(&r, WARM);
    r.o.setpoint_pct = 80.0f;
    r.v = 1.95f;
    while (r.d.out.reaction != EGRFW_REACT_RETRY) {
        rig_tick(&r);
    }
    r.o.vbat_V = 5.0f;
    rig_run(&r, 10);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_SUSPEND);
    assert_int_equal(r.d.jam.phase, EGRFW_JAM_IDLE);
}

static void test_diag_position_stuck_while_moving(void **state)
{
    rig_t r;
    int k;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    /* the sensor is stuck while the valve runs: 6 V of back-EMF at 5 A */
    for (k = 0; k < SECOND && r.d.out.reaction != EGRFW_REACT_OFF; k++) {
        r.o.v_applied_V = 6.5f;
        r.o.i_meas_A = 5.0f + 0.01f * (float)(k & 3);
        r.o.i_ref_A = 5.0f;
        r.o.parts = FRAME_PARTS(k);
        egrfw_diag_step(&r.d, &r.o);
    }
    assert_true(k < 200);  /* within 10 ms */
    assert_true((status(&r, EGRFW_DTC_POS_STUCK) & EGRFW_DTC_TF) != 0u);
    /* the electrical monitor did not take the EMF for a fault */
    assert_int_equal(status(&r, EGRFW_DTC_CUR_SENSOR) & EGRFW_DTC_TF, 0);
    assert_int_equal(status(&r, EGRFW_DTC_MOTOR_OPEN) & EGRFW_DTC_TF, 0);
}

static void test_diag_current_offset_step_at_a_still_valve(void **state)
{
    rig_t r;
    int k;
    (void)state;
    rig_init(&r);
    r.v = 1.0f;  /* holding 10 A: +10 A on the sensor is within the R band there (R / 2) */
    rig_run(&r, WARM);
    assert_no_dtc(&r);
    r.offset = 10.0f;
    for (k = 0; k < SECOND && (status(&r, EGRFW_DTC_CUR_SENSOR) & EGRFW_DTC_TF) == 0u; k++) {
        rig_tick(&r);
    }
    /* the offset monitor's change test (8 ms debounce on the position task), not the band */
    assert_true(k > 150 && k < 220);
    assert_int_equal(r.d.off.deb.result, EGRFW_TEST_FAIL);
    assert_int_not_equal(r.d.elec.sensor.result, EGRFW_TEST_FAIL);
    rig_run(&r, 2);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_OFF);
}

/* the bridge off at a still valve: the zero point judges the sensor even when an EMF travel
 * from before is left (it cannot grow with no EMF observed); not with the position sensor failed */
static int bridge_off_ticks_to_sensor_fault(rig_t *r, float offset_A, int max)
{
    int k;
    r->o.bridge_on = 0u;
    r->o.v_applied_V = 0.0f;
    for (k = 1; k <= max; k++) {
        r->o.i_meas_A = offset_A + 0.01f * (float)(k & 3);
        r->o.parts = FRAME_PARTS(k);
        egrfw_diag_step(&r->d, &r->o);
        if ((status(r, EGRFW_DTC_CUR_SENSOR) & EGRFW_DTC_TF) != 0u) {
            return k;
        }
    }
    return -1;
}

static void test_diag_zero_point_despite_a_travel_residue(void **state)
{
    rig_t r;
    int n;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    r.d.pos.travel_pct = 0.001f;  /* a hundredth of a count, left from pushing at a stop */
    n = bridge_off_ticks_to_sensor_fault(&r, 3.0f, 1000);
    assert_true(n > r.cfg.elec.off_n && n < r.cfg.elec.off_n + 150);  /* off_n, then the 5 ms debounce */
    /* the same with the position sensor failed: its counts cannot tell a coasting valve */
    rig_init(&r);
    rig_run(&r, WARM);
    r.d.pos.travel_pct = 0.001f;
    r.d.pos.stuck.result = EGRFW_TEST_FAIL;
    assert_int_equal(bridge_off_ticks_to_sensor_fault(&r, 3.0f, 1000), -1);
    /* ... and with the bridge on a travel blocks the still tests as before */
    rig_init(&r);
    rig_run(&r, WARM);
    r.d.pos.travel_pct = 0.001f;
    r.v = 0.0f;
    r.offset = 3.0f;
    rig_run(&r, 1000);
    assert_int_equal(status(&r, EGRFW_DTC_CUR_SENSOR) & EGRFW_DTC_TF, 0);
}

static int unreported(const rig_t *r)
{
    const uint32_t x = (r->d.fail_now ^ r->d.fail_rep) | (r->d.pass_now ^ r->d.pass_rep);
    return __builtin_popcount(x);
}

/* a clear reports every standing result afresh, one DTC a tick, so a tick's cost stays bounded */
static void test_diag_reports_one_dtc_a_tick(void **state)
{
    rig_t r;
    int n;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    assert_int_equal(unreported(&r), 0);
    egrfw_diag_clear(&r.d, EGRFW_DTC_ALL);
    n = unreported(&r);
    assert_true(n > 10);
    while (n > 0) {
        r.o.parts = 0u;  /* no part: only the reporting changes the masks */
        egrfw_diag_step(&r.d, &r.o);
        assert_int_equal(unreported(&r), n - 1);
        n--;
    }
    /* a standing failure is reported once */
    r.o.setpoint_invalid = 1u;
    rig_run(&r, SECOND / 5);
    assert_true((status(&r, EGRFW_DTC_SETPOINT) & EGRFW_DTC_TF) != 0u);
    assert_int_equal(unreported(&r), 0);
}

/* pos_ts: 1 to 255 ticks, rounded to the nearest; else it fails as winding.tau_s; i_max from the
 * derating floors up to 1e3 A, both ends included */
static void test_diag_init_frame_and_limit_edges(void **state)
{
    egrfw_diag_cfg_t c;
    egrfw_diag_t d;
    (void)state;
    egrfw_diag_cfg_default(&c);
#define BAD(field) EGRFW_BAD(egrfw_diag_cfg_t, field)
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 0.5f * TS), EGRFW_OK);  /* 0.5 rounds to 1 */
    assert_int_equal(d.frame_n, 1u);
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 1.1f * TS), EGRFW_OK);
    assert_int_equal(d.frame_n, 1u);
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 0.4f * TS), BAD(winding.tau_s));
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 10.4f * TS), EGRFW_OK);
    assert_int_equal(d.frame_n, 10u);
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 10.6f * TS), EGRFW_OK);
    assert_int_equal(d.frame_n, 11u);
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 255.0f * TS), EGRFW_OK);
    assert_int_equal(d.frame_n, 255u);
    assert_int_equal(d.elec.n, 255u);  /* the electrical step: the frame */
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 256.0f * TS), BAD(winding.tau_s));
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 300.0f * TS), BAD(winding.tau_s));
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, 1000.0f * TS), BAD(winding.tau_s));
    /* i_max */
    c.bridge.i_floor_A = c.winding.i_floor_A;
    assert_int_equal(egrfw_diag_init(&d, &c, c.winding.i_floor_A, TS, POS_TS), EGRFW_OK);
    assert_int_equal(egrfw_diag_init(&d, &c, 1.0e3f, TS, POS_TS), EGRFW_OK);
    assert_int_equal(egrfw_diag_init(&d, &c, 1.2e3f, TS, POS_TS), BAD(winding.i_floor_A));
    c.bridge.i_floor_A = 9.0f;
    c.winding.i_floor_A = 7.0f;
    assert_int_equal(egrfw_diag_init(&d, &c, 9.0f, TS, POS_TS), EGRFW_OK);
#undef BAD
}

/* init starts from nothing: whatever the memory held, the first output is RUN at i_max with
 * nothing judged, and the first tick reports nothing not judged */
static void test_diag_init_is_a_clean_start(void **state)
{
    egrfw_diag_cfg_t c;
    egrfw_diag_t d;
    egrfw_diag_obs_t o;
    (void)state;
    egrfw_diag_cfg_default(&c);
    memset(&d, 0xA5, sizeof(d));
    assert_int_equal(egrfw_diag_init(&d, &c, 20.0f, TS, POS_TS), EGRFW_OK);
    assert_int_equal(d.out.reaction, EGRFW_REACT_RUN);
    ASSERT_NEAR(d.out.i_lim_A, 20.0f, 0.0f);
    ASSERT_NEAR(d.out.i_override_A, 0.0f, 0.0f);
    ASSERT_NEAR(d.out.setpoint_pct, 0.0f, 0.0f);
    assert_int_equal(d.out.clean_active, 0u);
    assert_int_equal(d.confirmed, 0u);
    memset(&o, 0, sizeof(o));
    o.vbat_V = 12.0f;
    o.bridge_on = 1u;
    o.active = 1u;
    {
        uint8_t st[EGRFW_DTC_COUNT];
        for (uint8_t id = 0u; id < EGRFW_DTC_COUNT; id++) {
            st[id] = status_of(&d, id);
        }
        for (int k = 0; k < 30; k++) {
            egrfw_diag_step(&d, &o);  /* no part runs: no monitor judges, nothing is reported */
            for (uint8_t id = 0u; id < EGRFW_DTC_COUNT; id++) {
                if (id != EGRFW_DTC_OVERCURRENT && id != EGRFW_DTC_INTERNAL) {  /* (judged every tick) */
                    assert_int_equal(status_of(&d, id), st[id]);
                }
            }
        }
    }
    assert_int_equal(d.out.reaction, EGRFW_REACT_RUN);
}

/* reset from a dirty state: the monitors start over, the next ticks as in a fresh instance
 * (the DTC memory and the learned values stay) */
static void test_diag_reset_is_a_fresh_start(void **state)
{
    rig_t r;
    egrfw_diag_t *fresh = test_malloc(sizeof(egrfw_diag_t));
    egrfw_diag_obs_t o;
    (void)state;
    rig_init(&r);
    memset(fresh, 0, sizeof(*fresh));
    assert_int_equal(egrfw_diag_init(fresh, &r.cfg, 20.0f, TS, POS_TS), EGRFW_OK);
    /* dirty: a deviation, a jam and its retry, hot parts, an over-current, a cleaning, a bad setpoint */
    rig_run(&r, WARM);
    egrfw_diag_request_cleaning(&r.d);
    r.o.setpoint_pct = 80.0f;
    r.v = 1.95f;
    for (int k = 0; k < SECOND && r.d.out.reaction != EGRFW_REACT_RETRY; k++) {
        rig_tick(&r);
    }
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RETRY);
    rig_run(&r, 37);
    r.o.setpoint_invalid = 1u;
    r.o.nonfinite = 1u;
    rig_run(&r, 5);
    egrfw_diag_reset(&r.d);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);
    ASSERT_NEAR(r.d.out.i_lim_A, 20.0f, 0.0f);
    ASSERT_NEAR(r.d.out.i_override_A, 0.0f, 0.0f);
    ASSERT_NEAR(r.d.out.setpoint_pct, 0.0f, 0.0f);
    assert_int_equal(r.d.tick, 0u);           /* ticks since the last reset */
    assert_int_equal(r.d.i2_n, 0u);           /* no current since */
    ASSERT_NEAR(r.d.i2_sum_A2, 0.0f, 0.0f);
    assert_int_equal(r.d.still_on, 0u);       /* not still until the sensors part says so */
    assert_int_equal(r.d.still_off, 0u);
    assert_int_equal(r.d.fail_now | r.d.pass_now | r.d.latched, 0u);  /* nothing judged */
    /* the monitors as fresh ones */
    assert_memory_equal(&r.d.pos, &fresh->pos, sizeof(fresh->pos));
    assert_memory_equal(&r.d.elec, &fresh->elec, sizeof(fresh->elec));
    assert_memory_equal(&r.d.off, &fresh->off, sizeof(fresh->off));
    assert_memory_equal(&r.d.supply, &fresh->supply, sizeof(fresh->supply));
    assert_memory_equal(&r.d.winding, &fresh->winding, sizeof(fresh->winding));
    assert_memory_equal(&r.d.bridge, &fresh->bridge, sizeof(fresh->bridge));
    assert_memory_equal(&r.d.dev, &fresh->dev, sizeof(fresh->dev));
    assert_memory_equal(&r.d.jam, &fresh->jam, sizeof(fresh->jam));
    assert_memory_equal(&r.d.clean, &fresh->clean, sizeof(fresh->clean));
    assert_memory_equal(&r.d.internal, &fresh->internal, sizeof(fresh->internal));
    assert_memory_equal(&r.d.setpoint, &fresh->setpoint, sizeof(fresh->setpoint));
    assert_int_equal(r.d.stick.result, fresh->stick.result);
    assert_int_equal(r.d.stop.closed_result, fresh->stop.closed_result);
    assert_int_equal(r.d.stop.open_result, fresh->stop.open_result);
    /* and tick by tick the same */
    o = r.o;
    o.setpoint_invalid = 0u;
    o.nonfinite = 0u;
    o.setpoint_pct = 50.0f;
    o.v_applied_V = 0.4f;
    for (uint32_t k = 0u; k < 2000u; k++) {
        o.i_meas_A = 4.0f + 0.01f * (float)(k & 3u);
        o.parts = FRAME_PARTS(k);
        egrfw_diag_step(&r.d, &o);
        egrfw_diag_step(fresh, &o);
        assert_int_equal(r.d.out.reaction, fresh->out.reaction);
        assert_true(r.d.out.i_lim_A == fresh->out.i_lim_A);
        assert_int_equal(r.d.fail_now, fresh->fail_now);
        assert_int_equal(r.d.pass_now, fresh->pass_now);
    }
    test_free(fresh);
}

/* a new operation cycle: the standing results are reported afresh into the new cycle */
static void test_diag_new_cycle_reports_afresh(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    r.o.setpoint_invalid = 1u;
    rig_run(&r, SECOND / 5);
    assert_true((status(&r, EGRFW_DTC_SETPOINT) & EGRFW_DTC_TF) != 0u);
    assert_true((status(&r, EGRFW_DTC_POS_LOW) & EGRFW_DTC_TNCTOC) == 0u);
    egrfw_diag_new_cycle(&r.d, 0u);
    assert_true((status(&r, EGRFW_DTC_POS_LOW) & EGRFW_DTC_TNCTOC) != 0u);
    rig_run(&r, SECOND / 5);
    assert_true((status(&r, EGRFW_DTC_SETPOINT) & EGRFW_DTC_TFTOC) != 0u);  /* failed again this cycle */
    assert_true((status(&r, EGRFW_DTC_POS_LOW) & EGRFW_DTC_TNCTOC) == 0u);  /* passed again this cycle */
}

/* confirmedDTC per DTC, as the memory says: after a report, a restore, a clear */
static void test_diag_confirmed_bits(void **state)
{
    rig_t r, s;
    egrfw_diag_nvm_t nvm;
    uint32_t want = 0u;
    (void)state;
    rig_init(&r);
    rig_run(&r, SECOND / 5);
    assert_int_equal(r.d.confirmed, 0u);  /* a score of passes reported: none confirmed */
    r.o.setpoint_invalid = 1u;
    for (int cycle = 0; cycle < 3; cycle++) {  /* failed in cycle after cycle: confirmed */
        rig_run(&r, SECOND / 5);
        egrfw_diag_new_cycle(&r.d, 1u);
    }
    rig_run(&r, SECOND / 5);
    for (uint8_t k = 0u; k < EGRFW_DTC_COUNT; k++) {
        if ((status(&r, k) & EGRFW_DTC_CDTC) != 0u) {
            want |= 1u << k;
        }
    }
    assert_true((want & (1u << EGRFW_DTC_SETPOINT)) != 0u);
    assert_int_equal(r.d.confirmed, want);
    memset(&nvm, 0, sizeof(nvm));
    egrfw_diag_save(&r.d, &nvm);
    rig_init(&s);
    assert_int_equal(s.d.confirmed, 0u);
    assert_int_equal(egrfw_diag_restore(&s.d, &nvm), EGRFW_OK);
    assert_int_equal(s.d.confirmed, want);
    egrfw_diag_clear(&s.d, EGRFW_DTC_ALL);
    assert_int_equal(s.d.confirmed, 0u);
}

/* the thermal models take the mean I2 of the ticks since the last inputs part */
static void test_diag_thermal_mean_current(void **state)
{
    rig_t a, b;
    float t0;
    (void)state;
    rig_init(&a);
    rig_init(&b);
    a.cfg.winding.tau_s = 0.05f;  /* fast: a frame's heating shows */
    b.cfg.winding.tau_s = 0.05f;
    assert_int_equal(egrfw_diag_init(&a.d, &a.cfg, 20.0f, TS, POS_TS), EGRFW_OK);
    assert_int_equal(egrfw_diag_init(&b.d, &b.cfg, 20.0f, TS, POS_TS), EGRFW_OK);
    a.o.parts = EGRFW_DIAG_PARTS;
    a.o.i_meas_A = 0.0f;
    egrfw_diag_step(&a.d, &a.o);
    b.o = a.o;
    egrfw_diag_step(&b.d, &b.o);
    /* the next thermal tick at once (its own sample of 3 A), or after three more: the same mean */
    a.o.parts = EGRFW_DIAG_PART_THERMAL;
    a.o.i_meas_A = 3.0f;
    egrfw_diag_step(&a.d, &a.o);
    b.o.parts = 0u;
    b.o.i_meas_A = 3.0f;
    for (int k = 0; k < 3; k++) {
        egrfw_diag_step(&b.d, &b.o);
    }
    b.o.parts = EGRFW_DIAG_PART_THERMAL;
    egrfw_diag_step(&b.d, &b.o);
    assert_true(a.d.winding.t_C > a.cfg.winding.t_amb_C);
    assert_true(a.d.winding.t_C == b.d.winding.t_C);
    assert_int_equal(a.d.i2_n, 0u);
    ASSERT_NEAR(a.d.i2_sum_A2, 0.0f, 0.0f);
    /* the next with no finite sample at all: a zero mean, the winding cools; the frame's current is 0 */
    t0 = a.d.winding.t_C;
    a.o.i_meas_A = (float)NAN;
    egrfw_diag_step(&a.d, &a.o);
    assert_true(a.d.winding.t_C < t0);
    ASSERT_NEAR(a.d.frame.i_A, 0.0f, 0.0f);
    assert_int_equal(a.d.i2_n, 0u);
    /* the sample count saturates */
    a.o.parts = 0u;
    a.o.i_meas_A = 1.0f;
    for (int k = 0; k < 70000; k++) {
        egrfw_diag_step(&a.d, &a.o);
    }
    assert_int_equal(a.d.i2_n, 0xFFFFu);
}

/* each part judges in its own tick (D21): the supply alone, the thermal models alone report
 * theirs; the cleaning routine runs only in the performance part's ticks */
static void test_diag_parts_in_their_own_ticks(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    r.o.parts = EGRFW_DIAG_PART_SUPPLY;
    for (int k = 0; k < 200; k++) {
        egrfw_diag_step(&r.d, &r.o);
    }
    assert_true((status(&r, EGRFW_DTC_VBAT_HIGH) & EGRFW_DTC_TNCTOC) == 0u);
    assert_true((status(&r, EGRFW_DTC_SETPOINT) & EGRFW_DTC_TNCTOC) == 0u);
    assert_true((status(&r, EGRFW_DTC_WINDING_HOT) & EGRFW_DTC_TNCTOC) != 0u);
    rig_init(&r);
    r.o.parts = EGRFW_DIAG_PART_THERMAL;
    for (int k = 0; k < 200; k++) {
        egrfw_diag_step(&r.d, &r.o);
    }
    assert_true((status(&r, EGRFW_DTC_WINDING_HOT) & EGRFW_DTC_TNCTOC) == 0u);
    assert_true((status(&r, EGRFW_DTC_BRIDGE_HOT) & EGRFW_DTC_TNCTOC) == 0u);
    assert_true((status(&r, EGRFW_DTC_VBAT_HIGH) & EGRFW_DTC_TNCTOC) != 0u);
    /* cleaning: requested, but no performance part runs */
    rig_init(&r);
    egrfw_diag_request_cleaning(&r.d);
    r.o.parts = (uint8_t)(EGRFW_DIAG_PARTS & ~EGRFW_DIAG_PART_PERF);
    for (int k = 0; k < 500; k++) {
        egrfw_diag_step(&r.d, &r.o);
        assert_int_equal(r.d.out.clean_active, 0u);
    }
    r.o.parts = EGRFW_DIAG_PART_PERF;
    egrfw_diag_step(&r.d, &r.o);
    assert_int_equal(r.d.out.clean_active, 1u);
}

/* the position controller's friction at its drift bound: the sticking monitor fails (a
 * warning: control goes on) */
static void test_diag_drift_is_sticking(void **state)
{
    rig_t r;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    assert_true((status(&r, EGRFW_DTC_STICKING) & EGRFW_DTC_TF) == 0u);
    egrfw_diag_drift(&r.d, 1u);
    rig_run(&r, 100);
    assert_true((status(&r, EGRFW_DTC_STICKING) & EGRFW_DTC_TF) != 0u);
    assert_int_equal(r.d.out.reaction, EGRFW_REACT_RUN);
}

/* the freeing retry: the reaction follows it in the tick it starts and in the tick it ends */
static void test_diag_retry_reaction_in_its_tick(void **state)
{
    rig_t r;
    int started = 0, ended = 0;
    (void)state;
    rig_init(&r);
    rig_run(&r, WARM);
    r.o.setpoint_pct = 80.0f;
    r.v = 1.95f;
    for (int k = 0; k < SECOND && r.d.out.reaction != EGRFW_REACT_OFF; k++) {
        const uint8_t was = r.d.jam.phase;
        rig_tick(&r);
        if (was == EGRFW_JAM_IDLE && r.d.jam.phase != EGRFW_JAM_IDLE) {
            assert_int_equal(r.d.out.reaction, EGRFW_REACT_RETRY);
            started++;
        }
        if (was != EGRFW_JAM_IDLE && r.d.jam.phase == EGRFW_JAM_IDLE) {
            assert_int_not_equal(r.d.out.reaction, EGRFW_REACT_RETRY);
            ended++;
        }
    }
    assert_true(started > 0 && ended > 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_diag_reports_one_dtc_a_tick),
        cmocka_unit_test(test_diag_init_names_the_field),
        cmocka_unit_test(test_diag_healthy_hold_sets_nothing),
        cmocka_unit_test(test_diag_current_offset_step_at_a_still_valve),
        cmocka_unit_test(test_diag_zero_point_despite_a_travel_residue),
        cmocka_unit_test(test_diag_position_sensor_open_is_latched_safe_state),
        cmocka_unit_test(test_diag_crank_dip_suspends_and_resumes_without_dtc),
        cmocka_unit_test(test_diag_thermal_derating),
        cmocka_unit_test(test_diag_jam_retry_then_safe_state),
        cmocka_unit_test(test_diag_deviation_blocked_by_a_circuit_fault),
        cmocka_unit_test(test_diag_internal_and_setpoint),
        cmocka_unit_test(test_diag_cleaning),
        cmocka_unit_test(test_diag_save_restore),
        cmocka_unit_test(test_diag_edges),
        cmocka_unit_test(test_diag_jam_open_and_current_mode),
        cmocka_unit_test(test_diag_position_stuck_while_moving),
        cmocka_unit_test(test_diag_init_frame_and_limit_edges),
        cmocka_unit_test(test_diag_init_is_a_clean_start),
        cmocka_unit_test(test_diag_reset_is_a_fresh_start),
        cmocka_unit_test(test_diag_new_cycle_reports_afresh),
        cmocka_unit_test(test_diag_confirmed_bits),
        cmocka_unit_test(test_diag_thermal_mean_current),
        cmocka_unit_test(test_diag_parts_in_their_own_ticks),
        cmocka_unit_test(test_diag_drift_is_sticking),
        cmocka_unit_test(test_diag_retry_reaction_in_its_tick),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
