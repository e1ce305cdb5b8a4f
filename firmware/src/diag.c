#include "egrfw/diag.h"
#include <egrfw/dtc_table.h>
#include "egrfw_util.h"
#include "diag_util.h"

/* The table as bit masks, one bit per DTC: the reactions and the latch are constants. */
#define EGRFW_DIAG_BIT(id) ((uint32_t)1u << (id))
#define EGRFW_DIAG_LATCH_(id, code, reaction, latch, wir, name) | ((latch) ? EGRFW_DIAG_BIT(EGRFW_DTC_##id) : 0u)
#define EGRFW_DIAG_OFF_(id, code, reaction, latch, wir, name) \
    | (((reaction) == EGRFW_REACT_OFF) ? EGRFW_DIAG_BIT(EGRFW_DTC_##id) : 0u)
#define EGRFW_DIAG_SUSPEND_(id, code, reaction, latch, wir, name) \
    | (((reaction) == EGRFW_REACT_SUSPEND) ? EGRFW_DIAG_BIT(EGRFW_DTC_##id) : 0u)
#define EGRFW_DIAG_LATCH (0u EGRFW_DTC_TABLE(EGRFW_DIAG_LATCH_))
#define EGRFW_DIAG_OFF (0u EGRFW_DTC_TABLE(EGRFW_DIAG_OFF_))
#define EGRFW_DIAG_SUSPEND (0u EGRFW_DTC_TABLE(EGRFW_DIAG_SUSPEND_))

/* a sensor or circuit fault: the performance monitors cannot judge the valve */
#define EGRFW_DIAG_CIRCUIT                                                                          \
    (EGRFW_DIAG_BIT(EGRFW_DTC_POS_LOW) | EGRFW_DIAG_BIT(EGRFW_DTC_POS_HIGH) |                        \
     EGRFW_DIAG_BIT(EGRFW_DTC_POS_STUCK) | EGRFW_DIAG_BIT(EGRFW_DTC_POS_ERRATIC) |                   \
     EGRFW_DIAG_BIT(EGRFW_DTC_MOTOR_OPEN) | EGRFW_DIAG_BIT(EGRFW_DTC_MOTOR_SHORT) |                  \
     EGRFW_DIAG_BIT(EGRFW_DTC_OVERCURRENT) | EGRFW_DIAG_BIT(EGRFW_DTC_CUR_SENSOR) |                  \
     EGRFW_DIAG_BIT(EGRFW_DTC_INTERNAL))
#define EGRFW_DIAG_POS_SENSOR                                                                       \
    (EGRFW_DIAG_BIT(EGRFW_DTC_POS_LOW) | EGRFW_DIAG_BIT(EGRFW_DTC_POS_HIGH) |                        \
     EGRFW_DIAG_BIT(EGRFW_DTC_POS_STUCK) | EGRFW_DIAG_BIT(EGRFW_DTC_POS_ERRATIC))

#define SUB(expr, field) egrfw_sub_bad((expr), offsetof(egrfw_diag_cfg_t, field))

static int32_t egrfw_diag_init_monitors(egrfw_diag_t *d, const egrfw_diag_cfg_t *c, float ts_s, float pos_ts_s)
{
    int32_t r = SUB(egrfw_posmon_init(&d->pos, &c->pos), pos);
    if (r == EGRFW_OK) {
        r = SUB(egrfw_elecmon_init(&d->elec, &c->elec, ts_s, (d->frame_n > 0u) ? d->frame_n : 1u), elec);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_offmon_init(&d->off, &c->off, c->elec.r_ohm), off);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_supplymon_init(&d->supply, &c->supply), supply);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_thermal_init(&d->winding, &c->winding, pos_ts_s), winding);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_thermal_init(&d->bridge, &c->bridge, pos_ts_s), bridge);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_devmon_init(&d->dev, &c->dev), dev);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_jammon_init(&d->jam, &c->jam), jam);
    }
    return r;
}

