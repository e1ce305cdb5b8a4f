#include <string.h>
#include "test_util.h"
#include "egrfw/offmon.h"
#include "egrfw/diag.h"

static egrfw_offmon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.off;
}

#define BAD(field) EGRFW_BAD(egrfw_offmon_cfg_t, field)
#define BAD_DEB(field) ((int32_t)(EGRFW_BAD(egrfw_debounce_cfg_t, field) + offsetof(egrfw_offmon_cfg_t, deb)))

static int32_t init_with(const egrfw_offmon_cfg_t *c)
{
    egrfw_offmon_t m;
    return egrfw_offmon_init(&m, c, 0.1f);
}

static void test_offmon_init_names_the_field(void **state)
{
    egrfw_offmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(init_with(&c), EGRFW_OK);
#define CHECK(field, value, code)                \
    do {                                         \
        c = cfg_default();                       \
        c.field = (value);                       \
        assert_int_equal(init_with(&c), (code)); \
    } while (0)
    CHECK(tol_rel, -0.01f, BAD(tol_rel));
    CHECK(tol_rel, t_nanf(), BAD(tol_rel));
    CHECK(tol_rel, 10.5f, BAD(tol_rel));
    CHECK(creep_V, 0.0f, BAD(creep_V));
    CHECK(max_A, 0.0f, BAD(max_A));
    CHECK(max_A, t_nanf(), BAD(max_A));
    CHECK(max_A, t_inff(), BAD(max_A));
    CHECK(ref_filt, 0.0f, BAD(ref_filt));
    CHECK(ref_filt, 1.5f, BAD(ref_filt));
    CHECK(ref_n, 0u, BAD(ref_n));
    CHECK(judge_n, 1u, BAD(judge_n));  /* before the reference */
    CHECK(deb.inc, 0, BAD_DEB(inc));
    CHECK(deb.pass_at, 1, BAD_DEB(pass_at));
    CHECK(tol_rel, 0.0f, EGRFW_OK);
    CHECK(tol_rel, 10.0f, EGRFW_OK);
    CHECK(judge_n, c.ref_n, EGRFW_OK);
    /* each range's ends are in it, just outside them is not */
    CHECK(max_A, 1.0e-3f, EGRFW_OK);
    CHECK(max_A, nextafterf(1.0e-3f, 0.0f), BAD(max_A));
    CHECK(max_A, 1.0e3f, EGRFW_OK);
    CHECK(max_A, nextafterf(1.0e3f, 2.0e3f), BAD(max_A));
    CHECK(ref_filt, 1.0e-6f, EGRFW_OK);
    CHECK(ref_filt, nextafterf(1.0e-6f, 0.0f), BAD(ref_filt));
    CHECK(ref_filt, 1.0f, EGRFW_OK);
    CHECK(ref_n, 1u, EGRFW_OK);
#undef CHECK
}

/* a still armature as the electrical monitor observes it: c = (R - R_nom) i - R_nom offset */
typedef struct {
    float r_err_ohm;   /* R - R_nom */
    float i_A;         /* the true current */
    float offset_A;
    float creep_V;     /* back-EMF of a valve creeping below one count */
} still_t;

static float emf_of(const still_t *s)
{
    return s->r_err_ohm * s->i_A - 0.1f * s->offset_A + s->creep_V;
}

/* n samples with the counts still since still0 (counting on), bridge on; returns the sample
 * (1-based) the result first read failed, 0 if never */
static int run(egrfw_offmon_t *m, const still_t *s, uint16_t *still_n, int n)
{
    int first = 0;
    for (int k = 1; k <= n; k++) {
        if (egrfw_offmon_step(m, emf_of(s), s->i_A + s->offset_A, *still_n, 1u) == EGRFW_TEST_FAIL && first == 0) {
            first = k;
        }
        *still_n = (uint16_t)(*still_n + 1u);
    }
    return first;
}

static void test_offmon_offset_step_at_a_still_valve(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    still_t s = {0.02f, 6.0f, 0.0f, 0.0f};  /* 20 % high resistance, 6 A holding */
    uint16_t n = 0u;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    assert_int_equal(run(&m, &s, &n, 40), 0);
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    /* +10 A on the sensor: c moves by 1 V with the current unchanged */
    s.offset_A = 10.0f;
    assert_int_equal(run(&m, &s, &n, 40), c.deb.fail_at);
    /* ... -8 A as well (0.8 V, the reading 8 A lower: more than the R error over that) */
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    s.offset_A = 0.0f;
    n = 0u;
    (void)run(&m, &s, &n, 40);
    s.offset_A = -8.0f;
    assert_int_equal(run(&m, &s, &n, 40), c.deb.fail_at);
    /* an offset that moves c by less than the creep allowance is not judged a fault */
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    s.offset_A = 0.0f;
    n = 0u;
    (void)run(&m, &s, &n, 40);
    s.offset_A = 2.5f;
    assert_int_equal(run(&m, &s, &n, 100), 0);
}

