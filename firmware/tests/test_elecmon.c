#include <math.h>
#include <string.h>
#include "test_util.h"
#include "diag_test_util.h"
#include "egrfw/elecmon.h"
#include "egrfw/diag.h"

#define TS 50.0e-6f

static egrfw_elecmon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.elec;
}

#define BAD(field) EGRFW_BAD(egrfw_elecmon_cfg_t, field)

/* one tick of a monitor that steps every tick (n = 1: the sample and the step together) */
static void tick1(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o, uint8_t still)
{
    egrfw_elecmon_sample(m, o);
    egrfw_elecmon_step(m, o, still);
}
#define BAD_DEB(sub, field) ((int32_t)(EGRFW_BAD(egrfw_debounce_cfg_t, field) + offsetof(egrfw_elecmon_cfg_t, sub)))

static int32_t init_with(egrfw_elecmon_cfg_t *c)
{
    egrfw_elecmon_t m;
    return egrfw_elecmon_init(&m, c, TS, 1u);
}

static void test_elecmon_init_names_the_field(void **state)
{
    egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    (void)state;
    assert_int_equal(init_with(&c), EGRFW_OK);
#define CHECK(field, value, code)     \
    do {                              \
        c = cfg_default();            \
        c.field = (value);            \
        assert_int_equal(init_with(&c), (code)); \
    } while (0)
    CHECK(r_ohm, 0.0f, BAD(r_ohm));
    CHECK(r_ohm, 200.0f, BAD(r_ohm));
    CHECK(l_H, 0.0f, BAD(l_H));
    CHECK(l_H, 2.0f, BAD(l_H));
    CHECK(l_H, 1.0e-6f, BAD(l_H));  /* tau 10 us: shorter than the 50 us tick */
    CHECK(rl_tol, 0.9f, BAD(rl_tol));
    CHECK(rl_tol, -0.1f, BAD(rl_tol));
    CHECK(band_A, 0.0f, BAD(band_A));
    CHECK(filt, 0.0f, BAD(filt));
    CHECK(filt, 1.5f, BAD(filt));
    CHECK(open_max_A, (float)NAN, BAD(open_max_A));
    CHECK(open_expect_A, 0.5f, BAD(open_expect_A));  /* not above open_max_A */
    CHECK(sat_duty, 0.0f, BAD(sat_duty));
    CHECK(short_min_A, 0.0f, BAD(short_min_A));
    CHECK(short_ratio, 1.0f, BAD(short_ratio));
    CHECK(frozen_V, 0.0f, BAD(frozen_V));
    CHECK(oc_A, -1.0f, BAD(oc_A));
    CHECK(emf_band_V, -0.1f, BAD(emf_band_V));
    CHECK(frozen_n, 1u, BAD(frozen_n));
    CHECK(off_n, 0u, BAD(off_n));
    CHECK(open_deb.inc, 0, BAD_DEB(open_deb, inc));
    CHECK(open_sat_deb.dec, 0, BAD_DEB(open_sat_deb, dec));
    CHECK(short_deb.fail_at, 0, BAD_DEB(short_deb, fail_at));
    CHECK(sensor_deb.pass_at, 1, BAD_DEB(sensor_deb, pass_at));
    CHECK(oc_deb.inc, -1, BAD_DEB(oc_deb, inc));
    CHECK(rl_tol, 0.0f, EGRFW_OK);
    CHECK(emf_band_V, 0.0f, EGRFW_OK);
#undef CHECK
    c = cfg_default();
    assert_int_equal(egrfw_elecmon_init(&m, &c, 0.0f, 1u), BAD(l_H));
    assert_int_equal(egrfw_elecmon_init(&m, &c, 2.0e-3f, 1u), BAD(l_H));
}

/* on each edge of each range, just inside and just outside */
static void test_elecmon_init_range_edges(void **state)
{
    egrfw_elecmon_cfg_t c;
    egrfw_elecmon_t m;
    (void)state;
#define CHECK2(f1, v1, f2, v2, code)  \
    do {                              \
        c = cfg_default();            \
        c.f1 = (v1);                  \
        c.f2 = (v2);                  \
        assert_int_equal(init_with(&c), (code)); \
    } while (0)
    CHECK2(r_ohm, 1.0e-4f, l_H, 1.0e-4f, EGRFW_OK);
    CHECK2(r_ohm, 0.9e-4f, l_H, 1.0e-4f, BAD(r_ohm));
    CHECK2(r_ohm, 100.0f, l_H, 1.0f, EGRFW_OK);
    CHECK2(r_ohm, 101.0f, l_H, 1.0f, BAD(r_ohm));
    CHECK2(l_H, 1.0e-7f, r_ohm, 1.0e-3f, EGRFW_OK);
    CHECK2(l_H, 0.9e-7f, r_ohm, 1.0e-3f, BAD(l_H));
    CHECK2(l_H, 1.0f, r_ohm, 0.1f, EGRFW_OK);
    CHECK2(l_H, 1.01f, r_ohm, 0.1f, BAD(l_H));
    CHECK2(filt, 1.0e-6f, off_n, 1u, EGRFW_OK);
    CHECK2(filt, 0.9e-6f, off_n, 1u, BAD(filt));
    CHECK2(filt, 1.0f, frozen_n, 2u, EGRFW_OK);
    CHECK2(short_ratio, 1.2f, rl_tol, 0.8f, EGRFW_OK);
#undef CHECK2
    c = cfg_default();
    c.l_H = 1.0f;
    c.r_ohm = 1.0f;
    assert_int_equal(egrfw_elecmon_init(&m, &c, 1.0e-7f, 1u), EGRFW_OK);
    assert_int_equal(egrfw_elecmon_init(&m, &c, 0.9e-7f, 1u), BAD(l_H));
    assert_int_equal(egrfw_elecmon_init(&m, &c, 1.0f, 1u), EGRFW_OK);  /* ts up to L / R */
}

