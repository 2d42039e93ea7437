/* Foremost journeys of the temporal contact graph in C (decision 0967): measurement code.
 *
 * The same sweep as consensus.foremost_arrivals, the pure-Python reference: the events
 * (arrivals, queries, departures) come in the order that function sorts them (time
 * descending; at one time departures, then queries, then arrivals), and
 * a[v] holds the earliest arrivals of journeys that start at v departing at or after the
 * time swept down to. Integer arithmetic only; nothing is allocated here: the caller passes
 * the n x n matrix, a pool of `slots` rows for the frames in flight (arrived in the sweep,
 * not yet departed), a stack of the free slots and one slot index per frame.
 */
#ifndef NM_FOREMOST_H
#define NM_FOREMOST_H

#include <stddef.h>
#include <stdint.h>

#define NM_FOREMOST_ARRIVAL 0
#define NM_FOREMOST_QUERY 1
#define NM_FOREMOST_DEPARTURE 2

/* rows: m x (sender, receiver, departure_us, arrival_us); events: n_ev (kind, index, time);
 * queries: n_q x (origin, t_us); a: n x n, filled with `never` by the caller; pool: slots x n;
 * stack: slots (scratch); slot_of: m, filled with -1 by the caller; out: n_q x n.
 * Returns 0, or -1 when a row or query names a robot outside 0..n-1 or the pool is too small. */
int nm_foremost(uint32_t n, const int64_t *rows, size_t m,
                const int64_t *ev_kind, const int64_t *ev_index, const int64_t *ev_time,
                size_t n_ev, const int64_t *queries, size_t n_q,
                int64_t *a, int64_t *pool, int64_t *stack, size_t slots, int64_t *slot_of,
                int64_t *out);

#endif
