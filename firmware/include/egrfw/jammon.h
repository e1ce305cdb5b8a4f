/* egrfw/jammon.h - jam / stall monitor with a freeing retry, every position sample.
 *
 * A stall is the current at the limit (at least i_frac of it), pushing towards the
 * setpoint, with the position changing by less than move_counts, for stall_n samples;
 * pushing into a learned end stop is not one. A stall is not yet a jam: static friction
 * is higher than sliding friction, so a valve that moves back easily can pass its sticky
 * spot with a run-up. The retry backs off (back_frac of the limit, reversed, back_n
 * samples), then pushes at the full limit (push_n samples); the valve passing the stall
 * position by move_counts frees it. After `retries` tries the jam is declared (FAIL),
 * with the direction it could not move in.
 */
#ifndef EGRFW_JAMMON_H
#define EGRFW_JAMMON_H

#include <stdint.h>
#include "egrfw/diag_types.h"

#define EGRFW_JAM_IDLE 0
#define EGRFW_JAM_BACK 1
#define EGRFW_JAM_PUSH 2

typedef struct {
    float i_frac;                /* stall: |current| at least this fraction of the limit, [1e-3, 1] */
    float back_frac;             /* retry: back-off current, fraction of the limit, [0, 1] */
    uint16_t move_counts;        /* counts: a change of this many counts is motion (>= 1) */
    uint16_t stall_n;            /* samples: samples of stall before the retry (>= 1) */
    uint16_t back_n;             /* samples: samples of back-off per try (0: none) */
    uint16_t push_n;             /* samples: samples of push per try (>= 1) */
    uint8_t retries;             /* -: tries before the jam is declared (>= 1) */
} egrfw_jammon_cfg_t;

typedef struct {
    const egrfw_jammon_cfg_t *cfg;
    float i_override_A;          /* the retry's current reference (phase != IDLE), A */
    uint16_t ref_adc;            /* position where the stall began, counts */
    uint16_t timer;              /* samples in the stall or in the retry phase */
    int8_t dir;                  /* +1: pushing open, -1: pushing closed (of the stall) */
    uint8_t phase;               /* EGRFW_JAM_* */
    uint8_t tries;               /* tries done in this retry */
    uint8_t result;              /* EGRFW_TEST_FAIL: jammed (in direction dir); PASS: moved */
} egrfw_jammon_t;

int32_t egrfw_jammon_init(egrfw_jammon_t *m, const egrfw_jammon_cfg_t *cfg);
void egrfw_jammon_reset(egrfw_jammon_t *m);
/* err_pct: setpoint - position; i_lim_A: the effective current limit; into_stop: the
 * current pushes into a learned end stop; enable: conditions hold. */
void egrfw_jammon_step(egrfw_jammon_t *m, uint16_t adc, float i_meas_A, float err_pct, float i_lim_A,
                       uint8_t into_stop, uint8_t enable);

#endif /* EGRFW_JAMMON_H */
