#include "egrfw/elecmon.h"
#include "egrfw_check.h"
#include "egrfw_util.h"

#define EGRFW_ELEC_FROZEN_WEIGHT 25u
#include "diag_util.h"

#define ELEC_OFF(f) ((uint16_t)offsetof(egrfw_elecmon_cfg_t, f))

static const egrfw_range_t elec_ranges[] = {
    {ELEC_OFF(r_ohm), 0u, EGRFW_V_1E_4, EGRFW_V_100},
    {ELEC_OFF(l_H), 0u, EGRFW_V_1E_7, EGRFW_V_1},
    {ELEC_OFF(rl_tol), 0u, EGRFW_V_0, EGRFW_V_0_8},
    {ELEC_OFF(band_A), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {ELEC_OFF(filt), 0u, EGRFW_V_1E_6, EGRFW_V_1},
    {ELEC_OFF(open_max_A), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {ELEC_OFF(open_expect_A), EGRFW_LO_OPEN | EGRFW_LO_FIELD, EGRFW_AT(egrfw_elecmon_cfg_t, open_max_A, 4u),
     EGRFW_V_BIG},
    {ELEC_OFF(sat_duty), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {ELEC_OFF(short_min_A), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {ELEC_OFF(short_ratio), EGRFW_LO_OPEN, EGRFW_V_1, EGRFW_V_BIG},
    {ELEC_OFF(frozen_V), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {ELEC_OFF(oc_A), EGRFW_LO_OPEN, EGRFW_V_0, EGRFW_V_BIG},
    {ELEC_OFF(emf_band_V), 0u, EGRFW_V_0, EGRFW_V_BIG},
    {ELEC_OFF(frozen_n), EGRFW_U16, EGRFW_V_2, EGRFW_V_BIG},
    {ELEC_OFF(off_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_BIG},
};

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

/* 1 - (1 - filt)^n: the low-pass of n ticks in one step (filt itself for n = 1) */
static float egrfw_elecmon_filt_n(float filt, uint8_t n)
{
    float keep = 1.0f;
    uint8_t k;
    if (n == 1u) {
        return filt;
    }
    for (k = 0u; k < n; k++) {
        keep *= 1.0f - filt;
    }
    return 1.0f - keep;
}

int32_t egrfw_elecmon_init(egrfw_elecmon_t *m, const egrfw_elecmon_cfg_t *cfg, float ts_s, uint8_t n)
{
    int32_t r = egrfw_check_ranges(cfg, elec_ranges, EGRFW_NROWS(elec_ranges));
    if (r == EGRFW_OK && !egrfw_in_range(ts_s, 1.0e-7f, cfg->l_H / cfg->r_ohm)) {
        r = EGRFW_BAD(egrfw_elecmon_cfg_t, l_H);  /* the model wants ts within the electrical time constant */
    }
    if (r == EGRFW_OK && n < 1u) {
        r = EGRFW_BAD(egrfw_elecmon_cfg_t, filt);  /* no step period: the filters' rate */
    }
    if (r == EGRFW_OK) {
        r = egrfw_elecmon_debouncers(m, cfg);
    }
    if (r != EGRFW_OK) {
        return r;
    }
    m->cfg = cfg;
    m->n = n;
    m->step_s = (float)n * ts_s;  /* n = 1: ts_s itself */
    m->inv_n = 1.0f / (float)n;
    m->filt = egrfw_elecmon_filt_n(cfg->filt, n);
    m->frozen_w = (uint8_t)((n <= 10u) ? n * EGRFW_ELEC_FROZEN_WEIGHT : 255u);
    /* the model's backward-Euler step over the whole step period (stable for any step;
     * accurate while the step is within a few electrical time constants) */
    m->a = 1.0f / (1.0f + m->step_s * cfg->r_ohm / cfg->l_H);
    m->b = m->step_s / cfg->l_H;
    m->emf_band_A = cfg->emf_band_V / cfg->r_ohm;  /* the still test's quotients, once */
    m->tol_ratio = cfg->rl_tol / (1.0f - cfg->rl_tol);
    egrfw_elecmon_reset(m);
    return EGRFW_OK;
}

/* the step's sums start over */
static void egrfw_elecmon_restart(egrfw_elecmon_t *m)
{
    m->sum_i_A = 0.0f;
    m->sum_v_V = 0.0f;
    m->sum_vbat_V = 0.0f;
    m->count = 0u;
    m->on_n = 0u;
    m->frozen_seen = 0u;
    m->skip = 0u;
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
    m->i_step_A = 0.0f;
    m->frozen = 0u;
    m->off = 0u;
    m->started = 0u;
    m->stepped = 0u;
    egrfw_elecmon_restart(m);
}

/* a reading bit-identical to the last one while the applied voltage keeps moving (every tick) */
static uint8_t egrfw_elecmon_frozen(egrfw_elecmon_t *m, float i, float v)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    if (!(m->started && i == m->i_prev_A)) {
        m->frozen = 0u;  /* the usual tick: a live reading */
        m->frozen_V = 0.0f;
        return 0u;
    }
    m->frozen = egrfw_sat_inc16(m->frozen);
    m->frozen_V = egrfw_minf(m->frozen_V + egrfw_absf(v - m->v_prev_V), 2.0f * c->frozen_V);
    return (uint8_t)(m->frozen >= c->frozen_n && m->frozen_V >= c->frozen_V);
}

/* the step's means (the sums times 1/n) */
typedef struct {
    float i;                     /* current, A */
    float v;                     /* applied voltage, V */
    float vbat;                  /* supply, V */
} egrfw_elecmon_means_t;

/* the observed back-EMF over the step and its lower bound in magnitude: the step's mean
 * voltage, current and di/dt (the mean of L di/dt over the step is L times the change of
 * the current over it, from the last reading of the last step to this one's) */
static void egrfw_elecmon_emf(egrfw_elecmon_t *m, const egrfw_elecmon_means_t *x, float i_last, uint8_t on)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    if (on && m->stepped) {
        const float e = x->v - c->r_ohm * x->i - c->l_H * (i_last - m->i_step_A) / m->step_s;
        m->emf_V += m->filt * (e - m->emf_V);
        m->emf_lo_V = egrfw_maxf(0.0f, egrfw_absf(m->emf_V) - c->rl_tol * c->r_ohm * egrfw_absf(m->i_filt_A) -
                                           c->emf_band_V);
    } else {
        m->emf_V = 0.0f;
        m->emf_lo_V = 0.0f;
    }
    m->emf_lo_Vs = egrfw_minf(m->emf_lo_Vs + m->emf_lo_V * m->step_s, 1.0e3f);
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
static uint8_t egrfw_elecmon_moving(egrfw_elecmon_t *m, float i_ref, float v, float vbat)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    const uint8_t sat = (uint8_t)(v >= c->sat_duty * vbat && vbat > 0.0f && egrfw_absf(i_ref) >= c->open_expect_A);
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

/* one step's sample results */
typedef struct {
    uint8_t open;                /* open load, still valve */
    uint8_t open_sat;            /* open load, moving (saturated duty) */
    uint8_t shrt;                /* short */
    uint8_t sensor;              /* current sensor */
} egrfw_elecmon_samples_t;

/* bridge off over the whole step: no current can flow once the freewheeling current is gone */
static uint8_t egrfw_elecmon_off(egrfw_elecmon_t *m, float vbat, uint8_t still)
{
    const uint32_t off = (uint32_t)m->off + m->n;
    m->off = (uint16_t)((off < 0xFFFFu) ? off : 0xFFFFu);
    m->i_model_A = egrfw_elecmon_freewheel(m, vbat);
    if (m->off >= m->cfg->off_n && still) {
        return (egrfw_absf(m->i_filt_A) > m->cfg->band_A) ? EGRFW_TEST_FAIL : EGRFW_TEST_PASS;
    }
    return EGRFW_TEST_NONE;
}

/* the step's sample results: bridge off over the whole step, on over the whole step (the
 * still valve's tests or the moving one's), or switched within it (no verdict, the model
 * follows the measurement) */
static void egrfw_elecmon_judge(egrfw_elecmon_t *m, const egrfw_elecmon_means_t *x, float i_ref, uint8_t still,
                                egrfw_elecmon_samples_t *s)
{
    if (m->on_n == 0u) {
        s->sensor = egrfw_elecmon_off(m, x->vbat, still);
        return;
    }
    m->off = 0u;
    if (m->on_n != m->count) {
        m->i_model_A = m->i_filt_A;
    } else if (still) {
        egrfw_elecmon_still(m, x->v, &s->open, &s->shrt, &s->sensor);
    } else {
        s->open_sat = egrfw_elecmon_moving(m, i_ref, x->v, x->vbat);
    }
}

/* the step's sample results, into the debouncers (each counts the step's ticks) */
static void egrfw_elecmon_tests(egrfw_elecmon_t *m, const egrfw_elecmon_means_t *x, float i_ref, uint8_t still)
{
    egrfw_elecmon_samples_t s = {EGRFW_TEST_NONE, EGRFW_TEST_NONE, EGRFW_TEST_NONE, EGRFW_TEST_NONE};
    egrfw_elecmon_judge(m, x, i_ref, still, &s);
    (void)egrfw_debounce_step_n(&m->open, s.open, m->n);
    (void)egrfw_debounce_step_n(&m->open_sat, s.open_sat, m->n);
    (void)egrfw_debounce_step_n(&m->shrt, s.shrt, m->n);
    /* bit-identical readings under a moving voltage: strong evidence, each tick of it counts
     * EGRFW_ELEC_FROZEN_WEIGHT times (a stuck sensor trips within about 1 ms; the residual
     * test, which a creeping valve can fool for a while, keeps its debounce) */
    if (m->frozen_seen) {
        (void)egrfw_debounce_step_n(&m->sensor, EGRFW_TEST_FAIL, m->frozen_w);
    } else {
        (void)egrfw_debounce_step_n(&m->sensor, s.sensor, m->n);
    }
}

void egrfw_elecmon_sample(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o)
{
    const egrfw_elecmon_cfg_t *c = m->cfg;
    const float i = o->i_meas_A;
    const float v = o->v_applied_V;
    /* NaN when one of them is not finite (x - x: NaN for NaN and inf, else 0) */
    const float z = (i - i) + (v - v) + (o->vbat_V - o->vbat_V) + (o->i_ref_A - o->i_ref_A);

    if (z != z) {
        m->skip = 1u;  /* the tick is the controller's safe state; its step judges nothing */
        return;
    }
    /* the trip judges the drive: with the bridge off there is nothing to trip (a current then
     * is the motor's, braked by its back-EMF) */
    if (o->bridge_on) {  /* (a sample NONE would leave the trip's debouncer as it is) */
        if (egrfw_absf(i) > c->oc_A) {
            (void)egrfw_debounce_step(&m->oc, EGRFW_TEST_FAIL);
        } else if (!egrfw_debounce_settled(&m->oc)) {
            (void)egrfw_debounce_step(&m->oc, EGRFW_TEST_PASS);
        }
        m->on_n++;  /* <= count: compared only when count is n (a saturated count never is) */
    }
    m->frozen_seen |= egrfw_elecmon_frozen(m, i, v);
    /* raw: the step limits the means, so a wild sample cannot make a filter or the model infinite */
    m->sum_i_A += i;
    m->sum_v_V += v;
    m->sum_vbat_V += o->vbat_V;
    m->count = egrfw_sat_inc16(m->count);
    m->i_prev_A = i;
    m->v_prev_V = v;
    m->started = 1u;
}

/* x within [-lim, lim] (a sum of wild readings may be infinite: it ends at the limit) */
static float egrfw_elecmon_limit(float x, float lim)
{
    return egrfw_clampf(x, -lim, lim);
}

uint8_t egrfw_elecmon_step(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o, uint8_t still)
{
    egrfw_elecmon_means_t x;
    float i_last;
    if (m->skip || m->count != m->n) {
        egrfw_elecmon_restart(m);  /* a tick of the step was not finite, or a partial step */
        return 0u;
    }
    x.i = egrfw_elecmon_limit(m->sum_i_A * m->inv_n, 1.0e4f);
    x.v = egrfw_elecmon_limit(m->sum_v_V * m->inv_n, 1.0e3f);
    x.vbat = m->sum_vbat_V * m->inv_n;
    i_last = egrfw_elecmon_limit(m->i_prev_A, 1.0e4f);
    m->i_filt_A += m->filt * (x.i - m->i_filt_A);
    egrfw_elecmon_tests(m, &x, o->i_ref_A, still);
    m->r_filt_A += m->filt * ((x.i - m->i_model_A) - m->r_filt_A);
    egrfw_elecmon_emf(m, &x, i_last, (uint8_t)(m->on_n == m->count));
    m->i_step_A = i_last;
    m->stepped = 1u;
    egrfw_elecmon_restart(m);
    return 1u;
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
