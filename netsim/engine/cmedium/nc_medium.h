/* The radio medium's per-frame work in C (decision 0990): placement, half-duplex, carrier
 * sense and the end-of-frame counts of netsim/engine/medium.py's `Medium` (the reference),
 * with the same state, the same order of work and the same results, receivers in the order
 * of the link set. Integers only; nothing is allocated here: the caller owns every array
 * (nc_medium_init takes them) and each frame's outcome buffer, which must stay alive and in
 * place until the frame's end (a later frame may mark it collided until then).
 *
 * SINR capture (decision 0880) is here too, with the reference's per-receiver lists of the
 * signals present (end, power, arrival order) in a pool of `cap` entries per receiver and
 * the interference summed in the reference's order (noise, then the signals in arrival
 * order), so the doubles are the same. Not here: Gilbert-Elliott burst loss (drawn in Python into the outcome buffer before nc_medium_start_tx: outcomes
 * combine by maximum, so the order of the two does not matter), the MAC and agent callbacks.
 */
#ifndef NC_MEDIUM_H
#define NC_MEDIUM_H

#include <stdint.h>

/* Outcome codes (netsim/engine/trace.py), by precedence: the largest wins. */
enum {
    NC_DELIVERED = 0,
    NC_BURST_LOSS = 1,
    NC_COLLIDED = 2,
    NC_BELOW_SENSITIVITY = 3,
    NC_RX_BUSY_TX = 4,
    NC_N_OUTCOMES = 5
};

/* SINR capture's state: the caller's arrays (n receivers, n x cap pool entries). */
typedef struct {
    int32_t cap;              /* room for signals present per receiver (0: no capture) */
    int32_t *n_present;       /* per receiver: entries in use (not yet pruned) */
    int64_t *pres_end;        /* (n, cap): each signal's end ... */
    double *pres_mw;          /* ... its power in mW ... */
    uint8_t **pres_out;       /* ... and its outcome byte (who it is: the lock's identity) */
    double *lock_mw;          /* per receiver: the power of the reception being decoded */
    double ratio;             /* the capture threshold as a power ratio */
    double noise_mw;          /* the receiver noise in the SINR's denominator */
} nc_sinr_t;

typedef struct {
    int32_t n;                /* stations */
    int64_t never_us;         /* "no time yet": below every time of a run */
    int64_t *tx_until;        /* half-duplex: the station transmits until then */
    int64_t *rx_end;          /* energy present on the station's antenna until then */
    int64_t *lock_end;        /* the reception being decoded ends then (never: none) */
    uint8_t **lock_out;       /* that reception's outcome byte (in its frame's buffer) */
    int64_t *cs_busy_until;   /* carrier sense: busy until then */
    uint8_t *cs_watch;        /* 1: the station's MAC wants carrier-sense onsets */
    int64_t *delivered_to;    /* frames delivered to each station */
    int64_t counts[5];        /* receptions per outcome code */
    nc_sinr_t sinr;           /* SINR capture (on when sinr.cap > 0: nc_medium_capture) */
} nc_medium_t;

/* Take the caller's arrays and reset them. `rows` holds 5 x n int64 entries: the rows
 * tx_until, rx_end, lock_end, cs_busy_until (set to never_us) and delivered_to (set to 0);
 * lock_out and cs_watch hold n entries (set to NULL and 0); the counts are set to 0.
 * Returns 0, or -1 for n < 0 or a NULL array. */
int nc_medium_init(nc_medium_t *m, int32_t n, int64_t never_us, int64_t *rows,
                   uint8_t **lock_out, uint8_t *cs_watch);

/* Switch SINR capture on with `sinr` (copied; its arrays stay the caller's): n_present and
 * lock_mw are reset here. Returns 0, or -1 for cap < 1 or a NULL array. */
int nc_medium_capture(nc_medium_t *m, const nc_sinr_t *sinr);

/* A frame of `sender` goes on the air at now_us until end_us: what Medium.start_tx does
 * before its MAC callbacks. The sender's own reception in progress is lost (rx_busy_tx);
 * receiver i of rx[0..k) fails its decode when p_ok is not NULL and u[i] >= p_ok[i]
 * (below_sensitivity); then the frame is placed at each receiver (rx_busy_tx, collided, or
 * the radio locks onto it; with capture, by SINR with power_mw[i] the frame's power at
 * receiver i); then every station of cs[0..n_cs) senses the carrier busy until
 * at least end_us. `out[0..k)` holds the frame's outcomes (raised, never lowered). The
 * watched stations of cs, in cs order, are written to `watched` (room for n_cs); returns
 * their count; -1 if a receiver had `cap` signals present already (the state is then
 * inconsistent: the run cannot go on). */
int32_t nc_medium_start_tx(nc_medium_t *m, int32_t sender, int64_t now_us, int64_t end_us,
                           int32_t k, const int64_t *rx, const double *p_ok, const double *u,
                           const double *power_mw, uint8_t *out, int32_t n_cs,
                           const int64_t *cs, int32_t *watched);

/* A frame's end: count its k outcomes and its deliveries; returns how many were delivered. */
int32_t nc_medium_end(nc_medium_t *m, int32_t k, const int64_t *rx, const uint8_t *out);

#endif