static int32_t egrfw_diag_init_rest(egrfw_diag_t *d, const egrfw_diag_cfg_t *c)
{
    int32_t r = SUB(egrfw_stickmon_init(&d->stick, &c->stick), stick);
    if (r == EGRFW_OK) {
        r = SUB(egrfw_endstop_init(&d->stop, &c->stop), stop);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_clean_init(&d->clean, &c->clean), clean);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_dtc_init(&d->dtc, &c->dtc), dtc);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_debounce_init(&d->internal, &c->internal_deb), internal_deb);
    }
    if (r == EGRFW_OK) {
        r = SUB(egrfw_debounce_init(&d->setpoint, &c->setpoint_deb), setpoint_deb);
    }
    return r;
}

/* the ticks of a position frame, pos_ts / ts rounded; 0 when not 1 .. 255 (NaN too) */
static uint8_t egrfw_diag_frame_n(float ts_s, float pos_ts_s)
{
    const float n = (ts_s > 0.0f) ? pos_ts_s / ts_s + 0.5f : 0.0f;
    return (uint8_t)((n >= 1.0f && n < 256.0f) ? n : 0.0f);
}

int32_t egrfw_diag_init(egrfw_diag_t *d, const egrfw_diag_cfg_t *cfg, float i_max_A, float ts_s, float pos_ts_s)
{
    /* the arguments are checked by the blocks that use them (ts: elec, pos_ts: the thermal
     * models and the frame's ticks); i_max against the derating floors, each named for its floor */
    int32_t r;
    d->frame_n = egrfw_diag_frame_n(ts_s, pos_ts_s);
    r = egrfw_diag_init_monitors(d, cfg, ts_s, pos_ts_s);
    if (r == EGRFW_OK && d->frame_n == 0u) {
        r = EGRFW_BAD(egrfw_diag_cfg_t, winding.tau_s);  /* pos_ts, as the thermal models name it */
    }
    if (r == EGRFW_OK) {
        r = egrfw_diag_init_rest(d, cfg);
    }
    if (r == EGRFW_OK && !(cfg->winding.i_floor_A <= i_max_A && i_max_A <= 1.0e3f)) {
        r = EGRFW_BAD(egrfw_diag_cfg_t, winding.i_floor_A);
    }
    if (r == EGRFW_OK && !(cfg->bridge.i_floor_A <= i_max_A)) {
        r = EGRFW_BAD(egrfw_diag_cfg_t, bridge.i_floor_A);
    }
    if (r != EGRFW_OK) {
        return r;
    }
    d->cfg = cfg;
    d->i_max_A = i_max_A;
    d->ts_s = ts_s;
    egrfw_diag_reset(d);
    return EGRFW_OK;
}

/* bit per DTC: confirmedDTC, from the whole memory (after a reset, clear or restore; a
 * report updates its own bit) */
static void egrfw_diag_confirm_all(egrfw_diag_t *d)
{
    uint32_t bits = 0u;
    uint8_t k;
    for (k = 0u; k < EGRFW_DTC_COUNT; k++) {
        if ((egrfw_dtc_status(&d->dtc, k) & (uint8_t)EGRFW_DTC_CDTC) != 0u) {
            bits |= EGRFW_DIAG_BIT(k);
        }
    }
    d->confirmed = bits;
}

void egrfw_diag_reset(egrfw_diag_t *d)
{
    egrfw_posmon_reset(&d->pos);
    egrfw_elecmon_reset(&d->elec);
    egrfw_offmon_reset(&d->off);
    egrfw_supplymon_reset(&d->supply);
    egrfw_thermal_reset(&d->winding);
    egrfw_thermal_reset(&d->bridge);
    egrfw_devmon_reset(&d->dev);
    egrfw_jammon_reset(&d->jam);
    egrfw_stickmon_reset(&d->stick);
    egrfw_endstop_reset(&d->stop);
    egrfw_clean_reset(&d->clean);
    egrfw_debounce_reset(&d->internal);
    egrfw_debounce_reset(&d->setpoint);
    d->fail_now = 0u;
    d->pass_now = 0u;
    d->tick_results = 0u;
    d->fail_rep = 0u;
    d->pass_rep = 0u;
    d->out.i_lim_A = d->i_max_A;
    d->out.i_override_A = 0.0f;
    d->out.setpoint_pct = 0.0f;
    d->out.reaction = EGRFW_REACT_RUN;
    d->out.clean_active = 0u;
    d->i2_sum_A2 = 0.0f;
    d->i2_n = 0u;
    d->tick = 0u;
    d->latched = 0u;
    d->react_due = 1u;
    d->still_on = 0u;
    d->still_off = 0u;
    egrfw_diag_confirm_all(d);
}

