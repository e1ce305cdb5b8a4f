/* Valve plant: DC motor, H-bridge, gear, crank, return spring, stick-slip
 * friction and sensors. MuJoCo-style split: egr_plant_model_t is constant
 * after egr_plant_model_init(), egr_plant_state_t is everything that changes.
 *
 * This header is also the cffi cdef of the Python extension: the build strips
 * every preprocessor line except "#define NAME <integer>", so keep it plain C
 * declarations. Parameter field names are the TOML keys (units in the name).
 */
#ifndef EGR_PLANT_H
#define EGR_PLANT_H

#include <stddef.h>
#include <stdint.h>

#define EGR_FRICTION_KARNOPP 0
#define EGR_FRICTION_LUGRE 1

#define EGR_PLANT_OK 0
#define EGR_PLANT_EINVAL 1

#define EGR_NORMAL_TABLE_N 1024

/* Valve parameters, exactly the TOML keys. */
typedef struct {
    double vbat_V;
    double kt_Nm_per_A;
    double R_ohm;
    double L_H;
    double J_kgm2;
    double gear_ratio;
    double crank_radius_mm;
    double crank_angle0_deg;
    double travel_deg;
    double Ts_Nm;
    double Tc_Nm;
    double ws_rpm;
    double B_Nm_s_per_rad;
    int32_t friction_model;
    double lugre_sigma0_Nm_per_rad;
    double lugre_sigma1_Nm_s_per_rad;
    double spring_stiffness_N_per_mm;
    double spring_preload_mm;
    double spring_coulomb_Nm;
    double pos_lag_s;
    int32_t pos_adc_bits;
    int32_t pos_adc_at_0pct;
    int32_t pos_adc_at_100pct;
    double current_noise_A;
    double current_offset_A;
    double speed_lag_s;
} egr_plant_params_t;

/* Constant model: the parameters in SI plus everything derived once. */
typedef struct {
    egr_plant_params_t p;
    double period_s;        /* control period (voltage held over it) */
    int32_t substeps;
    double h;               /* sub-step */
    double ke;              /* V s/rad, = kt */
    double r_m, x0_m, k_N_per_m, thL0, theta_max, lift_m;
    double spring_gain;     /* r k / n */
    double cos_thL0, pct_per_m;
    double pct_at_c0, pct_per_c; /* position % = pct_at_c0 - pct_per_c cos(crank angle) */
    double ws_radps, ws_cut;/* Stribeck scale and |w| beyond which exp() < 1e-16 */
    double inv_ws, inv_n;   /* 1/ws, 1/gear_ratio */
    double Ad[3][3], Bd[3][2]; /* exact ZOH of [i, w, theta] with inputs [v, T] */
    double AdP[3][3], BdP[3][2]; /* the same over a whole period (= sub-step ZOH ^ substeps) */
    double Bd_duty[3], BdP_duty[3]; /* Bd[.][0], BdP[.][0] times vbat_V: the steps take the duty,
                                     * one multiply less on the closed loop's current chain */
    double ws_fast;         /* |w| above which a whole period slides at the Coulomb level */
    int32_t fast_paths;     /* 1 (default): whole-period stuck and sliding shortcuts; 0: every sub-step */
    double ai, bi;          /* stuck current update: i' = ai i + bi v */
    double ai_period;       /* ai over a whole period */
    double bv, bv_period;        /* bi * vbat_V and its whole-period value: the stuck current from the duty */
    double pos_beta, speed_beta; /* per-period first-order lag factors */
    double adc_max, adc_per_pct, pct_per_adc;
    double adc_at_0pct;     /* pos_adc_at_0pct as a double */
    double normal_table[EGR_NORMAL_TABLE_N + 1];
    double normal_slope[EGR_NORMAL_TABLE_N]; /* normal_table[k + 1] - normal_table[k] */
    double exp2_64[64];                      /* 2^(j/64): the Stribeck curve's inline exp */
} egr_plant_model_t;

