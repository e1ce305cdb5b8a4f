/* egrfw/elecmon.h - current sensor and motor circuit monitor.
 *
 * Two rates: every tick (20 kHz) egrfw_elecmon_sample trips on over-current, watches for a
 * stuck reading and adds the current, the applied voltage and the supply into sums; every
 * n-th tick (the step, n from init: the position frame, 2 kHz) egrfw_elecmon_step runs the
 * model and the tests on the step's means, each test's debouncer counting the step's n
 * ticks (the debounce times stay in ticks). With n = 1 the two run every tick.
 * The measured current is checked against the armature's electrical model
 * L di/dt = v - R i - e (v = duty * vbat of the last period, e the back-EMF):
 *  - while the valve is still (e = 0; the position monitor says so) the model current
 *    i_model (backward Euler over the step with the nominal R, L) must match the measured mean within
 *    band_A + (R, L tolerance) |i_model|: too little -> open load, far too much -> short,
 *    the wrong sign, or a reading where the model expects none -> current sensor;
 *  - while it moves, an open circuit shows as a saturated duty with no current;
 *  - with the bridge off (and the valve still) no current can flow: a reading is an offset;
 *  - a step in which the bridge switched judges nothing (the model restarts from the
 *    measurement), nor does one with a non-finite tick;
 *  - a reading that stays bit-identical while the applied voltage changes is a stuck
 *    sensor (a live shunt amplifier always shows noise and ripple);
 *  - |current| above oc_A with the bridge on trips (software over-current).
 * It also observes the back-EMF, v - R i - L di/dt, low-passed, and its lower bound in
 * magnitude after the R and L tolerance: the position monitor's stuck test integrates it.
 */
#ifndef EGRFW_ELECMON_H
#define EGRFW_ELECMON_H

#include <stdint.h>
#include "egrfw/diag_types.h"
#include "egrfw/debounce.h"

typedef struct {
    float r_ohm;                 /* ohm: nominal armature resistance, ohm (1e-4..100) */
    float l_H;                   /* H: nominal armature inductance, H (1e-7..1, >= ts R) */
    float rl_tol;                /* 1: relative tolerance of R and L (production, temperature), [0, 0.8] */
    float band_A;                /* A: residual band, absolute part (noise, offset tolerance), A (> 0) */
    float filt;                  /* 1: low-pass coefficient per tick of current, residual and EMF, (0, 1] */
    float open_expect_A;         /* open load: the model (or, moving, the reference) expects at least this |current|, A */
    float open_max_A;            /* A: ... and the measured |current| stays below this, A (> 0, < open_expect_A) */
    float sat_duty;              /* 1: open load while moving: |duty| at least this, (0, 1]; above 1: test off */
    float short_min_A;           /* short: |measured| above this, A (> 0) ... */
    float short_ratio;           /* 1: ... and above short_ratio |i_model| + band_A (> 1) */
    float frozen_V;              /* stuck reading: the applied voltage moved by this much in all, V (> 0) ... */
    float oc_A;                  /* A: software over-current trip level, A (> 0) */
    float emf_band_V;            /* V: back-EMF lower bound: absolute uncertainty, V (>= 0) */
    uint16_t frozen_n;           /* ticks: ... over this many bit-identical readings in a row, ticks (>= 2) */
    uint16_t off_n;              /* ticks: bridge off this long before no current is expected, ticks (>= 1) */
    egrfw_debounce_cfg_t open_deb;      /* 1: open load, still valve, ticks */
    egrfw_debounce_cfg_t open_sat_deb;  /* 1: open load, moving (saturated duty), ticks */
    egrfw_debounce_cfg_t short_deb;     /* 1: short, ticks */
    egrfw_debounce_cfg_t sensor_deb;    /* 1: current sensor implausible, ticks */
    egrfw_debounce_cfg_t oc_deb;        /* 1: over-current, ticks */
} egrfw_elecmon_cfg_t;

typedef struct {
    const egrfw_elecmon_cfg_t *cfg;
    egrfw_debounce_t open;       /* open load, still */
    egrfw_debounce_t open_sat;   /* open load, moving */
    egrfw_debounce_t shrt;       /* short */
    egrfw_debounce_t sensor;     /* current sensor */
    egrfw_debounce_t oc;         /* over-current */
    float step_s;                /* the step's period, n ticks, s */
    float inv_n;                 /* 1 / n */
    float filt;                  /* low-pass coefficient per step: 1 - (1 - cfg filt)^n */
    float a;                     /* model: 1 / (1 + step R / L) */
    float b;                     /* model: step / L, A per V and step */
    float emf_band_A;            /* emf_band_V / R, A */
    float tol_ratio;             /* rl_tol / (1 - rl_tol) */
    float i_model_A;             /* model current of a still valve, A */
    float i_filt_A;              /* low-passed measured current, A */
    float r_filt_A;              /* low-passed residual, measured - model, A */
    float i_prev_A;              /* last measured current, A */
    float i_step_A;              /* the last measured current at the last step, A */
    float sum_i_A;               /* the step's sums so far: measured current, A */
    float sum_v_V;               /* ... applied voltage, V */
    float sum_vbat_V;            /* ... supply, V */
    float v_prev_V;              /* last applied voltage, V */
    float frozen_V;              /* applied-voltage travel over the run of identical readings, V */
    float emf_V;                 /* observed back-EMF, low-passed, V */
    float emf_lo_V;              /* its lower bound in magnitude, V (>= 0) */
    float emf_lo_Vs;             /* emf_lo_V integrated since the last egrfw_elecmon_take_emf, V s */
    uint16_t frozen;             /* bit-identical readings in a row */
    uint16_t off;                /* ticks with the bridge off (saturating) */
    uint16_t count;              /* ticks in the step's sums */
    uint16_t on_n;               /* ... with the bridge on */
    uint8_t n;                   /* ticks per step */
    uint8_t frozen_w;            /* a frozen step's weight in the sensor debouncer: 25 per tick, at most 255 */
    uint8_t frozen_seen;         /* 1: the reading was stuck in a tick of the step */
    uint8_t skip;                /* 1: a tick of the step was not finite */
    uint8_t started;             /* 0 until the first finite sample */
    uint8_t stepped;             /* 0 until the first complete step */
} egrfw_elecmon_t;

/* ts_s: tick period, s (> 0, within L / R: fails as l_H); n: ticks per step (>= 1: 0 fails as filt). */
int32_t egrfw_elecmon_init(egrfw_elecmon_t *m, const egrfw_elecmon_cfg_t *cfg, float ts_s, uint8_t n);
void egrfw_elecmon_reset(egrfw_elecmon_t *m);
/* Every tick: the over-current trip, the stuck-reading watch, the step's sums. */
void egrfw_elecmon_sample(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o);
/* Every n-th tick, after its sample: the model and the tests on the last n ticks' means
 * (a step with fewer, or with a non-finite tick, judges nothing); the sums start over.
 * still: the valve has not moved for a while (no back-EMF); o: the i_ref_A of the tick. */
/* returns 1 when it judged the step (0: a partial step or one with a non-finite tick) */
uint8_t egrfw_elecmon_step(egrfw_elecmon_t *m, const egrfw_diag_obs_t *o, uint8_t still);
/* Returns the EMF lower-bound integral since the last call and restarts it, V s. */
float egrfw_elecmon_take_emf(egrfw_elecmon_t *m);
/* Qualified open-load result: failed if either test failed. */
uint8_t egrfw_elecmon_open(const egrfw_elecmon_t *m);

#endif /* EGRFW_ELECMON_H */