void egrfw_diag_new_cycle(egrfw_diag_t *d, uint8_t warmup)
{
    egrfw_dtc_new_cycle(&d->dtc, warmup);
    egrfw_diag_reset(d);
}

/* the results' encoding that egrfw_diag_put relies on (C99 has no static_assert) */
typedef char egrfw_diag_result_bits[(EGRFW_TEST_NONE == 0 && EGRFW_TEST_PASS == 1 && EGRFW_TEST_FAIL == 2) ? 1 : -1];

/* one monitor's qualified result as its bit of the fail and the pass mask: FAIL (2) sets the
 * fail bit, PASS (1) the pass bit, NONE neither; without a branch or a call */
#define EGRFW_DIAG_FAILS(r, id) ((uint32_t)((r) >> 1) << EGRFW_DTC_##id)
#define EGRFW_DIAG_PASSES(r, id) ((uint32_t)((r) & 1u) << EGRFW_DTC_##id)

/* the qualified results of one group of monitors into the fail and pass masks (mask: the
 * group's DTCs) */
static void egrfw_diag_put(egrfw_diag_t *d, uint32_t mask, uint32_t fails, uint32_t passes)
{
    d->fail_now = (d->fail_now & ~mask) | fails;
    d->pass_now = (d->pass_now & ~mask) | passes;
}

/* the DTCs judged every tick: the over-current trip, the non-finite guard */
#define EGRFW_DIAG_TICK (EGRFW_DIAG_BIT(EGRFW_DTC_OVERCURRENT) | EGRFW_DIAG_BIT(EGRFW_DTC_INTERNAL))

/* (when either result changed: the usual tick compares one byte) */
static void egrfw_diag_results_tick(egrfw_diag_t *d)
{
    const uint8_t oc = d->elec.oc.result, internal = d->internal.result;
    const uint8_t now = (uint8_t)(oc | (internal << 2));
    if (now != d->tick_results) {
        d->tick_results = now;
        egrfw_diag_put(d, EGRFW_DIAG_TICK, EGRFW_DIAG_FAILS(oc, OVERCURRENT) | EGRFW_DIAG_FAILS(internal, INTERNAL),
                       EGRFW_DIAG_PASSES(oc, OVERCURRENT) | EGRFW_DIAG_PASSES(internal, INTERNAL));
    }
}

/* ... the electrical monitor's step */
#define EGRFW_DIAG_ELEC                                                                             \
    (EGRFW_DIAG_BIT(EGRFW_DTC_MOTOR_OPEN) | EGRFW_DIAG_BIT(EGRFW_DTC_MOTOR_SHORT) |                  \
     EGRFW_DIAG_BIT(EGRFW_DTC_CUR_SENSOR))

static void egrfw_diag_results_elec(egrfw_diag_t *d)
{
    const uint8_t open = egrfw_elecmon_open(&d->elec), shrt = d->elec.shrt.result;
    const uint8_t sensor = (d->off.deb.result == EGRFW_TEST_FAIL) ? EGRFW_TEST_FAIL : d->elec.sensor.result;
    egrfw_diag_put(d, EGRFW_DIAG_ELEC,
                   EGRFW_DIAG_FAILS(open, MOTOR_OPEN) | EGRFW_DIAG_FAILS(shrt, MOTOR_SHORT) |
                       EGRFW_DIAG_FAILS(sensor, CUR_SENSOR),
                   EGRFW_DIAG_PASSES(open, MOTOR_OPEN) | EGRFW_DIAG_PASSES(shrt, MOTOR_SHORT) |
                       EGRFW_DIAG_PASSES(sensor, CUR_SENSOR));
}

/* ... the supply and thermal parts: supply, setpoint input, thermal models */
#define EGRFW_DIAG_INPUTS                                                                           \
    (EGRFW_DIAG_BIT(EGRFW_DTC_VBAT_LOW) | EGRFW_DIAG_BIT(EGRFW_DTC_VBAT_HIGH) |                      \
     EGRFW_DIAG_BIT(EGRFW_DTC_WINDING_HOT) | EGRFW_DIAG_BIT(EGRFW_DTC_BRIDGE_HOT) |                  \
     EGRFW_DIAG_BIT(EGRFW_DTC_SETPOINT))

