#include <math.h>
#include <string.h>
#include "test_util.h"
#include "egrfw/dtc.h"
#include <egrfw/dtc_table.h>

static egrfw_dtc_cfg_t cfg_obd(void)
{
    egrfw_dtc_cfg_t c;
    c.confirm_cycles = 2u;
    c.wir_off_cycles = 3u;
    c.aging_cycles = 40u;
    return c;
}

static egrfw_freeze_frame_t frame(float t)
{
    egrfw_freeze_frame_t f;
    f.t_s = t;
    f.setpoint_pct = 50.0f;
    f.pos_pct = 49.0f;
    f.current_A = 5.0f;
    f.vbat_V = 12.5f;
    f.t_winding_C = 130.0f;
    f.t_bridge_C = 125.0f;
    return f;
}

#define ST(d, id) egrfw_dtc_status(&(d), (id))

static void test_dtc_init_names_the_field(void **state)
{
    egrfw_dtc_t d;
    egrfw_dtc_cfg_t c = cfg_obd();
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    c.confirm_cycles = 0u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_BAD(egrfw_dtc_cfg_t, confirm_cycles));
    c.confirm_cycles = 11u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_BAD(egrfw_dtc_cfg_t, confirm_cycles));
    c = cfg_obd();
    c.wir_off_cycles = 0u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_BAD(egrfw_dtc_cfg_t, wir_off_cycles));
    c = cfg_obd();
    c.aging_cycles = 0u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_BAD(egrfw_dtc_cfg_t, aging_cycles));
    c.confirm_cycles = 10u;  /* the edges of the ranges are accepted */
    c.wir_off_cycles = 1u;
    c.aging_cycles = 1u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    c.confirm_cycles = 1u;
    c.wir_off_cycles = 255u;
    c.aging_cycles = 255u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
}

static void test_dtc_table_codes(void **state)
{
    (void)state;
    assert_int_equal(EGRFW_DTC_ROWS_, EGRFW_DTC_COUNT);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_POS_LOW), 0x0405);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_POS_HIGH), 0x0406);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_DEVIATION), 0x0404);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_MOTOR_OPEN), 0x0403);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_JAM_CLOSED), 0x042E);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_LEARN_CLOSED), 0x049D);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_SETPOINT), 0xC401);  /* U0401 */
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_COUNT), 0);
}

static void test_dtc_cleared_memory(void **state)
{
    egrfw_dtc_t d;
    const egrfw_dtc_cfg_t c = cfg_obd();
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    for (uint8_t k = 0u; k < EGRFW_DTC_COUNT; k++) {
        assert_int_equal(ST(d, k), EGRFW_DTC_TNCSLC | EGRFW_DTC_TNCTOC);
        assert_true(egrfw_dtc_status_ok(ST(d, k)));
    }
    assert_int_equal(egrfw_dtc_status(&d, EGRFW_DTC_COUNT), 0);
    assert_int_equal(d.mem.cycles, 0u);
}

