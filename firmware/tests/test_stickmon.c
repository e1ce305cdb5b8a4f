#include <math.h>
#include <string.h>
#include "test_util.h"
#include "egrfw/stickmon.h"
#include "egrfw/diag.h"

static egrfw_stickmon_cfg_t cfg_default(void)
{
    egrfw_diag_cfg_t d;
    egrfw_diag_cfg_default(&d);
    return d.stick;
}

#define BAD(field) EGRFW_BAD(egrfw_stickmon_cfg_t, field)

static void test_stickmon_init_names_the_field(void **state)
{
    egrfw_stickmon_t m;
    egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    ASSERT_NEAR(m.learned.brk_A[0], c.brk_nom_A, 0.0f);
    ASSERT_NEAR(m.learned.brk_A[1], c.brk_nom_A, 0.0f);
#define CHECK(field, value, code)                            \
    do {                                                     \
        c = cfg_default();                                   \
        c.field = (value);                                   \
        assert_int_equal(egrfw_stickmon_init(&m, &c), (code)); \
    } while (0)
    CHECK(brk_nom_A, 0.0f, BAD(brk_nom_A));
    CHECK(brk_nom_A, 2000.0f, BAD(brk_nom_A));
    CHECK(warn_ratio, 1.0f, BAD(warn_ratio));
    CHECK(warn_ratio, 11.0f, BAD(warn_ratio));
    CHECK(heal_ratio, 1.5f, BAD(heal_ratio));
    CHECK(heal_ratio, -1.0f, BAD(heal_ratio));
    CHECK(learn, 0.0f, BAD(learn));
    CHECK(learn, 1.1f, BAD(learn));
    CHECK(brk_min_A, (float)NAN, BAD(brk_min_A));
    CHECK(still_n, 0u, BAD(still_n));
    CHECK(lag_n, EGRFW_STICK_HIST - 2u, BAD(lag_n));
    CHECK(lag_n, EGRFW_STICK_HIST - 3u, EGRFW_OK);
    /* the edges of each range */
    CHECK(brk_nom_A, 1.0e-3f, EGRFW_OK);
    CHECK(brk_nom_A, 0.9e-3f, BAD(brk_nom_A));
    CHECK(brk_nom_A, 1.0e3f, EGRFW_OK);
    CHECK(brk_nom_A, 1.01e3f, BAD(brk_nom_A));
    CHECK(learn, 1.0e-6f, EGRFW_OK);
    CHECK(learn, 0.9e-6f, BAD(learn));
    CHECK(learn, 1.0f, EGRFW_OK);
    CHECK(still_n, (uint16_t)(c.lag_n + 2u), BAD(still_n));  /* the spell must cover the samples a breakaway reads */
    CHECK(still_n, (uint16_t)(c.lag_n + 3u), EGRFW_OK);
    CHECK(heal_ratio, 0.0f, EGRFW_OK);
    CHECK(heal_ratio, 0.5f, EGRFW_OK);
    CHECK(warn_ratio, 10.0f, EGRFW_OK);
    c = cfg_default();
    c.warn_ratio = 1.01f;  /* just above 1, with a heal level below it */
    c.heal_ratio = 1.0f;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
#undef CHECK
}

static float learned(const egrfw_stickmon_t *m, int k)
{
    egrfw_stickmon_nvm_t nvm;
    egrfw_stickmon_save(m, &nvm);
    return nvm.brk_A[k];
}

/* n still samples at adc, the current above the spring (0 A) ramping as a breakaway does */
static void still(egrfw_stickmon_t *m, uint16_t adc, int n)
{
    for (int k = 0; k < n; k++) {
        egrfw_stickmon_step(m, adc, 12.0f * (float)k / (float)(n > 1 ? n - 1 : 1), 0.0f, 1u);
    }
}

/* init over any RAM content gives the documented start (no verdict, nominal breakaways),
 * and nothing outside the instance is written */
