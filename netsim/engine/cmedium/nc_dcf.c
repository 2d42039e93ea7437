/* The DCF's freeze / resume / attempt and its timers in C: see nc_dcf.h and decision 1004.
 * Every step repeats one method of netsim/engine/mac.py's DcfMac (or Medium's batching of
 * resumes, decision 0954) with the same tests in the same order; the comments name which. */
#include "nc_dcf.h"

#include <stddef.h>

/* ---- the timer heap: entries (t, eid, ref), ordered by (t, eid); eids are unique ---- */

static int before(const nc_dcf_t *d, int32_t a, int32_t b)
{
    return d->h_t[a] < d->h_t[b] || (d->h_t[a] == d->h_t[b] && d->h_eid[a] < d->h_eid[b]);
}

static void place(nc_dcf_t *d, int32_t i, int64_t t, int64_t eid, int32_t ref)
{
    d->h_t[i] = t;
    d->h_eid[i] = eid;
    d->h_ref[i] = ref;
    if (ref >= 0)
        d->fire_pos[ref] = i;
    else
        d->batch_pos[-1 - ref] = i;
}

static void swap(nc_dcf_t *d, int32_t i, int32_t j)
{
    int64_t t = d->h_t[i], e = d->h_eid[i];
    int32_t r = d->h_ref[i];
    place(d, i, d->h_t[j], d->h_eid[j], d->h_ref[j]);
    place(d, j, t, e, r);
}

static void sift_up(nc_dcf_t *d, int32_t i)
{
    while (i > 0) {
        int32_t p = (i - 1) / 2;
        if (!before(d, i, p))
            break;
        swap(d, i, p);
        i = p;
    }
}

static void sift_down(nc_dcf_t *d, int32_t i)
{
    for (;;) {
        int32_t l = 2 * i + 1, r = l + 1, m = i;
        if (l < d->h_len && before(d, l, m))
            m = l;
        if (r < d->h_len && before(d, r, m))
            m = r;
        if (m == i)
            return;
        swap(d, i, m);
        i = m;
    }
}

static void set_top(nc_dcf_t *d)
{
    if (d->h_len > 0) {
        d->top_t = d->h_t[0];
        d->top_eid = d->h_eid[0];
    } else {
        d->top_t = INT64_MAX;
        d->top_eid = INT64_MAX;
    }
}

/* Schedule a timer now: it takes the engine counter's next number, as `Timers.at` would. */
static void push(nc_dcf_t *d, int64_t t, int32_t ref)
{
    int32_t i = d->h_len++;
    place(d, i, t, d->eid_next++, ref);
    sift_up(d, i);
    set_top(d);
}

/* Take entry i out of the heap (a frozen countdown end, or the top when it runs). */
static void take(nc_dcf_t *d, int32_t i)
{
    int32_t ref = d->h_ref[i];
    int32_t last = --d->h_len;
    if (ref >= 0)
        d->fire_pos[ref] = -1;
    else
        d->batch_pos[-1 - ref] = -1;
    if (i != last) {
        place(d, i, d->h_t[last], d->h_eid[last], d->h_ref[last]);
        sift_down(d, i);
        sift_up(d, i);
    }
    set_top(d);
}

int nc_dcf_init(nc_dcf_t *d, int32_t n, int64_t difs_us, int64_t slot_us,
                const int64_t *cs_busy_until, uint8_t *cs_watch, int64_t *i64, int32_t *i32,
                int64_t *trace, int64_t trace_cap)
{
    int32_t i;
    size_t un = (size_t)(n > 0 ? n : 0);
    if (d == NULL || n < 0 || n > (INT32_MAX - 1) / 2 || cs_busy_until == NULL ||
        cs_watch == NULL || i64 == NULL || i32 == NULL || slot_us < 1 || difs_us < 0)
        return -1;
    /* Every field not named is zero (the counters, the heap's length, the open batches). */
    *d = (nc_dcf_t){
        .n = n, .difs_us = difs_us, .slot_us = slot_us, .cs_busy_until = cs_busy_until,
        .cs_watch = cs_watch, .count_start = i64, .fire_at = i64 + un, .open_t = i64 + 2 * un,
        .h_t = i64 + 3 * un, .h_eid = i64 + 5 * un, .slots_left = i32, .pending = i32 + un,
        .next = i32 + 2 * un, .fire_pos = i32 + 3 * un, .head = i32 + 4 * un,
        .tail = i32 + 5 * un, .batch_pos = i32 + 6 * un, .free_ids = i32 + 7 * un,
        .open_id = i32 + 8 * un, .h_ref = i32 + 9 * un, .n_free = n, .fired = -1,
        .trace = trace, .trace_cap = trace == NULL ? 0 : trace_cap};
    for (i = 0; i < n; i++) {
        d->count_start[i] = 0;
        d->fire_at[i] = 0;
        d->open_t[i] = 0;
        d->slots_left[i] = 0;
        d->pending[i] = -1;
        d->next[i] = -1;
        d->fire_pos[i] = -1;
        d->head[i] = -1;
        d->tail[i] = -1;
        d->batch_pos[i] = -1;
        d->free_ids[i] = n - 1 - i; /* pop order 0, 1, 2, ... */
        d->open_id[i] = -1;
    }
    set_top(d);
    return 0;
}