/* a still armature: the true current, the sensor's reading and the observation */
typedef struct {
    float r_ohm;        /* true resistance */
    float i_true;
    float offset;       /* sensor offset */
    float noise;        /* sensor noise amplitude */
    uint32_t rng;
    egrfw_diag_obs_t o;
} plant_t;

static void plant_init(plant_t *p, float r_ohm)
{
    p->r_ohm = r_ohm;
    p->i_true = 0.0f;
    p->offset = 0.0f;
    p->noise = 0.05f;
    p->rng = 1u;
    p->o.i_meas_A = 0.0f;
    p->o.vbat_V = 12.0f;
    p->o.v_applied_V = 0.0f;
    p->o.i_ref_A = 0.0f;
    p->o.setpoint_pct = 50.0f;
    p->o.pos_pct = 50.0f;
    p->o.spring_A = 0.0f;
    p->o.pos_adc = 512u;
    p->o.parts = 0u;
    p->o.bridge_on = 1u;
    p->o.active = 1u;
    p->o.nonfinite = 0u;
    p->o.setpoint_invalid = 0u;
}

static float noise(plant_t *p)
{
    p->rng = p->rng * 1664525u + 1013904223u;
    return p->noise * ((float)(p->rng >> 8) * (1.0f / 8388608.0f) - 1.0f);
}

/* v over the period that ends now; the exact first-order step of a still RL load */
static void plant_step(plant_t *p, float v)
{
    const float a = t_exp_neg(TS * p->r_ohm / 1.0e-4f);
    p->i_true = a * p->i_true + (1.0f - a) * (p->o.bridge_on ? v : 0.0f) / p->r_ohm;
    p->o.v_applied_V = p->o.bridge_on ? v : 0.0f;
    p->o.i_meas_A = p->i_true + p->offset + noise(p);
}

static int run(egrfw_elecmon_t *m, plant_t *p, float v, uint8_t still, int n)
{
    for (int k = 0; k < n; k++) {
        plant_step(p, v);
        tick1(m, &p->o, still);
    }
    return n;
}

static void assert_healthy(const egrfw_elecmon_t *m)
{
    assert_int_not_equal(egrfw_elecmon_open(m), EGRFW_TEST_FAIL);
    assert_int_not_equal(m->shrt.result, EGRFW_TEST_FAIL);
    assert_int_not_equal(m->sensor.result, EGRFW_TEST_FAIL);
    assert_int_not_equal(m->oc.result, EGRFW_TEST_FAIL);
}

static void test_elecmon_healthy_valve_within_tolerance(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    const float r[3] = {0.08f, 0.10f, 0.12f};  /* production +-20 % */
    (void)state;
    for (int j = 0; j < 3; j++) {
        egrfw_elecmon_t m;
        plant_t p;
        plant_init(&p, r[j]);
        assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
        /* holding at 0 .. 20 A and steps between them: no failure at any time */
        const float v[5] = {0.0f, 0.5f, 2.0f * r[j] / 0.1f, 0.3f, 0.0f};
        for (int s = 0; s < 5; s++) {
            for (int k = 0; k < 400; k++) {
                run(&m, &p, v[s], 1u, 1);
                assert_healthy(&m);
            }
        }
        run(&m, &p, 0.3f, 1u, 400);
        assert_int_equal(m.shrt.result, EGRFW_TEST_PASS);
        assert_int_equal(m.sensor.result, EGRFW_TEST_PASS);
        assert_int_equal(m.open.result, EGRFW_TEST_PASS);
        assert_int_equal(m.oc.result, EGRFW_TEST_PASS);
    }
}

static int ticks_to(egrfw_elecmon_t *m, plant_t *p, float v, const uint8_t *result, int max)
{
    for (int k = 1; k <= max; k++) {
        run(m, p, v, 1u, 1);
        if (*result == EGRFW_TEST_FAIL) {
            return k;
        }
    }
    return -1;
}

static void test_elecmon_open_load(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    int n;
    (void)state;
    plant_init(&p, 1.0e6f);  /* an open circuit */
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    n = ticks_to(&m, &p, 1.0f, &m.open.result, 400);  /* 1 V would drive 10 A */
    assert_true(n > 0 && n <= 60);  /* the model reaches 3 A, then the 2 ms debounce */
    assert_int_equal(egrfw_elecmon_open(&m), EGRFW_TEST_FAIL);
    assert_int_not_equal(m.sensor.result, EGRFW_TEST_FAIL);  /* it is the circuit, not the sensor */
    assert_int_not_equal(m.shrt.result, EGRFW_TEST_FAIL);
}