static void test_stickmon_init_over_dirty_ram(void **state)
{
    struct {
        egrfw_stickmon_t m;
        uint8_t guard[1100];
    } g;
    const egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    memset(&g, 0xFF, sizeof g);
    assert_int_equal(egrfw_stickmon_init(&g.m, &c), EGRFW_OK);
    assert_int_equal(g.m.result, EGRFW_TEST_NONE);
    ASSERT_NEAR(learned(&g.m, 0), c.brk_nom_A, 0.0f);
    still(&g.m, 400u, c.still_n - 1);  /* too short a spell: nothing learned */
    egrfw_stickmon_step(&g.m, 405u, 12.0f, 0.0f, 1u);
    ASSERT_NEAR(learned(&g.m, 0), c.brk_nom_A, 0.0f);
    for (size_t k = 0; k < sizeof g.guard; k++) {
        assert_int_equal(g.guard[k], 0xFF);
    }
}

/* restore reads the two learned values and nothing past them */
static void test_stickmon_restore_reads_only_the_memory(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    struct {
        egrfw_stickmon_nvm_t nvm;
        float after;
    } g;
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    g.nvm.brk_A[0] = 11.0f;
    g.nvm.brk_A[1] = 12.0f;
    g.after = (float)NAN;
    assert_int_equal(egrfw_stickmon_restore(&m, &g.nvm), EGRFW_OK);
    ASSERT_NEAR(learned(&m, 1), 12.0f, 0.0f);
}

/* a sample without a usable current is no breakaway evidence: the shortest spell allowed
 * starts after it, even with no floor on the breakaway (brk_min_A 0, where its 0 A
 * placeholder would be learned) */
static void test_stickmon_an_unusable_sample_is_no_evidence(void **state)
{
    egrfw_stickmon_t m;
    egrfw_stickmon_cfg_t c = cfg_default();
    uint16_t k;
    (void)state;
    c.still_n = (uint16_t)(c.lag_n + 3u);
    c.brk_min_A = 0.0f;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    egrfw_stickmon_step(&m, 300u, 1.0f, 0.0f, 1u);
    egrfw_stickmon_step(&m, 300u, 1.0f, 0.0f, 0u);  /* disabled */
    for (k = 0u; k + 1u < c.still_n; k++) {
        egrfw_stickmon_step(&m, 300u, 1.0f, 0.0f, 1u);
    }
    egrfw_stickmon_step(&m, 305u, 1.0f, 0.0f, 1u);  /* one sample short of a spell */
    ASSERT_NEAR(learned(&m, 0), c.brk_nom_A, 0.0f);
}

/* a still spell is still_n samples, counted from a reset, a move, or an unusable sample */
static void test_stickmon_the_still_spell_is_counted_whole(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    float b;
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    /* after a reset (from a long still spell): still_n - 1 samples are not enough ... */
    still(&m, 300u, 100);
    egrfw_stickmon_reset(&m);
    still(&m, 400u, c.still_n - 1);
    egrfw_stickmon_step(&m, 405u, 12.0f, 0.0f, 1u);
    ASSERT_NEAR(learned(&m, 0), c.brk_nom_A, 0.0f);
    /* ... still_n are, the first sample after the reset included */
    still(&m, 300u, 100);
    egrfw_stickmon_reset(&m);
    still(&m, 400u, c.still_n);
    egrfw_stickmon_step(&m, 405u, 12.0f, 0.0f, 1u);
    b = learned(&m, 0);
    assert_true(b > c.brk_nom_A);
    /* after a move: the count starts over at the new position */
    still(&m, 405u, c.still_n - 1);
    egrfw_stickmon_step(&m, 410u, 12.0f, 0.0f, 1u);
    ASSERT_NEAR(learned(&m, 0), b, 0.0f);
    /* an unusable sample (disabled) starts it over too */
    still(&m, 410u, 30);
    egrfw_stickmon_step(&m, 410u, 12.0f, 0.0f, 0u);
    still(&m, 410u, c.still_n - 1);
    egrfw_stickmon_step(&m, 415u, 12.0f, 0.0f, 1u);
    ASSERT_NEAR(learned(&m, 0), b, 0.0f);
}

