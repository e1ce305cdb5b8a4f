/* egrfw/diag.h - the supervisor: monitors, DTC memory and fault reactions, one step per
 * 20 kHz tick on the controller's observation (egrfw_diag_obs_t).
 *
 * Every tick: the non-finite check, the electrical monitor's over-current trip and sums,
 * the current's I2t sum, and the reporting of what changed (one DTC a tick into the DTC
 * memory; the reaction when one of its inputs changed).
 * Once per position frame each, in the ticks the controller names in o->parts
 * (EGRFW_DIAG_PART_*, its frame schedule): the electrical monitor's model and tests on the
 * frame's means and the current sensor's offset step (offmon); the inputs (supply, setpoint input, thermal derating), which take the
 * frame's observation (the position read at the frame's start, the current of that tick);
 * on that observation the position sensor, the end stops, and the performance monitors
 * (deviation, jam with its freeing retry, sticking) with the cleaning routine. A part's
 * results reach the DTC memory from the next tick on; the reaction follows a reported
 * result, and a change of the suspension, the derating or the freeing retry in its tick.
 * Enable conditions and dependencies: the performance monitors run only with the supply
 * at or above perf_min_V, a position controller driving the bridge, outside the
 * suppression after power-up and after a low supply, and while no sensor or circuit
 * fault is failed; the electrical model's still-valve tests only while the position
 * sensor is not suspect (no EMF travel without counts).
 * Each qualified result goes to the DTC memory (dtc_table.h); the reaction is the most
 * severe of the failed DTCs' (latched ones until the next operation cycle), the supply
 * suspension, the freeing retry and thermal derating.
 * Learned values (end stops, breakaway) and the DTC memory are egrfw_diag_nvm_t.
 */
#ifndef EGRFW_DIAG_H
#define EGRFW_DIAG_H

#include <stdint.h>
#include "egrfw/diag_types.h"
#include "egrfw/debounce.h"
#include "egrfw/dtc.h"
#include "egrfw/thermal.h"
#include "egrfw/posmon.h"
#include "egrfw/elecmon.h"
#include "egrfw/offmon.h"
#include "egrfw/supplymon.h"
#include "egrfw/devmon.h"
#include "egrfw/jammon.h"
#include "egrfw/stickmon.h"
#include "egrfw/endstop.h"
#include "egrfw/clean.h"

typedef struct {
    egrfw_posmon_cfg_t pos;      /* -: position sensor */
    egrfw_elecmon_cfg_t elec;    /* -: current sensor and motor circuit */
    egrfw_offmon_cfg_t off;      /* -: current-sensor offset step, still valve (position task) */
    egrfw_supplymon_cfg_t supply;  /* -: supply voltage */
    egrfw_thermal_cfg_t winding; /* -: motor winding I2t */
    egrfw_thermal_cfg_t bridge;  /* -: H-bridge I2t */
    egrfw_devmon_cfg_t dev;      /* -: control deviation */
    egrfw_jammon_cfg_t jam;      /* -: jam / stall and the freeing retry */
    egrfw_stickmon_cfg_t stick;  /* -: breakaway learning, sticking warning */
    egrfw_endstop_cfg_t stop;    /* -: end-stop learning */
    egrfw_clean_cfg_t clean;     /* -: cleaning routine */
    egrfw_dtc_cfg_t dtc;         /* -: operation-cycle handling */
    egrfw_debounce_cfg_t internal_deb;  /* -: non-finite input or state, ticks (1, 1, 20, -20: 1 ms) */
    egrfw_debounce_cfg_t setpoint_deb;  /* -: invalid setpoint input, ticks (1, 1, 2000, -20: 0.1 s) */
} egrfw_diag_cfg_t;

/* What the supervisor keeps across power cycles (its part of egrfw_nvm_t). */
typedef struct {
    egrfw_dtc_nvm_t dtc;         /* DTC memory with freeze frames */
    egrfw_endstop_nvm_t stops;   /* learned end stops */
    egrfw_stickmon_nvm_t stick;  /* learned breakaway currents */
} egrfw_diag_nvm_t;

typedef struct {
    float i_lim_A;               /* effective current limit, A (0 .. i_max; 0 when suspended or off) */
    float i_override_A;          /* current reference of the freeing retry (reaction RETRY), A */
    float setpoint_pct;          /* the cleaning routine's setpoint (clean_active), % */
    uint8_t reaction;            /* EGRFW_REACT_*: RUN, DERATE, RETRY, SUSPEND, OFF (safe state) */
    uint8_t clean_active;        /* 1: the cleaning routine owns the setpoint */
} egrfw_diag_out_t;

/* The frame's observation, taken in the inputs part (the position sensor, the end stops and
 * the performance monitors judge it in theirs). */
