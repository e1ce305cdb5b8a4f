/* Cortex-M4F link check for the egrfw library (target glue, not library code).
 * Instantiates the top-level controller and steps it in a loop with inputs from
 * volatile variables (stand-ins for ADC/DMA registers). */
#include <stdint.h>
#include "egrfw/egrfw.h"

volatile uint16_t hal_pos_adc = 512u;
volatile float hal_current_A = 0.0f;
volatile float hal_vbat_V = 12.0f;
volatile float hal_speed_radps = 0.0f;
volatile uint8_t hal_speed_valid = 0u;
volatile float host_setpoint_pct = 50.0f;
volatile float host_current_ref_A = 0.0f;
volatile uint8_t host_mode = EGRFW_MODE_DEFAULT;
volatile float pwm_duty = 0.0f;
volatile uint8_t pwm_enable = 0u;
volatile uint32_t tlm_flags = 0u;

/* The calibration: one const object in flash (calibration.c, built without link-time
 * optimisation: its values are unknown here); the controller keeps a pointer to it. */
extern const egrfw_ctrl_cfg_t egrfw_calibration;

static egrfw_ctrl_t ctrl;
#ifdef EGRFW_TARGET_WITH_IDENT
/* End-of-line image: the bench identification routines run instead of the
 * controller while host_ident is set. */
volatile uint8_t host_ident = 0u;
static egrfw_ident_cfg_t ident_cfg;  /* filled at start-up; the block keeps a pointer to it */
static egrfw_ident_t ident;
#endif

static int32_t controller_setup(void)
{
#ifdef EGRFW_TARGET_WITH_IDENT
    int32_t r;
    egrfw_ident_cfg_default(&ident_cfg);
    r = egrfw_ident_init(&ident, &ident_cfg);
    if (r != EGRFW_OK) return r;
#endif
    return egrfw_ctrl_init(&ctrl, &egrfw_calibration);
}

int main(void)
{
    if (controller_setup() != EGRFW_OK) {
        for (;;) {
            pwm_enable = 0u;
        }
    }
    for (;;) {
        egrfw_inputs_t in;
        egrfw_outputs_t out;
        in.pos_adc = hal_pos_adc;
        in.current_A = hal_current_A;
        in.vbat_V = hal_vbat_V;
        in.speed_radps = hal_speed_radps;
        in.speed_valid = hal_speed_valid;
        (void)egrfw_ctrl_set_mode(&ctrl, host_mode);
        egrfw_ctrl_set_setpoint(&ctrl, host_setpoint_pct);
        egrfw_ctrl_set_current_ref(&ctrl, host_current_ref_A);
#ifdef EGRFW_TARGET_WITH_IDENT
        if (host_ident) {
            if (host_ident == 1u) {
                egrfw_ident_start(&ident);
                host_ident = 2u;
            }
            egrfw_ident_step(&ident, &in, &out);
        } else
#endif
        egrfw_ctrl_step(&ctrl, &in, &out);
        pwm_duty = out.duty;
        pwm_enable = out.enable;
        tlm_flags = ctrl.flags;
        if (tlm_flags & EGRFW_FLAG_SETPOINT_CLAMPED) {
            egrfw_ctrl_clear_flags(&ctrl, EGRFW_FLAG_SETPOINT_CLAMPED);
        }
    }
}
