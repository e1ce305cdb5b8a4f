#include "egrfw/elecmon.h"
#include "egrfw_util.h"

#define EGRFW_ELEC_FROZEN_WEIGHT 25u
#include "diag_util.h"

static int32_t egrfw_elecmon_check(const egrfw_elecmon_cfg_t *c)
{
    if (!egrfw_in_range(c->r_ohm, 1.0e-4f, 100.0f)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, r_ohm);
    }
    if (!egrfw_in_range(c->l_H, 1.0e-7f, 1.0f)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, l_H);
    }
    if (!egrfw_in_range(c->rl_tol, 0.0f, 0.8f)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, rl_tol);
    }
    if (!egrfw_is_pos(c->band_A)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, band_A);
    }
    if (!egrfw_in_range(c->filt, 1.0e-6f, 1.0f)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, filt);
    }
    if (!egrfw_is_pos(c->open_max_A)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, open_max_A);
    }
    if (!egrfw_isfinite(c->open_expect_A) || !(c->open_expect_A > c->open_max_A)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, open_expect_A);
    }
    if (!egrfw_is_pos(c->sat_duty)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, sat_duty);
    }
    return EGRFW_OK;
}

static int32_t egrfw_elecmon_check2(const egrfw_elecmon_cfg_t *c)
{
    if (!egrfw_is_pos(c->short_min_A)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, short_min_A);
    }
    if (!egrfw_isfinite(c->short_ratio) || !(c->short_ratio > 1.0f)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, short_ratio);
    }
    if (!egrfw_is_pos(c->frozen_V)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, frozen_V);
    }
    if (!egrfw_is_pos(c->oc_A)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, oc_A);
    }
    if (!egrfw_is_nonneg(c->emf_band_V)) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, emf_band_V);
    }
    if (c->frozen_n < 2u) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, frozen_n);
    }
    if (c->off_n < 1u) {
        return EGRFW_BAD(egrfw_elecmon_cfg_t, off_n);
    }
    return EGRFW_OK;
}

static int32_t egrfw_elecmon_debouncers(egrfw_elecmon_t *m, const egrfw_elecmon_cfg_t *c)
{
    int32_t r = egrfw_sub_bad(egrfw_debounce_init(&m->open, &c->open_deb), offsetof(egrfw_elecmon_cfg_t, open_deb));
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_debounce_init(&m->open_sat, &c->open_sat_deb),
                          offsetof(egrfw_elecmon_cfg_t, open_sat_deb));
    }
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_debounce_init(&m->shrt, &c->short_deb), offsetof(egrfw_elecmon_cfg_t, short_deb));
    }
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_debounce_init(&m->sensor, &c->sensor_deb), offsetof(egrfw_elecmon_cfg_t, sensor_deb));
    }
    if (r == EGRFW_OK) {
        r = egrfw_sub_bad(egrfw_debounce_init(&m->oc, &c->oc_deb), offsetof(egrfw_elecmon_cfg_t, oc_deb));
    }
    return r;
}

int32_t egrfw_elecmon_init(egrfw_elecmon_t *m, const egrfw_elecmon_cfg_t *cfg, float ts_s)
{
    int32_t r = egrfw_elecmon_check(cfg);
    if (r == EGRFW_OK) {
        r = egrfw_elecmon_check2(cfg);
    }
    if (r == EGRFW_OK && !egrfw_in_range(ts_s, 1.0e-7f, cfg->l_H / cfg->r_ohm)) {
        r = EGRFW_BAD(egrfw_elecmon_cfg_t, l_H);  /* the model wants ts within the electrical time constant */
    }
    if (r == EGRFW_OK) {
        r = egrfw_elecmon_debouncers(m, cfg);
    }
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    m->ts_s = ts_s;
    m->a = 1.0f / (1.0f + ts_s * cfg->r_ohm / cfg->l_H);
    m->b = ts_s / cfg->l_H;
    m->emf_band_A = cfg->emf_band_V / cfg->r_ohm;  /* the still test's quotients, once */
    m->tol_ratio = cfg->rl_tol / (1.0f - cfg->rl_tol);
    egrfw_elecmon_reset(m);
    return EGRFW_OK;
}

