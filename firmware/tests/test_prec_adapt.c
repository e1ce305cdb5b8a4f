#include "test_util.h"
#include "egrfw/prec_adapt.h"

/* rate, level_rate, lo, hi, heal, spring_max, jump_max, sample_min, still_n, lag_n, window_n */
static const egrfw_prec_adapt_cfg_t good = {0.5f, 0.25f, 0.5f, 1.5f, 1.2f, 1.0f, 3.0f, 0.3f, 3u, 1u, 2u};
/* the calibrated breakaways: opening 10 A, closing 8 A (the rest unused here) */
static const egrfw_prec_brk_cfg_t cal = {10.0f, 8.0f, 2000.0f, 0.3f, 2.0e-3f, 0.5f, 2.0f};

static int32_t init_adapt(const void *cfg)
{
    egrfw_prec_adapt_t a;
    return egrfw_prec_adapt_init(&a, (const egrfw_prec_adapt_cfg_t *)cfg, &cal);
}

#define AD(f) offsetof(egrfw_prec_adapt_cfg_t, f)

static void test_adapt_init_bounds(void **state)
{
    const t_bound_t rows[] = {
        {AD(rate), 0.0f, 1.0f, T_LO_OPEN, 0, 0},
        {AD(level_rate), 0.0f, 1.0f, T_LO_OPEN, 0, 0},
        {AD(brk_lo_rel), 0.0f, 1.0f, T_LO_OPEN, 0, 0},
        {AD(brk_hi_rel), 1.2f, 10.0f, 0, EGRFW_BAD(egrfw_prec_adapt_cfg_t, heal_rel), 0},  /* >= heal_rel */
        {AD(heal_rel), 0.5f, 1.5f, T_LO_OPEN, 0, 0},  /* above brk_lo_rel, <= brk_hi_rel */
        {AD(spring_max_A), 0.0f, 0.0f, T_NO_HI, 0, 0},
        {AD(jump_max_A), 0.0f, 0.0f, T_LO_OPEN | T_NO_HI, 0, 0},
        {AD(sample_min_rel), 0.0f, 0.0f, T_NO_HI, 0, 0},
        {AD(still_n), 3.0f, 255.0f, T_U8, 0, 0},  /* at least lag_n + window_n */
        {AD(lag_n), 0.0f, 3.0f, T_U8, 0, 0},
        {AD(window_n), 1.0f, 4.0f, T_U8, 0, 0},
    };
    egrfw_prec_adapt_cfg_t c = good;
    (void)state;
    c.still_n = 7u;  /* the longest lag and window fit */
    t_bounds(init_adapt, &c, sizeof c, rows, sizeof rows / sizeof rows[0], 0);
    /* a drift bound at the calibration would start a new valve drifted */
    c = good;
    c.brk_hi_rel = 1.0f;
    c.heal_rel = 0.9f;
    assert_int_equal(init_adapt(&c), EGRFW_BAD(egrfw_prec_adapt_cfg_t, brk_hi_rel));
    c.brk_hi_rel = 1.001f;
    assert_int_equal(init_adapt(&c), EGRFW_OK);
    /* a heal level at or below the learned values' floor could never be left */
    c = good;
    c.heal_rel = c.brk_lo_rel;
    assert_int_equal(init_adapt(&c), EGRFW_BAD(egrfw_prec_adapt_cfg_t, heal_rel));
    /* the lower end of still_n with the cross-field rule met: no lag, a window of 1 */
    c = good;
    c.lag_n = 0u;
    c.window_n = 1u;
    c.still_n = 1u;
    assert_int_equal(init_adapt(&c), EGRFW_OK);
    c.still_n = 0u;
    assert_int_equal(init_adapt(&c), EGRFW_BAD(egrfw_prec_adapt_cfg_t, still_n));
}

/* one position sample; elastic_A the spring the caller looks up at a motion start */
static uint8_t feed(egrfw_prec_adapt_t *a, float pos, float i, float elastic_A)
{
    const uint8_t due = egrfw_prec_adapt_step(a, pos, i, 1u);
    egrfw_prec_adapt_take(a, due ? elastic_A : 0.0f);
    return due;
}