/* reset from a dirty state: every test starts over, as in a fresh instance */
static void test_elecmon_reset_is_a_fresh_start(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m, fresh;
    plant_t p, q;
    (void)state;
    plant_init(&p, 1.0e6f);  /* open, then a short, an over-current, a frozen reading */
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    (void)run(&m, &p, 1.0f, 1u, 400);
    p.r_ohm = 0.01f;
    (void)run(&m, &p, 6.0f, 1u, 400);
    p.o.bridge_on = 0u;
    (void)run(&m, &p, 0.0f, 1u, 400);
    p.o.bridge_on = 1u;
    (void)run(&m, &p, 3.0f, 0u, 50);
    egrfw_elecmon_reset(&m);
    assert_int_equal(egrfw_elecmon_open(&m), EGRFW_TEST_NONE);
    assert_int_equal(m.shrt.result, EGRFW_TEST_NONE);
    assert_int_equal(m.sensor.result, EGRFW_TEST_NONE);
    assert_int_equal(m.oc.result, EGRFW_TEST_NONE);
    ASSERT_NEAR(egrfw_elecmon_take_emf(&m), 0.0f, 0.0f);
    ASSERT_NEAR(m.i_model_A, 0.0f, 0.0f);
    ASSERT_NEAR(m.i_filt_A, 0.0f, 0.0f);
    ASSERT_NEAR(m.r_filt_A, 0.0f, 0.0f);
    ASSERT_NEAR(m.i_prev_A, 0.0f, 0.0f);
    ASSERT_NEAR(m.v_prev_V, 0.0f, 0.0f);
    ASSERT_NEAR(m.frozen_V, 0.0f, 0.0f);
    ASSERT_NEAR(m.emf_V, 0.0f, 0.0f);
    ASSERT_NEAR(m.emf_lo_V, 0.0f, 0.0f);
    assert_int_equal(m.frozen, 0u);
    assert_int_equal(m.off, 0u);
    assert_int_equal(m.started, 0u);
    /* then the same as a fresh one, tick by tick */
    assert_int_equal(egrfw_elecmon_init(&fresh, &c, TS, 1u), EGRFW_OK);
    plant_init(&p, 0.1f);
    plant_init(&q, 0.1f);
    for (int k = 0; k < 600; k++) {
        const float v = (k < 300) ? 2.0f : -1.0f;
        plant_step(&p, v);
        plant_step(&q, v);
        tick1(&m, &p.o, (uint8_t)(k % 7 != 0));
        tick1(&fresh, &q.o, (uint8_t)(k % 7 != 0));
        assert_true(m.i_model_A == fresh.i_model_A && m.r_filt_A == fresh.r_filt_A);
        assert_true(m.emf_V == fresh.emf_V);
        assert_int_equal(m.shrt.count, fresh.shrt.count);
        assert_int_equal(m.oc.count, fresh.oc.count);
        assert_int_equal(m.open.count, fresh.open.count);
    }
}

