/* Foremost journeys in C (see nm_foremost.h; the reference is consensus.foremost_arrivals). */
#include "nm_foremost.h"

#include <string.h>

static void copy_row(int64_t *dst, const int64_t *src, uint32_t n)
{
    memcpy(dst, src, (size_t)n * sizeof(int64_t));
}

int nm_foremost(uint32_t n, const int64_t *rows, size_t m,
                const int64_t *ev_kind, const int64_t *ev_index, const int64_t *ev_time,
                size_t n_ev, const int64_t *queries, size_t n_q,
                int64_t *a, int64_t *pool, int64_t *stack, size_t slots, int64_t *slot_of,
                int64_t *out)
{
    size_t k;
    size_t n_free = slots;
    int64_t *free_stack = stack; /* the free slots of the pool */
    for (k = 0; k < slots; k++) {
        free_stack[k] = (int64_t)(slots - 1 - k);
    }
    for (k = 0; k < m; k++) {
        const int64_t *r = rows + 4 * k;
        if (r[0] < 0 || r[0] >= (int64_t)n || r[1] < 0 || r[1] >= (int64_t)n) {
            return -1;
        }
    }
    for (k = 0; k < n_q; k++) {
        if (queries[2 * k] < 0 || queries[2 * k] >= (int64_t)n) {
            return -1;
        }
    }
    for (k = 0; k < n_ev; k++) {
        const int64_t kind = ev_kind[k];
        const size_t i = (size_t)ev_index[k];
        const int64_t t = ev_time[k];
        if (kind == NM_FOREMOST_ARRIVAL) {
            /* What the receiver can reach departing at >= t, and the receiver itself at t.
             * A frame whose departure was swept already (zero airtime) needs no slot: the
             * reference keeps such a vector but never reads it. */
            const int64_t *r = rows + 4 * i;
            int64_t *v;
            if (slot_of[i] == -2) {
                continue;
            }
            if (n_free == 0) {
                return -1;
            }
            slot_of[i] = free_stack[--n_free];
            v = pool + (size_t)slot_of[i] * n;
            copy_row(v, a + (size_t)r[1] * n, n);
            v[r[1]] = t;
        } else if (kind == NM_FOREMOST_DEPARTURE) {
            const int64_t *r = rows + 4 * i;
            int64_t *dst = a + (size_t)r[0] * n;
            const int64_t *v;
            uint32_t j;
            if (slot_of[i] >= 0) {
                v = pool + (size_t)slot_of[i] * n;
                for (j = 0; j < n; j++) {
                    if (v[j] < dst[j]) {
                        dst[j] = v[j];
                    }
                }
                free_stack[n_free++] = slot_of[i];
            } else {
                /* departure == arrival: the arrival is swept after this, so it adds the
                 * receiver's own row as it stands now, the receiver itself at the arrival */
                const int64_t *src = a + (size_t)r[1] * n;
                for (j = 0; j < n; j++) {
                    const int64_t x = j == (uint32_t)r[1] ? r[3] : src[j];
                    if (x < dst[j]) {
                        dst[j] = x;
                    }
                }
            }
            slot_of[i] = -2; /* departed */
        } else {
            const int64_t origin = queries[2 * i];
            int64_t *o = out + i * (size_t)n;
            copy_row(o, a + (size_t)origin * n, n);
            o[origin] = queries[2 * i + 1];
        }
    }
    return 0;
}
