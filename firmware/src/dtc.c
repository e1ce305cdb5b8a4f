#include "egrfw/dtc.h"
#include <egrfw/dtc_table.h>
#include "egrfw_util.h"
#include "egrfw_check.h"

/* the table and the count that cffi sees agree (C99 has no static_assert) */
typedef char egrfw_dtc_count_matches_table[(EGRFW_DTC_ROWS_ == EGRFW_DTC_COUNT) ? 1 : -1];

#define EGRFW_DTC_CODE_(id, code, reaction, latch, wir, name) code,
#define EGRFW_DTC_WIR_(id, code, reaction, latch, wir, name) wir,
static const uint16_t egrfw_dtc_codes[EGRFW_DTC_COUNT] = {EGRFW_DTC_TABLE(EGRFW_DTC_CODE_)};
static const uint8_t egrfw_dtc_wir[EGRFW_DTC_COUNT] = {EGRFW_DTC_TABLE(EGRFW_DTC_WIR_)};

#define ST(bit) ((uint8_t)(bit))

#define DTC_OFF(f) ((uint16_t)offsetof(egrfw_dtc_cfg_t, f))

static const egrfw_range_t dtc_ranges[] = {
    {DTC_OFF(confirm_cycles), EGRFW_U8, 1u, 10u},
    {DTC_OFF(wir_off_cycles), EGRFW_U8, 1u, 255u},
    {DTC_OFF(aging_cycles), EGRFW_U8, 1u, 255u},
};

