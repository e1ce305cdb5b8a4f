/* egrfw/telemetry.h - what the controller publishes every tick: one channel per field,
 * declared here only (the SIL records whole structs, the host derives channel names,
 * types and units from this struct, an A2L its MEASUREMENTs). Comment: "unit: meaning". */
#ifndef EGRFW_TELEMETRY_H
#define EGRFW_TELEMETRY_H

#include <stdint.h>

typedef struct {
    /* every tick */
    float setpoint_fw_pct;        /* %: the active (clamped) setpoint */
    float pos_fw_pct;             /* %: the position as the firmware last read it (position task) */
    float current_ref_A;          /* A: current reference of the current loop, limited (0 while the bridge is off) */
    float duty;                   /* 1: bridge duty written, -1..1 (0 while the bridge is off) */
    uint32_t flags;               /* -: EGRFW_FLAG_* bits */
    uint8_t mode;                 /* -: active mode, EGRFW_MODE_* */
    uint8_t enable;               /* -: 1 while the bridge is enabled */
    /* the position task's */
    uint8_t in_band;              /* -: proposed: error in its band; precision: holding */
    uint8_t prec_phase;           /* -: precision's phase, EGRFW_PREC_* (0 move, 1 settle, 2 pulse, 3 hold) */
    uint8_t reaction;             /* -: every tick: the supervisor's fault reaction, EGRFW_REACT_* (0 run, 1 derate, 2 retry, 3 suspend, 4 off) */
    float ki_eff;                 /* A/(% s): the proposed controller's effective integral gain */
    float i_ref_pos_A;            /* A: the position controller's current reference */
    float ff_A;                   /* A: spring feed-forward of the active position controller */
    float prec_v_count_pct_s;     /* %/s: precision's valve speed from the position counts */
    float prec_v_emf_pct_s;       /* %/s: precision's valve speed from the back-EMF, at kin = 1 */
    float prec_v_ref_pct_s;       /* %/s: precision's approach speed reference */
    float prec_brk_open_A;        /* A: precision's learned breakaway preload, opening */
    float prec_brk_close_A;       /* A: precision's learned breakaway preload, closing */
    float prec_pulse_open_A;      /* A: precision's learned pulse amplitude above the breakaway, opening */
    float prec_pulse_close_A;     /* A: precision's learned pulse amplitude above the breakaway, closing */
    float prec_jk_A_per_pct_s2;   /* A per %/s^2: precision's learned inertia at kin = 1 */
    float prec_lag_s;             /* s: precision's learned sensor lag (compensated delay) */
    uint32_t prec_pulses;         /* -: precision's pulses since its reset */
    float prec_adapt_open_A;      /* A: precision's adapted breakaway level above the elastic spring, opening */
    float prec_adapt_close_A;     /* A: precision's adapted breakaway level above the elastic spring, closing */
    float etb_bias_pct;           /* %: etb_pid's bias-table duty (percent of duty) at its set point */
    float etb_iterm_pct;          /* %: etb_pid's integrator (percent of duty) */
    float etb_tune_kp;            /* %/%: etb_pid's autotuned kp (0 until a relay cycle has ended) */
    float etb_tune_ki;            /* %/(% s): etb_pid's autotuned ki */
    float etb_tune_kd;            /* % s/%: etb_pid's autotuned kd */
    uint16_t etb_tune_cycles;     /* -: etb_pid's whole relay cycles in the autotune result */
    uint8_t etb_limiting;         /* -: etb_pid: 1 while its current clamp cuts the duty */
    /* the supervisor's, every tick */
    float i_lim_A;                /* A: the supervisor's current limit (i_max; lower when derating; 0 suspended or off) */
    uint32_t dtc_failed;          /* -: bit per DTC (EGRFW_DTC_* of dtc_table.h): its monitor's qualified result is failed */
    uint32_t dtc_confirmed;       /* -: bit per DTC: confirmedDTC in the DTC memory (read when a failure is reported) */
    float t_winding_C;            /* degC: the supervisor's I2t estimate of the winding temperature */
    float t_bridge_C;             /* degC: the supervisor's I2t estimate of the H-bridge temperature */
} egrfw_telemetry_t;

#endif /* EGRFW_TELEMETRY_H */