/* after a reset only the samples since count: the history before it is gone */
static void test_stickmon_reset_forgets_the_current_history(void **state)
{
    egrfw_stickmon_t m;
    egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    c.still_n = (uint16_t)(c.lag_n + 3u);  /* the shortest spell: every sample it reads is since the reset */
    c.brk_min_A = 0.5f;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    for (int k = 0; k < 2 * EGRFW_STICK_HIST; k++) {
        egrfw_stickmon_step(&m, 300u, 15.0f, 0.0f, 1u);
    }
    egrfw_stickmon_reset(&m);
    for (int k = 0; k < (int)c.still_n; k++) {
        egrfw_stickmon_step(&m, 300u, 0.2f, 0.0f, 1u);
    }
    egrfw_stickmon_step(&m, 305u, 0.2f, 0.0f, 1u);
    ASSERT_NEAR(learned(&m, 0), c.brk_nom_A, 0.0f);
    ASSERT_NEAR(learned(&m, 1), c.brk_nom_A, 0.0f);
}

/* the breakaway is the current lag_n samples before the count change, learned when it is at
 * least brk_min_A and moved by at most brk_min_A over the two samples before it; the one
 * before those does not count. Every slot of the history ring. */
static void test_stickmon_ramp_rule_edges(void **state)
{
    egrfw_stickmon_t m;
    egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    c.learn = 1.0f;  /* the learned value is the breakaway itself */
    /* the last five currents of the spell, oldest first; the move sample follows */
    const float cases[3][5] = {
        {0.0f, 10.0f, 11.0f, 12.0f, 12.0f},  /* moved by exactly brk_min_A: learned, 12 A */
        {0.0f, 2.0f, 2.0f, 2.0f, 2.0f},      /* exactly brk_min_A: learned, 2 A */
        {0.0f, 10.0f, 10.0f, 10.0f, 10.0f},  /* a step three samples back: a ramp, 10 A */
    };
    const float want[3] = {12.0f, 2.0f, 10.0f};
    for (int j = 0; j < 3; j++) {
        for (int phase = 0; phase < EGRFW_STICK_HIST; phase++) {
            assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
            for (int k = 0; k < (int)c.still_n + phase; k++) {
                egrfw_stickmon_step(&m, 300u, 0.0f, 0.0f, 1u);
            }
            for (int k = 0; k < 5; k++) {
                egrfw_stickmon_step(&m, 300u, cases[j][k], 0.0f, 1u);
            }
            /* the move: lag_n (2) samples after the breakaway sample cases[j][3] */
            egrfw_stickmon_step(&m, 305u, 12.0f, 0.0f, 1u);
            ASSERT_NEAR(learned(&m, 0), want[j], 1e-5f);
        }
    }
    /* just below: 1.99 A is no breakaway; a 2.01 A rise over the two samples is a step */
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    for (int k = 0; k < (int)c.still_n; k++) {
        egrfw_stickmon_step(&m, 300u, 1.99f, 0.0f, 1u);
    }
    egrfw_stickmon_step(&m, 305u, 12.0f, 0.0f, 1u);
    ASSERT_NEAR(learned(&m, 0), c.brk_nom_A, 0.0f);
    for (int k = 0; k < (int)c.still_n; k++) {
        egrfw_stickmon_step(&m, 305u, (k < (int)c.still_n - 3) ? 10.0f : 12.01f, 0.0f, 1u);
    }
    egrfw_stickmon_step(&m, 310u, 12.0f, 0.0f, 1u);
    ASSERT_NEAR(learned(&m, 0), c.brk_nom_A, 0.0f);
}