typedef struct {
    egrfw_diag_obs_t o;          /* the observation of the sensors part's tick */
    float i_A;                   /* its current, 0 when not finite, A */
    float i_lim_A;               /* the derating limit then, A */
    uint8_t perf;                /* 1: the performance monitors judge */
    uint8_t into_stop;           /* 1: the current pushes into the stop the valve is at */
    uint8_t pos_ok;              /* 1: no position-sensor DTC failed (before the sensors part) */
    uint8_t pos_on;              /* 1: the position monitor's motion tests judge (bridge on, no suspension, no circuit fault) */
} egrfw_diag_frame_t;

typedef struct {
    const egrfw_diag_cfg_t *cfg;
    egrfw_posmon_t pos;
    egrfw_elecmon_t elec;
    egrfw_offmon_t off;
    egrfw_supplymon_t supply;
    egrfw_thermal_t winding;
    egrfw_thermal_t bridge;
    egrfw_devmon_t dev;
    egrfw_jammon_t jam;
    egrfw_stickmon_t stick;
    egrfw_endstop_t stop;
    egrfw_clean_t clean;
    egrfw_dtc_t dtc;
    egrfw_debounce_t internal;   /* non-finite ticks */
    egrfw_debounce_t setpoint;   /* invalid setpoint ticks */
    egrfw_diag_out_t out;        /* the reaction of the last step */
    float i_max_A;               /* the controller's current limit, A */
    float ts_s;                  /* tick period, s */
    float i2_sum_A2;             /* sum of the squared current since the last inputs part, A^2 */
    uint32_t tick;               /* ticks since the last reset */
    uint32_t latched;            /* bit per DTC: its reaction holds until the next operation cycle */
    uint32_t fail_now;           /* bit per DTC: its monitor's qualified result is failed */
    uint32_t pass_now;           /* ... is passed (neither: not yet qualified) */
    uint32_t fail_rep;           /* fail_now as last reported to the DTC memory */
    uint32_t pass_rep;           /* pass_now as last reported */
    uint32_t confirmed;          /* bit per DTC: its memory entry is confirmed (CDTC), kept where the memory changes */
    uint16_t i2_n;               /* ticks in i2_sum_A2 */
    uint8_t frame_n;             /* ticks per position frame (pos_ts / ts) */
    uint8_t tick_results;        /* the every-tick results as last put: over-current | internal << 2 */
    egrfw_diag_frame_t frame;    /* the position part's observation */
    uint8_t react_due;           /* 1: the reaction is to be worked out afresh (an input of it changed, a reset, a clear) */
    uint8_t still_on;            /* 1: still for the electrical monitor with the bridge on (from the sensors part) */
    uint8_t still_off;           /* 1: ... with the bridge off */
} egrfw_diag_t;

/* Fills cfg with the defaults for the default valve (20 kHz tick, 2 kHz position task). */
void egrfw_diag_cfg_default(egrfw_diag_cfg_t *cfg);
/* i_max_A: the controller's current limit (<= 1e3, >= the derating floors); ts_s: the tick
 * period; pos_ts_s: the position task's, 1 to 255 ticks (else fails as winding.tau_s). Returns EGRFW_OK or 1 + offsetof(egrfw_diag_cfg_t,
 * first bad field); a bad argument names the field it fails against.
 * The DTC memory starts cleared, the learned values at nominal. */
int32_t egrfw_diag_init(egrfw_diag_t *d, const egrfw_diag_cfg_t *cfg, float i_max_A, float ts_s, float pos_ts_s);
/* Power-up: the monitors start over (transient state); DTC memory and learned values stay. */
void egrfw_diag_reset(egrfw_diag_t *d);
/* Ends the operation cycle and starts the next (after a restore at power-up); warmup: the
 * cycle that ended was a warm-up cycle. Resets the monitors, lifts latched reactions. */
void egrfw_diag_new_cycle(egrfw_diag_t *d, uint8_t warmup);
/* One tick. The reaction is in d->out. */
void egrfw_diag_step(egrfw_diag_t *d, const egrfw_diag_obs_t *o);
void egrfw_diag_request_cleaning(egrfw_diag_t *d);
/* Clear request (one id of dtc_table.h, or EGRFW_DTC_ALL): memory and latched reaction. */
void egrfw_diag_clear(egrfw_diag_t *d, uint8_t id);
/* The position controller's adaptation: 1 while its learned friction is at its drift bound
 * (the sticking monitor fails). */
void egrfw_diag_drift(egrfw_diag_t *d, uint8_t drift);
void egrfw_diag_save(const egrfw_diag_t *d, egrfw_diag_nvm_t *nvm);
/* Returns EGRFW_OK or 1 + the offset in egrfw_diag_nvm_t of the first bad field (nothing restored). */
int32_t egrfw_diag_restore(egrfw_diag_t *d, const egrfw_diag_nvm_t *nvm);

#endif /* EGRFW_DIAG_H */