static void test_dtc_two_trip_confirmation_and_lamp(void **state)
{
    egrfw_dtc_t d;
    const egrfw_dtc_cfg_t c = cfg_obd();
    const egrfw_freeze_frame_t f1 = frame(1.5f), f2 = frame(9.0f);
    const uint8_t id = EGRFW_DTC_POS_LOW;
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, &f1);
    /* the first failed cycle: pending, not confirmed, no lamp */
    assert_int_equal(ST(d, id), EGRFW_DTC_TF | EGRFW_DTC_TFTOC | EGRFW_DTC_PDTC | EGRFW_DTC_TFSLC);
    assert_int_equal(d.mem.entry[id].occurrences, 1);
    ASSERT_NEAR(d.mem.entry[id].ff.t_s, 1.5f, 0.0f);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, &f2);  /* same cycle: nothing new */
    assert_int_equal(d.mem.entry[id].occurrences, 1);
    egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
    assert_int_equal(ST(d, id), EGRFW_DTC_TFTOC | EGRFW_DTC_PDTC | EGRFW_DTC_TFSLC);
    egrfw_dtc_new_cycle(&d, 1u);
    assert_int_equal(ST(d, id), EGRFW_DTC_PDTC | EGRFW_DTC_TFSLC | EGRFW_DTC_TNCTOC);  /* failed last cycle */
    /* the second: confirmed, lamp on; the freeze frame stays the first one */
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, &f2);
    assert_int_equal(ST(d, id), EGRFW_DTC_TF | EGRFW_DTC_TFTOC | EGRFW_DTC_PDTC | EGRFW_DTC_CDTC |
                                    EGRFW_DTC_TFSLC | EGRFW_DTC_WIR);
    ASSERT_NEAR(d.mem.entry[id].ff.t_s, 1.5f, 0.0f);
    assert_int_equal(d.mem.entry[id].occurrences, 2);
    assert_int_equal(d.mem.cycles, 1u);
}

static void test_dtc_no_lamp_rows_confirm_without_lamp(void **state)
{
    egrfw_dtc_t d;
    const egrfw_dtc_cfg_t c = cfg_obd();
    const uint8_t id = EGRFW_DTC_VBAT_LOW;
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    egrfw_dtc_new_cycle(&d, 0u);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    assert_true((ST(d, id) & EGRFW_DTC_CDTC) != 0);
    assert_true((ST(d, id) & EGRFW_DTC_WIR) == 0);
    ASSERT_NEAR(d.mem.entry[id].ff.vbat_V, 0.0f, 0.0f);  /* no frame given: none kept */
}

static void test_dtc_pending_cleared_by_a_passed_cycle_only(void **state)
{
    egrfw_dtc_t d;
    const egrfw_dtc_cfg_t c = cfg_obd();
    const uint8_t id = EGRFW_DTC_DEVIATION;
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    egrfw_dtc_new_cycle(&d, 0u);
    /* a cycle whose test never completed keeps the pending state and the count */
    egrfw_dtc_new_cycle(&d, 0u);
    assert_true((ST(d, id) & EGRFW_DTC_PDTC) != 0);
    assert_int_equal(d.mem.entry[id].fail_cycles, 1);
    /* a passed cycle clears it: the next failure starts the count anew */
    egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
    egrfw_dtc_new_cycle(&d, 0u);
    assert_int_equal(ST(d, id), EGRFW_DTC_TFSLC | EGRFW_DTC_TNCTOC);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    assert_true((ST(d, id) & EGRFW_DTC_CDTC) == 0);
}

static void confirm(egrfw_dtc_t *d, uint8_t id)
{
    egrfw_dtc_report(d, id, EGRFW_TEST_FAIL, NULL);
    egrfw_dtc_new_cycle(d, 0u);
    egrfw_dtc_report(d, id, EGRFW_TEST_FAIL, NULL);
}