static void egrfw_diag_results_inputs(egrfw_diag_t *d)
{
    const uint8_t vlo = d->supply.low.result, vhi = d->supply.high.result;
    const uint8_t wh = d->winding.result, bh = d->bridge.result, sp = d->setpoint.result;
    egrfw_diag_put(d, EGRFW_DIAG_INPUTS,
                   EGRFW_DIAG_FAILS(vlo, VBAT_LOW) | EGRFW_DIAG_FAILS(vhi, VBAT_HIGH) |
                       EGRFW_DIAG_FAILS(wh, WINDING_HOT) | EGRFW_DIAG_FAILS(bh, BRIDGE_HOT) |
                       EGRFW_DIAG_FAILS(sp, SETPOINT),
                   EGRFW_DIAG_PASSES(vlo, VBAT_LOW) | EGRFW_DIAG_PASSES(vhi, VBAT_HIGH) |
                       EGRFW_DIAG_PASSES(wh, WINDING_HOT) | EGRFW_DIAG_PASSES(bh, BRIDGE_HOT) |
                       EGRFW_DIAG_PASSES(sp, SETPOINT));
}

/* ... the sensors part: the position sensor */
static void egrfw_diag_results_sensors(egrfw_diag_t *d)
{
    const uint8_t lo = egrfw_posmon_low(&d->pos), hi = egrfw_posmon_high(&d->pos);
    const uint8_t stuck = d->pos.stuck.result, jump = d->pos.jump.result;
    egrfw_diag_put(d, EGRFW_DIAG_POS_SENSOR,
                   EGRFW_DIAG_FAILS(lo, POS_LOW) | EGRFW_DIAG_FAILS(hi, POS_HIGH) |
                       EGRFW_DIAG_FAILS(stuck, POS_STUCK) | EGRFW_DIAG_FAILS(jump, POS_ERRATIC),
                   EGRFW_DIAG_PASSES(lo, POS_LOW) | EGRFW_DIAG_PASSES(hi, POS_HIGH) |
                       EGRFW_DIAG_PASSES(stuck, POS_STUCK) | EGRFW_DIAG_PASSES(jump, POS_ERRATIC));
}

/* ... the end-stop part */
#define EGRFW_DIAG_STOPS (EGRFW_DIAG_BIT(EGRFW_DTC_LEARN_CLOSED) | EGRFW_DIAG_BIT(EGRFW_DTC_LEARN_OPEN))

static void egrfw_diag_results_stops(egrfw_diag_t *d)
{
    const uint8_t lc = d->stop.closed_result, lop = d->stop.open_result;
    egrfw_diag_put(d, EGRFW_DIAG_STOPS, EGRFW_DIAG_FAILS(lc, LEARN_CLOSED) | EGRFW_DIAG_FAILS(lop, LEARN_OPEN),
                   EGRFW_DIAG_PASSES(lc, LEARN_CLOSED) | EGRFW_DIAG_PASSES(lop, LEARN_OPEN));
}

/* ... the performance part */
#define EGRFW_DIAG_PERF                                                                             \
    (EGRFW_DIAG_BIT(EGRFW_DTC_DEVIATION) | EGRFW_DIAG_BIT(EGRFW_DTC_JAM_CLOSED) |                    \
     EGRFW_DIAG_BIT(EGRFW_DTC_JAM_OPEN) | EGRFW_DIAG_BIT(EGRFW_DTC_STICKING))