static void test_offmon_healthy_changes_pass(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    still_t s = {0.05f, 2.0f, 0.0f, 0.0f};  /* the resistance at its tolerance */
    uint16_t n = 0u;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    (void)run(&m, &s, &n, 20);
    /* the current loop steps 2 -> 20 A at the still valve: c follows the R error */
    s.i_A = 20.0f;
    assert_int_equal(run(&m, &s, &n, 100), 0);
    s.i_A = -10.0f;
    assert_int_equal(run(&m, &s, &n, 100), 0);
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    /* a valve creeping when the reference was taken comes to rest: its EMF decays, no fault */
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    s.r_err_ohm = 0.0f;
    s.i_A = 4.0f;
    s.creep_V = 0.8f;
    n = 0u;
    for (int k = 0; k < 40; k++) {
        (void)run(&m, &s, &n, 1);
        s.creep_V *= 0.9f;
    }
    assert_int_not_equal(m.deb.result, EGRFW_TEST_FAIL);
    ASSERT_NEAR(m.c_ref_V, 0.8f * 0.0148f, 0.02f);  /* the reference followed it to rest */
    /* a slow drift of c (the winding warming over a long hold) is followed by the reference */
    s.creep_V = 0.0f;
    s.r_err_ohm = 0.0f;
    s.i_A = 15.0f;
    for (int k = 0; k < 4000; k++) {
        s.r_err_ohm += 0.02f / 4000.0f;  /* +20 % of R in 2 s */
        assert_int_equal(run(&m, &s, &n, 1), 0);
    }
}

static void test_offmon_restarts_when_the_counts_move_or_the_bridge_is_off(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    uint16_t k;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    /* before ref_n samples of still counts nothing is taken; until judge_n nothing judged */
    assert_int_equal(egrfw_offmon_step(&m, 0.0f, 5.0f, (uint16_t)(c.ref_n - 1u), 1u), EGRFW_TEST_NONE);
    assert_int_equal(m.have_ref, 0u);
    for (k = c.ref_n; k < c.judge_n; k++) {
        assert_int_equal(egrfw_offmon_step(&m, (k == c.ref_n) ? 0.0f : -1.0f, 5.0f, k, 1u), EGRFW_TEST_NONE);
    }
    assert_int_equal(m.have_ref, 1u);
    ASSERT_NEAR(m.c_ref_V, 0.0f, 0.0f);
    /* judged: failing, then the counts move: the counter restarts, the result stands */
    for (k = c.judge_n; k < c.judge_n + 5u; k++) {
        (void)egrfw_offmon_step(&m, -1.0f, 5.0f, k, 1u);
    }
    assert_int_equal(m.deb.count, 5);
    assert_int_equal(egrfw_offmon_step(&m, -1.0f, 5.0f, 0u, 1u), EGRFW_TEST_NONE);
    assert_int_equal(m.deb.count, 0);
    assert_int_equal(m.have_ref, 0u);
    /* the bridge off: the same */
    (void)egrfw_offmon_step(&m, 0.0f, 5.0f, 100u, 1u);
    for (k = 0u; k < 5u; k++) {
        (void)egrfw_offmon_step(&m, -1.0f, 5.0f, 100u, 1u);
    }
    assert_int_equal(m.deb.count, 5);
    (void)egrfw_offmon_step(&m, -1.0f, 5.0f, 100u, 0u);
    assert_int_equal(m.deb.count, 0);
    assert_int_equal(m.have_ref, 0u);
    /* a failed result stays failed across a restart */
    (void)egrfw_offmon_step(&m, 0.0f, 5.0f, 100u, 1u);
    for (k = 0u; k < (uint16_t)c.deb.fail_at; k++) {
        (void)egrfw_offmon_step(&m, -1.0f, 5.0f, 100u, 1u);
    }
    assert_int_equal(m.deb.result, EGRFW_TEST_FAIL);
    assert_int_equal(egrfw_offmon_step(&m, 0.0f, 5.0f, 0u, 1u), EGRFW_TEST_FAIL);
    egrfw_offmon_reset(&m);
    assert_int_equal(m.deb.result, EGRFW_TEST_NONE);
}