static void test_dtc_lamp_off_after_three_passed_cycles_then_aging(void **state)
{
    egrfw_dtc_t d;
    const egrfw_dtc_cfg_t c = cfg_obd();
    const uint8_t id = EGRFW_DTC_JAM_CLOSED;
    int k;
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    confirm(&d, id);
    egrfw_dtc_new_cycle(&d, 1u);  /* ends the failed cycle */
    for (k = 0; k < 2; k++) {
        egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
        egrfw_dtc_new_cycle(&d, 1u);
        assert_true((ST(d, id) & EGRFW_DTC_WIR) != 0);  /* warm-ups with the lamp on do not age */
    }
    egrfw_dtc_new_cycle(&d, 1u);  /* not completed: counts for neither */
    assert_int_equal(d.mem.entry[id].pass_cycles, 2);
    egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
    egrfw_dtc_new_cycle(&d, 1u);
    assert_true((ST(d, id) & EGRFW_DTC_WIR) == 0);
    assert_true((ST(d, id) & EGRFW_DTC_CDTC) != 0);
    assert_int_equal(d.mem.entry[id].aging, 1);  /* that warm-up already counts */
    for (k = 0; k < 10; k++) {
        egrfw_dtc_new_cycle(&d, 0u);  /* not warm-up cycles */
    }
    assert_int_equal(d.mem.entry[id].aging, 1);
    for (k = 0; k < 38; k++) {
        egrfw_dtc_new_cycle(&d, 1u);
    }
    assert_true((ST(d, id) & EGRFW_DTC_CDTC) != 0);
    assert_int_equal(d.mem.entry[id].aging, 39);
    egrfw_dtc_new_cycle(&d, 1u);
    /* aged out: only "failed since the last clear" remains */
    assert_int_equal(ST(d, id), EGRFW_DTC_TFSLC | EGRFW_DTC_TNCTOC);
    assert_int_equal(d.mem.entry[id].occurrences, 0);
    assert_int_equal(d.mem.entry[id].aging, 0);
    assert_true(egrfw_dtc_status_ok(ST(d, id)));
}

static void test_dtc_failure_restarts_healing_and_aging(void **state)
{
    egrfw_dtc_t d;
    egrfw_dtc_cfg_t c = cfg_obd();
    const uint8_t id = EGRFW_DTC_MOTOR_OPEN;
    (void)state;
    c.wir_off_cycles = 1u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    confirm(&d, id);
    egrfw_dtc_new_cycle(&d, 1u);
    egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
    egrfw_dtc_new_cycle(&d, 1u);  /* lamp off (one cycle), first aging count */
    assert_int_equal(d.mem.entry[id].aging, 1);
    assert_int_equal(d.mem.entry[id].pass_cycles, 0);  /* < wir_off_cycles: restorable */
    {
        egrfw_dtc_t e;
        egrfw_dtc_nvm_t nvm;
        assert_int_equal(egrfw_dtc_init(&e, &c), EGRFW_OK);
        egrfw_dtc_save(&d, &nvm);
        assert_int_equal(egrfw_dtc_restore(&e, &nvm), EGRFW_OK);
    }
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);  /* fails again */
    assert_int_equal(d.mem.entry[id].aging, 0);
    assert_true((ST(d, id) & EGRFW_DTC_WIR) == 0);  /* a lamp needs two cycles again */
    egrfw_dtc_new_cycle(&d, 1u);
    assert_int_equal(d.mem.entry[id].aging, 0);  /* a failed cycle does not age */
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    assert_true((ST(d, id) & EGRFW_DTC_WIR) != 0);
}

static void test_dtc_single_trip_and_occurrence_saturation(void **state)
{
    egrfw_dtc_t d;
    egrfw_dtc_cfg_t c = cfg_obd();
    const uint8_t id = EGRFW_DTC_INTERNAL;
    (void)state;
    c.confirm_cycles = 1u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    assert_true((ST(d, id) & (EGRFW_DTC_CDTC | EGRFW_DTC_WIR)) == (EGRFW_DTC_CDTC | EGRFW_DTC_WIR));
    d.mem.entry[id].occurrences = 0xFFFFu;
    egrfw_dtc_new_cycle(&d, 0u);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    assert_int_equal(d.mem.entry[id].occurrences, 0xFFFF);
    assert_int_equal(d.mem.entry[id].fail_cycles, 1);  /* saturates at confirm_cycles */
}