void egrfw_elecmon_reset(egrfw_elecmon_t *m)
{
    egrfw_debounce_reset(&m->open);
    egrfw_debounce_reset(&m->open_sat);
    egrfw_debounce_reset(&m->shrt);
    egrfw_debounce_reset(&m->sensor);
    egrfw_debounce_reset(&m->oc);
    m->i_model_A = 0.0f;
    m->i_filt_A = 0.0f;
    m->r_filt_A = 0.0f;
    m->i_prev_A = 0.0f;
    m->v_prev_V = 0.0f;
    m->frozen_V = 0.0f;
    m->emf_V = 0.0f;
    m->emf_lo_V = 0.0f;
    m->emf_lo_Vs = 0.0f;
    m->frozen = 0u;
    m->off = 0u;
    m->started = 0u;
}

/* a reading bit-identical to the last one while the applied voltage keeps moving */
static uint8_t egrfw_elecmon_frozen(egrfw_elecmon_t *m, float i, float v)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    if (m->started && i == m->i_prev_A) {
        m->frozen = egrfw_sat_inc16(m->frozen);
        m->frozen_V = egrfw_minf(m->frozen_V + egrfw_absf(v - m->v_prev_V), 2.0f * c->frozen_V);
    } else {
        m->frozen = 0u;
        m->frozen_V = 0.0f;
    }
    return (uint8_t)(m->frozen >= c->frozen_n && m->frozen_V >= c->frozen_V);
}

/* the observed back-EMF and its lower bound in magnitude */
static void egrfw_elecmon_emf(egrfw_elecmon_t *m, float i, float v, uint8_t on)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    if (on && m->started) {
        const float e = v - c->r_ohm * i - c->l_H * (i - m->i_prev_A) / m->ts_s;
        m->emf_V += c->filt * (e - m->emf_V);
        m->emf_lo_V = egrfw_maxf(0.0f, egrfw_absf(m->emf_V) - c->rl_tol * c->r_ohm * egrfw_absf(m->i_filt_A) -
                                           c->emf_band_V);
    } else {
        m->emf_V = 0.0f;
        m->emf_lo_V = 0.0f;
    }
    m->emf_lo_Vs = egrfw_minf(m->emf_lo_Vs + m->emf_lo_V * m->ts_s, 1.0e3f);
}

static uint8_t egrfw_elecmon_sensor(int in_band, uint8_t sensor_evidence)
{
    if (in_band) {
        return EGRFW_TEST_PASS;
    }
    return sensor_evidence ? EGRFW_TEST_FAIL : EGRFW_TEST_NONE;
}

/* the still valve's tests: sample results for open, short and the sensor. Too little
 * current for the voltage is an open circuit, far too much a short; a reading of the
 * wrong sign, or one where no current is expected, is the sensor's (a sensor offset and a
 * resistance change look alike at one operating point: only the zero point tells) */
static void egrfw_elecmon_still(egrfw_elecmon_t *m, float v, uint8_t *open, uint8_t *shrt, uint8_t *sensor)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    const float im = egrfw_absf(m->i_model_A);
    const float ia = egrfw_absf(m->i_filt_A);
    const uint8_t same = (uint8_t)(m->i_filt_A * m->i_model_A >= 0.0f);
    const uint8_t is_open = (uint8_t)(im >= c->open_expect_A && ia < c->open_max_A);
    /* a short needs a voltage to drive its current: at the zero point a reading is the sensor's;
     * a valve creeping below the counts' resolution drives emf_band_V / R of its own */
    const uint8_t is_short = (uint8_t)(same && im > c->band_A && ia > c->short_min_A &&
                                       ia > c->short_ratio * (im + m->emf_band_A) + c->band_A);
    const float band = c->band_A + m->tol_ratio * im;

    m->i_model_A = m->a * (m->i_model_A + m->b * v);
    *open = is_open ? EGRFW_TEST_FAIL : ((ia >= c->open_max_A) ? EGRFW_TEST_PASS : EGRFW_TEST_NONE);
    *shrt = is_short ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS;
    *sensor = egrfw_elecmon_sensor(egrfw_absf(m->r_filt_A) <= band,
                                   (uint8_t)(!is_open && !is_short && (im <= c->band_A || !same)));
}

/* moving: an open circuit shows as a saturated duty without current; opening only (against
 * the return spring: closing at full duty the motor runs up to its no-load speed, where the
 * back-EMF takes the supply and no current flows either) */
static uint8_t egrfw_elecmon_moving(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o, float v)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    const uint8_t sat = (uint8_t)(v >= c->sat_duty * o->vbat_V && o->vbat_V > 0.0f &&
                                  egrfw_absf(o->i_ref_A) >= c->open_expect_A);
    m->i_model_A = m->i_filt_A;  /* the model starts from the measurement when the valve stops */
    if (!sat) {
        return EGRFW_TEST_NONE;
    }
    return (egrfw_absf(m->i_filt_A) < c->open_max_A) ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS;
}

