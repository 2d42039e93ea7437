/* The DCF's freeze / resume / attempt in C: see nc_dcf.h and decision 1004. Every function
 * repeats one method of netsim/engine/mac.py's DcfMac (or Medium's batching of resumes,
 * decision 0954) with the same tests in the same order; the comments name which. */
#include "nc_dcf.h"

#include <stddef.h>

#define KEY_SHIFT 31 /* a countdown end's key: token << 31 | station (station < 2^31) */

int nc_dcf_init(nc_dcf_t *d, int32_t n, int64_t difs_us, int64_t slot_us,
                const int64_t *cs_busy_until, uint8_t *cs_watch, int64_t *i64, int32_t *i32,
                int64_t *acts, int32_t cap_acts)
{
    int32_t i;
    if (d == NULL || n < 0 || cs_busy_until == NULL || cs_watch == NULL || i64 == NULL ||
        i32 == NULL || acts == NULL || slot_us < 1 || difs_us < 0 || cap_acts < n + 1)
        return -1;
    d->n = n;
    d->difs_us = difs_us;
    d->slot_us = slot_us;
    d->cs_busy_until = cs_busy_until;
    d->cs_watch = cs_watch;
    d->count_start = i64;
    d->fire_at = i64 + n;
    d->token = i64 + 2 * (size_t)n;
    d->pend_token = i64 + 3 * (size_t)n;
    d->open_t = i64 + 4 * (size_t)n;
    d->slots_left = i32;
    d->pending = i32 + n;
    d->next = i32 + 2 * (size_t)n;
    d->head = i32 + 3 * (size_t)n;
    d->tail = i32 + 4 * (size_t)n;
    d->free_ids = i32 + 5 * (size_t)n;
    d->open_id = i32 + 6 * (size_t)n;
    for (i = 0; i < n; i++) {
        d->count_start[i] = 0;
        d->fire_at[i] = 0;
        d->token[i] = 0;
        d->pend_token[i] = 0;
        d->open_t[i] = 0;
        d->slots_left[i] = 0;
        d->pending[i] = -1;
        d->next[i] = -1;
        d->head[i] = -1;
        d->tail[i] = -1;
        d->free_ids[i] = n - 1 - i; /* pop order 0, 1, 2, ... */
        d->open_id[i] = -1;
    }
    d->n_free = n;
    d->n_open = 0;
    d->in_step = 0;
    d->acts = acts;
    d->cap_acts = cap_acts;
    d->n_acts = 0;
    return 0;
}

static void emit(nc_dcf_t *d, int64_t t_us, int64_t kind, int64_t value)
{
    /* Room is guaranteed by init (cap_acts >= n + 1, at most one action per station). */
    int64_t *a = d->acts + 3 * (size_t)d->n_acts;
    a[0] = t_us;
    a[1] = kind;
    a[2] = value;
    d->n_acts++;
}

/* Medium.defer_resume: a resume of s at t_us; in a step the resumes of one time share the
 * batch opened first for it, otherwise a batch (and timer) of its own. */
static int32_t defer(nc_dcf_t *d, int32_t s, int64_t t_us)
{
    int32_t id = -1;
    int32_t j;
    if (d->pending[s] >= 0)
        return -2; /* already waiting: the one-resume-per-station invariant is broken */
    d->token[s]++;
    d->pend_token[s] = d->token[s];
    if (d->in_step) {
        for (j = 0; j < d->n_open; j++) {
            if (d->open_t[j] == t_us) {
                id = d->open_id[j];
                break;
            }
        }
    }
    if (id < 0) {
        if (d->n_free <= 0)
            return -2; /* unreachable while every station waits in at most one batch */
        id = d->free_ids[--d->n_free];
        d->head[id] = -1;
        d->tail[id] = -1;
        emit(d, t_us, NC_DCF_BATCH, id);
        if (d->in_step) {
            d->open_t[d->n_open] = t_us;
            d->open_id[d->n_open] = id;
            d->n_open++;
        }
    }
    d->next[s] = -1;
    if (d->tail[id] < 0)
        d->head[id] = s;
    else
        d->next[d->tail[id]] = s;
    d->tail[id] = s;
    d->pending[s] = id;
    return 0;
}