static void test_elecmon_open_load_while_moving(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    (void)state;
    plant_init(&p, 1.0e6f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    p.o.i_ref_A = 20.0f;
    for (int k = 0; k < 199; k++) {
        plant_step(&p, 12.0f);  /* the current loop saturated */
        tick1(&m, &p.o, 0u);
    }
    assert_int_not_equal(m.open_sat.result, EGRFW_TEST_FAIL);
    run(&m, &p, 12.0f, 0u, 2);
    assert_int_equal(m.open_sat.result, EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_elecmon_open(&m), EGRFW_TEST_FAIL);
    assert_int_equal(m.open.result, EGRFW_TEST_NONE);  /* the still test never ran */
    /* a saturated duty with current: a fast move, passes; without saturation: no verdict */
    egrfw_elecmon_reset(&m);
    plant_init(&p, 0.3f);
    p.o.i_ref_A = 20.0f;
    run(&m, &p, 12.0f, 0u, 100);
    assert_int_equal(m.open_sat.result, EGRFW_TEST_PASS);
    /* when the valve stops the model starts from the measured current: no transient */
    run(&m, &p, 12.0f, 1u, 1);
    ASSERT_NEAR(m.i_model_A, m.a * (m.i_filt_A + m.b * 12.0f), 2.0f);
    egrfw_elecmon_reset(&m);
    p.o.vbat_V = 0.0f;
    run(&m, &p, 12.0f, 0u, 100);
    assert_int_equal(m.open_sat.result, EGRFW_TEST_NONE);
}

static void test_elecmon_short(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    int n;
    (void)state;
    plant_init(&p, 0.01f);  /* the winding shorted: a tenth of its resistance */
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    /* 50 A flow where 5 A should; the shorted winding's own time constant is 10 ms, so the
     * current passes 30.5 A (3 x (the model's + a creeping valve's emf_band / R) + band)
     * after 9.4 ms, then 2 ms debounce */
    n = ticks_to(&m, &p, 0.5f, &m.shrt.result, 400);
    assert_true(n > 150 && n <= 300);
    assert_int_not_equal(m.sensor.result, EGRFW_TEST_FAIL);
    assert_int_not_equal(egrfw_elecmon_open(&m), EGRFW_TEST_FAIL);
}

static void test_elecmon_sensor_offset_still_and_off(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    int n;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    run(&m, &p, 0.3f, 1u, 400);
    p.offset = 2.0f;  /* 5 A read where 3 A flows: a resistance 40 % low would read the same */
    run(&m, &p, 0.3f, 1u, 400);
    assert_int_equal(m.sensor.result, EGRFW_TEST_PASS);
    assert_int_equal(m.shrt.result, EGRFW_TEST_PASS);
    /* where no current flows the offset shows: the zero point */
    n = ticks_to(&m, &p, 0.0f, &m.sensor.result, 400);
    assert_true(n > 0 && n <= 200);  /* 5 ms of residual evidence once the current decayed */
    assert_int_not_equal(m.shrt.result, EGRFW_TEST_FAIL);
    /* a large offset at the zero point is the sensor's too, not a short */
    egrfw_elecmon_reset(&m);
    plant_init(&p, 0.1f);
    p.offset = 4.0f;
    run(&m, &p, 0.0f, 1u, 400);
    assert_int_equal(m.sensor.result, EGRFW_TEST_FAIL);
    assert_int_not_equal(m.shrt.result, EGRFW_TEST_FAIL);
    /* a reading of the wrong sign */
    egrfw_elecmon_reset(&m);
    plant_init(&p, 0.1f);
    run(&m, &p, 0.5f, 1u, 400);
    p.offset = -8.0f;
    n = ticks_to(&m, &p, 0.5f, &m.sensor.result, 400);
    assert_true(n > 0 && n <= 120);
    assert_int_not_equal(egrfw_elecmon_open(&m), EGRFW_TEST_FAIL);
    /* bridge off and the valve still: no current can flow, the reading is the offset */
    egrfw_elecmon_reset(&m);
    plant_init(&p, 0.1f);
    p.o.bridge_on = 0u;
    p.offset = -1.0f;
    run(&m, &p, 0.0f, 1u, c.off_n - 1);
    assert_int_equal(m.sensor.result, EGRFW_TEST_NONE);
    n = ticks_to(&m, &p, 0.0f, &m.sensor.result, 200);
    assert_true(n > 0 && n <= 110);
    /* a zero reading with the bridge off passes */
    egrfw_elecmon_reset(&m);
    p.offset = 0.0f;
    run(&m, &p, 0.0f, 1u, 300);
    assert_int_equal(m.sensor.result, EGRFW_TEST_PASS);
    /* ... but not while the valve moves (it may generate) */
    egrfw_elecmon_reset(&m);
    p.offset = 3.0f;
    run(&m, &p, 0.0f, 0u, 300);
    assert_int_equal(m.sensor.result, EGRFW_TEST_NONE);
}

static void test_elecmon_frozen_reading(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    int k;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    run(&m, &p, 0.5f, 0u, 100);
    /* the sensor sticks at 0 A while the current loop winds the voltage up, valve moving */
    for (k = 1; k <= 40; k++) {
        p.o.v_applied_V = 0.5f + 0.05f * (float)k;
        p.o.i_meas_A = 0.0f;
        tick1(&m, &p.o, 0u);
        if (m.sensor.result == EGRFW_TEST_FAIL) {
            break;
        }
    }
    assert_true(k >= 10 && k <= 25);  /* within ~1 ms: before the true current gets far */
    /* a constant reading with a constant voltage is no evidence */
    egrfw_elecmon_reset(&m);
    for (k = 0; k < 300; k++) {
        p.o.v_applied_V = 0.5f;
        p.o.i_meas_A = 5.0f;
        tick1(&m, &p.o, 0u);
    }
    assert_int_not_equal(m.sensor.result, EGRFW_TEST_FAIL);
    assert_true(m.frozen >= 299u);  /* the first reading has none to match */
}

static void test_elecmon_overcurrent(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    p.noise = 0.0f;
    for (int k = 0; k < 9; k++) {
        p.o.i_meas_A = 31.0f;
        tick1(&m, &p.o, 0u);
    }
    assert_int_not_equal(m.oc.result, EGRFW_TEST_FAIL);  /* a 0.45 ms transient */
    tick1(&m, &p.o, 0u);
    assert_int_equal(m.oc.result, EGRFW_TEST_FAIL);
    p.o.i_meas_A = -3.0e38f;  /* finite, wild */
    tick1(&m, &p.o, 1u);
    assert_true(isfinite(m.i_filt_A) && isfinite(m.r_filt_A) && isfinite(m.emf_V) && isfinite(m.i_model_A));
}

static void test_elecmon_nonfinite_tick_is_skipped(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    egrfw_elecmon_t before;
    (void)state;
    memset(&m, 0, sizeof(m));  /* padding too: compared byte by byte */
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    run(&m, &p, 0.5f, 1u, 50);
    before = m;
    p.o.i_meas_A = (float)NAN;
    tick1(&m, &p.o, 1u);
    p.o.i_meas_A = 1.0f;
    p.o.v_applied_V = (float)INFINITY;
    tick1(&m, &p.o, 1u);
    p.o.v_applied_V = 1.0f;
    p.o.vbat_V = (float)NAN;
    tick1(&m, &p.o, 1u);
    p.o.vbat_V = 12.0f;
    p.o.i_ref_A = (float)NAN;
    tick1(&m, &p.o, 1u);
    assert_memory_equal(&m, &before, sizeof(m));
}

static void test_elecmon_emf_observer(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    float s;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    /* a valve running at 8 V of back-EMF, 2 A: v = 8 + 0.2 */
    p.noise = 0.0f;
    for (int k = 0; k < 200; k++) {
        p.o.v_applied_V = 8.2f;
        p.o.i_meas_A = 2.0f;
        tick1(&m, &p.o, 0u);
    }
    ASSERT_NEAR(m.emf_V, 8.0f, 0.01f);
    ASSERT_NEAR(m.emf_lo_V, 8.0f - c.rl_tol * 0.2f - 0.5f, 0.01f);
    s = egrfw_elecmon_take_emf(&m);
    assert_true(s > 190.0f * 7.35f * TS && s < 200.0f * 7.45f * TS);
    ASSERT_NEAR(egrfw_elecmon_take_emf(&m), 0.0f, 0.0f);
    /* braking (negative EMF) counts by its magnitude */
    for (int k = 0; k < 200; k++) {
        p.o.v_applied_V = -8.2f;
        p.o.i_meas_A = -2.0f;
        tick1(&m, &p.o, 0u);
    }
    ASSERT_NEAR(m.emf_lo_V, 8.0f - c.rl_tol * 0.2f - 0.5f, 0.01f);
    /* bridge off: nothing observed */
    p.o.bridge_on = 0u;
    tick1(&m, &p.o, 0u);
    ASSERT_NEAR(m.emf_lo_V, 0.0f, 0.0f);
    ASSERT_NEAR(m.emf_V, 0.0f, 0.0f);
}

/* --- the step every n ticks, on the frame's means (the supervisor's 2 kHz step) --- */
#define N 10u

/* n ticks of the plant and their samples, then the step */
static void frame(egrfw_elecmon_t *m, plant_t *p, float v, uint8_t still)
{
    for (unsigned k = 0u; k < N; k++) {
        plant_step(p, v);
        egrfw_elecmon_sample(m, &p->o);
    }
    egrfw_elecmon_step(m, &p->o, still);
}

static int frames_to(egrfw_elecmon_t *m, plant_t *p, float v, const uint8_t *result, int max)
{
    for (int k = 1; k <= max; k++) {
        frame(m, p, v, 1u);
        if (*result == EGRFW_TEST_FAIL) {
            return k;
        }
    }
    return -1;
}

static void test_elecmon_frame_init(void **state)
{
    egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    (void)state;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 0u), BAD(filt));  /* no step period */
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, (uint8_t)N), EGRFW_OK);
    ASSERT_NEAR(m.step_s, 10.0f * TS, 1e-9f);
    ASSERT_NEAR(m.filt, 1.0f - 0.3486784f, 1e-5f);  /* ten ticks of 0.1: 1 - 0.9^10 */
    assert_int_equal(m.frozen_w, 250u);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 11u), EGRFW_OK);
    assert_int_equal(m.frozen_w, 255u);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 20u), EGRFW_OK);
    assert_int_equal(m.frozen_w, 255u);  /* at most what the debouncer's step takes */
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    ASSERT_NEAR(m.filt, c.filt, 0.0f);  /* n = 1: the tick's own */
}