/* still at pos for n samples with the current of each in i[], then a count change */
static uint8_t spell(egrfw_prec_adapt_t *a, float pos, const float *i, int n, float pos_next, float i_next,
                     float elastic_A)
{
    int k;
    for (k = 0; k < n; k++) {
        assert_int_equal(feed(a, pos, i[k], elastic_A), (k == 0) ? a->pending : 0u);
    }
    return feed(a, pos_next, i_next, elastic_A);
}

static void start(egrfw_prec_adapt_t *a, const egrfw_prec_adapt_cfg_t *c)
{
    assert_int_equal(egrfw_prec_adapt_init(a, c, &cal), EGRFW_OK);
    (void)feed(a, 30.0f, 0.0f, 0.0f);  /* the first sample: a count change from 0 %, no spell before */
}

/* opening after a still spell: the window's peak above the elastic spring, learned by rate
 * in the band the valve stood in (30 %: band 1); the other bands and direction kept */
static void test_adapt_learns_an_opening_breakaway(void **state)
{
    egrfw_prec_adapt_t a;
    const float ramp[] = {0.0f, 8.0f, 9.0f, 10.0f};
    (void)state;
    start(&a, &good);
    /* window: the 2 samples ending 1 before the change: {9, 10}, peak 10 reached by +1 A */
    assert_int_equal(spell(&a, 30.0f, ramp, 4, 30.1f, 11.0f, 2.0f), 1u);
    ASSERT_NEAR(a.learned.brk_A[0][1], 10.0f + 0.5f * (8.0f - 10.0f), 1e-6f);
    ASSERT_NEAR(a.learned.brk_A[0][0], 10.0f, 0.0f);
    ASSERT_NEAR(a.learned.brk_A[1][1], 8.0f, 0.0f);
    assert_int_equal(egrfw_prec_adapt_band(30.0f), 1u);
    /* the level by level_rate: 10 + 0.25 (8 - 10) */
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_OPEN), 9.5f, 1e-6f);
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_CLOSE), 8.0f, 0.0f);
    ASSERT_NEAR(egrfw_prec_adapt_rel(&a, EGRFW_DIR_OPEN), -0.05f, 1e-6f);
    ASSERT_NEAR(egrfw_prec_adapt_rel(&a, EGRFW_DIR_CLOSE), 0.0f, 0.0f);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 1u), -0.5f, 1e-6f);  /* (9 - 10) / 2 */
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 0u), 0.0f, 0.0f);
}

/* closing: the current below the spring counts; band 3 at the top end, band 0 at and below 0 */
static void test_adapt_learns_a_closing_breakaway_and_bands(void **state)
{
    egrfw_prec_adapt_t a;
    const float down[] = {0.0f, -6.0f, -7.0f, -8.0f};
    (void)state;
    start(&a, &good);
    /* window {-7, -8}: 9 A below a spring of 1 A */
    assert_int_equal(spell(&a, 100.0f, down, 4, 99.9f, -9.0f, 1.0f), 1u);
    ASSERT_NEAR(a.learned.brk_A[1][3], 8.0f + 0.5f * (9.0f - 8.0f), 1e-6f);
    assert_int_equal(spell(&a, -1.0f, down, 4, -1.1f, -9.0f, -2.0f), 1u);  /* 6 A below -2 A */
    ASSERT_NEAR(a.learned.brk_A[1][0], 8.0f + 0.5f * (6.0f - 8.0f), 1e-6f);
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_CLOSE), 8.25f + 0.25f * (6.0f - 8.25f), 1e-6f);
}

/* no sample: a spell shorter than still_n, a step larger than jump_max_A, a breakaway below
 * sample_min_rel x calibration, a non-finite current (the spell starts over), learn 0, a
 * non-finite spring */