/* bridge off: the current freewheels through the diodes into the supply until it is gone */
static float egrfw_elecmon_freewheel(const egrfw_elecmon_t *m, float vbat_V)
{
    const float im = m->i_model_A;
    const float n = m->a * (im + m->b * ((im > 0.0f) ? -vbat_V : vbat_V));
    return (n * im > 0.0f) ? n : 0.0f;
}

static void egrfw_elecmon_tests(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o, uint8_t still, uint8_t frozen,
                                float v)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    uint8_t open = EGRFW_TEST_NONE, open_sat = EGRFW_TEST_NONE, shrt = EGRFW_TEST_NONE;
    uint8_t sensor = frozen ? EGRFW_TEST_FAIL : EGRFW_TEST_NONE;

    if (!o->bridge_on) {
        m->off = egrfw_sat_inc16(m->off);
        m->i_model_A = egrfw_elecmon_freewheel(m, o->vbat_V);
        if (m->off >= c->off_n && still && !frozen) {  /* no current can flow */
            sensor = (egrfw_absf(m->i_filt_A) > c->band_A) ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS;
        }
    } else if (still) {
        uint8_t s = EGRFW_TEST_NONE;
        m->off = 0u;
        egrfw_elecmon_still(m, v, &open, &shrt, &s);
        if (!frozen) {
            sensor = s;
        }
    } else {
        m->off = 0u;
        open_sat = egrfw_elecmon_moving(m, o, v);
    }
    (void)egrfw_debounce_step(&m->open, open);
    (void)egrfw_debounce_step(&m->open_sat, open_sat);
    (void)egrfw_debounce_step(&m->shrt, shrt);
    /* bit-identical readings under a moving voltage: strong evidence, it counts
     * EGRFW_ELEC_FROZEN_WEIGHT times (a stuck sensor trips within about 1 ms; the
     * residual test, which a creeping valve can fool for a while, keeps its debounce) */
    if (frozen) {
        (void)egrfw_debounce_step_n(&m->sensor, sensor, EGRFW_ELEC_FROZEN_WEIGHT);
    } else {
        (void)egrfw_debounce_step(&m->sensor, sensor);
    }
}

void egrfw_elecmon_step(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o, uint8_t still)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    /* limited, so a wild sample cannot make a filter or the model infinite */
    const float i = egrfw_clampf(o->i_meas_A, -1.0e4f, 1.0e4f);
    const float v = egrfw_clampf(o->v_applied_V, -1.0e3f, 1.0e3f);
    uint8_t frozen;

    if (!egrfw_isfinite(o->i_meas_A) || !egrfw_isfinite(o->v_applied_V) || !egrfw_isfinite(o->vbat_V) ||
        !egrfw_isfinite(o->i_ref_A)) {
        return;  /* the tick is the controller's safe state; nothing to judge */
    }
    /* the trip judges the drive: with the bridge off there is nothing to trip (a current then
     * is the motor's, braked by its back-EMF) */
    (void)egrfw_debounce_step(&m->oc, !o->bridge_on ? EGRFW_TEST_NONE
                                                    : ((egrfw_absf(o->i_meas_A) > c->oc_A) ? EGRFW_TEST_FAIL
                                                                                           : EGRFW_TEST_PASS));
    m->i_filt_A += c->filt * (i - m->i_filt_A);
    frozen = egrfw_elecmon_frozen(m, i, v);
    egrfw_elecmon_tests(m, o, still, frozen, v);
    m->r_filt_A += c->filt * ((i - m->i_model_A) - m->r_filt_A);
    egrfw_elecmon_emf(m, i, v, o->bridge_on);
    m->i_prev_A = i;
    m->v_prev_V = v;
    m->started = 1u;
}

float egrfw_elecmon_take_emf(egrfw_elecmon_t *m)
{
    const float s = m->emf_lo_Vs;
    m->emf_lo_Vs = 0.0f;
    return s;
}

uint8_t egrfw_elecmon_open(const egrfw_elecmon_t *m)
{
    if (m->open.result == EGRFW_TEST_FAIL || m->open_sat.result == EGRFW_TEST_FAIL) {
        return EGRFW_TEST_FAIL;
    }
    return m->open.result;
}