static void test_dtc_clear_and_bad_ids(void **state)
{
    egrfw_dtc_t d;
    const egrfw_dtc_cfg_t c = cfg_obd();
    const egrfw_freeze_frame_t f = frame(2.0f);
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, EGRFW_DTC_POS_LOW, EGRFW_TEST_FAIL, &f);
    egrfw_dtc_report(&d, EGRFW_DTC_POS_HIGH, EGRFW_TEST_FAIL, &f);
    egrfw_dtc_report(&d, EGRFW_DTC_COUNT, EGRFW_TEST_FAIL, &f);  /* ignored */
    egrfw_dtc_report(&d, EGRFW_DTC_SETPOINT, EGRFW_TEST_NONE, &f);  /* ignored */
    assert_int_equal(ST(d, EGRFW_DTC_SETPOINT), EGRFW_DTC_CLEARED);
    egrfw_dtc_clear(&d, EGRFW_DTC_POS_LOW);
    assert_int_equal(ST(d, EGRFW_DTC_POS_LOW), EGRFW_DTC_CLEARED);
    ASSERT_NEAR(d.mem.entry[EGRFW_DTC_POS_LOW].ff.t_s, 0.0f, 0.0f);
    assert_true((ST(d, EGRFW_DTC_POS_HIGH) & EGRFW_DTC_TF) != 0);
    egrfw_dtc_clear(&d, EGRFW_DTC_ALL);
    assert_int_equal(ST(d, EGRFW_DTC_POS_HIGH), EGRFW_DTC_CLEARED);
}

static void assert_no_frame(const egrfw_freeze_frame_t *f)
{
    const float *v = &f->t_s;  /* seven floats: zeros mean no frame */
    for (int k = 0; k < (int)(sizeof *f / sizeof(float)); k++) {
        assert_true(v[k] == 0.0f);
    }
}

static void assert_entry_equal(const egrfw_dtc_entry_t *a, const egrfw_dtc_entry_t *b)
{
    assert_memory_equal(&a->ff, &b->ff, sizeof(egrfw_freeze_frame_t));  /* floats only: no padding */
    assert_int_equal(a->occurrences, b->occurrences);
    assert_int_equal(a->status, b->status);
    assert_int_equal(a->fail_cycles, b->fail_cycles);
    assert_int_equal(a->pass_cycles, b->pass_cycles);
    assert_int_equal(a->aging, b->aging);
}

/* a clear request leaves the entry as a new ECU has it, whatever state it was in */
static void test_dtc_clear_gives_a_new_entry(void **state)
{
    egrfw_dtc_t d, fresh;
    egrfw_dtc_cfg_t c = cfg_obd();
    const egrfw_freeze_frame_t f = frame(4.0f);
    const uint8_t id = EGRFW_DTC_POS_LOW;
    (void)state;
    assert_int_equal(egrfw_dtc_init(&fresh, &c), EGRFW_OK);
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, &f);
    egrfw_dtc_new_cycle(&d, 1u);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, &f);  /* confirmed, lamp on */
    egrfw_dtc_new_cycle(&d, 1u);
    egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
    egrfw_dtc_new_cycle(&d, 1u);  /* one passed cycle towards the lamp off */
    assert_int_equal(d.mem.entry[id].pass_cycles, 1);
    egrfw_dtc_clear(&d, id);
    assert_entry_equal(&d.mem.entry[id], &fresh.mem.entry[id]);
    assert_no_frame(&d.mem.entry[id].ff);
}

/* the freeze frame and the occurrences of a confirmed DTC age out with it: all zeros */
static void test_dtc_aging_drops_the_freeze_frame(void **state)
{
    egrfw_dtc_t d;
    egrfw_dtc_cfg_t c = cfg_obd();
    const egrfw_freeze_frame_t f = frame(4.0f);
    const uint8_t id = EGRFW_DTC_POS_HIGH;
    (void)state;
    c.confirm_cycles = 1u;
    c.wir_off_cycles = 1u;
    c.aging_cycles = 1u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, &f);
    egrfw_dtc_new_cycle(&d, 1u);
    egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
    egrfw_dtc_new_cycle(&d, 1u);  /* lamp off and aged out in the same cycle */
    assert_int_equal(ST(d, id), EGRFW_DTC_TFSLC | EGRFW_DTC_TNCTOC);
    assert_no_frame(&d.mem.entry[id].ff);
    assert_int_equal(d.mem.entry[id].occurrences, 0);
    assert_int_equal(d.mem.entry[id].fail_cycles, 0);
    assert_int_equal(d.mem.entry[id].pass_cycles, 0);
}

