/* libFuzzer harness of the supervisor (egrfw_diag): a default configuration patched by
 * the input goes through init; an accepted one then runs the input's observation
 * sequence, and every tick the invariants are checked:
 *  - the reaction is one of EGRFW_REACT_*; off or suspended means no current at all;
 *  - the current limit is finite and within [0, i_max]; the retry current within it;
 *  - the cleaning setpoint and the thermal estimates are finite;
 *  - every DTC status byte is consistent;
 *  - a saved NVM image restores.
 * Input: [patches: count, then (word, value) each] [i_max] [observations...]. */
#include "fuzz_common.h"
#include "egrfw/diag.h"

static void patch_cfg(fz_t *f, egrfw_diag_cfg_t *cfg)
{
    const uint8_t n = (uint8_t)(fz_u8(f) & 15u);
    uint8_t *bytes = (uint8_t *)cfg;
    for (uint8_t k = 0u; k < n; k++) {
        /* a 32-bit word of the struct (most fields are floats): a decoded float, or raw bits
         * for the integer fields packed in it */
        const uint8_t sel = fz_u8(f);
        const size_t w = (size_t)sel % (sizeof(*cfg) / 4u);
        if (fz_u8(f) & 1u) {
            const float x = fz_float(f, 0.01f);
            memcpy(bytes + 4u * w, &x, sizeof(x));
        } else {
            const uint32_t v = fz_u32(f);
            memcpy(bytes + 4u * w, &v, sizeof(v));
        }
    }
}

static void check(const egrfw_diag_t *d, float i_max)
{
    const egrfw_diag_out_t *o = &d->out;
    FZ_CHECK(o->reaction <= EGRFW_REACT_OFF);
    FZ_CHECK(isfinite(o->i_lim_A) && o->i_lim_A >= 0.0f && o->i_lim_A <= i_max);
    FZ_CHECK(isfinite(o->i_override_A) && fabsf(o->i_override_A) <= o->i_lim_A);
    FZ_CHECK(o->reaction < EGRFW_REACT_SUSPEND || o->i_lim_A == 0.0f);
    FZ_CHECK(o->reaction == EGRFW_REACT_RETRY || o->i_override_A == 0.0f);
    FZ_CHECK(isfinite(o->setpoint_pct));
    FZ_CHECK(isfinite(d->winding.t_C) && isfinite(d->bridge.t_C));
    for (uint8_t k = 0u; k < EGRFW_DTC_COUNT; k++) {
        FZ_CHECK(egrfw_dtc_status_ok(egrfw_dtc_status(&d->dtc, k)));
    }
}

static void observe(fz_t *f, egrfw_diag_obs_t *o, uint8_t *repeat)
{
    const uint8_t flags = fz_u8(f);
    o->i_meas_A = fz_float(f, 0.002f);    /* +-65 A */
    o->vbat_V = fz_float(f, 0.001f);      /* +-32 V */
    o->v_applied_V = fz_float(f, 0.001f);
    o->i_ref_A = o->i_meas_A + (float)(int8_t)fz_u8(f) * 0.1f;
    o->setpoint_pct = (flags & 128u) ? fz_float(f, 0.01f) : (float)fz_u8(f) * 0.5f;
    o->pos_pct = (flags & 128u) ? fz_float(f, 0.01f) : (float)fz_u8(f) * 0.5f;
    o->spring_A = (flags & 64u) ? NAN : (float)fz_u8(f) * 0.05f;
    o->pos_adc = (uint16_t)(fz_u16(f) & 0x7FFu);
    o->bridge_on = (uint8_t)(flags & 1u);
    o->active = (uint8_t)((flags >> 1) & 1u);
    o->nonfinite = (uint8_t)((flags & 0x0Cu) == 0x0Cu);
    o->setpoint_invalid = (uint8_t)((flags & 0x30u) == 0x30u);
    *repeat = (uint8_t)(1u + (fz_u8(f) & 0x7Fu));  /* ticks this observation holds */
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static egrfw_diag_cfg_t cfg;   /* static: the instance keeps pointers into it */
    static egrfw_diag_t d;
    static egrfw_diag_nvm_t nvm;
    fz_t f = {data, size};
    egrfw_diag_obs_t o;
    float i_max;
    uint32_t ticks = 0u;

    egrfw_diag_cfg_default(&cfg);
    patch_cfg(&f, &cfg);
    i_max = fz_float(&f, 0.01f);
    if (!(i_max > 0.0f)) {
        i_max = 20.0f;
    }
    if (egrfw_diag_init(&d, &cfg, i_max, 50.0e-6f, 0.5e-3f) != EGRFW_OK) {
        return 0;
    }
    check(&d, i_max);
    memset(&o, 0, sizeof(o));
    while (f.n > 0u && ticks < 200000u) {
        uint8_t repeat;
        observe(&f, &o, &repeat);
        for (uint8_t r = 0u; r < repeat; r++, ticks++) {
            o.parts = (uint8_t)((ticks % 10u == 0u) ? EGRFW_DIAG_PARTS : 0u);  /* every part in the frame's first tick */
            egrfw_diag_step(&d, &o);
            check(&d, i_max);
        }
        if ((o.pos_adc & 0x700u) == 0x700u) {  /* now and then: a power cycle through the NVM */
            egrfw_diag_save(&d, &nvm);
            FZ_CHECK(egrfw_diag_restore(&d, &nvm) == EGRFW_OK);
            egrfw_diag_new_cycle(&d, (uint8_t)(o.pos_adc & 1u));
            check(&d, i_max);
        }
        if ((o.pos_adc & 0x7F0u) == 0x7F0u) {
            egrfw_diag_clear(&d, (uint8_t)(o.pos_adc & 0x1Fu));
            egrfw_diag_request_cleaning(&d);
        }
    }
    return 0;
}