/* the healthy valve and the faults, judged on the frame's means: the same verdicts, the
 * debounce times in ticks as at n = 1 (to a frame) */
static void test_elecmon_frame_verdicts(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    int n;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, (uint8_t)N), EGRFW_OK);
    const float v[4] = {0.0f, 0.5f, 2.0f, 0.3f};
    for (int s = 0; s < 4; s++) {
        for (int k = 0; k < 40; k++) {
            frame(&m, &p, v[s], 1u);
            assert_healthy(&m);
        }
    }
    assert_int_equal(m.shrt.result, EGRFW_TEST_PASS);
    assert_int_equal(m.sensor.result, EGRFW_TEST_PASS);
    assert_int_equal(m.open.result, EGRFW_TEST_PASS);
    /* an open circuit: 2 ms of debounce once the model expects 3 A */
    plant_init(&p, 1.0e6f);
    egrfw_elecmon_reset(&m);
    n = frames_to(&m, &p, 1.0f, &m.open.result, 40);
    assert_true(n > 0 && n <= 6);
    assert_int_not_equal(m.sensor.result, EGRFW_TEST_FAIL);
    /* an offset where no current flows: the sensor's */
    plant_init(&p, 0.1f);
    p.offset = 4.0f;
    egrfw_elecmon_reset(&m);
    n = frames_to(&m, &p, 0.0f, &m.sensor.result, 40);
    assert_true(n > 0 && n <= 12);
    assert_int_not_equal(m.shrt.result, EGRFW_TEST_FAIL);
    /* bridge off and still: after off_n ticks a reading is an offset */
    plant_init(&p, 0.1f);
    p.o.bridge_on = 0u;
    p.offset = -1.0f;
    egrfw_elecmon_reset(&m);
    n = frames_to(&m, &p, 0.0f, &m.sensor.result, 40);
    assert_true(n > (int)(c.off_n / N) && n <= 22);
}

/* a stuck reading under a moving voltage: a whole frame of it counts 25 per tick */
static void test_elecmon_frame_frozen(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, (uint8_t)N), EGRFW_OK);
    frame(&m, &p, 0.5f, 0u);
    for (unsigned k = 0u; k < N; k++) {
        p.o.v_applied_V = 0.5f + 0.1f * (float)k;
        p.o.i_meas_A = 0.0f;
        egrfw_elecmon_sample(&m, &p.o);
    }
    assert_true(m.frozen_seen);
    egrfw_elecmon_step(&m, &p.o, 0u);
    assert_int_equal(m.sensor.result, EGRFW_TEST_FAIL);
    assert_int_equal(m.frozen_seen, 0u);  /* the next frame starts over */
}

/* a frame the monitor cannot judge: switched within it, short, or with a non-finite tick */
static void test_elecmon_frame_no_verdict(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    egrfw_debounce_t before;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, (uint8_t)N), EGRFW_OK);
    for (int k = 0; k < 30; k++) {
        frame(&m, &p, 0.5f, 1u);
    }
    /* the bridge switched off within the frame: no verdict, the model follows the measurement */
    before = m.sensor;
    m.off = 7u;
    for (unsigned k = 0u; k < N; k++) {
        p.o.bridge_on = (uint8_t)(k < N / 2u);
        plant_step(&p, 0.5f);
        egrfw_elecmon_sample(&m, &p.o);
    }
    assert_int_equal(m.on_n, N / 2u);
    egrfw_elecmon_step(&m, &p.o, 1u);
    assert_int_equal(m.sensor.count, before.count);
    assert_int_equal(m.off, 0u);
    ASSERT_NEAR(m.i_model_A, m.i_filt_A, 0.0f);
    /* a partial frame (after a reset of the caller's schedule): judged nothing, the sums start over */
    p.o.bridge_on = 1u;
    before = m.sensor;
    for (unsigned k = 0u; k < N - 1u; k++) {
        plant_step(&p, 0.5f);
        egrfw_elecmon_sample(&m, &p.o);
    }
    egrfw_elecmon_step(&m, &p.o, 1u);
    assert_int_equal(m.sensor.count, before.count);
    assert_int_equal(m.count, 0u);
    ASSERT_NEAR(m.sum_i_A, 0.0f, 0.0f);
    /* a non-finite tick in the frame */
    for (unsigned k = 0u; k < N; k++) {
        plant_step(&p, 0.5f);
        if (k == 3u) {
            p.o.vbat_V = (float)NAN;
        }
        egrfw_elecmon_sample(&m, &p.o);
        p.o.vbat_V = 12.0f;
    }
    assert_int_equal(m.skip, 1u);
    assert_int_equal(m.count, N - 1u);
    egrfw_elecmon_step(&m, &p.o, 1u);
    assert_int_equal(m.sensor.count, before.count);
    assert_int_equal(m.skip, 0u);
    /* wild finite readings: the means are limited, the filters stay finite */
    for (unsigned k = 0u; k < N; k++) {
        p.o.i_meas_A = (k & 1u) ? 3.0e38f : 2.0e38f;
        p.o.v_applied_V = 3.0e38f;
        egrfw_elecmon_sample(&m, &p.o);
    }
    egrfw_elecmon_step(&m, &p.o, 1u);
    assert_true(isfinite(m.i_filt_A) && isfinite(m.r_filt_A) && isfinite(m.emf_V) && isfinite(m.i_model_A));
}