/* only a confirmed DTC ages: a pending one keeps its frame and count through warm-ups */
static void test_dtc_unconfirmed_does_not_age(void **state)
{
    egrfw_dtc_t d;
    egrfw_dtc_cfg_t c = cfg_obd();
    const egrfw_freeze_frame_t f = frame(6.0f);
    const uint8_t id = EGRFW_DTC_DEVIATION;
    (void)state;
    c.aging_cycles = 1u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, &f);
    egrfw_dtc_new_cycle(&d, 1u);
    for (int k = 0; k < 2; k++) {
        egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
        egrfw_dtc_new_cycle(&d, 1u);
    }
    assert_int_equal(ST(d, id), EGRFW_DTC_TFSLC | EGRFW_DTC_TNCTOC);
    assert_int_equal(d.mem.entry[id].occurrences, 1);
    ASSERT_NEAR(d.mem.entry[id].ff.t_s, 6.0f, 0.0f);
    ASSERT_NEAR(d.mem.entry[id].ff.current_A, 5.0f, 0.0f);
    assert_int_equal(d.mem.entry[id].aging, 0);
    assert_int_equal(d.mem.entry[id].pass_cycles, 0);  /* counted only while the lamp is on */
}

/* the lamp goes off after wir_off_cycles CONSECUTIVE passed cycles: a failure restarts them */
static void test_dtc_lamp_off_needs_consecutive_passed_cycles(void **state)
{
    egrfw_dtc_t d;
    const egrfw_dtc_cfg_t c = cfg_obd();
    const uint8_t id = EGRFW_DTC_JAM_CLOSED;
    int k;
    (void)state;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    confirm(&d, id);
    egrfw_dtc_new_cycle(&d, 0u);
    for (k = 0; k < 2; k++) {
        egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
        egrfw_dtc_new_cycle(&d, 0u);
    }
    egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
    egrfw_dtc_new_cycle(&d, 0u);
    for (k = 0; k < 2; k++) {
        egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
        egrfw_dtc_new_cycle(&d, 0u);
        assert_true((ST(d, id) & EGRFW_DTC_WIR) != 0);
    }
    egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
    egrfw_dtc_new_cycle(&d, 0u);
    assert_true((ST(d, id) & EGRFW_DTC_WIR) == 0);
    /* the memory the block leaves is one it accepts back */
    egrfw_dtc_t e;
    egrfw_dtc_nvm_t nvm;
    assert_int_equal(egrfw_dtc_init(&e, &c), EGRFW_OK);
    egrfw_dtc_save(&d, &nvm);
    assert_int_equal(egrfw_dtc_restore(&e, &nvm), EGRFW_OK);
}

/* an unknown id reads as 0, whatever lies beyond the memory */
static void test_dtc_unknown_id_reads_nothing(void **state)
{
    struct {
        egrfw_dtc_t d;
        uint8_t beyond[64];
    } g;
    const egrfw_dtc_cfg_t c = cfg_obd();
    (void)state;
    memset(&g, 0xA5, sizeof g);
    assert_int_equal(egrfw_dtc_init(&g.d, &c), EGRFW_OK);
    g.d.mem.cycles = 0xFFFFFFFFu;
    assert_int_equal(egrfw_dtc_status(&g.d, EGRFW_DTC_COUNT), 0);
    assert_int_equal(egrfw_dtc_status(&g.d, EGRFW_DTC_ALL), 0);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_COUNT), 0);
    assert_int_equal(egrfw_dtc_code(EGRFW_DTC_ALL), 0);
    /* and nothing writes past it */
    memset(g.beyond, 0, sizeof g.beyond);
    egrfw_dtc_new_cycle(&g.d, 1u);
    egrfw_dtc_clear(&g.d, EGRFW_DTC_ALL);
    egrfw_dtc_report(&g.d, EGRFW_DTC_COUNT, EGRFW_TEST_FAIL, NULL);
    for (size_t k = 0; k < sizeof g.beyond; k++) {
        assert_int_equal(g.beyond[k], 0);
    }
}

