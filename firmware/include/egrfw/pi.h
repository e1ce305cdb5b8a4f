/* egrfw/pi.h - generic PI controller with anti-windup.
 *
 * u = kp*e + I,  I += ki*ts*e  (forward Euler; u uses the advanced I, computed
 * as (kp + ki*ts)*e + I_previous: equal up to float rounding, one operation
 * shorter on the current loop's critical path).
 * Anti-windup: conditional integration (no integration while the output is
 * saturated and the error drives further into saturation) plus clamping of the
 * integrator to the output limits. With ki == 0 the integrator is frozen.
 */
#ifndef EGRFW_PI_H
#define EGRFW_PI_H

#include <stdint.h>
#include "egrfw/types.h"

typedef struct {
    float kp;       /* proportional gain, out/err */
    float ki;       /* integral gain, out/(err*s) */
    float ts;       /* sample time, s (> 0) */
    float out_min;  /* lower output limit */
    float out_max;  /* upper output limit (> out_min) */
} egrfw_pi_cfg_t;

typedef struct {
    egrfw_pi_cfg_t cfg;  /* copy of the configuration */
    float integ;         /* integrator state (output units) */
    float u;             /* last output */
    float u_raw;         /* last output before the limits */
    uint8_t saturated;   /* 1 if the last output was clamped */
} egrfw_pi_t;

/* Returns EGRFW_OK or EGRFW_ERR_PARAM (ts <= 0, out_min >= out_max, NaN). */
int egrfw_pi_init(egrfw_pi_t *pi, const egrfw_pi_cfg_t *cfg);
void egrfw_pi_reset(egrfw_pi_t *pi);
/* One step with the configured gains and limits. Returns u. */
float egrfw_pi_step(egrfw_pi_t *pi, float e);
/* One step with an explicit integral gain and output limits (used for the
 * variable-Ki controller and the battery-voltage-dependent voltage limit). */
float egrfw_pi_step_ex(egrfw_pi_t *pi, float e, float ki, float out_min, float out_max);

#endif /* EGRFW_PI_H */