/* --- the tests' edges and the model's pieces, each from the header's description --- */

/* an observation of a still valve, noise-free, set by hand */
static egrfw_diag_obs_t obs(float i, float v)
{
    plant_t p;
    plant_init(&p, 0.1f);
    p.o.i_meas_A = i;
    p.o.v_applied_V = v;
    return p.o;
}

/* a winding at the low edge of the R tolerance (R (1 - rl_tol) and a little): its larger current
 * is within the band, the sensor passes (the band is band_A + rl_tol / (1 - rl_tol) |i_model|) */
static void test_elecmon_band_covers_the_resistance_tolerance(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    (void)state;
    plant_init(&p, c.r_ohm * (1.0f - c.rl_tol) * 1.05f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 0; k < 400; k++) {
        run(&m, &p, 0.4f, 1u, 1);  /* 4 A expected, 7.6 A flow */
        assert_healthy(&m);
    }
    assert_int_equal(m.sensor.result, EGRFW_TEST_PASS);
    assert_int_equal(m.shrt.result, EGRFW_TEST_PASS);
}

/* n samples of (i[k], v[k]) into a monitor that steps every N ticks: 1 when a stuck reading was seen */
static uint8_t frozen_seen(const egrfw_elecmon_cfg_t *c, const float *i, const float *v, unsigned n)
{
    egrfw_elecmon_t m;
    assert_int_equal(egrfw_elecmon_init(&m, c, TS, (uint8_t)N), EGRFW_OK);
    for (unsigned k = 0u; k < n; k++) {
        egrfw_diag_obs_t o = obs(i[k], v[k]);
        egrfw_elecmon_sample(&m, &o);
    }
    return m.frozen_seen;
}

/* the run of identical readings and the voltage's travel over it start over at every live reading */
static void test_elecmon_frozen_run_starts_over(void **state)
{
    egrfw_elecmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(c.frozen_n, 4u);  /* the sequences below are written for 4 ticks, 0.5 V */
    ASSERT_NEAR(c.frozen_V, 0.5f, 0.0f);
    {   /* 3 repeats moving 0.6 V, a live reading, 3 repeats again: never 4 in a row */
        const float i[9] = {1.0f, 1.0f, 1.0f, 1.0f, 2.0f, 2.0f, 2.0f, 2.0f, 3.0f};
        const float v[9] = {0.0f, 0.2f, 0.4f, 0.6f, 0.8f, 1.0f, 1.2f, 1.4f, 1.6f};
        assert_int_equal(frozen_seen(&c, i, v, 9u), 0u);
        /* ... and 4 repeats moving 0.8 V: stuck */
        const float i4[6] = {1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 3.0f};
        assert_int_equal(frozen_seen(&c, i4, v, 6u), 1u);
    }
    {   /* 3 repeats moving 0.45 V, a live reading, 4 repeats moving 0.1 V: the travel is the run's */
        const float i[10] = {1.0f, 1.0f, 1.0f, 1.0f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 3.0f};
        const float v[10] = {0.0f, 0.15f, 0.3f, 0.45f, 0.45f, 0.475f, 0.5f, 0.525f, 0.55f, 0.55f};
        assert_int_equal(frozen_seen(&c, i, v, 10u), 0u);
    }
    {   /* the voltage moved by exactly frozen_V over the run: stuck */
        const float i[8] = {1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f};
        const float v[8] = {0.0f, 0.125f, 0.25f, 0.375f, 0.5f, 0.5f, 0.5f, 0.5f};
        assert_int_equal(frozen_seen(&c, i, v, 8u), 1u);
        const float w[8] = {0.0f, 0.125f, 0.25f, 0.375f, 0.375f, 0.375f, 0.375f, 0.375f};
        assert_int_equal(frozen_seen(&c, i, w, 8u), 0u);
    }
    {   /* a larger frozen_V: the voltage must travel that far */
        const float i[8] = {1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f};
        const float v[8] = {0.0f, 0.5f, 1.0f, 1.5f, 2.0f, 2.5f, 3.0f, 3.5f};
        c.frozen_V = 2.0f;
        assert_int_equal(frozen_seen(&c, i, v, 8u), 1u);
        c.frozen_V = 4.0f;
        assert_int_equal(frozen_seen(&c, i, v, 8u), 0u);
    }
}

/* a still valve whose current ramps: v = R i + L di/dt, no back-EMF (the model's L di/dt is
 * the change of the current over the step); a constant current from the first step on: none either */