static void test_adapt_refuses_what_is_no_breakaway(void **state)
{
    egrfw_prec_adapt_t a;
    const float ramp[] = {0.0f, 8.0f, 9.0f, 10.0f};
    const float step[] = {0.0f, 0.0f, 0.0f, 10.0f};
    const float small[] = {0.0f, 1.0f, 1.5f, 2.0f};
    const float nan_in[] = {0.0f, 8.0f, t_nanf(), 10.0f};
    (void)state;
    start(&a, &good);
    assert_int_equal(spell(&a, 30.0f, ramp, 2, 30.1f, 11.0f, 0.0f), 0u);   /* 2 still samples only */
    assert_int_equal(spell(&a, 30.1f, step, 4, 30.2f, 11.0f, 0.0f), 0u);   /* the peak by a 10 A step: not pending */
    assert_int_equal(spell(&a, 30.2f, small, 4, 30.3f, 3.0f, 0.0f), 1u);   /* 2 A < 0.3 x 10 */
    assert_int_equal(spell(&a, 30.3f, nan_in, 4, 30.4f, 11.0f, 0.0f), 0u); /* 1 still sample after the NaN */
    assert_int_equal(spell(&a, 30.4f, ramp, 4, 30.5f, 11.0f, t_nanf()), 1u);
    for (int k = 0; k < 4; k++) {
        assert_int_equal(egrfw_prec_adapt_step(&a, 30.5f, 9.0f, (uint8_t)(k != 2)), 0u);
        egrfw_prec_adapt_take(&a, 0.0f);
    }
    assert_int_equal(egrfw_prec_adapt_step(&a, 30.6f, 11.0f, 1u), 0u);  /* learn 0 restarted the spell */
    egrfw_prec_adapt_take(&a, 0.0f);
    for (int k = 0; k < 2 * EGRFW_ADAPT_BANDS; k++) {
        ASSERT_NEAR(a.learned.brk_A[k / EGRFW_ADAPT_BANDS][k % EGRFW_ADAPT_BANDS], (k < EGRFW_ADAPT_BANDS) ? 10.0f : 8.0f, 0.0f);
    }
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_OPEN), 10.0f, 0.0f);
}

/* the learned values stay within [lo, hi] x calibration; the spring correction of a band:
 * the antisymmetric part, bounded; drift: both levels at hi, held while their mean ratio is
 * at least heal (1.2), cleared below */
static void test_adapt_bounds_drift_and_spring(void **state)
{
    egrfw_prec_adapt_t a;
    const float up[] = {0.0f, 28.0f, 29.0f, 30.0f};
    const float down[] = {0.0f, -28.0f, -29.0f, -30.0f};
    const float low[] = {0.0f, 3.0f, 3.5f, 4.0f};
    const float mid[] = {0.0f, 9.0f, 10.0f, 11.0f};
    int k;
    (void)state;
    start(&a, &good);
    (void)spell(&a, 60.0f, up, 4, 60.1f, 31.0f, 0.0f);  /* band 2 */
    ASSERT_NEAR(a.learned.brk_A[0][2], 15.0f, 0.0f);      /* 10 + 0.5 (30 - 10) = 20, at most 1.5 x 10 */
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_OPEN), 15.0f, 0.0f);  /* 10 + 0.25 (30 - 10), at the bound */
    assert_int_equal(egrfw_prec_adapt_drift(&a), 0u);   /* the closing direction not yet */
    /* open +5 A over its calibration, close 0: the spring correction +2.5, bounded at 1 A */
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 2u), 1.0f, 1e-6f);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 1u), 0.0f, 1e-6f);
    assert_int_equal(egrfw_prec_adapt_band(100.0f), 3u);
    assert_int_equal(egrfw_prec_adapt_band(-5.0f), 0u);
    assert_int_equal(egrfw_prec_adapt_band(50.0f), 2u);
    (void)spell(&a, 60.1f, down, 4, 60.0f, -31.0f, 0.0f);
    ASSERT_NEAR(a.learned.brk_A[1][2], 12.0f, 0.0f);     /* 1.5 x 8 */
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_CLOSE), 12.0f, 0.0f);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 1u);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 2u), 0.5f * (5.0f - 4.0f), 1e-6f);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 3u), 0.0f, 1e-6f);
    (void)spell(&a, 60.0f, mid, 4, 60.1f, 12.0f, 0.0f);  /* open level 15 + 0.25 (11 - 15) = 14 */
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_OPEN), 14.0f, 1e-6f);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 1u);   /* held: mean ratio (1.4 + 1.5) / 2 */
    for (k = 0; k < 3; k++) {
        (void)spell(&a, 60.1f, low, 4, 60.2f, 5.0f, 0.0f);
        (void)spell(&a, 60.2f, low, 4, 60.1f, 5.0f, 0.0f);  /* closing: below the spring's 0, no sample */
    }
    /* open level 14 -> 11.5 -> 9.625 -> 8.22: mean ratio (0.82 + 1.5) / 2 < 1.2 */
    assert_int_equal(egrfw_prec_adapt_drift(&a), 0u);   /* healed */
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 2u), -1.0f, 1e-6f);  /* bounded */
    for (k = 0; k < 6; k++) {
        (void)spell(&a, 60.1f, low, 4, 60.2f, 5.0f, 0.0f);
        (void)spell(&a, 60.2f, low, 4, 60.1f, 5.0f, 0.0f);
    }
    ASSERT_NEAR(a.learned.brk_A[0][2], 5.0f, 0.0f);       /* at least 0.5 x 10 */
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_OPEN), 5.0f, 1e-3f);
    /* reset keeps the learned values, forget goes back to the calibration */
    egrfw_prec_adapt_reset(&a);
    ASSERT_NEAR(a.learned.brk_A[0][2], 5.0f, 0.0f);
    egrfw_prec_adapt_forget(&a);
    ASSERT_NEAR(a.learned.brk_A[0][2], 10.0f, 0.0f);
    ASSERT_NEAR(a.learned.brk_A[1][2], 8.0f, 0.0f);
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_CLOSE), 8.0f, 0.0f);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 2u), 0.0f, 0.0f);
}

