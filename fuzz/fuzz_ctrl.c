/* libFuzzer harness of the whole controller (egrfw_ctrl with its supervisor). The first
 * byte picks:
 *  - a patched configuration: the defaults with words of the struct replaced by the input,
 *    through egrfw_ctrl_init; an accepted one runs the input's sequence;
 *  - the default configuration of one controller (OFF, CURRENT, conventional, proposed,
 *    precision), running the input's sequence.
 * The sequence drives an R-L motor model (R 0.1 ohm, L 0.1 mH, the valve held still, so
 * no back-EMF); each tick the measured current is the model's, or the input's value
 * (NaN, inf, huge, arbitrary); supply, position ADC, setpoint, current reference and mode
 * changes come from the input. Every tick the invariants of the controller are checked:
 *  - the duty is finite and within [-1, 1]; the bridge off means duty 0;
 *  - a tick whose current or supply input is not finite or not plausible has the bridge off;
 *  - the current loop's integrator, the position controller's reference and the telemetry's
 *    floats are finite; the reference within the supervisor's limit;
 *  - while the sensor tells the truth the true current stays within 1.1 i_max but for
 *    transients of less than 1 ms (20 ticks), with the current loop and motor constants
 *    of the defaults (a patched gain may overshoot: that bound is the tuning's);
 *  - the supervisor's reaction is one of EGRFW_REACT_*; OFF or SUSPEND: the bridge off;
 *  - save, restore into the same instance: accepted.
 * Input: [selector] [patches...] [ticks...]. */
#include "fuzz_common.h"
#include "egrfw/egrfw.h"

static egrfw_ctrl_cfg_t cfg;
static egrfw_ctrl_t ctrl;
static egrfw_nvm_t nvm;

static void patch_cfg(fz_t *f, egrfw_ctrl_cfg_t *c)
{
    const uint8_t n = (uint8_t)(fz_u8(f) & 7u);
    uint8_t *bytes = (uint8_t *)c;
    for (uint8_t k = 0u; k < n; k++) {
        const size_t w = (size_t)fz_u16(f) % (sizeof(*c) / 4u);
        if (fz_u8(f) & 1u) {
            const float x = fz_float(f, 0.01f);
            memcpy(bytes + 4u * w, &x, sizeof(x));
        } else {
            const uint32_t v = fz_u32(f);
            memcpy(bytes + 4u * w, &v, sizeof(v));
        }
    }
}

typedef struct {
    float i_A;      /* true current */
    uint16_t over;  /* ticks in a row above 1.1 i_max */
    uint8_t truthful;  /* 1: the sensor has told the truth since the current last was 0 */
    uint8_t checked;   /* 1: the current bound is checked (the loop and the motor as the defaults') */
} motor_t;

/* the duty, the enable bit and the integrators: finite and in range, the bridge off on bad inputs */
static void check_outputs(const egrfw_ctrl_t *c, const egrfw_inputs_t *in, const egrfw_outputs_t *out)
{
    const uint8_t bad_in = (uint8_t)(!isfinite(in->current_A) || fabsf(in->current_A) > c->cfg->i_range_A ||
                                     !isfinite(in->vbat_V) || in->vbat_V < 0.0f || in->vbat_V > c->cfg->vbat_range_V);
    FZ_CHECK(isfinite(out->duty) && out->duty >= -1.0f && out->duty <= 1.0f);
    FZ_CHECK(out->enable <= 1u);
    FZ_CHECK(out->enable || out->duty == 0.0f);
    FZ_CHECK(!bad_in || !out->enable);
    FZ_CHECK(isfinite(egrfw_current_loop_integ(&c->cl)));
    FZ_CHECK(isfinite(c->i_ref_pos_A));
}

/* the supervisor's reaction and limits as the telemetry reports them */
static void check_telemetry(const egrfw_ctrl_t *c, const egrfw_outputs_t *out)
{
    const egrfw_telemetry_t *t = egrfw_ctrl_telemetry(c);
    FZ_CHECK(t->reaction <= EGRFW_REACT_OFF);
    FZ_CHECK(t->reaction < EGRFW_REACT_SUSPEND || !out->enable);
    FZ_CHECK(isfinite(t->i_lim_A) && t->i_lim_A >= 0.0f && t->i_lim_A <= c->cfg->current_loop.i_max_A);
    FZ_CHECK(isfinite(t->current_ref_A) && fabsf(t->current_ref_A) <= t->i_lim_A + 1e-3f);
    FZ_CHECK(isfinite(t->setpoint_fw_pct) && isfinite(t->t_winding_C) && isfinite(t->t_bridge_C));
}

