/* See nc_medium.h. Each loop mirrors its counterpart in netsim/engine/medium.py line by line
 * (Medium.start_tx, Medium._place, Medium._end): a change there is a change here. */
#include "nc_medium.h"

#include <stddef.h>

int nc_medium_init(nc_medium_t *m, int32_t n, int64_t never_us, int64_t *rows,
                   uint8_t **lock_out, uint8_t *cs_watch)
{
    int32_t i, j;
    if (m == NULL || n < 0 || rows == NULL || lock_out == NULL || cs_watch == NULL)
        return -1;
    int64_t **const row_of[5] = {&m->tx_until, &m->rx_end, &m->lock_end, &m->cs_busy_until,
                                 &m->delivered_to};
    m->n = n;
    m->never_us = never_us;
    m->lock_out = lock_out;
    m->cs_watch = cs_watch;
    for (j = 0; j < 5; j++) {
        /* The four time rows start at never, the deliveries (the last row) at 0. */
        *row_of[j] = rows + (size_t)j * (size_t)n;
        for (i = 0; i < n; i++)
            (*row_of[j])[i] = j < 4 ? never_us : 0;
    }
    for (i = 0; i < n; i++) {
        lock_out[i] = NULL;
        cs_watch[i] = 0;
    }
    for (i = 0; i < NC_N_OUTCOMES; i++)
        m->counts[i] = 0;
    return 0;
}

/* Raise an outcome byte to `code` (outcomes only ever move up the precedence). */
static void raise_to(uint8_t *o, uint8_t code)
{
    if (*o < code)
        *o = code;
}

int32_t nc_medium_start_tx(nc_medium_t *m, int32_t sender, int64_t now_us, int64_t end_us,
                           int32_t k, const int64_t *rx, const double *p_ok, const double *u,
                           uint8_t *out, int32_t n_cs, const int64_t *cs, int32_t *watched)
{
    int64_t *const tx_until = m->tx_until;
    int64_t *const rx_end = m->rx_end;
    int64_t *const lock_end = m->lock_end;
    uint8_t **const lock_out = m->lock_out;
    int64_t *const cs_busy = m->cs_busy_until;
    const int64_t never = m->never_us;
    int32_t i, w = 0;

    /* Half-duplex: whatever the sender was decoding is lost. */
    if (lock_end[sender] > now_us) {
        raise_to(lock_out[sender], NC_RX_BUSY_TX);
        lock_end[sender] = never;
    }
    tx_until[sender] = end_us;
    if (p_ok != NULL) {
        for (i = 0; i < k; i++)
            if (u[i] >= p_ok[i])
                raise_to(&out[i], NC_BELOW_SENSITIVITY);
    }
    for (i = 0; i < k; i++) {
        const int64_t r = rx[i];
        if (tx_until[r] > now_us) {
            out[i] = NC_RX_BUSY_TX;
        } else if (rx_end[r] > now_us) {
            /* Energy already present at r: the receptions overlap. */
            if (lock_end[r] > now_us) {
                raise_to(lock_out[r], NC_COLLIDED);
                lock_end[r] = never;
            }
            raise_to(&out[i], NC_COLLIDED);
        } else {
            /* Nothing on r's antenna (rx_end <= now < end): the radio takes the frame. */
            lock_end[r] = end_us;
            lock_out[r] = &out[i];
            rx_end[r] = end_us;
            continue;
        }
        if (rx_end[r] < end_us)
            rx_end[r] = end_us;
    }
    for (i = 0; i < n_cs; i++) {
        const int64_t c = cs[i];
        if (cs_busy[c] < end_us)
            cs_busy[c] = end_us;
        /* The MACs' on_cs_busy change only their own station's watch, so reading every
         * watch here, before the callbacks run, reads what the reference's loop reads. */
        if (m->cs_watch[c])
            watched[w++] = (int32_t)c;
    }
    return w;
}

int32_t nc_medium_end(nc_medium_t *m, int32_t k, const int64_t *rx, const uint8_t *out)
{
    int32_t i, n_ok = 0;
    for (i = 0; i < k; i++) {
        const uint8_t o = out[i];
        m->counts[o < NC_N_OUTCOMES ? o : NC_RX_BUSY_TX] += 1;
        if (o == NC_DELIVERED) {
            m->delivered_to[rx[i]] += 1;
            n_ok++;
        }
    }
    return n_ok;
}