static void egrfw_diag_results_perf(egrfw_diag_t *d)
{
    const uint8_t jam_fail = (uint8_t)(d->jam.result == EGRFW_TEST_FAIL);
    const uint8_t dev = d->dev.deb.result, stick = d->stick.result;
    const uint8_t jc = (jam_fail && d->jam.dir < 0) ? EGRFW_TEST_NONE : d->jam.result;
    const uint8_t jo = (jam_fail && d->jam.dir > 0) ? EGRFW_TEST_NONE : d->jam.result;
    egrfw_diag_put(d, EGRFW_DIAG_PERF,
                   EGRFW_DIAG_FAILS(dev, DEVIATION) | EGRFW_DIAG_FAILS(jc, JAM_CLOSED) |
                       EGRFW_DIAG_FAILS(jo, JAM_OPEN) | EGRFW_DIAG_FAILS(stick, STICKING),
                   EGRFW_DIAG_PASSES(dev, DEVIATION) | EGRFW_DIAG_PASSES(jc, JAM_CLOSED) |
                       EGRFW_DIAG_PASSES(jo, JAM_OPEN) | EGRFW_DIAG_PASSES(stick, STICKING));
}

/* every DTC in exactly one group (C99 has no static_assert) */
#define EGRFW_DIAG_GROUPS_OR                                                                        \
    (EGRFW_DIAG_TICK | EGRFW_DIAG_ELEC | EGRFW_DIAG_INPUTS | EGRFW_DIAG_POS_SENSOR | EGRFW_DIAG_STOPS |        \
     EGRFW_DIAG_PERF)
#define EGRFW_DIAG_GROUPS_SUM                                                                       \
    (EGRFW_DIAG_TICK + EGRFW_DIAG_ELEC + EGRFW_DIAG_INPUTS + EGRFW_DIAG_POS_SENSOR + EGRFW_DIAG_STOPS +        \
     EGRFW_DIAG_PERF)
typedef char egrfw_diag_groups_cover[(EGRFW_DIAG_GROUPS_OR == EGRFW_DIAG_BIT(EGRFW_DTC_COUNT) - 1u &&
                                      EGRFW_DIAG_GROUPS_SUM == EGRFW_DIAG_BIT(EGRFW_DTC_COUNT) - 1u)
                                         ? 1
                                         : -1];

static void egrfw_diag_freeze(const egrfw_diag_t *d, const egrfw_diag_obs_t *o, egrfw_freeze_frame_t *ff)
{
    ff->t_s = (float)d->tick * d->ts_s;
    ff->setpoint_pct = egrfw_isfinite(o->setpoint_pct) ? o->setpoint_pct : 0.0f;
    ff->pos_pct = egrfw_isfinite(o->pos_pct) ? o->pos_pct : 0.0f;
    ff->current_A = egrfw_isfinite(o->i_meas_A) ? o->i_meas_A : 0.0f;
    ff->vbat_V = egrfw_isfinite(o->vbat_V) ? o->vbat_V : 0.0f;
    ff->t_winding_C = d->winding.t_C;
    ff->t_bridge_C = d->bridge.t_C;
}

/* the index of the lowest set bit of x (x != 0): RBIT + CLZ on the target */
static uint8_t egrfw_diag_lowest(uint32_t x)
{
#if defined(__GNUC__)
    return (uint8_t)__builtin_ctz(x);
#else
    uint8_t k = 0u;
    while ((x & 1u) == 0u) {
        x >>= 1;
        k++;
    }
    return k;
#endif
}

/* a changed result to the DTC memory (with a freeze frame when it is a failure); usually none */
static uint8_t egrfw_diag_report(egrfw_diag_t *d, const egrfw_diag_obs_t *o)
{
    const uint32_t changed = (d->fail_now ^ d->fail_rep) | (d->pass_now ^ d->pass_rep);
    egrfw_freeze_frame_t ff;
    uint8_t k;
    uint32_t b;
    if (changed == 0u) {
        return 0u;
    }
    /* one a tick, the lowest first: a tick's cost stays bounded (at power-up a score of
     * results pass within a few frames) */
    k = egrfw_diag_lowest(changed);
    b = EGRFW_DIAG_BIT(k);
    if ((d->fail_now & b) != 0u) {
        egrfw_diag_freeze(d, o, &ff);
    }
    egrfw_dtc_report(&d->dtc, k,
                     ((d->fail_now & b) != 0u) ? EGRFW_TEST_FAIL
                                                : (((d->pass_now & b) != 0u) ? EGRFW_TEST_PASS : EGRFW_TEST_NONE),
                     &ff);
    d->confirmed = (d->confirmed & ~b) | (((egrfw_dtc_status(&d->dtc, k) & (uint8_t)EGRFW_DTC_CDTC) != 0u) ? b : 0u);
    d->fail_rep = (d->fail_rep & ~b) | (d->fail_now & b);
    d->pass_rep = (d->pass_rep & ~b) | (d->pass_now & b);
    return 1u;
}

