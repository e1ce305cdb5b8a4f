/* egrfw/ctrl.h - top-level valve controller, stepped at 20 kHz.
 *
 * Each egrfw_ctrl_step():
 *   1. on the position task's ticks (every pos_divider-th, the first step
 *      included; egrfw_ctrl_reads_position says which) reads the position ADC:
 *      to % (adc_at_0pct -> 0 %, adc_at_100pct -> 100 %) and range-checked;
 *      on the other ticks in->pos_adc is not read, so the HAL may sample the
 *      position only at the task rate,
 *   2. range-checks the inputs (finite, within i_range_A / vbat_range_V): a tick with
 *      an implausible input, or a non-finite state, has the bridge off,
 *   3. runs the supervisor (egrfw_diag): its every-tick part, and its frame parts one a
 *      tick from tick diag_phase of the pos_divider-tick frame on (supply and thermal
 *      models, which take the frame's observation with the position read at the frame's
 *      start; position sensor; end stops; performance; -; the electrical step; the spring
 *      current for the sticking monitor), wrapping round the frame past the position task's
 *      tick (the default frame: ticks 5 to 8, 1 and 2); all in tick diag_phase when the
 *      frame has no more ticks than that,
 *   4. applies its reaction: OFF (and MODE_OFF): bridge off, loops reset (what the
 *      controllers learned stays); SUSPEND: bridge off, every loop frozen, on resume the
 *      current loop and precision's move start afresh; RETRY: the freeing retry's current
 *      reference; DERATE (every reaction): the current reference within i_lim_A,
 *      precision's pulses within 1.1 i_lim_A (their peak); cleaning: the routine's setpoint,
 *   5. on the position task's ticks runs the selected position controller (at a learned
 *      end stop with the setpoint on or beyond it: no controller, the closed stop zero
 *      current, the open stop open_hold_A); its fresh i_ref is used in the same tick,
 *   6. runs the current loop, and the final output guard (duty finite in [-1, 1], else
 *      bridge off and loops reset), and writes duty/enable.
 * The telemetry of every tick is egrfw_ctrl_telemetry(c) (egrfw/telemetry.h).
 */
#ifndef EGRFW_CTRL_H
#define EGRFW_CTRL_H

#include <stdint.h>
#include "egrfw/types.h"
#include "egrfw/adc.h"
#include "egrfw/current_loop.h"
#include "egrfw/cascade.h"
#include "egrfw/proposed.h"
#include "egrfw/precision.h"
#include "egrfw/etb_pid.h"
#include "egrfw/diag.h"
#include "egrfw/telemetry.h"
#include "egrfw/nvm.h"

/* Modes (egrfw_ctrl_cfg_t.mode / egrfw_ctrl_t.mode). */
#define EGRFW_MODE_OFF 0
#define EGRFW_MODE_CURRENT 1
#define EGRFW_MODE_CONVENTIONAL 2
#define EGRFW_MODE_PROPOSED 3
#define EGRFW_MODE_PRECISION 4
/* the rusEFI-style peer: duty straight from a position PID (egrfw/etb_pid.h) */
#define EGRFW_MODE_ETB_PID 5
#define EGRFW_MODE_COUNT 6

/* EGRFW_ETB_PID 1 (host builds, the default): the etb_pid mode is compiled in; 0 (the
 * product image, firmware/target/flags.sh: a peer to compare with is no product code): it
 * is not, init refuses it as cfg.mode and set_mode as a mode (the cfg keeps its etb part). */
#ifndef EGRFW_ETB_PID
#define EGRFW_ETB_PID 1
#endif

/* Flag bits (egrfw_ctrl_t.flags, telemetry flags). */
#define EGRFW_FLAG_POS_SENSOR_FAULT 1     /* a position-sensor DTC failed (reaction OFF, latched for the cycle) */
#define EGRFW_FLAG_SETPOINT_INVALID 2
#define EGRFW_FLAG_SETPOINT_CLAMPED 4
#define EGRFW_FLAG_CURRENT_REF_INVALID 8
#define EGRFW_FLAG_CURRENT_INVALID 16     /* a current sample not finite or beyond i_range_A */
#define EGRFW_FLAG_VBAT_INVALID 32        /* a supply sample not finite or outside 0..vbat_range_V */
#define EGRFW_FLAG_SPEED_INVALID 64
#define EGRFW_FLAG_SAFE_STATE 128         /* bridge off by the supervisor or the guard in this tick */
#define EGRFW_FLAG_CURRENT_REF_CLAMPED 256
#define EGRFW_FLAG_SUSPENDED 512          /* supply out of range: control suspended in this tick */
#define EGRFW_FLAG_STATE_INVALID 1024     /* the guard found a non-finite state or duty */

