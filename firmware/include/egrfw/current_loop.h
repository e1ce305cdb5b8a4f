/* egrfw/current_loop.h - 20 kHz armature current loop, i_ref -> duty.
 *
 * |i_ref| is limited to i_max_A; a PI computes the bridge voltage (anti-windup
 * on +-vbat), which is scaled by 1/(measured battery voltage) (guarded by
 * vbat_min_V) so the loop gain does not depend on the supply (9..16 V).
 * Pole-zero-cancelling tuning: kp = L*wc, ki = R*wc (computed off-target).
 * Over-current: when |i_meas| exceeds i_max + over_A (the motor stalled at an end
 * stop: its back-EMF, held in the integrator, is gone) and the integrator drives it
 * that way, the integrator is cut to a quarter per tick, so the current does not
 * overshoot the limit by ~9 A for ~1 ms.
 */
#ifndef EGRFW_CURRENT_LOOP_H
#define EGRFW_CURRENT_LOOP_H

#include <stdint.h>
#include "egrfw/types.h"
#include "egrfw/pi.h"

typedef struct {
    float kp_V_per_A;    /* proportional gain, V/A */
    float ki_V_per_As;   /* integral gain, V/(A s) */
    float ts_s;          /* sample time, s (50e-6) */
    float i_max_A;       /* current reference limit, A (> 0) */
    float vbat_min_V;    /* battery voltage floor used for the division, V (> 0) */
    float over_A;        /* over-current margin above i_max_A, A (>= 0) */
} egrfw_current_loop_cfg_t;

typedef struct {
    egrfw_current_loop_cfg_t cfg;
    egrfw_pi_t pi;       /* voltage PI */
    float i_ref_A;       /* limited current reference of the last step */
    float v_cmd_V;       /* commanded bridge voltage of the last step */
    float duty;          /* last duty in [-1, 1] */
    float i_over2_A2;    /* (i_max_A + over_A)^2: compared with i_meas^2 (no fabs select on the i -> duty path) */
} egrfw_current_loop_t;

int egrfw_current_loop_init(egrfw_current_loop_t *cl, const egrfw_current_loop_cfg_t *cfg);
void egrfw_current_loop_reset(egrfw_current_loop_t *cl);
/* Adds dv_V to the PI's integrator: a voltage feed-forward that stays in the loop
 * (the precision controller's observed back-EMF change, every tick it runs). */
void egrfw_current_loop_feed(egrfw_current_loop_t *cl, float dv_V);
/* Returns the duty in [-1, 1]. */
float egrfw_current_loop_step(egrfw_current_loop_t *cl, float i_ref_A, float i_meas_A, float vbat_V);

#endif /* EGRFW_CURRENT_LOOP_H */
