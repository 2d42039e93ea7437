/* The 802.11 DCF's per-station state, its freeze / resume / attempt arithmetic and its timers
 * in C (decision 1004), for netsim/engine/mac.py's `CDcfMac`; `DcfMac` is the reference.
 *
 * What stays in Python: the backoff draws (each station's own stream, drawn in `begin`, as
 * the reference draws them), the callbacks into the medium and every other timer. What is
 * here: each station's slots left, countdown start and end, the batches of resumes waiting
 * for a time (decision 0954: resumes of one time asked for in one step share one timer), the
 * open batches of the step being run, and the DCF's timers themselves (batches of resumes
 * and countdown ends) in a heap of their own keyed as the engine's (netsim/engine/events.py):
 * (time, engine counter at scheduling). The caller hands the engine counter in (`eid_next`)
 * before a call that may schedule and takes it back after, so every DCF timer gets the
 * number the reference's would, and the engine's timer loop merges this heap with its own by
 * key: the order of every timer stays the reference's.
 *
 * Two differences from the reference, neither visible in a run: a countdown end frozen
 * before its time is taken out of the heap at the freeze (the reference leaves it there and
 * skips it by a token when it comes up: it does nothing either way), and the resumes and
 * countdown ends are run here, without a call into Python, up to the first countdown end that
 * sends (`nc_dcf_run`).
 *
 * Integer microseconds only; nothing is allocated here: the caller owns every array
 * (nc_dcf_init takes them). The carrier sense and the watch flags are the compiled medium's
 * (nc_medium_t's cs_busy_until and cs_watch).
 */
#ifndef NC_DCF_H
#define NC_DCF_H

#include <stdint.h>

/* What a trace entry is (nc_dcf_t.trace): the kind of timer run. */
enum {
    NC_DCF_BATCH = 0,   /* a batch of resumes */
    NC_DCF_FIRE = 1     /* a countdown end (it sends) */
};

typedef struct {
    int32_t n;                    /* stations */
    int64_t difs_us;              /* DIFS */
    int64_t slot_us;              /* one backoff slot */
    const int64_t *cs_busy_until; /* the medium's carrier sense: busy until then */
    uint8_t *cs_watch;            /* the medium's watch flags (1: counting down) */
    /* per station */
    int32_t *slots_left;          /* backoff slots not yet counted */
    int64_t *count_start;         /* the countdown (DIFS first) started then */
    int64_t *fire_at;             /* ... and ends then */
    int32_t *pending;             /* the batch the station waits in (-1: none) */
    int32_t *next;                /* the next station of that batch (-1: the last) */
    int32_t *fire_pos;            /* heap index of its countdown end (-1: none) */
    /* per batch id (n of them: a station waits in at most one batch) */
    int32_t *head;                /* its first station (-1: the id is free) */
    int32_t *tail;                /* its last station */
    int32_t *batch_pos;           /* heap index of its timer */
    int32_t *free_ids;            /* free batch ids, a stack */
    int32_t n_free;
    /* the open batches of the step being run (by time; at most n) */
    int64_t *open_t;
    int32_t *open_id;
    int32_t n_open;
    int32_t in_step;              /* 1 while a step's batches are open */
    /* the timers: a binary heap of 2 x n entries by (t, eid); ref >= 0 is the countdown end of
     * station ref, ref < 0 the batch -1 - ref */
    int64_t *h_t;
    int64_t *h_eid;
    int32_t *h_ref;
    int32_t h_len;
    int64_t top_t;                /* the earliest timer's key (INT64_MAX, INT64_MAX: none) */
    int64_t top_eid;
    int64_t eid_next;             /* the engine counter: the next number to give (in/out) */
    int64_t now_us;               /* the time of the last timer run here */
    int32_t fired;                /* the station of the last countdown end run (it sends) */
    int64_t ran;                  /* timers run here so far */
    int64_t removed;              /* countdown ends taken out at a freeze so far */
    /* optional trace of the timers run: (t, eid, kind) x trace_len, room for trace_cap */
    int64_t *trace;
    int64_t trace_cap;
    int64_t trace_len;
} nc_dcf_t;

/* Take the caller's arrays and reset them. `i64` holds 8 x n entries (count_start, fire_at,
 * open_t, then h_t and h_eid of 2 x n each, one spare row), `i32` 12 x n (slots_left,
 * pending, next, fire_pos, head, tail, batch_pos, free_ids, open_id, h_ref of 2 x n, one
 * spare row). `trace` may be NULL (no trace). Returns 0, or -1 for n < 0, a NULL array,
 * slot_us < 1 or difs_us < 0. */
int nc_dcf_init(nc_dcf_t *d, int32_t n, int64_t difs_us, int64_t slot_us,
                const int64_t *cs_busy_until, uint8_t *cs_watch, int64_t *i64, int32_t *i32,
                int64_t *trace, int64_t trace_cap);

/* `DcfMac.begin` after its draw: station s starts contending at now_us with `slots` backoff
 * slots (outside any step). Returns 0, or -1 for a bad station or slot count, -2 if the
 * station already waits for a resume or counts down (no DCF does that). */
int32_t nc_dcf_begin(nc_dcf_t *d, int32_t s, int32_t slots, int64_t now_us);

/* A frame start's carrier-sense onsets at now_us: `DcfMac.on_cs_busy` for the w stations of
 * `watched` (the medium's list, in carrier-sense order) in one step. Returns 0, or -1 / -2 as
 * nc_dcf_begin. */
int32_t nc_dcf_freeze(nc_dcf_t *d, int64_t now_us, int32_t w, const int32_t *watched);

/* Run the timers here whose key (t, eid) sorts before (lim_t, lim_eid), in key order: each
 * batch of resumes (`Medium._run_resumes` with `DcfMac._attempt`) is run here; a countdown
 * end stops the run: returns 1 with its station in `fired` and its time in `now_us` (its
 * watch is off: the caller sends). Returns 0 when the next timer is not before the limit
 * (or there is none), -2 as nc_dcf_begin. */
int32_t nc_dcf_run(nc_dcf_t *d, int64_t lim_t, int64_t lim_eid);

/* Station s's state for tests and traces: writes slots_left, count_start, fire_at, the heap
 * index of its countdown end (-1: none), the batch it waits in (-1: none); returns 0, or -1
 * for a bad station. */
int nc_dcf_state(const nc_dcf_t *d, int32_t s, int64_t *out5);

#endif
