/* egrfw/devmon.h - position control deviation (the OBD "EGR position range/performance"
 * monitor, P0404), every position sample.
 *
 * Fails when |setpoint - position| stays beyond err_pct without the valve getting closer,
 * for as long as the debounce says. Moves in progress are excluded: a setpoint change of
 * more than step_pct (accumulated, so a ramp counts too) allows move_n_per_pct samples per
 * % of change, plus move_n for a step beyond err_pct when no move is in progress (a ramp
 * extends by its own part only, so a valve that stops following it is still caught); every progress of more than
 * progress_pct towards the setpoint allows progress_n more and restarts the deviation
 * clock (a valve that ratchets towards its target is moving, not deviating).
 */
#ifndef EGRFW_DEVMON_H
#define EGRFW_DEVMON_H

#include <stdint.h>
#include "egrfw/diag_types.h"
#include "egrfw/debounce.h"

typedef struct {
    float err_pct;               /* %: deviation beyond this fails, % (> 0) */
    float progress_pct;          /* %: getting more than this much closer is progress, % (> 0) */
    float step_pct;              /* %: setpoint change that starts a move, % (>= 0) */
    float move_n_per_pct;        /* %: samples allowed per % of setpoint change (0..1000) */
    uint16_t move_n;             /* samples: samples allowed for any move */
    uint16_t progress_n;         /* samples: samples allowed after each progress */
    egrfw_debounce_cfg_t deb;    /* 1: position samples */
} egrfw_devmon_cfg_t;

typedef struct {
    const egrfw_devmon_cfg_t *cfg;
    egrfw_debounce_t deb;        /* the DTC's qualified result */
    float sp_last;               /* setpoint at the start of the last move, % */
    float best_pct;              /* smallest deviation since, % */
    uint16_t allow;              /* samples left in which a deviation is a move in progress */
    uint8_t started;             /* 0 until the first finite sample */
} egrfw_devmon_t;

int32_t egrfw_devmon_init(egrfw_devmon_t *m, const egrfw_devmon_cfg_t *cfg);
void egrfw_devmon_reset(egrfw_devmon_t *m);
/* enable: the performance conditions hold and no sensor or circuit fault is active. */
void egrfw_devmon_step(egrfw_devmon_t *m, float setpoint_pct, float pos_pct, uint8_t enable);

#endif /* EGRFW_DEVMON_H */
