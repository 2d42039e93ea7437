/* The 802.11 DCF's per-station state and its freeze / resume / attempt arithmetic in C
 * (decision 1004), for netsim/engine/mac.py's `CDcfMac`; `DcfMac` is the reference.
 *
 * What stays in Python: the backoff draws (each station's own stream, drawn in `begin`, as
 * the reference draws them), the engine timers (netsim/engine/events.py) and the callbacks
 * into the medium. What is here: each station's slots left, countdown start and end, its
 * token (which of its timers is live), the batches of resumes waiting for a time (decision
 * 0954: resumes of one time asked for in one step share one timer) and the open batches of
 * the step being run. A step (a frame start's carrier-sense onsets, one batch of resumes, or
 * one begin) is ONE call; it writes the timers the reference would schedule in that step, in
 * the reference's order, as actions for the caller to put on the timer queue in that order
 * (so each gets the reference's tie-break: the engine counter at its scheduling).
 *
 * Integer microseconds only; nothing is allocated here: the caller owns every array
 * (nc_dcf_init takes them). The carrier sense and the watch flags are the compiled medium's
 * (nc_medium_t's cs_busy_until and cs_watch).
 */
#ifndef NC_DCF_H
#define NC_DCF_H

#include <stdint.h>

/* Kinds of action (the second of each action's three int64s). */
enum {
    NC_DCF_BATCH = 0,   /* a batch of resumes at t: value = the batch id (nc_dcf_resume) */
    NC_DCF_FIRE = 1     /* a countdown end at t: value = its key (nc_dcf_fire) */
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
    int64_t *token;               /* bumped at every timer the station schedules */
    int64_t *pend_token;          /* the token of the station's waiting resume */
    int32_t *pending;             /* the batch the station waits in (-1: none) */
    int32_t *next;                /* the next station of that batch (-1: the last) */
    /* per batch id (n of them: a station waits in at most one batch) */
    int32_t *head;                /* its first station (-1: the id is free) */
    int32_t *tail;                /* its last station */
    int32_t *free_ids;            /* free batch ids, a stack */
    int32_t n_free;
    /* the open batches of the step being run (by time; at most n) */
    int64_t *open_t;
    int32_t *open_id;
    int32_t n_open;
    int32_t in_step;              /* 1 while a step's batches are open */
    /* the actions of the last call: (t_us, kind, value) x n_acts, room for cap_acts */
    int64_t *acts;
    int32_t cap_acts;
    int32_t n_acts;
} nc_dcf_t;

/* Take the caller's arrays and reset them. `i64` holds 5 x n entries (count_start, fire_at,
 * token, pend_token, open_t), `i32` 7 x n (slots_left, pending, next, head, tail, free_ids,
 * open_id); `acts` has room for 3 x cap_acts int64s (n + 1 actions are
 * enough for any step: a step schedules at most one countdown end or one batch per
 * station it handles). Returns 0, or -1 for n < 0, a NULL array, slot_us < 1,
 * difs_us < 0 or too little room for actions. */
int nc_dcf_init(nc_dcf_t *d, int32_t n, int64_t difs_us, int64_t slot_us,
                const int64_t *cs_busy_until, uint8_t *cs_watch, int64_t *i64, int32_t *i32,
                int64_t *acts, int32_t cap_acts);

/* `DcfMac.begin` after its draw: station s starts contending at now_us with `slots` backoff
 * slots (outside any step). Returns the number of actions (1), or -1 for a bad station or
 * slot count, -2 if the station already waits for a resume (no DCF does that). */
int32_t nc_dcf_begin(nc_dcf_t *d, int32_t s, int32_t slots, int64_t now_us);

/* A frame start's carrier-sense onsets at now_us: `DcfMac.on_cs_busy` for the w stations of
 * `watched` (the medium's list, in carrier-sense order) in one step. Returns the number of
 * actions, or -1 / -2 as nc_dcf_begin. */
int32_t nc_dcf_freeze(nc_dcf_t *d, int64_t now_us, int32_t w, const int32_t *watched);

/* The batch `id`'s timer runs at now_us: every resume of it still live (`DcfMac._attempt`)
 * in one step, in the order they were asked for. Returns the number of actions, or -1 for
 * a batch id not waiting, -2 as nc_dcf_begin. */
int32_t nc_dcf_resume(nc_dcf_t *d, int64_t now_us, int32_t id);

/* A countdown end of key `key` runs: returns its station (whose watch is then off: it sends)
 * if the countdown is still live, else -1 (frozen since: a stale timer). */
int32_t nc_dcf_fire(nc_dcf_t *d, int64_t key);

/* Station s's state for tests and traces: writes slots_left, count_start, fire_at, token,
 * pending batch id; returns 0, or -1 for a bad station. */
int nc_dcf_state(const nc_dcf_t *d, int32_t s, int64_t *out5);

#endif
