/* egrfw/precision.h - the "precision" position controller, 2 kHz position task + 20 kHz tick.
 *
 * Uses only the product's signals (the lagged 10-bit position, the current, the supply)
 * and the calibration. A composition of small blocks; docs/DESIGN.md ("precision
 * controller") describes each. Phases: MOVE (approach and brake), SETTLE (wait for the
 * stop), PULSE (one calibrated pulse for the last fraction of a percent), HOLD.
 */
#ifndef EGRFW_PRECISION_H
#define EGRFW_PRECISION_H

#include <stdint.h>
#include "egrfw/types.h"
#include "egrfw/table.h"
#include "egrfw/prec_hw.h"
#include "egrfw/prec_speed.h"
#include "egrfw/prec_emf.h"
#include "egrfw/prec_approach.h"
#include "egrfw/prec_brk.h"
#include "egrfw/prec_inertia.h"
#include "egrfw/prec_lag.h"
#include "egrfw/prec_pulse.h"
#include "egrfw/prec_gen.h"
#include "egrfw/prec_hold.h"
#include "egrfw/prec_adapt.h"
#include "egrfw/telemetry.h"

typedef struct {
    egrfw_prec_hw_cfg_t hw;               /* periods, current limit, motor */
    egrfw_prec_speed_cfg_t speed;         /* speed from the counts */
    egrfw_prec_emf_cfg_t emf;             /* back-EMF observer */
    egrfw_prec_approach_cfg_t approach;   /* approach-and-brake law */
    egrfw_prec_brk_cfg_t breakaway;       /* breakaway preload, learned */
    egrfw_prec_inertia_cfg_t inertia;     /* inertia, learned */
    egrfw_prec_lag_cfg_t lag;             /* sensor lag, learned */
    egrfw_prec_pulse_cfg_t pulse;         /* pulses, learned */
    egrfw_prec_hold_cfg_t hold;           /* settle and hold */
    egrfw_table_cfg_t ff_open;            /* A vs %: spring current vs position, opening */
    egrfw_table_cfg_t ff_close;           /* A vs %: spring current vs position, closing */
    egrfw_table_cfg_t kin;                /* 1 vs %: kinematic gain d%/dtheta vs position, relative (max 1) */
    egrfw_prec_adapt_cfg_t adapt;         /* friction and spring adaptation, learned */
} egrfw_precision_cfg_t;

/* What precision learns: kept across resets, saved and restored as one part of the NVM. */
typedef struct {
    egrfw_prec_brk_learned_t breakaway;
    egrfw_prec_pulse_learned_t pulse;
    egrfw_prec_inertia_learned_t inertia;
    egrfw_prec_lag_learned_t lag;
    egrfw_prec_adapt_learned_t adapt;
} egrfw_prec_learned_t;

typedef struct {
    const egrfw_precision_cfg_t *cfg;
    egrfw_prec_speed_t speed;
    egrfw_prec_emf_t emf;
    egrfw_prec_approach_t approach;
    egrfw_prec_brk_t brk;
    egrfw_prec_inertia_t inertia;
    egrfw_prec_lag_t lag;
    egrfw_prec_pulse_t pulse;
    egrfw_prec_gen_t gen;
    egrfw_prec_hold_t hold;
    egrfw_prec_adapt_t adapt;
    egrfw_table_t ff_open;       /* the tables of the config, prepared at init */
    egrfw_table_t ff_close;
    egrfw_table_t kin;
    egrfw_table_t elastic;       /* (ff_open + ff_close) / 2 when on the same breakpoints */
    float elastic_y[EGRFW_TABLE_MAX];  /* A: its values */
    float x_est;                 /* %: lag-compensated position */
    float e;                     /* %: error on x_est of the last step */
    float ref_last;              /* %: set point of the last step */
    float kin_ref;               /* 1: kinematic gain at ref_last (the table's, once per set point) */
    float adapt_ff_A;            /* A: the adaptation's spring correction at ref_last (per set point and learned change) */
    float adapt_coulomb_A[2];    /* A: ... its change of the Coulomb compensation per direction, signed as applied */
    float ff_A;                  /* A: spring feed-forward of the last step */
    float i_ref;                 /* A: current reference of the last step */
    float i_meas_A;              /* A: measured current at this step (egrfw_precision_sense) */
    uint32_t pulses;             /* pulses fired since reset */
    uint8_t phase;               /* EGRFW_PREC_* */
    uint8_t started;             /* 0 until the first step */
    uint8_t elastic_mean;        /* 1: elastic is the mean table, 0: the two evaluated */
} egrfw_precision_t;