/* End-stop handling (egrfw_ctrl_t.stop) */
#define EGRFW_STOP_NONE 0
#define EGRFW_STOP_CLOSED 1               /* parked on the closed stop: no current, the spring holds */
#define EGRFW_STOP_OPEN 2                 /* held on the open stop with open_hold_A */

/* The frame's ticks whose supervisor parts egrfw_ctrl_init tabulates (longer frames work them out) */
#define EGRFW_CTRL_FRAME_N 16

/* egrfw_ctrl_set_mode() on a mode that does not exist */
#define EGRFW_ERR_MODE 1

/* The calibration: one struct at one address (an A2L points into it); the instance keeps
 * a pointer to it, so it must outlive the instance. */
typedef struct {
    uint8_t mode;                 /* -: controller mode at init and reset, EGRFW_MODE_* (3: proposed), 0..5 */
    uint16_t adc_at_0pct;         /* counts: position ADC at 0 % (12 on the default valve) */
    uint16_t adc_at_100pct;       /* counts: position ADC at 100 % (1012), != adc_at_0pct */
    uint8_t pos_divider;          /* ticks: position task every N-th tick (10: 2 kHz), >= 1 */
    uint8_t diag_phase;           /* ticks: the frame's tick of the supervisor's position part (5), < pos_divider, 0 only if pos_divider is 1 */
    float setpoint_min_pct;       /* %: lowest setpoint (0), >= -10 */
    float setpoint_max_pct;       /* %: highest setpoint (100), > setpoint_min_pct, <= 110 */
    float i_range_A;              /* A: plausible measured |current| (100), > i_max, <= 1000 */
    float vbat_range_V;           /* V: plausible measured supply, 0 .. this (40), >= diag.supply.over_V, <= 100 */
    float open_hold_A;            /* A: current that holds the valve on the open stop (the spring there and a margin), 0 .. i_max */
    float stop_band_pct;          /* %: a setpoint within this of a stop, or beyond it, is on the stop (0.05), 0 .. 1 */
    egrfw_diag_cfg_t diag;        /* the supervisor */
    egrfw_current_loop_cfg_t current_loop;
    egrfw_cascade_cfg_t cascade;
    egrfw_proposed_cfg_t proposed;
    egrfw_precision_cfg_t precision;  /* ts_s must equal the position-task period */
    egrfw_etb_pid_cfg_t etb;      /* ts_s = divider x the position-task period, clamp_ts_s = the tick */
} egrfw_ctrl_cfg_t;

typedef struct {
    const egrfw_ctrl_cfg_t *cfg;
    egrfw_diag_t diag;
    egrfw_current_loop_t cl;
    egrfw_cascade_t cas;
    egrfw_proposed_t prop;
    egrfw_precision_t prec;
    egrfw_etb_pid_t etb;
    float pct_per_count;          /* %: ADC scaling, from init */
    float pulse_L_per_ts;         /* H/s: precision's L / fast_ts (its pulse limit), from init */
    float pos_pct;                /* %: measured position at the last position-task tick */
    float setpoint_pct;           /* %: active (clamped) setpoint */
    float i_ref_ext_A;            /* A: external current reference (mode CURRENT) */
    float i_ref_pos_A;            /* A: last output of the position controller */
    float ff_A;                   /* A: feed-forward of the last position-task tick */
    float duty;                   /* last duty (the EMF observer's applied voltage; 0 while off) */
    float i_lim_A;                /* A: the current limit applied in the last tick (the supervisor's) */
    float spring_A;               /* A: the spring current at the frame's position (the sticking monitor's), its part of the frame */
    uint32_t flags;               /* EGRFW_FLAG_* bits */
    uint32_t tick;                /* 20 kHz steps since reset */
    uint32_t pos_task_count;      /* position-task executions since reset */
    uint16_t pos_adc;             /* counts: the position read at the frame's start */
    uint8_t mode;                 /* active mode */
    uint8_t div_count;            /* tick of the pos_divider-tick frame (0: the position task's) */
    uint8_t enabled;              /* 1: the bridge was enabled in the last tick */
    uint8_t suspended;            /* 1: control suspended (supply), loops frozen */
    uint8_t stop;                 /* EGRFW_STOP_*: end-stop handling of the last position task */
    uint8_t sp_invalid;           /* 1: the last setpoint received was not finite (until a valid one comes) */
    uint8_t guard_bad;            /* 1: the output guard found a non-finite state or duty in the last tick */
    uint8_t loops_fresh;          /* 1: the loops are as reset (nothing ran since) */
    uint8_t diag_parts[EGRFW_CTRL_FRAME_N];  /* the supervisor's parts (EGRFW_DIAG_PART_*) of the frame's first ticks, from init */
    egrfw_telemetry_t tlm;        /* published at the end of every step */
} egrfw_ctrl_t;