/* a zero calibration: no drift, no spring correction */
static void test_adapt_zero_calibration(void **state)
{
    egrfw_prec_adapt_t a;
    egrfw_prec_brk_cfg_t zero = cal;
    (void)state;
    zero.open_A = 0.0f;
    zero.close_A = 0.0f;
    assert_int_equal(egrfw_prec_adapt_init(&a, &good, &zero), EGRFW_OK);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 0u);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 2u), 0.0f, 0.0f);
    ASSERT_NEAR(egrfw_prec_adapt_rel(&a, EGRFW_DIR_CLOSE), 0.0f, 0.0f);
    /* restored at 0 (the only value within [lo, hi] x 0): still no drift */
    {
        egrfw_prec_adapt_learned_t l;
        memset(&l, 0, sizeof l);
        assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_OK);
        assert_int_equal(egrfw_prec_adapt_drift(&a), 0u);
        /* one direction above 0 (not reachable): the other still at 0 */
        zero.open_A = 1.0f;
        assert_int_equal(egrfw_prec_adapt_init(&a, &good, &zero), EGRFW_OK);
        for (int k = 0; k < EGRFW_ADAPT_BANDS; k++) {
            l.brk_A[0][k] = 1.0f;
        }
        l.level_A[EGRFW_DIR_OPEN] = 1.5f;  /* at its bound */
        assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_OK);
        assert_int_equal(egrfw_prec_adapt_drift(&a), 0u);
    }
}

/* restore takes values within [lo, hi] x calibration, refuses the first other with its field */
static void test_adapt_restore(void **state)
{
    egrfw_prec_adapt_t a;
    egrfw_prec_adapt_learned_t l = {{{5.0f, 15.0f, 10.0f, 12.0f}, {4.0f, 12.0f, 8.0f, 9.0f}}, {15.0f, 12.0f}};
    (void)state;
    assert_int_equal(egrfw_prec_adapt_init(&a, &good, &cal), EGRFW_OK);
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_OK);
    ASSERT_NEAR(a.learned.brk_A[0][1], 15.0f, 0.0f);
    ASSERT_NEAR(a.learned.brk_A[1][0], 4.0f, 0.0f);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 1u), 0.5f, 0.0f);  /* ((15 - 10) - (12 - 8)) / 2 */
    assert_int_equal(egrfw_prec_adapt_drift(&a), 1u);  /* levels 15 = 1.5 x 10 and 12 = 1.5 x 8, at the bound */
    l.level_A[EGRFW_DIR_CLOSE] = 11.0f;                /* between heal and the bound: a fresh judgement */
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_OK);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 0u);
    l.brk_A[0][2] = nextafterf(15.0f, 20.0f);
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l),
                     (int32_t)(1u + offsetof(egrfw_prec_adapt_learned_t, brk_A) + 2u * sizeof(float)));
    ASSERT_NEAR(a.learned.brk_A[0][2], 10.0f, 0.0f);  /* refused: nothing taken */
    l.brk_A[0][2] = 10.0f;
    l.brk_A[1][3] = nextafterf(4.0f, 0.0f);
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l),
                     (int32_t)(1u + offsetof(egrfw_prec_adapt_learned_t, brk_A) + 7u * sizeof(float)));
    l.brk_A[1][3] = t_nanf();
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l),
                     (int32_t)(1u + offsetof(egrfw_prec_adapt_learned_t, brk_A) + 7u * sizeof(float)));
    l.brk_A[1][3] = 8.0f;
    l.level_A[EGRFW_DIR_CLOSE] = nextafterf(12.0f, 20.0f);
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l),
                     (int32_t)(1u + offsetof(egrfw_prec_adapt_learned_t, level_A) + sizeof(float)));
    l.level_A[EGRFW_DIR_CLOSE] = 8.0f;
    l.brk_A[0][0] = nextafterf(5.0f, 0.0f);
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_BAD(egrfw_prec_adapt_learned_t, brk_A));
}