/* the performance monitors' enable: supply, output commanded, no sensor or circuit fault */
static uint8_t egrfw_diag_perf(const egrfw_diag_t *d, const egrfw_diag_obs_t *o, uint8_t circuit)
{
    return (uint8_t)(d->supply.perf_ok && o->active && o->bridge_on && !circuit &&
                     d->out.reaction <= EGRFW_REACT_RETRY);
}

/* the electrical monitor's step on the frame's means (its still-valve tests on the sensors
 * part's still flags), then, on a frame it judged, the current sensor's offset step on what
 * it observed */
static void egrfw_diag_elec(egrfw_diag_t *d, const egrfw_diag_obs_t *o)
{
    if (egrfw_elecmon_step(&d->elec, o, o->bridge_on ? d->still_on : d->still_off)) {
        (void)egrfw_offmon_step(&d->off, d->elec.emf_V, d->elec.i_filt_A, d->pos.still, o->bridge_on);
    }
    egrfw_diag_results_elec(d);
}

/* the supply part: supply voltage, the setpoint input (its flag holds until a valid setpoint
 * comes: one sample stands for the frame's ticks); a change of the suspension is the
 * reaction's, in this tick */
static void egrfw_diag_supply(egrfw_diag_t *d, const egrfw_diag_obs_t *o)
{
    const uint8_t suspend = d->supply.suspend;
    egrfw_supplymon_step(&d->supply, o->vbat_V);
    (void)egrfw_debounce_step_n(&d->setpoint, o->setpoint_invalid ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS, d->frame_n);
    egrfw_diag_results_inputs(d);
    d->react_due |= (uint8_t)(d->supply.suspend != suspend);
}

/* the thermal part: both models on the mean I2 since the last, then the frame's observation
 * for the parts that follow (a change of the derating limit is the reaction's, in this tick) */
static void egrfw_diag_thermal(egrfw_diag_t *d, const egrfw_diag_obs_t *o)
{
    egrfw_diag_frame_t *f = &d->frame;
    const float i2 = (d->i2_n > 0u) ? d->i2_sum_A2 / (float)d->i2_n : 0.0f;
    const float lim = egrfw_minf(d->winding.i_lim_A, d->bridge.i_lim_A);
    const float i = egrfw_isfinite(o->i_meas_A) ? o->i_meas_A : 0.0f;
    const uint8_t circuit = (uint8_t)((d->fail_now & EGRFW_DIAG_CIRCUIT) != 0u);
    (void)egrfw_thermal_step(&d->winding, i2, d->i_max_A);
    (void)egrfw_thermal_step(&d->bridge, i2, d->i_max_A);
    d->i2_sum_A2 = 0.0f;
    d->i2_n = 0u;
    egrfw_diag_results_inputs(d);
    f->o = *o;
    f->i_A = i;
    f->i_lim_A = egrfw_minf(d->winding.i_lim_A, d->bridge.i_lim_A);
    f->perf = egrfw_diag_perf(d, o, circuit);
    f->into_stop = (uint8_t)((i > 0.0f && d->stop.at_open) || (i < 0.0f && d->stop.at_closed));
    f->pos_ok = (uint8_t)((d->fail_now & EGRFW_DIAG_POS_SENSOR) == 0u);
    f->pos_on = (uint8_t)(o->bridge_on && !d->supply.suspend && !circuit);
    d->react_due |= (uint8_t)(f->i_lim_A != lim);
}

/* the still valve for the electrical monitor, from the position part (whose state it reads):
 * no count change for a while and no EMF travel the counts did not show; with the bridge off
 * (no EMF observed, none to travel on) and the position sensor not failed, the counts alone
 * (a travel left from before, however small, would block the zero point) */
static void egrfw_diag_still(egrfw_diag_t *d)
{
    const uint8_t still = egrfw_posmon_still(&d->pos);
    d->still_on = (uint8_t)(still && d->pos.travel_pct <= 0.0f);
    d->still_off = (uint8_t)(d->still_on || (still && (d->fail_now & EGRFW_DIAG_POS_SENSOR) == 0u));
}

