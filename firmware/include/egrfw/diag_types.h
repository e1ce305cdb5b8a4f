/* egrfw/diag_types.h - what the diagnostic blocks (monitors, debounce, DTC memory) share:
 * test results, reactions and the per-tick observation of the controller.
 */
#ifndef EGRFW_DIAG_TYPES_H
#define EGRFW_DIAG_TYPES_H

#include <stddef.h>
#include <stdint.h>
#include "egrfw/types.h"

/* The init contract (decision 4 of the plan): EGRFW_OK or 1 + the offset of the first
 * failing field in the block's own cfg type. types.h will define it for every block. */
#ifndef EGRFW_BAD
#define EGRFW_BAD(type, field) ((int32_t)(1 + (int32_t)offsetof(type, field)))
#endif

/* Result of one test sample, and the debounced (qualified) result of a monitor. */
#define EGRFW_TEST_NONE 0
#define EGRFW_TEST_PASS 1
#define EGRFW_TEST_FAIL 2

/* Fault reactions, by severity: the supervisor applies the most severe one active. */
#define EGRFW_REACT_RUN 0
#define EGRFW_REACT_DERATE 1
#define EGRFW_REACT_RETRY 2
#define EGRFW_REACT_SUSPEND 3
#define EGRFW_REACT_OFF 4

/* The supervisor's parts that run once per position frame (egrfw_diag_obs_t.parts), each in
 * the tick its controller schedules; several in one tick run in this order. */
#define EGRFW_DIAG_PART_ELEC 1u      /* the electrical monitor's step on the frame's means */
#define EGRFW_DIAG_PART_SUPPLY 2u    /* supply voltage, setpoint input */
#define EGRFW_DIAG_PART_THERMAL 4u   /* thermal models (derating); takes the frame's observation */
#define EGRFW_DIAG_PART_SENSORS 8u   /* position sensor on that observation */
#define EGRFW_DIAG_PART_STOPS 16u    /* end-stop learning on it */
#define EGRFW_DIAG_PART_PERF 32u     /* performance monitors on it, cleaning routine */
#define EGRFW_DIAG_PARTS 63u         /* all of them */

/* What the controller measured and commanded in one 20 kHz tick (the supervisor's input). */
typedef struct {
    float i_meas_A;              /* measured motor current of this tick, A */
    float vbat_V;                /* measured supply voltage of this tick, V */
    float v_applied_V;           /* bridge voltage over the period that ends now: last duty * vbat, 0 when off, V */
    float i_ref_A;               /* current reference the controller commands, A */
    float setpoint_pct;          /* active setpoint, % */
    float pos_pct;               /* measured position of the last position-task read, % */
    float spring_A;              /* spring current at this position as the calibration has it (NaN: unknown), A */
    uint16_t pos_adc;            /* raw position ADC counts of the frame's position read */
    uint8_t parts;               /* EGRFW_DIAG_PART_* bits: the supervisor's frame parts that run in this tick */
    uint8_t bridge_on;           /* 1: the bridge was enabled over the period that ends now */
    uint8_t active;              /* 1: a position controller drives the output (not OFF, not CURRENT mode) */
    uint8_t nonfinite;           /* 1: an input or the controller's state was not finite in this tick */
    uint8_t setpoint_invalid;    /* 1: the setpoint input was rejected (NaN/inf) in this tick */
} egrfw_diag_obs_t;

#endif /* EGRFW_DIAG_TYPES_H */