static void test_dtc_status_invariants(void **state)
{
    (void)state;
    assert_true(egrfw_dtc_status_ok(0u));
    assert_true(egrfw_dtc_status_ok(EGRFW_DTC_CLEARED));
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_TF));                       /* TF without TFTOC */
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_TFTOC | EGRFW_DTC_TFSLC));  /* ... without pending */
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_TFTOC | EGRFW_DTC_PDTC | EGRFW_DTC_TFSLC | EGRFW_DTC_TNCTOC));
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_TNCSLC));                   /* without TNCTOC */
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_TFSLC | EGRFW_DTC_TNCSLC | EGRFW_DTC_TNCTOC));
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_CDTC));
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_PDTC));
    assert_false(egrfw_dtc_status_ok(EGRFW_DTC_WIR | EGRFW_DTC_TFSLC));
    assert_true(egrfw_dtc_status_ok(EGRFW_DTC_WIR | EGRFW_DTC_CDTC | EGRFW_DTC_TFSLC));
}

/* every sequence of reports, cycles and clears keeps every status byte consistent */
static void test_dtc_random_operations_keep_the_invariants(void **state)
{
    egrfw_dtc_t d;
    egrfw_dtc_cfg_t c = cfg_obd();
    uint32_t x = 12345u;
    int seen_confirmed = 0, seen_lamp = 0;
    (void)state;
    c.aging_cycles = 3u;
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    for (int k = 0; k < 20000; k++) {
        const uint8_t id = (uint8_t)((x >> 8) % 3u);  /* a few entries, so they go through every state */
        const uint32_t op = (x >> 16) % 10u;
        x = x * 1103515245u + 12345u;
        if (op < 4u) {
            egrfw_dtc_report(&d, id, EGRFW_TEST_PASS, NULL);
        } else if (op < 6u) {
            egrfw_dtc_report(&d, id, EGRFW_TEST_FAIL, NULL);
        } else if (op < 9u) {
            egrfw_dtc_new_cycle(&d, (uint8_t)(op & 1u));
        } else if ((x & 63u) == 0u) {
            egrfw_dtc_clear(&d, id);
        }
        if (k % 97 == 0) {  /* the memory is always one that restore accepts */
            egrfw_dtc_t e;
            egrfw_dtc_nvm_t nvm;
            assert_int_equal(egrfw_dtc_init(&e, &c), EGRFW_OK);
            egrfw_dtc_save(&d, &nvm);
            assert_int_equal(egrfw_dtc_restore(&e, &nvm), EGRFW_OK);
        }
        for (uint8_t j = 0u; j < 3u; j++) {
            const uint8_t s = ST(d, j);
            assert_true(egrfw_dtc_status_ok(s));
            seen_confirmed |= (s & EGRFW_DTC_CDTC) != 0;
            seen_lamp |= (s & EGRFW_DTC_WIR) != 0;
        }
    }
    assert_true(seen_confirmed && seen_lamp);
}