/* the sensors part on the frame's observation: the position sensor */
static void egrfw_diag_sensors(egrfw_diag_t *d)
{
    const egrfw_diag_frame_t *f = &d->frame;
    egrfw_posmon_step(&d->pos, f->o.pos_adc, egrfw_elecmon_take_emf(&d->elec), egrfw_absf(f->i_A), f->pos_on);
    egrfw_diag_results_sensors(d);
    egrfw_diag_still(d);
}

/* the end-stop part on the frame's observation */
static void egrfw_diag_stops(egrfw_diag_t *d)
{
    const egrfw_diag_frame_t *f = &d->frame;
    egrfw_endstop_step(&d->stop, f->o.pos_adc, f->o.setpoint_pct, f->i_A, f->o.bridge_on, f->pos_ok);
    egrfw_diag_results_stops(d);
}

/* the performance part on the frame's observation, then the cleaning routine; the freeing
 * retry is the reaction's while it runs and when it ends */
static void egrfw_diag_perf_part(egrfw_diag_t *d, float spring_A)
{
    const egrfw_diag_frame_t *f = &d->frame;
    const egrfw_diag_obs_t *o = &f->o;
    const uint8_t jam = d->jam.phase;
    egrfw_devmon_step(&d->dev, o->setpoint_pct, o->pos_pct, f->perf);
    egrfw_jammon_step(&d->jam, o->pos_adc, f->i_A, o->setpoint_pct - o->pos_pct, f->i_lim_A, f->into_stop,
                      (uint8_t)(f->perf && f->i_lim_A >= 0.95f * d->i_max_A));
    egrfw_stickmon_step(&d->stick, o->pos_adc, f->i_A, spring_A, f->perf);
    egrfw_diag_results_perf(d);
    d->react_due |= (uint8_t)(jam != EGRFW_JAM_IDLE || d->jam.phase != EGRFW_JAM_IDLE);
    if (d->out.reaction > EGRFW_REACT_DERATE) {
        egrfw_clean_cancel(&d->clean);
    }
    d->out.clean_active = egrfw_clean_step(&d->clean);
    d->out.setpoint_pct = d->clean.setpoint_pct;
}

/* the frame's parts of this tick, in this order when several share it */
static void egrfw_diag_parts(egrfw_diag_t *d, const egrfw_diag_obs_t *o)
{
    const uint8_t p = o->parts;
    if ((p & EGRFW_DIAG_PART_ELEC) != 0u) {
        egrfw_diag_elec(d, o);
    }
    if ((p & EGRFW_DIAG_PART_SUPPLY) != 0u) {
        egrfw_diag_supply(d, o);
    }
    if ((p & EGRFW_DIAG_PART_THERMAL) != 0u) {
        egrfw_diag_thermal(d, o);
    }
    if ((p & EGRFW_DIAG_PART_SENSORS) != 0u) {
        egrfw_diag_sensors(d);
    }
    if ((p & EGRFW_DIAG_PART_STOPS) != 0u) {
        egrfw_diag_stops(d);
    }
    if ((p & EGRFW_DIAG_PART_PERF) != 0u) {
        egrfw_diag_perf_part(d, o->spring_A);
    }
}

/* the most severe reaction of the failed and latched DTCs (latching the new ones), the
 * supply suspension, the freeing retry, derating */
static void egrfw_diag_react(egrfw_diag_t *d)
{
    egrfw_diag_out_t *out = &d->out;
    const float i_lim = egrfw_minf(d->winding.i_lim_A, d->bridge.i_lim_A);
    uint32_t active;
    uint8_t react = EGRFW_REACT_RUN;

    d->latched |= d->fail_now & EGRFW_DIAG_LATCH;
    active = d->fail_now | d->latched;
    if ((active & EGRFW_DIAG_OFF) != 0u) {
        react = EGRFW_REACT_OFF;
    } else if ((active & EGRFW_DIAG_SUSPEND) != 0u || d->supply.suspend) {
        react = EGRFW_REACT_SUSPEND;
    } else if (d->jam.phase != EGRFW_JAM_IDLE) {
        react = EGRFW_REACT_RETRY;
    } else if (i_lim < d->i_max_A) {
        react = EGRFW_REACT_DERATE;
    }
    out->reaction = react;
    out->i_lim_A = (react >= EGRFW_REACT_SUSPEND) ? 0.0f : egrfw_clampf(i_lim, 0.0f, d->i_max_A);
    out->i_override_A = (react == EGRFW_REACT_RETRY) ? egrfw_clampf(d->jam.i_override_A, -out->i_lim_A, out->i_lim_A)
                                                     : 0.0f;
}