int32_t egrfw_dtc_init(egrfw_dtc_t *d, const egrfw_dtc_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, dtc_ranges, EGRFW_NROWS(dtc_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    d->cfg = cfg;
    d->mem.cycles = 0u;
    egrfw_dtc_clear(d, EGRFW_DTC_ALL);
    return EGRFW_OK;
}

static void egrfw_dtc_clear_entry(egrfw_dtc_entry_t *e)
{
    e->ff.t_s = 0.0f;
    e->ff.setpoint_pct = 0.0f;
    e->ff.pos_pct = 0.0f;
    e->ff.current_A = 0.0f;
    e->ff.vbat_V = 0.0f;
    e->ff.t_winding_C = 0.0f;
    e->ff.t_bridge_C = 0.0f;
    e->occurrences = 0u;
    e->status = ST(EGRFW_DTC_CLEARED);
    e->fail_cycles = 0u;
    e->pass_cycles = 0u;
    e->aging = 0u;
}

void egrfw_dtc_clear(egrfw_dtc_t *d, uint8_t id)
{
    uint8_t k;
    for (k = 0u; k < EGRFW_DTC_COUNT; k++) {
        if (id == EGRFW_DTC_ALL || id == k) {
            egrfw_dtc_clear_entry(&d->mem.entry[k]);
        }
    }
}

static uint8_t egrfw_sat_inc(uint8_t n, uint8_t max)
{
    return (n < max) ? (uint8_t)(n + 1u) : max;
}

/* the end of a cycle for one entry (before the new cycle's bits are set) */
static void egrfw_dtc_end_cycle(const egrfw_dtc_cfg_t *c, egrfw_dtc_entry_t *e, uint8_t warmup)
{
    const uint8_t failed = (uint8_t)((e->status & ST(EGRFW_DTC_TFTOC)) != 0u);
    const uint8_t passed = (uint8_t)(!failed && (e->status & ST(EGRFW_DTC_TNCTOC)) == 0u);

    if (passed) {
        e->fail_cycles = 0u;
        e->status &= ST(~EGRFW_DTC_PDTC);
        if ((e->status & ST(EGRFW_DTC_WIR)) != 0u) {
            e->pass_cycles = egrfw_sat_inc(e->pass_cycles, c->wir_off_cycles);
            if (e->pass_cycles >= c->wir_off_cycles) {
                e->status &= ST(~EGRFW_DTC_WIR);
                e->pass_cycles = 0u;
            }
        }
    }
    /* aging: once the indicator is off, warm-up cycles without a failure */
    if (!failed && warmup && (e->status & ST(EGRFW_DTC_CDTC)) != 0u && (e->status & ST(EGRFW_DTC_WIR)) == 0u) {
        e->aging = egrfw_sat_inc(e->aging, c->aging_cycles);
        if (e->aging >= c->aging_cycles) {
            const uint8_t keep = (uint8_t)(e->status & ST(EGRFW_DTC_TFSLC | EGRFW_DTC_TNCTOC | EGRFW_DTC_PDTC));
            egrfw_dtc_clear_entry(e);
            e->status = keep;  /* failed since the last clear stays until a clear request */
        }
    }
}

void egrfw_dtc_new_cycle(egrfw_dtc_t *d, uint8_t warmup)
{
    uint8_t k;
    for (k = 0u; k < EGRFW_DTC_COUNT; k++) {
        egrfw_dtc_entry_t *e = &d->mem.entry[k];
        egrfw_dtc_end_cycle(d->cfg, e, warmup);
        /* the monitors start over: nothing failed or completed in the new cycle yet */
        e->status &= ST(~(EGRFW_DTC_TF | EGRFW_DTC_TFTOC));
        e->status |= ST(EGRFW_DTC_TNCTOC);
    }
    d->mem.cycles++;
}

static void egrfw_dtc_fail(const egrfw_dtc_cfg_t *c, egrfw_dtc_entry_t *e, uint8_t wir,
                           const egrfw_freeze_frame_t *ff)
{
    if ((e->status & ST(EGRFW_DTC_TFTOC)) == 0u) {  /* the first failure of this cycle */
        if (e->occurrences == 0u && ff != NULL) {
            e->ff = *ff;
        }
        if (e->occurrences < 0xFFFFu) {
            e->occurrences++;
        }
        e->fail_cycles = egrfw_sat_inc(e->fail_cycles, c->confirm_cycles);
        e->pass_cycles = 0u;
        e->aging = 0u;
        if (e->fail_cycles >= c->confirm_cycles) {
            e->status |= ST(EGRFW_DTC_CDTC);
            if (wir) {
                e->status |= ST(EGRFW_DTC_WIR);
            }
        }
    }
    e->status |= ST(EGRFW_DTC_TF | EGRFW_DTC_TFTOC | EGRFW_DTC_PDTC | EGRFW_DTC_TFSLC);
    e->status &= ST(~(EGRFW_DTC_TNCTOC | EGRFW_DTC_TNCSLC));
}

void egrfw_dtc_report(egrfw_dtc_t *d, uint8_t id, uint8_t result, const egrfw_freeze_frame_t *ff)
{
    egrfw_dtc_entry_t *e;
    if (id >= EGRFW_DTC_COUNT) {
        return;
    }
    e = &d->mem.entry[id];
    if (result == EGRFW_TEST_FAIL) {
        egrfw_dtc_fail(d->cfg, e, egrfw_dtc_wir[id], ff);
    } else if (result == EGRFW_TEST_PASS) {
        e->status &= ST(~(EGRFW_DTC_TF | EGRFW_DTC_TNCTOC | EGRFW_DTC_TNCSLC));
    }
}

uint8_t egrfw_dtc_status(const egrfw_dtc_t *d, uint8_t id)
{
    return (id < EGRFW_DTC_COUNT) ? d->mem.entry[id].status : 0u;
}

uint16_t egrfw_dtc_code(uint8_t id)
{
    return (id < EGRFW_DTC_COUNT) ? egrfw_dtc_codes[id] : 0u;
}

/* b implies a: every bit of b set needs every bit of a set */
static uint8_t egrfw_implies(uint8_t s, uint8_t b, uint8_t a)
{
    return (uint8_t)((s & b) == 0u || (s & a) == a);
}

uint8_t egrfw_dtc_status_ok(uint8_t s)
{
    return (uint8_t)(egrfw_implies(s, ST(EGRFW_DTC_TF), ST(EGRFW_DTC_TFTOC)) &&
                     egrfw_implies(s, ST(EGRFW_DTC_TFTOC), ST(EGRFW_DTC_TFSLC | EGRFW_DTC_PDTC)) &&
                     !((s & ST(EGRFW_DTC_TFTOC)) != 0u && (s & ST(EGRFW_DTC_TNCTOC)) != 0u) &&
                     egrfw_implies(s, ST(EGRFW_DTC_TNCSLC), ST(EGRFW_DTC_TNCTOC)) &&
                     !((s & ST(EGRFW_DTC_TFSLC)) != 0u && (s & ST(EGRFW_DTC_TNCSLC)) != 0u) &&
                     egrfw_implies(s, ST(EGRFW_DTC_PDTC | EGRFW_DTC_CDTC), ST(EGRFW_DTC_TFSLC)) &&
                     egrfw_implies(s, ST(EGRFW_DTC_WIR), ST(EGRFW_DTC_CDTC)));
}

void egrfw_dtc_save(const egrfw_dtc_t *d, egrfw_dtc_nvm_t *nvm)
{
    *nvm = d->mem;
}

static uint8_t egrfw_ff_ok(const egrfw_freeze_frame_t *f)
{
    return (uint8_t)(egrfw_isfinite(f->t_s) && egrfw_isfinite(f->setpoint_pct) && egrfw_isfinite(f->pos_pct) &&
                     egrfw_isfinite(f->current_A) && egrfw_isfinite(f->vbat_V) &&
                     egrfw_isfinite(f->t_winding_C) && egrfw_isfinite(f->t_bridge_C));
}

/* 0, or the offset of the first bad field inside the entry, + 1 */
static int32_t egrfw_dtc_entry_bad(const egrfw_dtc_cfg_t *c, const egrfw_dtc_entry_t *e)
{
    if (!egrfw_ff_ok(&e->ff)) {
        return EGRFW_BAD(egrfw_dtc_entry_t, ff);
    }
    if (!egrfw_dtc_status_ok(e->status)) {
        return EGRFW_BAD(egrfw_dtc_entry_t, status);
    }
    if (e->fail_cycles > c->confirm_cycles) {
        return EGRFW_BAD(egrfw_dtc_entry_t, fail_cycles);
    }
    if (e->pass_cycles >= c->wir_off_cycles) {
        return EGRFW_BAD(egrfw_dtc_entry_t, pass_cycles);
    }
    if (e->aging >= c->aging_cycles) {
        return EGRFW_BAD(egrfw_dtc_entry_t, aging);
    }
    return EGRFW_OK;
}

int32_t egrfw_dtc_restore(egrfw_dtc_t *d, const egrfw_dtc_nvm_t *nvm)
{
    uint8_t k;
    for (k = 0u; k < EGRFW_DTC_COUNT; k++) {
        const int32_t bad = egrfw_dtc_entry_bad(d->cfg, &nvm->entry[k]);
        if (bad != EGRFW_OK) {
            return bad + (int32_t)(offsetof(egrfw_dtc_nvm_t, entry) + (size_t)k * sizeof(egrfw_dtc_entry_t));
        }
    }
    d->mem = *nvm;
    return EGRFW_OK;
}