/* Medium.defer_resume: a resume of s at t_us; in a step the resumes of one time share the
 * batch opened first for it, otherwise a batch (and timer) of its own. */
static int32_t defer(nc_dcf_t *d, int32_t s, int64_t t_us)
{
    int32_t id = -1;
    int32_t j;
    if (d->pending[s] >= 0 || d->fire_pos[s] >= 0)
        return -2; /* already waiting or counting: the one-timer-per-station rule is broken */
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
        push(d, t_us, -1 - id);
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
    if (d->fire_pos[s] >= 0)
        return -2;
    d->count_start[s] = now_us;
    d->fire_at[s] = now_us + d->difs_us + (int64_t)d->slots_left[s] * d->slot_us;
    d->cs_watch[s] = 1;
    close_at(d, d->fire_at[s]);
    push(d, d->fire_at[s], s);
    return 0;
}

int32_t nc_dcf_begin(nc_dcf_t *d, int32_t s, int32_t slots, int64_t now_us)
{
    if (s < 0 || s >= d->n || slots < 0)
        return -1;
    if (d->pending[s] >= 0)
        return -2;
    d->in_step = 0;
    d->slots_left[s] = slots;
    return attempt(d, s, now_us);
}

int32_t nc_dcf_freeze(nc_dcf_t *d, int64_t now_us, int32_t w, const int32_t *watched)
{
    int32_t j;
    int32_t rc = 0;
    d->n_open = 0;
    d->in_step = 1;
    for (j = 0; j < w && rc == 0; j++) {
        int32_t s = watched[j];
        int64_t elapsed;
        if (s < 0 || s >= d->n) {
            rc = -1;
            break;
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
        /* The reference's countdown end stays queued and does nothing (its token is old). */
        if (d->fire_pos[s] >= 0) {
            take(d, d->fire_pos[s]);
            d->removed++;
        }
        rc = defer(d, s, d->cs_busy_until[s]);
    }
    d->in_step = 0;
    return rc;
}

/* Medium._run_resumes of batch `id` at now_us: every resume of it, in the order asked for. */
static int32_t resume(nc_dcf_t *d, int64_t now_us, int32_t id)
{
    int32_t s = d->head[id];
    int32_t rc = 0;
    d->head[id] = -1;
    d->tail[id] = -1;
    d->free_ids[d->n_free++] = id; /* the batch is taken: its id is free again */
    d->n_open = 0;
    d->in_step = 1;
    while (s >= 0 && rc == 0) {
        int32_t nxt = d->next[s];
        d->next[s] = -1;
        d->pending[s] = -1;
        rc = attempt(d, s, now_us);
        s = nxt;
    }
    d->in_step = 0;
    return rc;
}

int32_t nc_dcf_run(nc_dcf_t *d, int64_t lim_t, int64_t lim_eid)
{
    while (d->h_len > 0 &&
           (d->h_t[0] < lim_t || (d->h_t[0] == lim_t && d->h_eid[0] < lim_eid))) {
        int64_t t = d->h_t[0];
        int32_t ref = d->h_ref[0];
        int32_t rc;
        if (d->trace_len < d->trace_cap) {
            int64_t *e = d->trace + 3 * d->trace_len++;
            e[0] = t;
            e[1] = d->h_eid[0];
            e[2] = ref >= 0 ? NC_DCF_FIRE : NC_DCF_BATCH;
        }
        take(d, 0);
        d->now_us = t;
        d->ran++;
        if (ref >= 0) {
            d->cs_watch[ref] = 0; /* DcfMac._fire: stop watching, then send */
            d->fired = ref;
            return 1;
        }
        rc = resume(d, t, -1 - ref);
        if (rc < 0)
            return rc;
    }
    return 0;
}

int nc_dcf_state(const nc_dcf_t *d, int32_t s, int64_t *out5)
{
    if (s < 0 || s >= d->n || out5 == NULL)
        return -1;
    out5[0] = d->slots_left[s];
    out5[1] = d->count_start[s];
    out5[2] = d->fire_at[s];
    out5[3] = d->fire_pos[s];
    out5[4] = d->pending[s];
    return 0;
}