static const float flat9[] = {9.0f, 9.0f, 9.0f, 9.0f};

/* a dirty instance (a motion start pending, a long still spell at 30.1 %) reset, or
 * initialised again: nothing pending, and the still spell starts at the first sample (a
 * count change from the reset's position, wherever the valve stood before: at 1 % or 30.1 %) */
static void test_adapt_reset_and_init_start_afresh(void **state)
{
    egrfw_prec_adapt_t a;
    int k;
    (void)state;
    for (int how = 0; how < 3; how++) {
        const float x = (how == 0) ? 1.0f : 30.1f;
        start(&a, &good);
        for (k = 0; k < 4; k++) {
            assert_int_equal(egrfw_prec_adapt_step(&a, 30.0f, 9.0f, 1u), 0u);
        }
        assert_int_equal(egrfw_prec_adapt_step(&a, 30.1f, 9.0f, 1u), 1u);  /* pending, not taken */
        for (k = 0; k < 10; k++) {
            assert_int_equal(egrfw_prec_adapt_step(&a, 30.1f, 9.0f, 1u), 1u);
        }
        if (how == 2) {
            assert_int_equal(egrfw_prec_adapt_init(&a, &good, &cal), EGRFW_OK);
        } else {
            egrfw_prec_adapt_reset(&a);
        }
        /* a count change first, then still_n - 1 still samples: too short */
        for (k = 0; k < good.still_n; k++) {
            assert_int_equal(egrfw_prec_adapt_step(&a, x, 9.0f, 1u), 0u);
        }
        assert_int_equal(egrfw_prec_adapt_step(&a, x + 0.1f, 9.0f, 1u), 0u);
        /* still_n still samples after the change: a motion start */
        for (k = 0; k < good.still_n; k++) {
            assert_int_equal(egrfw_prec_adapt_step(&a, x + 0.1f, 9.0f, 1u), 0u);
        }
        assert_int_equal(egrfw_prec_adapt_step(&a, x + 0.2f, 9.0f, 1u), 1u);
    }
}

/* still_n 1, no lag, a window of 1: the first sample after a reset is never a motion start
 * (the window would read the current from before the reset) */
static void test_adapt_reset_needs_a_spell_seen_whole(void **state)
{
    egrfw_prec_adapt_cfg_t c = good;
    egrfw_prec_adapt_t a;
    (void)state;
    c.still_n = 1u;
    c.lag_n = 0u;
    c.window_n = 1u;
    start(&a, &c);
    assert_int_equal(egrfw_prec_adapt_step(&a, 30.0f, 9.0f, 1u), 0u);
    assert_int_equal(egrfw_prec_adapt_step(&a, 30.1f, 9.0f, 1u), 1u);  /* 1 still sample suffices */
    egrfw_prec_adapt_take(&a, 0.0f);
    for (int k = 0; k < EGRFW_ADAPT_HIST; k++) {
        assert_int_equal(egrfw_prec_adapt_step(&a, 30.1f, 9.0f, 1u), 0u);  /* the ring full of 9 A */
    }
    egrfw_prec_adapt_reset(&a);
    assert_int_equal(egrfw_prec_adapt_step(&a, 40.0f, 9.0f, 1u), 0u);
    assert_int_equal(egrfw_prec_adapt_step(&a, 40.1f, 9.0f, 1u), 0u);
}

/* the still spell: counted from the count change (still_n - 1 after it are too few), from
 * a sample not learning (learn 0 or a non-finite current: the spell starts there), and
 * saturating (a spell longer than 255 samples still counts) */
