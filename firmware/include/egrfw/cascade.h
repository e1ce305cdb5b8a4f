/* egrfw/cascade.h - conventional P-PI cascade position controller (paper ref. [11]), 2 kHz.
 *
 * Position P: w_ref = kp_pos * (ref - pos), limited to +-w_max.
 * Speed PI on the bench speed sensor: i_ref = ff + kp_spd*(w_ref - w) + I,
 * I += ki_spd*ts*(w_ref - w), |i_ref| <= i_max with anti-windup.
 * The optional spring feed-forward ff_A is supplied by the caller (the top-level
 * controller takes it from the opening spring table when ff_enable = 1).
 */
#ifndef EGRFW_CASCADE_H
#define EGRFW_CASCADE_H

#include <stdint.h>
#include "egrfw/types.h"
#include "egrfw/pi.h"

typedef struct {
    float kp_pos_radps_per_pct;  /* position P gain, (rad/s)/% */
    float w_max_radps;           /* speed reference limit, rad/s (> 0) */
    float kp_spd_A_per_radps;    /* speed P gain, A/(rad/s) */
    float ki_spd_A_per_rad;      /* speed I gain, A/rad */
    float i_max_A;               /* current reference limit, A (> 0) */
    float ts_s;                  /* sample time, s */
    uint8_t ff_enable;           /* 0 off (default), 1 spring feed-forward */
} egrfw_cascade_cfg_t;

typedef struct {
    egrfw_cascade_cfg_t cfg;
    egrfw_pi_t spd_pi;           /* speed PI (limits adjusted by ff) */
    float e_pct;                 /* position error of the last step, % */
    float w_ref_radps;           /* speed reference of the last step */
    float i_ref_A;               /* current reference of the last step */
} egrfw_cascade_t;

int egrfw_cascade_init(egrfw_cascade_t *c, const egrfw_cascade_cfg_t *cfg);
void egrfw_cascade_reset(egrfw_cascade_t *c);
/* Returns i_ref in A. ff_A is added (0 when unused). */
float egrfw_cascade_step(egrfw_cascade_t *c, float ref_pct, float pos_pct, float speed_radps, float ff_A);

#endif /* EGRFW_CASCADE_H */