static void test_elecmon_emf_of_a_current_ramp_is_zero(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    (void)state;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 1; k <= 100; k++) {
        const float i = 0.1f * (float)k;  /* 2000 A/s: L di/dt = 0.2 V */
        egrfw_diag_obs_t o = obs(i, c.r_ohm * i + c.l_H * 0.1f / TS);
        tick1(&m, &o, 0u);
        assert_true(fabsf(m.emf_V) < 0.02f);
    }
    ASSERT_NEAR(egrfw_elecmon_take_emf(&m), 0.0f, 0.0f);
    egrfw_elecmon_reset(&m);
    for (int k = 0; k < 50; k++) {
        egrfw_diag_obs_t o = obs(5.0f, 5.0f * c.r_ohm);
        tick1(&m, &o, 0u);
        assert_true(fabsf(m.emf_V) < 1.0e-3f);
    }
    ASSERT_NEAR(egrfw_elecmon_take_emf(&m), 0.0f, 0.0f);
}

/* bridge off: the model current freewheels into the supply, L di/dt = -vbat - R i (backward
 * Euler over the step), until it is gone; then it stays 0 */
static void test_elecmon_model_freewheels_when_off(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    const float a = 1.0f / (1.0f + TS * c.r_ohm / c.l_H);
    egrfw_elecmon_t m;
    (void)state;
    for (int sign = -1; sign <= 1; sign += 2) {
        int zero = 0;
        assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
        for (int k = 0; k < 400; k++) {
            egrfw_diag_obs_t o = obs((float)sign * 5.0f, (float)sign * 0.5f);
            tick1(&m, &o, 1u);
        }
        ASSERT_NEAR(m.i_model_A, (float)sign * 5.0f, 0.05f);
        for (int k = 0; k < 40; k++) {
            egrfw_diag_obs_t o = obs(0.0f, 0.0f);
            const float im = m.i_model_A;
            const float fw = a * (im - (float)sign * TS / c.l_H * 2.0f);  /* a 2 V supply: slow */
            o.bridge_on = 0u;
            o.vbat_V = 2.0f;
            tick1(&m, &o, 1u);
            if ((float)sign * fw > 0.0f) {
                ASSERT_NEAR(m.i_model_A, fw, 1.0e-4f);
            } else {
                ASSERT_NEAR(m.i_model_A, 0.0f, 0.0f);  /* gone: no current the other way */
                zero++;
            }
        }
        assert_true(zero > 20);
    }
    /* no current: none appears */
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 0; k < 10; k++) {
        egrfw_diag_obs_t o = obs(0.0f, 0.0f);
        o.bridge_on = 0u;
        tick1(&m, &o, 1u);
        ASSERT_NEAR(m.i_model_A, 0.0f, 0.0f);
    }
}

/* infinite readings are not finite either: the tick judges nothing */
static void test_elecmon_infinite_tick_is_skipped(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m, before;
    plant_t p;
    (void)state;
    memset(&m, 0, sizeof(m));
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    run(&m, &p, 0.5f, 1u, 50);
    before = m;
    p.o.i_meas_A = (float)INFINITY;
    tick1(&m, &p.o, 1u);
    p.o.i_meas_A = 1.0f;
    p.o.vbat_V = (float)INFINITY;
    tick1(&m, &p.o, 1u);
    p.o.vbat_V = 12.0f;
    p.o.i_ref_A = -(float)INFINITY;
    tick1(&m, &p.o, 1u);
    assert_memory_equal(&m, &before, sizeof(m));
}

/* the trip is above oc_A, not at it */
static void test_elecmon_overcurrent_edge(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    (void)state;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 0; k < 200; k++) {
        egrfw_diag_obs_t o = obs(-c.oc_A, 3.0f);
        tick1(&m, &o, 0u);
    }
    assert_int_equal(m.oc.result, EGRFW_TEST_PASS);
}

/* a step of n ticks with a non-finite one among them judges nothing, even when the caller
 * sampled one tick more than n */
static void test_elecmon_frame_nonfinite_among_n(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    int16_t before;
    (void)state;
    plant_init(&p, 0.1f);
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, (uint8_t)N), EGRFW_OK);
    for (int k = 0; k < 30; k++) {
        frame(&m, &p, 0.5f, 1u);
    }
    before = m.sensor.count;
    for (unsigned k = 0u; k < N + 1u; k++) {
        plant_step(&p, 0.5f);
        p.o.i_ref_A = (k == 4u) ? (float)NAN : 0.0f;
        egrfw_elecmon_sample(&m, &p.o);
    }
    assert_int_equal(m.count, N);
    {
        const float i_filt = m.i_filt_A, i_model = m.i_model_A, r_filt = m.r_filt_A;
        assert_int_equal(egrfw_elecmon_step(&m, &p.o, 1u), 0u);  /* not judged */
        assert_true(m.i_filt_A == i_filt && m.i_model_A == i_model && m.r_filt_A == r_filt);
    }
    assert_int_equal(m.sensor.count, before);
    assert_int_equal(m.count, 0u);
    /* a whole finite step is judged */
    for (unsigned k = 0u; k < N; k++) {
        plant_step(&p, 0.5f);
        egrfw_elecmon_sample(&m, &p.o);
    }
    assert_int_equal(egrfw_elecmon_step(&m, &p.o, 1u), 1u);
    /* a partial step judges nothing either (the filters and the model stand) */
    for (unsigned k = 0u; k < N - 1u; k++) {
        plant_step(&p, 0.5f);
        egrfw_elecmon_sample(&m, &p.o);
    }
    {
        const float i_filt = m.i_filt_A, i_model = m.i_model_A, r_filt = m.r_filt_A;
        assert_int_equal(egrfw_elecmon_step(&m, &p.o, 1u), 0u);  /* not judged */
        assert_true(m.i_filt_A == i_filt && m.i_model_A == i_model && m.r_filt_A == r_filt);
    }
}

/* open load while moving: at least sat_duty of the supply and at least open_expect_A asked for,
 * measured below open_max_A; judged on the frame's means as on the tick's */