static void test_adapt_counts_the_still_spell(void **state)
{
    egrfw_prec_adapt_t a;
    int k;
    (void)state;
    start(&a, &good);  /* a count change at 30 % */
    assert_int_equal(spell(&a, 30.0f, flat9, good.still_n - 1, 30.1f, 9.0f, 0.0f), 0u);
    assert_int_equal(spell(&a, 30.1f, flat9, good.still_n, 30.2f, 9.0f, 0.0f), 1u);
    /* learn 0 at a new position: the spell starts there */
    assert_int_equal(egrfw_prec_adapt_step(&a, 40.0f, 9.0f, 0u), 0u);
    assert_int_equal(spell(&a, 40.0f, flat9, good.still_n, 40.1f, 9.0f, 0.0f), 1u);
    assert_int_equal(egrfw_prec_adapt_step(&a, 50.0f, 9.0f, 0u), 0u);
    assert_int_equal(spell(&a, 50.0f, flat9, good.still_n - 1, 50.1f, 9.0f, 0.0f), 0u);
    assert_int_equal(egrfw_prec_adapt_step(&a, 60.0f, t_nanf(), 1u), 0u);
    assert_int_equal(spell(&a, 60.0f, flat9, good.still_n, 60.1f, 9.0f, 0.0f), 1u);
    assert_int_equal(egrfw_prec_adapt_step(&a, 70.0f, t_inff(), 1u), 0u);
    assert_int_equal(spell(&a, 70.0f, flat9, good.still_n - 1, 70.1f, 9.0f, 0.0f), 0u);
    for (k = 0; k < 256; k++) {
        assert_int_equal(feed(&a, 70.1f, 9.0f, 0.0f), 0u);
    }
    assert_int_equal(feed(&a, 70.2f, 9.0f, 0.0f), 1u);
}

/* the window: its maximum wherever it is in it (not the sample before it); reached by a
 * step of exactly jump_max_A still a sample, by one above not; a maximum held over two
 * samples rose by 0 at the later one (the valve stood a sample at that current) */
static void test_adapt_window_maximum(void **state)
{
    egrfw_prec_adapt_t a;
    const float older[] = {0.0f, 12.0f, 10.0f, 9.0f};  /* window {10, 9}, 12 before it */
    float edge[] = {0.0f, 7.0f, 10.0f, 9.0f};          /* 10 reached from 7: +3 A */
    const float held[] = {0.0f, 0.0f, 10.0f, 10.0f};   /* 0 -> 10, held */
    (void)state;
    start(&a, &good);
    assert_int_equal(spell(&a, 30.0f, older, 4, 30.1f, 11.0f, 2.0f), 1u);
    ASSERT_NEAR(a.learned.brk_A[EGRFW_DIR_OPEN][1], 10.0f + 0.5f * (8.0f - 10.0f), 1e-6f);  /* 10 - 2 A spring */
    assert_int_equal(spell(&a, 30.1f, edge, 4, 30.2f, 11.0f, 0.0f), 1u);
    edge[1] = nextafterf(7.0f, 0.0f);
    assert_int_equal(spell(&a, 30.2f, edge, 4, 30.3f, 11.0f, 0.0f), 0u);
    assert_int_equal(spell(&a, 30.3f, held, 4, 30.4f, 11.0f, 0.0f), 1u);
}

/* a breakaway of exactly sample_min_rel x calibration is a sample, one below is not */
static void test_adapt_sample_min_edge(void **state)
{
    egrfw_prec_adapt_t a;
    const float at = good.sample_min_rel * cal.open_A;
    float i[4];
    int k;
    (void)state;
    start(&a, &good);
    for (k = 0; k < 4; k++) {
        i[k] = nextafterf(at, 0.0f);
    }
    assert_int_equal(spell(&a, 30.0f, i, 4, 30.1f, at, 0.0f), 1u);
    ASSERT_NEAR(a.learned.brk_A[EGRFW_DIR_OPEN][1], 10.0f, 0.0f);
    for (k = 0; k < 4; k++) {
        i[k] = at;
    }
    assert_int_equal(spell(&a, 30.1f, i, 4, 30.2f, at, 0.0f), 1u);
    ASSERT_NEAR(a.learned.brk_A[EGRFW_DIR_OPEN][1], 10.0f + 0.5f * (at - 10.0f), 1e-6f);
}

/* the drift over both directions and a calibration below 1 A: levels at brk_hi_rel set it,
 * whatever the bands' spring corrections (band 0's positive here) */