static void test_offmon_large_change_is_motion(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    /* the counts frozen while the valve runs (a stuck position sensor): c beyond R_nom max_A is
     * the valve's back-EMF, not judged; the counter keeps what it had */
    (void)egrfw_offmon_step(&m, 0.0f, 5.0f, 100u, 1u);
    (void)egrfw_offmon_step(&m, -1.0f, 5.0f, 100u, 1u);
    assert_int_equal(m.deb.count, 1);
    for (int k = 0; k < 100; k++) {
        assert_int_not_equal(egrfw_offmon_step(&m, -0.1f * c.max_A - 0.1f, 5.0f, 100u, 1u), EGRFW_TEST_FAIL);
    }
    assert_int_equal(m.deb.count, 1);
    ASSERT_NEAR(m.c_ref_V, -0.002f, 1.0e-6f);  /* the reference does not follow the motion */
    /* exactly R_nom max_A is still judged */
    (void)egrfw_offmon_step(&m, -0.1f * c.max_A, 5.0f, 100u, 1u);
    assert_int_equal(m.deb.count, 2);
}

/* the tolerance and the largest offset follow R_nom: a 1-ohm winding 47 % hot (140 degC)
 * stepping 0 -> 8 A at a still valve moves c by 3.7 V, no offset; -2 A on its sensor, once
 * the reference has followed the step, is one */
static int run_r(egrfw_offmon_t *m, float r_nom, float r_err, float i_A, float offset_A, uint16_t *still_n, int n)
{
    int first = 0;
    for (int k = 1; k <= n; k++) {
        const float c = r_err * i_A - r_nom * offset_A;
        if (egrfw_offmon_step(m, c, i_A + offset_A, *still_n, 1u) == EGRFW_TEST_FAIL && first == 0) {
            first = k;
        }
        *still_n = (uint16_t)(*still_n + 1u);
    }
    return first;
}

static void test_offmon_scales_with_the_winding_resistance(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    uint16_t n = 0u;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 1.0f), EGRFW_OK);
    (void)run_r(&m, 1.0f, 0.468f, 0.0f, 0.0f, &n, 20);
    assert_int_equal(run_r(&m, 1.0f, 0.468f, 8.0f, 0.0f, &n, 3000), 0);  /* and the reference has followed */
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    assert_int_equal(run_r(&m, 1.0f, 0.468f, 8.0f, -2.0f, &n, 100), c.deb.fail_at);
    /* the same -2 A on the 0.1-ohm winding moves c by 0.2 V: below the creep allowance */
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    n = 0u;
    (void)run_r(&m, 0.1f, 0.0f, 8.0f, 0.0f, &n, 3000);
    assert_int_equal(run_r(&m, 0.1f, 0.0f, 8.0f, -2.0f, &n, 100), 0);
}

/* a non-finite sample takes no reference: the monitor starts afresh and still sees an offset after it */
static void test_offmon_a_nan_sample_starts_afresh(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    still_t s = {0.02f, 6.0f, 0.0f, 0.0f};
    uint16_t n = 0u;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    (void)run(&m, &s, &n, 40);
    assert_int_not_equal(egrfw_offmon_step(&m, t_nanf(), 6.0f, n++, 1u), EGRFW_TEST_FAIL);
    assert_int_equal(m.have_ref, 0);
    assert_int_not_equal(egrfw_offmon_step(&m, 0.1f, t_nanf(), n++, 1u), EGRFW_TEST_FAIL);
    assert_int_equal(m.have_ref, 0);
    (void)run(&m, &s, &n, 40);
    assert_true(m.c_ref_V == m.c_ref_V);  /* not NaN */
    s.offset_A = 10.0f;
    assert_int_equal(run(&m, &s, &n, 40), c.deb.fail_at);
}

/* a dirty instance (a reference taken, the counter up) reset, or initialised again, runs as
 * a fresh one: a still valve whose c sits at -0.5 V (an offset there before the spell: the
 * level is the zero-point tests') passes */
static void test_offmon_reset_and_init_start_afresh(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t fresh, m;
    uint16_t k;
    (void)state;
    for (int again = 0; again < 2; again++) {
        assert_int_equal(egrfw_offmon_init(&fresh, &c, 0.1f), EGRFW_OK);
        assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
        (void)egrfw_offmon_step(&m, 0.0f, 5.0f, 100u, 1u);
        for (k = 0u; k < 5u; k++) {
            (void)egrfw_offmon_step(&m, -1.0f, 5.0f, 100u, 1u);
        }
        assert_int_equal(m.deb.count, 5);
        if (again) {
            assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
        } else {
            egrfw_offmon_reset(&m);
        }
        for (k = 0u; k < (uint16_t)(2 * c.deb.fail_at); k++) {
            const uint8_t want = egrfw_offmon_step(&fresh, -0.5f, 0.0f, (uint16_t)(100u + k), 1u);
            assert_int_not_equal(want, EGRFW_TEST_FAIL);
            assert_int_equal(egrfw_offmon_step(&m, -0.5f, 0.0f, (uint16_t)(100u + k), 1u), want);
        }
        assert_int_equal(m.deb.count, fresh.deb.count);
        assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    }
}