static void test_dtc_save_restore(void **state)
{
    egrfw_dtc_t d, e;
    const egrfw_dtc_cfg_t c = cfg_obd();
    const egrfw_freeze_frame_t f = frame(3.0f);
    egrfw_dtc_nvm_t nvm, bad;
    const size_t entry = sizeof(egrfw_dtc_entry_t);
    (void)state;
    memset(&d, 0, sizeof(d));  /* padding too: compared byte by byte */
    memset(&e, 0, sizeof(e));
    memset(&nvm, 0, sizeof(nvm));
    assert_int_equal(egrfw_dtc_init(&d, &c), EGRFW_OK);
    assert_int_equal(egrfw_dtc_init(&e, &c), EGRFW_OK);
    confirm(&d, EGRFW_DTC_CUR_SENSOR);
    egrfw_dtc_report(&d, EGRFW_DTC_POS_STUCK, EGRFW_TEST_FAIL, &f);
    egrfw_dtc_save(&d, &nvm);
    assert_int_equal(egrfw_dtc_restore(&e, &nvm), EGRFW_OK);
    assert_memory_equal(&e.mem, &d.mem, sizeof(d.mem));

    bad = nvm;
    bad.entry[3].ff.vbat_V = (float)NAN;
    assert_int_equal(egrfw_dtc_restore(&e, &bad),
                     (int32_t)(1 + offsetof(egrfw_dtc_nvm_t, entry) + 3 * entry + offsetof(egrfw_dtc_entry_t, ff)));
    bad = nvm;
    bad.entry[0].status = EGRFW_DTC_WIR;
    assert_int_equal(egrfw_dtc_restore(&e, &bad),
                     (int32_t)(1 + offsetof(egrfw_dtc_nvm_t, entry) + offsetof(egrfw_dtc_entry_t, status)));
    bad = nvm;
    bad.entry[5].fail_cycles = 3u;
    assert_int_equal(egrfw_dtc_restore(&e, &bad), (int32_t)(1 + offsetof(egrfw_dtc_nvm_t, entry) + 5 * entry +
                                                            offsetof(egrfw_dtc_entry_t, fail_cycles)));
    bad = nvm;
    bad.entry[19].pass_cycles = 3u;
    assert_int_equal(egrfw_dtc_restore(&e, &bad), (int32_t)(1 + offsetof(egrfw_dtc_nvm_t, entry) + 19 * entry +
                                                            offsetof(egrfw_dtc_entry_t, pass_cycles)));
    bad = nvm;
    bad.entry[1].aging = 40u;
    assert_int_equal(egrfw_dtc_restore(&e, &bad), (int32_t)(1 + offsetof(egrfw_dtc_nvm_t, entry) + 1 * entry +
                                                            offsetof(egrfw_dtc_entry_t, aging)));
    /* a rejected image leaves the memory as it was */
    assert_memory_equal(&e.mem, &d.mem, sizeof(d.mem));
    /* the largest accepted counters */
    bad = nvm;
    bad.entry[2].fail_cycles = 2u;
    bad.entry[2].pass_cycles = 2u;
    bad.entry[2].aging = 39u;
    assert_int_equal(egrfw_dtc_restore(&e, &bad), EGRFW_OK);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dtc_init_names_the_field),
        cmocka_unit_test(test_dtc_table_codes),
        cmocka_unit_test(test_dtc_cleared_memory),
        cmocka_unit_test(test_dtc_two_trip_confirmation_and_lamp),
        cmocka_unit_test(test_dtc_no_lamp_rows_confirm_without_lamp),
        cmocka_unit_test(test_dtc_pending_cleared_by_a_passed_cycle_only),
        cmocka_unit_test(test_dtc_lamp_off_after_three_passed_cycles_then_aging),
        cmocka_unit_test(test_dtc_failure_restarts_healing_and_aging),
        cmocka_unit_test(test_dtc_single_trip_and_occurrence_saturation),
        cmocka_unit_test(test_dtc_clear_and_bad_ids),
        cmocka_unit_test(test_dtc_clear_gives_a_new_entry),
        cmocka_unit_test(test_dtc_aging_drops_the_freeze_frame),
        cmocka_unit_test(test_dtc_unconfirmed_does_not_age),
        cmocka_unit_test(test_dtc_lamp_off_needs_consecutive_passed_cycles),
        cmocka_unit_test(test_dtc_unknown_id_reads_nothing),
        cmocka_unit_test(test_dtc_status_invariants),
        cmocka_unit_test(test_dtc_random_operations_keep_the_invariants),
        cmocka_unit_test(test_dtc_save_restore),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