static void test_elecmon_open_while_moving_edges(void **state)
{
    egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    plant_t p;
    (void)state;
    /* the frame's mean supply */
    plant_init(&p, 1.0e6f);
    p.o.i_ref_A = 20.0f;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, (uint8_t)N), EGRFW_OK);
    for (int k = 0; k < 25; k++) {
        frame(&m, &p, 12.0f, 0u);
    }
    assert_int_equal(m.open_sat.result, EGRFW_TEST_FAIL);
    /* half the duty: no verdict */
    plant_init(&p, 1.0e6f);
    p.o.i_ref_A = 20.0f;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    run(&m, &p, 6.0f, 0u, 400);
    assert_int_equal(m.open_sat.result, EGRFW_TEST_NONE);
    /* exactly sat_duty, exactly open_expect_A asked for: judged */
    plant_init(&p, 1.0e6f);
    p.o.i_ref_A = -c.open_expect_A;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    run(&m, &p, c.sat_duty * 12.0f, 0u, 400);
    assert_int_equal(m.open_sat.result, EGRFW_TEST_FAIL);
    /* a reading of exactly open_max_A is not below it (filt 1: the filter is the reading) */
    c.filt = 1.0f;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 0; k < 400; k++) {
        egrfw_diag_obs_t o = obs(c.open_max_A, 12.0f);
        o.i_ref_A = 20.0f;
        tick1(&m, &o, 0u);
    }
    assert_int_equal(m.open_sat.result, EGRFW_TEST_PASS);
    /* ... nor at the still valve */
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 0; k < 400; k++) {
        egrfw_diag_obs_t o = obs(c.open_max_A, 0.5f);
        tick1(&m, &o, 1u);
    }
    assert_int_equal(m.open.result, EGRFW_TEST_PASS);
}

/* bridge off and still: the first verdict after off_n ticks, not one later */
static void test_elecmon_off_n_edge(void **state)
{
    const egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    (void)state;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 1; k <= (int)c.off_n; k++) {
        egrfw_diag_obs_t o = obs(0.0f, 0.0f);
        o.bridge_on = 0u;
        o.i_meas_A = 0.001f * (float)(k & 1);  /* a live reading */
        tick1(&m, &o, 1u);
        assert_int_equal(m.sensor.count, (k < (int)c.off_n) ? 0 : -c.sensor_deb.dec);
    }
    /* a reading of exactly band_A is within it (filt 1: the filter is the reading) */
    {
        egrfw_elecmon_cfg_t c1 = c;
        c1.filt = 1.0f;
        assert_int_equal(egrfw_elecmon_init(&m, &c1, TS, 1u), EGRFW_OK);
        for (int k = 0; k < (int)c.off_n + 200; k++) {
            egrfw_diag_obs_t o = obs((k & 1) ? c.band_A : -c.band_A, 0.0f);
            o.bridge_on = 0u;
            tick1(&m, &o, 1u);
        }
        assert_int_equal(m.sensor.result, EGRFW_TEST_PASS);
    }
}

/* a reading of the right sign, too large for a small current: a resistance change looks the
 * same, so it is no evidence against the sensor (no tolerance band here to hide it) */
static void test_elecmon_right_sign_is_no_sensor_evidence(void **state)
{
    egrfw_elecmon_cfg_t c = cfg_default();
    egrfw_elecmon_t m;
    (void)state;
    c.rl_tol = 0.0f;
    assert_int_equal(egrfw_elecmon_init(&m, &c, TS, 1u), EGRFW_OK);
    for (int k = 0; k < 400; k++) {
        egrfw_diag_obs_t o = obs(1.2f, 0.06f);  /* the model: 0.6 A */
        o.i_meas_A = 1.2f + 0.001f * (float)(k & 1);
        tick1(&m, &o, 1u);
    }
    assert_true(fabsf(m.r_filt_A) > c.band_A);  /* out of the band */
    assert_int_equal(m.sensor.result, EGRFW_TEST_NONE);
    assert_int_not_equal(m.shrt.result, EGRFW_TEST_FAIL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_elecmon_init_names_the_field),
        cmocka_unit_test(test_elecmon_init_range_edges),
        cmocka_unit_test(test_elecmon_reset_is_a_fresh_start),
        cmocka_unit_test(test_elecmon_healthy_valve_within_tolerance),
        cmocka_unit_test(test_elecmon_open_load),
        cmocka_unit_test(test_elecmon_open_load_while_moving),
        cmocka_unit_test(test_elecmon_short),
        cmocka_unit_test(test_elecmon_sensor_offset_still_and_off),
        cmocka_unit_test(test_elecmon_frozen_reading),
        cmocka_unit_test(test_elecmon_overcurrent),
        cmocka_unit_test(test_elecmon_nonfinite_tick_is_skipped),
        cmocka_unit_test(test_elecmon_emf_observer),
        cmocka_unit_test(test_elecmon_frame_init),
        cmocka_unit_test(test_elecmon_frame_verdicts),
        cmocka_unit_test(test_elecmon_frame_frozen),
        cmocka_unit_test(test_elecmon_frame_no_verdict),
        cmocka_unit_test(test_elecmon_band_covers_the_resistance_tolerance),
        cmocka_unit_test(test_elecmon_frozen_run_starts_over),
        cmocka_unit_test(test_elecmon_emf_of_a_current_ramp_is_zero),
        cmocka_unit_test(test_elecmon_model_freewheels_when_off),
        cmocka_unit_test(test_elecmon_infinite_tick_is_skipped),
        cmocka_unit_test(test_elecmon_overcurrent_edge),
        cmocka_unit_test(test_elecmon_frame_nonfinite_among_n),
        cmocka_unit_test(test_elecmon_open_while_moving_edges),
        cmocka_unit_test(test_elecmon_off_n_edge),
        cmocka_unit_test(test_elecmon_right_sign_is_no_sensor_evidence),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