static void test_adapt_drift_small_calibration_and_bands(void **state)
{
    egrfw_prec_adapt_t a;
    egrfw_prec_brk_cfg_t small = cal;
    egrfw_prec_adapt_learned_t l = {{{12.0f, 10.0f, 10.0f, 10.0f}, {8.0f, 8.0f, 8.0f, 8.0f}}, {15.0f, 12.0f}};
    (void)state;
    assert_int_equal(egrfw_prec_adapt_init(&a, &good, &cal), EGRFW_OK);
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_OK);
    ASSERT_NEAR(egrfw_prec_adapt_spring(&a, 0u), 1.0f, 0.0f);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 1u);
    small.open_A = 0.5f;
    small.close_A = 0.75f;
    assert_int_equal(egrfw_prec_adapt_init(&a, &good, &small), EGRFW_OK);
    for (int k = 0; k < EGRFW_ADAPT_BANDS; k++) {
        l.brk_A[EGRFW_DIR_OPEN][k] = 0.5f;
        l.brk_A[EGRFW_DIR_CLOSE][k] = 0.75f;
    }
    l.level_A[EGRFW_DIR_OPEN] = 0.75f;    /* 1.5 x 0.5 */
    l.level_A[EGRFW_DIR_CLOSE] = 1.125f;  /* 1.5 x 0.75 */
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_OK);
    ASSERT_NEAR(egrfw_prec_adapt_rel(&a, EGRFW_DIR_OPEN), 0.5f, 0.0f);
    ASSERT_NEAR(egrfw_prec_adapt_rel(&a, EGRFW_DIR_CLOSE), 0.5f, 0.0f);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 1u);
}

/* the drift is held while the levels' mean is at heal_rel or above: exactly at it held,
 * below it healed (heal_rel 1.25, every sample taken whole) */
static void test_adapt_drift_heals_below_heal_rel(void **state)
{
    egrfw_prec_adapt_cfg_t c = good;
    egrfw_prec_adapt_t a;
    const egrfw_prec_adapt_learned_t l = {{{10.0f, 10.0f, 10.0f, 10.0f}, {8.0f, 8.0f, 8.0f, 8.0f}}, {15.0f, 12.0f}};
    const float ten[] = {10.0f, 10.0f, 10.0f, 10.0f};
    const float less[] = {9.5f, 9.5f, 9.5f, 9.5f};
    (void)state;
    c.rate = 1.0f;
    c.level_rate = 1.0f;
    c.heal_rel = 1.25f;
    start(&a, &c);
    assert_int_equal(egrfw_prec_adapt_restore(&a, &l), EGRFW_OK);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 1u);
    /* opening level 10 (ratio 1), closing 12 (1.5): mean 1.25 */
    assert_int_equal(spell(&a, 30.0f, ten, 4, 30.1f, 10.0f, 0.0f), 1u);
    ASSERT_NEAR(egrfw_prec_adapt_level_A(&a, EGRFW_DIR_OPEN), 10.0f, 0.0f);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 1u);
    /* 9.5 (0.95): mean 1.225 */
    assert_int_equal(spell(&a, 30.1f, less, 4, 30.2f, 9.5f, 0.0f), 1u);
    assert_int_equal(egrfw_prec_adapt_drift(&a), 0u);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_adapt_init_bounds),
        cmocka_unit_test(test_adapt_learns_an_opening_breakaway),
        cmocka_unit_test(test_adapt_learns_a_closing_breakaway_and_bands),
        cmocka_unit_test(test_adapt_refuses_what_is_no_breakaway),
        cmocka_unit_test(test_adapt_bounds_drift_and_spring),
        cmocka_unit_test(test_adapt_zero_calibration),
        cmocka_unit_test(test_adapt_restore),
        cmocka_unit_test(test_adapt_reset_and_init_start_afresh),
        cmocka_unit_test(test_adapt_reset_needs_a_spell_seen_whole),
        cmocka_unit_test(test_adapt_counts_the_still_spell),
        cmocka_unit_test(test_adapt_window_maximum),
        cmocka_unit_test(test_adapt_sample_min_edge),
        cmocka_unit_test(test_adapt_drift_small_calibration_and_bands),
        cmocka_unit_test(test_adapt_drift_heals_below_heal_rel),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