/* The defaults for the default valve (proposed mode, Kp 3 A/%, Ki 5 A/(% s), 500 Hz
 * current loop for R 0.1 ohm / L 0.1 mH, no feed-forward), in flash. */
extern const egrfw_ctrl_cfg_t egrfw_ctrl_defaults;
/* Copies egrfw_ctrl_defaults into cfg (for a host that changes some values). */
void egrfw_ctrl_cfg_default(egrfw_ctrl_cfg_t *cfg);
/* EGRFW_OK or 1 + offsetof(egrfw_ctrl_cfg_t, first failing field); the instance is
 * unusable on error. cfg must outlive c. */
int32_t egrfw_ctrl_init(egrfw_ctrl_t *c, const egrfw_ctrl_cfg_t *cfg);
/* Back to the state just after init (mode from cfg, setpoint clamp(0), flags 0), the
 * supervisor's monitors at power-up; what the controllers and the supervisor learned and
 * the DTC memory stay (egrfw_ctrl_forget drops the learned values). */
void egrfw_ctrl_reset(egrfw_ctrl_t *c);
/* The learned values back to the calibration. */
void egrfw_ctrl_forget(egrfw_ctrl_t *c);
/* What the controllers and the supervisor learned and the DTC memory, for NVM. */
void egrfw_ctrl_save(const egrfw_ctrl_t *c, egrfw_nvm_t *nvm);
/* Takes each part of nvm whose values are finite and within what its block could learn;
 * EGRFW_OK, or 1 + offsetof(egrfw_nvm_t, the first refused field). */
int32_t egrfw_ctrl_restore(egrfw_ctrl_t *c, const egrfw_nvm_t *nvm);
/* Changes the mode at run time (controllers reset). Returns EGRFW_OK or EGRFW_ERR_MODE. */
int egrfw_ctrl_set_mode(egrfw_ctrl_t *c, uint8_t mode);
/* NaN/inf: previous setpoint kept, EGRFW_FLAG_SETPOINT_INVALID set.
 * Out of [setpoint_min, setpoint_max]: clamped, EGRFW_FLAG_SETPOINT_CLAMPED set. */
void egrfw_ctrl_set_setpoint(egrfw_ctrl_t *c, float pct);
/* Mode CURRENT reference. NaN/inf rejected (EGRFW_FLAG_CURRENT_REF_INVALID);
 * |A| > i_max clamped (EGRFW_FLAG_CURRENT_REF_CLAMPED). */
void egrfw_ctrl_set_current_ref(egrfw_ctrl_t *c, float amps);
/* Clears event flags (POS_SENSOR_FAULT follows the supervisor: egrfw_ctrl_clear_dtc). */
void egrfw_ctrl_clear_flags(egrfw_ctrl_t *c, uint32_t mask);
/* 1 if the next egrfw_ctrl_step reads in->pos_adc (a position-task tick). */
uint8_t egrfw_ctrl_reads_position(const egrfw_ctrl_t *c);
/* The 20 kHz step. */
void egrfw_ctrl_step(egrfw_ctrl_t *c, const egrfw_inputs_t *in, egrfw_outputs_t *out);
/* The DTC memory entry of id (EGRFW_DTC_<id> of dtc_table.h), NULL for an unknown id. */
const egrfw_dtc_entry_t *egrfw_ctrl_dtc(const egrfw_ctrl_t *c, uint8_t id);
/* Clear request (UDS 0x14): one id or EGRFW_DTC_ALL. */
void egrfw_ctrl_clear_dtc(egrfw_ctrl_t *c, uint8_t id);
/* Ends the operation cycle (warmup: it was a warm-up cycle) and starts the next: the
 * supervisor's monitors start over, latched reactions lift. */
void egrfw_ctrl_new_cycle(egrfw_ctrl_t *c, uint8_t warmup);
/* What the last step published (after reset: the reset state). */
const egrfw_telemetry_t *egrfw_ctrl_telemetry(const egrfw_ctrl_t *c);

#endif /* EGRFW_CTRL_H */
