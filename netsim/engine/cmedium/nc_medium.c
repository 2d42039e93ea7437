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
    m->sinr.cap = 0;
    return 0;
}

int nc_medium_capture(nc_medium_t *m, const nc_sinr_t *sinr)
{
    int32_t i;
    if (m == NULL || sinr == NULL || sinr->cap < 1 || sinr->n_present == NULL ||
        sinr->pres_end == NULL || sinr->pres_mw == NULL || sinr->pres_out == NULL ||
        sinr->lock_mw == NULL)
        return -1;
    m->sinr = *sinr;
    for (i = 0; i < m->n; i++) {
        m->sinr.n_present[i] = 0;
        m->sinr.lock_mw[i] = 0.0;
    }
    return 0;
}

/* Raise an outcome byte to `code` (outcomes only ever move up the precedence). */
static void raise_to(uint8_t *o, uint8_t code)
{
    if (*o < code)
        *o = code;
}

/* Medium._place_sinr: place a frame at its receivers by SINR against the summed
 * interference. Returns 0, or -1 when a receiver's pool is full. */
static int32_t place_sinr(nc_medium_t *m, int64_t now_us, int64_t end_us, int32_t k,
                          const int64_t *rx, const double *power_mw, uint8_t *out)
{
    int64_t *const tx_until = m->tx_until;
    int64_t *const rx_end = m->rx_end;
    int64_t *const lock_end = m->lock_end;
    uint8_t **const lock_out = m->lock_out;
    nc_sinr_t *const sn = &m->sinr;
    const double ratio = sn->ratio;
    const double noise = sn->noise_mw;
    const int64_t cap = sn->cap;
    int32_t i, j;
    for (i = 0; i < k; i++) {
        const int64_t r = rx[i];
        const double p = power_mw[i];
        int64_t *const pe = sn->pres_end + r * cap;
        double *const pm = sn->pres_mw + r * cap;
        uint8_t **const po = sn->pres_out + r * cap;
        int32_t np = 0;
        if (rx_end[r] > now_us) {
            /* The signals still present, in arrival order (the reference's pruning). */
            for (j = 0; j < sn->n_present[r]; j++) {
                if (pe[j] > now_us) {
                    pe[np] = pe[j];
                    pm[np] = pm[j];
                    po[np] = po[j];
                    np++;
                }
            }
        }
        if (np >= cap)
            return -1;
        if (tx_until[r] > now_us) {
            out[i] = NC_RX_BUSY_TX;
        } else if (np > 0) {
            /* Energy already present at r: the receptions overlap. */
            int survives = 0;
            int captured = 0;
            if (lock_end[r] > now_us) {
                double interference = noise;
                for (j = 0; j < np; j++)
                    if (po[j] != lock_out[r])
                        interference += pm[j];
                /* The reception in progress against noise + the others + the newcomer. */
                survives = sn->lock_mw[r] >= ratio * (interference + p);
                if (!survives) {
                    raise_to(lock_out[r], NC_COLLIDED);
                    lock_end[r] = m->never_us;
                }
            }
            if (!survives) {
                double interference = noise;
                for (j = 0; j < np; j++)
                    interference += pm[j];
                captured = p >= ratio * interference;
            }
            if (captured) {
                /* The new frame's SINR over everything present: it takes the radio. */
                lock_end[r] = end_us;
                lock_out[r] = &out[i];
                sn->lock_mw[r] = p;
            } else {
                raise_to(&out[i], NC_COLLIDED);
            }
        } else {
            /* Nothing on the antenna: the radio takes the frame. */
            lock_end[r] = end_us;
            lock_out[r] = &out[i];
            sn->lock_mw[r] = p;
        }
        pe[np] = end_us;
        pm[np] = p;
        po[np] = &out[i];
        sn->n_present[r] = np + 1;
        if (rx_end[r] < end_us)
            rx_end[r] = end_us;
    }
    return 0;
}

int32_t nc_medium_start_tx(nc_medium_t *m, int32_t sender, int64_t now_us, int64_t end_us,
                           int32_t k, const int64_t *rx, const double *p_ok, const double *u,
                           const double *power_mw, uint8_t *out, int32_t n_cs,
                           const int64_t *cs, int32_t *watched)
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
    if (m->sinr.cap > 0) {
        if (place_sinr(m, now_us, end_us, k, rx, power_mw, out) != 0)
            return -1;
        k = 0; /* placed: skip the loop without capture */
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