/* c back at exactly 0 (a valve that crept, at rest) is between the reference and zero: the
 * reference follows, no offset */
static void test_offmon_c_back_at_zero_is_no_offset(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    uint16_t n = 100u;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    for (int k = 0; k < 5; k++) {
        assert_int_not_equal(egrfw_offmon_step(&m, -0.8f, 5.0f, n++, 1u), EGRFW_TEST_FAIL);
    }
    for (int k = 0; k < 2 * c.deb.fail_at; k++) {
        assert_int_not_equal(egrfw_offmon_step(&m, 0.0f, 5.0f, n++, 1u), EGRFW_TEST_FAIL);
    }
    ASSERT_NEAR(m.c_ref_V, 0.0f, 0.0f);
}

/* c unchanged while the current steps (an offset there before, no resistance error): the
 * reference takes the new current, so a later offset step is judged against it. +5 A on
 * the sensor, the current loop 5 -> 25 A, then the offset +10 A more: c moves 1 V with the
 * reading 10 A up: more than the R error over 10 A (0.5 V) and the creep (0.3 V) */
static void test_offmon_reference_takes_the_current_when_c_stays(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    still_t s = {0.0f, 5.0f, 5.0f, 0.0f};
    uint16_t n = 0u;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    assert_int_equal(run(&m, &s, &n, 40), 0);  /* a constant c passes, whatever its level */
    assert_int_equal(m.deb.result, EGRFW_TEST_PASS);
    s.i_A = 25.0f;
    assert_int_equal(run(&m, &s, &n, 20), 0);
    ASSERT_NEAR(m.i_ref_A, 30.0f, 0.0f);
    s.offset_A = 15.0f;
    assert_int_equal(run(&m, &s, &n, 40), c.deb.fail_at);
}

/* the comparisons' edges: a change of exactly R_nom max_A is judged, one above is motion;
 * exactly the creep allowance (no current change) passes, one above fails */
static void test_offmon_judges_at_the_edges(void **state)
{
    const egrfw_offmon_cfg_t c = cfg_default();
    egrfw_offmon_t m;
    (void)state;
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    (void)egrfw_offmon_step(&m, 0.0f, 5.0f, 100u, 1u);  /* the reference (0 V, 5 A), a pass */
    assert_int_equal(m.deb.count, -1);
    (void)egrfw_offmon_step(&m, nextafterf(-0.1f * c.max_A, -1.0e3f), 5.0f, 100u, 1u);
    assert_int_equal(m.deb.count, -1);  /* not judged */
    (void)egrfw_offmon_step(&m, -0.1f * c.max_A, 5.0f, 100u, 1u);
    assert_int_equal(m.deb.count, 1);   /* failed */

    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    (void)egrfw_offmon_step(&m, 0.0f, 5.0f, 100u, 1u);
    (void)egrfw_offmon_step(&m, c.creep_V, 5.0f, 100u, 1u);
    assert_int_equal(m.deb.count, -2);  /* passed */
    assert_int_equal(egrfw_offmon_init(&m, &c, 0.1f), EGRFW_OK);
    (void)egrfw_offmon_step(&m, 0.0f, 5.0f, 100u, 1u);
    (void)egrfw_offmon_step(&m, nextafterf(c.creep_V, 1.0f), 5.0f, 100u, 1u);
    assert_int_equal(m.deb.count, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_offmon_init_names_the_field),
        cmocka_unit_test(test_offmon_offset_step_at_a_still_valve),
        cmocka_unit_test(test_offmon_healthy_changes_pass),
        cmocka_unit_test(test_offmon_restarts_when_the_counts_move_or_the_bridge_is_off),
        cmocka_unit_test(test_offmon_large_change_is_motion),
        cmocka_unit_test(test_offmon_scales_with_the_winding_resistance),
        cmocka_unit_test(test_offmon_a_nan_sample_starts_afresh),
        cmocka_unit_test(test_offmon_reset_and_init_start_afresh),
        cmocka_unit_test(test_offmon_c_back_at_zero_is_no_offset),
        cmocka_unit_test(test_offmon_reference_takes_the_current_when_c_stays),
        cmocka_unit_test(test_offmon_judges_at_the_edges),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