/* EGRFW_OK or 1 + offsetof(egrfw_precision_cfg_t, first failing field). The learned values
 * start from the calibration. cfg outlives p. */
int32_t egrfw_precision_init(egrfw_precision_t *p, const egrfw_precision_cfg_t *cfg);
/* Transient state only: what was learned stays. */
void egrfw_precision_reset(egrfw_precision_t *p);
/* The learned values back to the calibration. */
void egrfw_precision_forget(egrfw_precision_t *p);
void egrfw_precision_save(const egrfw_precision_t *p, egrfw_prec_learned_t *out);
/* Takes each part (breakaway, pulse, inertia, lag, adaptation) whose values the learner could reach;
 * EGRFW_OK, or 1 + offsetof(egrfw_prec_learned_t, the first refused field). */
int32_t egrfw_precision_restore(egrfw_precision_t *p, const egrfw_prec_learned_t *in);
/* The measured current of this position sample, before egrfw_precision_step (the adaptation's). */
static inline void egrfw_precision_sense(egrfw_precision_t *p, float i_meas_A)
{
    p->i_meas_A = i_meas_A;
}
/* 1: the learned friction drifted to its bound (the sticking-valve monitor's input) */
static inline uint8_t egrfw_precision_drift(const egrfw_precision_t *p)
{
    return egrfw_prec_adapt_drift(&p->adapt);
}
/* Position task (every hw.ts_s). Returns i_ref in A. */
float egrfw_precision_step(egrfw_precision_t *p, float ref_pct, float pos_pct);
/* Pulse generator, every tick: vb_V the supply as the current loop divides by it. Returns 1
 * and writes *duty while a pulse runs (the current loop is bypassed), 0 otherwise. */
static inline uint8_t egrfw_precision_fast(egrfw_precision_t *p, float vb_V, float *duty)
{
    return egrfw_prec_gen_step(&p->gen, p->ff_A, vb_V, duty);
}
/* Back-EMF observer, every tick before the current loop while egrfw_precision_emf_running:
 * v_applied_V the bridge voltage of the last tick, i_meas_A the current now. Returns the
 * change of the observed EMF, V: a voltage feed-forward into the current PI. */
static inline float egrfw_precision_emf(egrfw_precision_t *p, float i_meas_A, float v_applied_V)
{
    return egrfw_prec_emf_step(&p->emf, i_meas_A, v_applied_V);
}
static inline uint8_t egrfw_precision_emf_running(const egrfw_precision_t *p)
{
    return egrfw_prec_emf_running(&p->emf);
}
static inline uint8_t egrfw_precision_phase(const egrfw_precision_t *p)
{
    return p->phase;
}
static inline uint8_t egrfw_precision_holding(const egrfw_precision_t *p)
{
    return (uint8_t)(p->phase == EGRFW_PREC_HOLD);
}
/* A: spring feed-forward of the last step */
static inline float egrfw_precision_ff(const egrfw_precision_t *p)
{
    return p->ff_A;
}
/* Writes the prec_* channels. */
void egrfw_precision_publish(const egrfw_precision_t *p, egrfw_telemetry_t *t);

#endif /* EGRFW_PRECISION_H */