/* Mutable state. */
typedef struct {
    double t;
    double i, w, theta;
    int32_t stuck;          /* 1: speed exactly 0, friction holds */
    int32_t dir;            /* slip direction when w == 0 and not stuck */
    double s_phi, c_phi;    /* sin/cos of the crank angle, kept in step with theta */
    double spring_el;       /* elastic spring torque at theta (N m) */
    double cap;             /* static friction capacity at theta (N m) */
    double dspring;         /* d spring_el / d theta */
    double tl_Nm;           /* load torque of the last period */
    double hold_tl_Nm;      /* load torque the holding band is for (NaN: band to be computed) */
    double hold_i_lo, hold_i_hi; /* stuck: the valve holds while the current stays in this band */
    double lugre_friction_Nm; /* LuGre only: bristle + viscous torque of the last sub-step */
    double z;               /* LuGre bristle deflection */
    double pos_true_pct;    /* true position at theta */
    double pos_filt_pct;    /* position sensor lag state */
    double speed_filt;      /* bench speed sensor lag state (rad/s) */
    uint64_t rng[2];
    uint32_t rng_spare;     /* the low half of the last draw: the next normal sample */
    uint32_t rng_have;      /* 1: rng_spare holds a sample */
    int32_t slips;          /* stick-to-slip transitions so far */
    uint32_t kin_periods;   /* periods that moved sin/cos incrementally (renormalisation clock) */
    /* Whole-period slide: the spring and friction torques about the previous
     * period's start a_theta, valid while anchor_tag == kin_periods, as Taylor
     * coefficients in dd = theta - a_theta: elastic a_el + dd (a_dsp + dd a_d2h),
     * Coulomb dir (a_e0 + a_e1 dd). A slide takes its torques from them, so it
     * does not wait for the exact sin/cos of its start. */
    uint32_t anchor_tag;
    int32_t mid_ok;         /* 1: mid_tn is the last slip sub-step's midpoint torque */
    double mid_tn;          /* friction + spring torque held over the last slip sub-step (load
                             * excluded): the next sub-step's predictor takes it */
    double a_theta, a_el, a_dsp, a_d2h, a_e0, a_e1;
} egr_plant_state_t;

/* One sample of what the sensors show to the controller. */
typedef struct {
    uint16_t pos_adc;       /* egr_plant_record turns it into position_meas_pct */
    double current_meas_A;
    double vbat_V;
    double speed_meas_radps;
} egr_plant_sensors_t;

/* Output arrays of a run, one element per control period. A run takes a
 * NULL record (nothing recorded) or one with every channel set: the loop
 * stores without per-channel tests. */
typedef struct {
    double *t;
    double *current_A;
    double *theta_rad;
    double *speed_rpm;
    double *position_pct;
    double *position_meas_pct;
    uint8_t *stuck;
    double *friction_Nm;
    double *spring_Nm;
    double *current_meas_A;
    double *speed_meas_rpm;
} egr_plant_record_t;

int egr_plant_model_init(egr_plant_model_t *m, const egr_plant_params_t *p,
                         double period_s, int32_t substeps);
void egr_plant_state_init(const egr_plant_model_t *m, egr_plant_state_t *s,
                          double position_pct, uint64_t seed);
/* Advance one control period at H-bridge voltage duty*vbat and load torque TL.
 * Returns the new current s->i: in a register, for a loop that senses it next. */
double egr_plant_step(const egr_plant_model_t *m, egr_plant_state_t *s,
                      double duty, double TL_Nm);
/* Sample the sensors (draws the current noise). */
void egr_plant_sense(const egr_plant_model_t *m, egr_plant_state_t *s,
                     egr_plant_sensors_t *out);
/* The same in two parts, for a loop that reads the position only when the
 * firmware does (egrfw_ctrl_reads_position): the position ADC counts, and
 * every other sensor (leaves out->pos_adc alone). current_A is s->i, e.g. as
 * egr_plant_step returned it (no round trip through memory on the loop's
 * current -> duty -> current chain). */
uint16_t egr_plant_position_adc(const egr_plant_model_t *m, const egr_plant_state_t *s);
void egr_plant_sense_except_position(const egr_plant_model_t *m, egr_plant_state_t *s, double current_A,
                                     egr_plant_sensors_t *out);
/* Store sample k of the record (state at the start of period k); every channel set. */
void egr_plant_record(const egr_plant_model_t *m, const egr_plant_state_t *s,
                      const egr_plant_sensors_t *sens, const egr_plant_record_t *rec,
                      size_t k);

double egr_plant_position_pct(const egr_plant_model_t *m, double theta);
double egr_plant_theta_from_pct(const egr_plant_model_t *m, double pct);
double egr_plant_spring_elastic_Nm(const egr_plant_model_t *m, double theta);
double egr_plant_spring_coulomb_Nm(const egr_plant_model_t *m, double theta);
double egr_plant_stribeck_Nm(const egr_plant_model_t *m, double w);

/* Open loop: n periods of duty[k] (and TL[k], may be NULL). */
int egr_plant_run_open_loop(const egr_plant_model_t *m, egr_plant_state_t *s,
                            size_t n, const double *duty, const double *TL_Nm,
                            const egr_plant_record_t *rec);

#endif