/* sticking ABOVE warn_ratio x nominal, healed BELOW heal_ratio x nominal */
static void test_stickmon_warning_levels_are_exclusive(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    const float warn = c.warn_ratio * c.brk_nom_A, heal = c.heal_ratio * c.brk_nom_A;
    egrfw_stickmon_nvm_t nvm;
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    nvm.brk_A[0] = 0.0f;
    nvm.brk_A[1] = warn;
    assert_int_equal(egrfw_stickmon_restore(&m, &nvm), EGRFW_OK);  /* 0 A is in range */
    egrfw_stickmon_step(&m, 300u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
    nvm.brk_A[1] = warn + 0.01f;
    assert_int_equal(egrfw_stickmon_restore(&m, &nvm), EGRFW_OK);
    egrfw_stickmon_step(&m, 300u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    nvm.brk_A[1] = heal;
    assert_int_equal(egrfw_stickmon_restore(&m, &nvm), EGRFW_OK);
    egrfw_stickmon_step(&m, 300u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    nvm.brk_A[1] = heal - 0.01f;
    assert_int_equal(egrfw_stickmon_restore(&m, &nvm), EGRFW_OK);
    egrfw_stickmon_step(&m, 300u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    nvm.brk_A[0] = 0.5f;
    nvm.brk_A[1] = 10.0f * c.brk_nom_A;
    assert_int_equal(egrfw_stickmon_restore(&m, &nvm), EGRFW_OK);
}

/* a breakaway: still at adc with the current ramping to brk above the spring, then a move */
static uint16_t breakaway(egrfw_stickmon_t *m, uint16_t adc, float spring, float brk, int dir)
{
    for (int k = 0; k < 40; k++) {
        const float i = spring + (float)dir * brk * (float)k / 39.0f;
        egrfw_stickmon_step(m, adc, i, spring, 1u);
    }
    /* the lagged sensor shows it 2 samples later, the current already falling (sliding friction) */
    egrfw_stickmon_step(m, adc, spring + (float)dir * 3.0f, spring, 1u);
    adc = (uint16_t)((int)adc + dir * 5);
    egrfw_stickmon_step(m, adc, spring + (float)dir * 1.0f, spring, 1u);
    return adc;
}

static void test_stickmon_learns_each_direction(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    (void)breakaway(&m, 400u, 4.0f, 12.0f, 1);  /* opening, at 12 A above a 4 A spring */
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    ASSERT_NEAR(m.learned.brk_A[1], 10.7f, 0.0f);
    (void)breakaway(&m, 600u, 5.0f, 9.0f, -1);  /* closing: the spring helps, 9 A the other way */
    ASSERT_NEAR(m.learned.brk_A[1], 10.7f + 0.3f * (9.0f - 10.7f), 1e-4f);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    /* a short still spell is no breakaway */
    egrfw_stickmon_reset(&m);
    for (int k = 0; k < 10; k++) {
        egrfw_stickmon_step(&m, 300u, 15.0f, 0.0f, 1u);
    }
    egrfw_stickmon_step(&m, 301u, 15.0f, 0.0f, 1u);
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    /* nor one below brk_min (a push that was not stuck), nor one without a spring calibration */
    (void)breakaway(&m, 300u, 1.0f, 1.0f, 1);
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    for (int k = 0; k < 40; k++) {
        egrfw_stickmon_step(&m, 310u, 15.0f, (float)NAN, 1u);
    }
    egrfw_stickmon_step(&m, 320u, 15.0f, (float)NAN, 1u);
    ASSERT_NEAR(m.learned.brk_A[0], 10.7f + 0.3f * (12.0f - 10.7f), 1e-4f);
    /* nor a controller's current step (to -20 A, closing): the valve gave way at once, the
     * lagged counts show it only at the step's current */
    for (int k = 0; k < 40; k++) {
        egrfw_stickmon_step(&m, 500u, 6.0f, 6.0f, 1u);
    }
    egrfw_stickmon_step(&m, 500u, -20.0f, 6.0f, 1u);
    egrfw_stickmon_step(&m, 500u, -20.0f, 6.0f, 1u);
    egrfw_stickmon_step(&m, 495u, -20.0f, 6.0f, 1u);
    ASSERT_NEAR(m.learned.brk_A[1], 10.7f + 0.3f * (9.0f - 10.7f), 1e-4f);  /* unchanged */
}

static void test_stickmon_warns_before_the_valve_fails(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    uint16_t adc = 300u;
    int moves = 0;
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    /* soot: the breakaway rises to 17 A (still movable at 20 A) */
    while (m.result != EGRFW_TEST_FAIL && moves < 20) {
        adc = breakaway(&m, adc, 2.0f, 17.0f, 1);
        moves++;
    }
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    assert_true(moves >= 3 && moves <= 6);
    assert_true(m.learned.brk_A[0] > 1.5f * 10.7f);
    /* cleaned: the breakaway falls back, the warning heals below 1.3 x nominal */
    for (moves = 0; moves < 20 && m.result == EGRFW_TEST_FAIL; moves++) {
        adc = breakaway(&m, adc, 2.0f, 10.0f, 1);
    }
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    assert_true(m.learned.brk_A[0] < 1.3f * 10.7f);
    /* disabled: no verdict, no learning */
    egrfw_stickmon_reset(&m);
    for (int k = 0; k < 40; k++) {
        egrfw_stickmon_step(&m, 300u, 25.0f, 0.0f, 0u);
    }
    egrfw_stickmon_step(&m, 310u, 25.0f, 0.0f, 0u);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
    egrfw_stickmon_step(&m, 310u, (float)NAN, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_NONE);
}

/* the controller's adaptation at its drift bound fails the monitor while its own estimate is
 * nominal; judged only while enabled; gone, it heals below heal_ratio; a reset forgets it */
static void test_stickmon_fails_on_the_adaptation_drift(void **state)
{
    egrfw_stickmon_t m;
    egrfw_stickmon_cfg_t c = cfg_default();
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    egrfw_stickmon_drift(&m, 1u);
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 0u);
    assert_int_equal(m.result, EGRFW_TEST_PASS);  /* not enabled: not judged */
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_FAIL);
    egrfw_stickmon_drift(&m, 0u);
    egrfw_stickmon_step(&m, 100u, 0.0f, 0.0f, 1u);
    assert_int_equal(m.result, EGRFW_TEST_PASS);
    egrfw_stickmon_drift(&m, 1u);
    egrfw_stickmon_reset(&m);
    assert_int_equal(m.drift, 0u);
}

static void test_stickmon_save_restore(void **state)
{
    egrfw_stickmon_t m;
    const egrfw_stickmon_cfg_t c = cfg_default();
    egrfw_stickmon_nvm_t nvm, bad;
    (void)state;
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    (void)breakaway(&m, 400u, 4.0f, 14.0f, 1);
    egrfw_stickmon_save(&m, &nvm);
    assert_int_equal(egrfw_stickmon_init(&m, &c), EGRFW_OK);
    assert_int_equal(egrfw_stickmon_restore(&m, &nvm), EGRFW_OK);
    ASSERT_NEAR(m.learned.brk_A[0], nvm.brk_A[0], 0.0f);
    egrfw_stickmon_reset(&m);  /* a reset keeps what was learned */
    ASSERT_NEAR(m.learned.brk_A[0], nvm.brk_A[0], 0.0f);
    bad = nvm;
    bad.brk_A[1] = (float)NAN;
    assert_int_equal(egrfw_stickmon_restore(&m, &bad),
                     (int32_t)(1 + offsetof(egrfw_stickmon_nvm_t, brk_A) + sizeof(float)));
    bad = nvm;
    bad.brk_A[0] = -1.0f;
    assert_int_equal(egrfw_stickmon_restore(&m, &bad), (int32_t)(1 + offsetof(egrfw_stickmon_nvm_t, brk_A)));
    bad.brk_A[0] = 10.0f * c.brk_nom_A + 1.0f;
    assert_int_equal(egrfw_stickmon_restore(&m, &bad), (int32_t)(1 + offsetof(egrfw_stickmon_nvm_t, brk_A)));
    ASSERT_NEAR(m.learned.brk_A[1], nvm.brk_A[1], 0.0f);  /* unchanged */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_stickmon_init_names_the_field),
        cmocka_unit_test(test_stickmon_learns_each_direction),
        cmocka_unit_test(test_stickmon_warns_before_the_valve_fails),
        cmocka_unit_test(test_stickmon_fails_on_the_adaptation_drift),
        cmocka_unit_test(test_stickmon_save_restore),
        cmocka_unit_test(test_stickmon_init_over_dirty_ram),
        cmocka_unit_test(test_stickmon_restore_reads_only_the_memory),
        cmocka_unit_test(test_stickmon_an_unusable_sample_is_no_evidence),
        cmocka_unit_test(test_stickmon_the_still_spell_is_counted_whole),
        cmocka_unit_test(test_stickmon_reset_forgets_the_current_history),
        cmocka_unit_test(test_stickmon_ramp_rule_edges),
        cmocka_unit_test(test_stickmon_warning_levels_are_exclusive),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