static void check_tick(const egrfw_ctrl_t *c, const egrfw_inputs_t *in, const egrfw_outputs_t *out, motor_t *m)
{
    check_outputs(c, in, out);
    check_telemetry(c, out);
    if (m->truthful && m->checked && fabsf(m->i_A) > 1.1f * c->cfg->current_loop.i_max_A) {
        m->over++;
        FZ_CHECK(m->over < 20u);
    } else {
        m->over = 0u;
    }
}

/* one 50 us tick of the R-L motor at the bridge's output; the supply as the input says */
static void motor_step(motor_t *m, const egrfw_outputs_t *out, float vbat_V)
{
    const float v = (out->enable && isfinite(vbat_V)) ? out->duty * fminf(fmaxf(vbat_V, 0.0f), 40.0f) : 0.0f;
    const float a = 0.951229f;  /* exp(-ts R / L) */
    m->i_A = out->enable ? a * m->i_A + (1.0f - a) * v / 0.1f : 0.0f;  /* off: the diodes take it at once */
    if (m->i_A == 0.0f) {
        m->truthful = 1u;
    }
}

static void run_ticks(fz_t *f, egrfw_ctrl_t *c, uint8_t checked)
{
    motor_t m = {0.0f, 0u, 1u, 0u};
    egrfw_inputs_t in = {512u, 0.0f, 13.5f, 0.0f, 1u};
    egrfw_outputs_t out = {0.0f, 0u};
    m.checked = checked;
    while (f->n > 0u) {
        const uint8_t op = fz_u8(f);
        const uint8_t repeat = (uint8_t)(1u + (fz_u8(f) & 63u));
        if ((op & 7u) == 0u) {
            egrfw_ctrl_set_setpoint(c, fz_float(f, 0.01f));
        } else if ((op & 7u) == 1u) {
            egrfw_ctrl_set_current_ref(c, fz_float(f, 0.001f));
        } else if ((op & 7u) == 2u) {
            in.vbat_V = (op & 8u) ? fz_float(f, 0.001f) : 6.0f + (float)fz_u8(f) * 0.05f;
        } else if ((op & 7u) == 3u) {
            in.pos_adc = fz_u16(f);
        } else if ((op & 7u) == 4u) {
            (void)egrfw_ctrl_set_mode(c, (uint8_t)(fz_u8(f) % 6u));
        } else if ((op & 7u) == 5u) {
            egrfw_ctrl_save(c, &nvm);
            FZ_CHECK(egrfw_ctrl_restore(c, &nvm) == EGRFW_OK);
        }
        for (uint8_t k = 0u; k < repeat; k++) {
            const uint8_t lie = (uint8_t)((op & 0xC0u) == 0xC0u);
            in.current_A = lie ? fz_float(f, 0.002f) : m.i_A;
            if (lie) {
                m.truthful = 0u;
            }
            in.speed_valid = (uint8_t)((op >> 4) & 1u);
            egrfw_ctrl_step(c, &in, &out);
            check_tick(c, &in, &out, &m);
            motor_step(&m, &out, in.vbat_V);
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fz_t f = {data, size};
    const uint8_t sel = fz_u8(&f);
    egrfw_ctrl_cfg_default(&cfg);
    if (sel & 1u) {
        patch_cfg(&f, &cfg);
    } else {
        cfg.mode = (uint8_t)((sel >> 1) % EGRFW_MODE_COUNT);
    }
    if (egrfw_ctrl_init(&ctrl, &cfg) != EGRFW_OK) {
        return 0;
    }
    /* the current bound needs the tuning of the current loop and the motor the model is:
     * a patched gain or motor constant may legitimately overshoot (the bound is the tuning's) */
    run_ticks(&f, &ctrl,
              (uint8_t)(memcmp(&cfg.current_loop, &egrfw_ctrl_defaults.current_loop, sizeof(cfg.current_loop)) == 0 &&
                        memcmp(&cfg.precision.hw, &egrfw_ctrl_defaults.precision.hw, sizeof(cfg.precision.hw)) == 0));
    return 0;
}
