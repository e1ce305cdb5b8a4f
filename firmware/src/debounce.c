#include "egrfw/debounce.h"
#include "egrfw_check.h"

#define DEB_OFF(f) ((uint16_t)offsetof(egrfw_debounce_cfg_t, f))

static const egrfw_range_t deb_ranges[] = {
    {DEB_OFF(inc), EGRFW_S16, EGRFW_V_1, EGRFW_V_BIG},
    {DEB_OFF(dec), EGRFW_S16, EGRFW_V_1, EGRFW_V_BIG},
    {DEB_OFF(fail_at), EGRFW_S16, EGRFW_V_1, EGRFW_V_BIG},
    {DEB_OFF(pass_at), EGRFW_S16, EGRFW_V_NBIG, EGRFW_V_0},
};

int32_t egrfw_debounce_init(egrfw_debounce_t *d, const egrfw_debounce_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, deb_ranges, EGRFW_NROWS(deb_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    d->cfg = cfg;
    egrfw_debounce_reset(d);
    return EGRFW_OK;
}

void egrfw_debounce_reset(egrfw_debounce_t *d)
{
    d->count = 0;
    d->result = EGRFW_TEST_NONE;
}

uint8_t egrfw_debounce_step_n(egrfw_debounce_t *d, uint8_t sample, uint8_t n)
{
    const egrfw_debounce_cfg_t *c = d->cfg;
    int32_t k = d->count;  /* int32: n steps of an int16 cannot overflow it */

    if (sample == EGRFW_TEST_FAIL) {
        /* jump up: fail_at/inc failed samples in a row always qualify; the clamp is the same
         * after one step or n */
        k = ((k > 0) ? k : 0) + (int32_t)n * c->inc;
        if (k >= c->fail_at) {
            k = c->fail_at;
            d->result = EGRFW_TEST_FAIL;
        }
    } else if (sample == EGRFW_TEST_PASS) {
        k -= (int32_t)n * c->dec;
        if (k <= c->pass_at) {
            k = c->pass_at;
            d->result = EGRFW_TEST_PASS;
        }
    }
    d->count = (int16_t)k;
    return d->result;
}

uint8_t egrfw_debounce_step(egrfw_debounce_t *d, uint8_t sample)
{
    const egrfw_debounce_cfg_t *c = d->cfg;
    if (sample == EGRFW_TEST_PASS && d->count == c->pass_at) {
        d->result = EGRFW_TEST_PASS;  /* settled: the usual tick */
        return EGRFW_TEST_PASS;
    }
    return egrfw_debounce_step_n(d, sample, 1u);
}

void egrfw_debounce_restart(egrfw_debounce_t *d)
{
    d->count = 0;
}

#define WIN_OFF(f) ((uint16_t)offsetof(egrfw_window_cfg_t, f))
#define WIN_AT(f) EGRFW_AT(egrfw_window_cfg_t, f, 2u)

static const egrfw_range_t win_ranges[] = {
    {WIN_OFF(window_n), EGRFW_U16, EGRFW_V_1, EGRFW_V_BIG},
    {WIN_OFF(fail_n), EGRFW_U16 | EGRFW_HI_FIELD, EGRFW_V_1, WIN_AT(window_n)},
    {WIN_OFF(pass_n), EGRFW_U16 | EGRFW_HI_FIELD | EGRFW_HI_OPEN, EGRFW_V_0, WIN_AT(fail_n)},
};

int32_t egrfw_window_init(egrfw_window_t *w, const egrfw_window_cfg_t *cfg)
{
    const int32_t r = egrfw_check_ranges(cfg, win_ranges, EGRFW_NROWS(win_ranges));
    if (r != EGRFW_OK) {
        return r;
    }
    w->cfg = cfg;
    egrfw_window_reset(w);
    return EGRFW_OK;
}

void egrfw_window_reset(egrfw_window_t *w)
{
    w->cur = 0u;
    w->prev = 0u;
    w->pos = 0u;
    w->result = EGRFW_TEST_NONE;
}

uint32_t egrfw_window_count(const egrfw_window_t *w)
{
    const uint32_t n = w->cfg->window_n;
    return (uint32_t)w->prev * (n - w->pos) + (uint32_t)w->cur * n;
}

uint8_t egrfw_window_step(egrfw_window_t *w, uint8_t sample)
{
    const egrfw_window_cfg_t *c = w->cfg;
    uint32_t k;

    if (w->pos >= c->window_n) {  /* the block is full: it becomes the previous one */
        w->prev = w->cur;
        w->cur = 0u;
        w->pos = 0u;
    }
    w->pos++;
    if (sample == EGRFW_TEST_FAIL) {
        w->cur++;
    }
    k = egrfw_window_count(w);
    if (k >= (uint32_t)c->fail_n * c->window_n) {
        w->result = EGRFW_TEST_FAIL;
    } else if (sample == EGRFW_TEST_PASS && k <= (uint32_t)c->pass_n * c->window_n) {
        w->result = EGRFW_TEST_PASS;
    }
    return w->result;
}