/* The tick: first what must run every tick (the non-finite guard, the over-current trip and
 * the electrical sums, the I2 sum) and its results; one result not yet reported into the
 * DTC memory; the frame's parts of this tick (their results reach the memory from the next
 * tick on, so that no tick carries a part and the reporting of what it found); the
 * reaction, when a result was reported or one of its other inputs changed (else it stands). */
void egrfw_diag_step(egrfw_diag_t *d, const egrfw_diag_obs_t *o)
{
    d->tick++;
    if (o->nonfinite) {
        (void)egrfw_debounce_step(&d->internal, EGRFW_TEST_FAIL);
    } else if (!egrfw_debounce_settled(&d->internal)) {
        (void)egrfw_debounce_step(&d->internal, EGRFW_TEST_PASS);
    }
    egrfw_elecmon_sample(&d->elec, o);
    if (egrfw_isfinite(o->i_meas_A) && d->i2_n < 0xFFFFu) {
        const float i = egrfw_clampf(o->i_meas_A, -1.0e3f, 1.0e3f);
        d->i2_sum_A2 += i * i;
        d->i2_n++;
    }
    egrfw_diag_results_tick(d);
    d->react_due |= egrfw_diag_report(d, o);
    if (o->parts != 0u) {
        egrfw_diag_parts(d, o);
    }
    if (d->react_due) {
        d->react_due = 0u;
        egrfw_diag_react(d);
    }
}

void egrfw_diag_request_cleaning(egrfw_diag_t *d)
{
    egrfw_clean_request(&d->clean);
}

void egrfw_diag_clear(egrfw_diag_t *d, uint8_t id)
{
    uint8_t k;
    egrfw_dtc_clear(&d->dtc, id);
    egrfw_diag_confirm_all(d);
    d->react_due = 1u;
    for (k = 0u; k < EGRFW_DTC_COUNT; k++) {
        if (id == EGRFW_DTC_ALL || id == k) {
            /* unlatched, and reported afresh: the monitor's result stands */
            d->latched &= ~EGRFW_DIAG_BIT(k);
            d->fail_rep &= ~EGRFW_DIAG_BIT(k);
            d->pass_rep &= ~EGRFW_DIAG_BIT(k);
        }
    }
}

void egrfw_diag_drift(egrfw_diag_t *d, uint8_t drift)
{
    egrfw_stickmon_drift(&d->stick, drift);
}

void egrfw_diag_save(const egrfw_diag_t *d, egrfw_diag_nvm_t *nvm)
{
    egrfw_dtc_save(&d->dtc, &nvm->dtc);
    egrfw_endstop_save(&d->stop, &nvm->stops);
    egrfw_stickmon_save(&d->stick, &nvm->stick);
}

int32_t egrfw_diag_restore(egrfw_diag_t *d, const egrfw_diag_nvm_t *nvm)
{
    /* the small parts into copies first, so a bad part restores nothing */
    egrfw_endstop_t stop = d->stop;
    egrfw_stickmon_t stick = d->stick;
    int32_t r = egrfw_sub_bad(egrfw_endstop_restore(&stop, &nvm->stops), offsetof(egrfw_diag_nvm_t, stops));
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_stickmon_restore(&stick, &nvm->stick), offsetof(egrfw_diag_nvm_t, stick));
    }
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_dtc_restore(&d->dtc, &nvm->dtc), offsetof(egrfw_diag_nvm_t, dtc));
    }
    if (r == EGRFW_OK) {
        d->stop.learned = stop.learned;
        d->stick.learned = stick.learned;
        egrfw_diag_confirm_all(d);
    }
    return r;
}