/* Medium.close_resumes_at: a countdown end at t_us closes the open batch of that time. */
static void close_at(nc_dcf_t *d, int64_t t_us)
{
    int32_t j;
    if (!d->in_step)
        return;
    for (j = 0; j < d->n_open; j++) {
        if (d->open_t[j] == t_us) {
            /* Order among the open batches does not matter: they are found by time. */
            d->n_open--;
            d->open_t[j] = d->open_t[d->n_open];
            d->open_id[j] = d->open_id[d->n_open];
            return;
        }
    }
}

/* DcfMac._attempt. */
static int32_t attempt(nc_dcf_t *d, int32_t s, int64_t now_us)
{
    int64_t busy_until = d->cs_busy_until[s];
    if (busy_until > now_us)
        return defer(d, s, busy_until);
    d->count_start[s] = now_us;
    d->fire_at[s] = now_us + d->difs_us + (int64_t)d->slots_left[s] * d->slot_us;
    d->cs_watch[s] = 1;
    close_at(d, d->fire_at[s]);
    d->token[s]++;
    emit(d, d->fire_at[s], NC_DCF_FIRE, (d->token[s] << KEY_SHIFT) | (int64_t)s);
    return 0;
}

int32_t nc_dcf_begin(nc_dcf_t *d, int32_t s, int32_t slots, int64_t now_us)
{
    int32_t rc;
    if (s < 0 || s >= d->n || slots < 0)
        return -1;
    d->n_acts = 0;
    d->in_step = 0;
    d->slots_left[s] = slots;
    rc = attempt(d, s, now_us);
    return rc < 0 ? rc : d->n_acts;
}

int32_t nc_dcf_freeze(nc_dcf_t *d, int64_t now_us, int32_t w, const int32_t *watched)
{
    int32_t j;
    d->n_acts = 0;
    d->n_open = 0;
    d->in_step = 1;
    for (j = 0; j < w; j++) {
        int32_t s = watched[j];
        int64_t elapsed;
        int32_t rc;
        if (s < 0 || s >= d->n) {
            d->in_step = 0;
            return -1;
        }
        /* DcfMac.on_cs_busy */
        if (now_us >= d->fire_at[s])
            continue; /* the countdown ends now: it transmits too (a collision) */
        elapsed = now_us - d->count_start[s] - d->difs_us;
        if (elapsed > 0) {
            int64_t counted = elapsed / d->slot_us;
            d->slots_left[s] -= counted < d->slots_left[s] ? (int32_t)counted
                                                           : d->slots_left[s];
        }
        d->cs_watch[s] = 0;
        rc = defer(d, s, d->cs_busy_until[s]);
        if (rc < 0) {
            d->in_step = 0;
            return rc;
        }
    }
    d->in_step = 0;
    return d->n_acts;
}

int32_t nc_dcf_resume(nc_dcf_t *d, int64_t now_us, int32_t id)
{
    int32_t s;
    if (id < 0 || id >= d->n || d->head[id] < 0)
        return -1;
    /* Medium._run_resumes: take the batch (its id is free again), then each live resume. */
    s = d->head[id];
    d->head[id] = -1;
    d->tail[id] = -1;
    d->free_ids[d->n_free++] = id;
    d->n_acts = 0;
    d->n_open = 0;
    d->in_step = 1;
    while (s >= 0) {
        int32_t nxt = d->next[s];
        d->next[s] = -1;
        d->pending[s] = -1;
        if (d->token[s] == d->pend_token[s]) {
            int32_t rc = attempt(d, s, now_us);
            if (rc < 0) {
                d->in_step = 0;
                return rc;
            }
        }
        s = nxt;
    }
    d->in_step = 0;
    return d->n_acts;
}

int32_t nc_dcf_fire(nc_dcf_t *d, int64_t key)
{
    int64_t s = key & (((int64_t)1 << KEY_SHIFT) - 1);
    if (s >= d->n || d->token[s] != (key >> KEY_SHIFT))
        return -1;
    d->cs_watch[s] = 0; /* DcfMac._fire: stop watching, then send */
    return (int32_t)s;
}

int nc_dcf_state(const nc_dcf_t *d, int32_t s, int64_t *out5)
{
    if (s < 0 || s >= d->n || out5 == NULL)
        return -1;
    out5[0] = d->slots_left[s];
    out5[1] = d->count_start[s];
    out5[2] = d->fire_at[s];
    out5[3] = d->token[s];
    out5[4] = d->pending[s];
    return 0;
}
