/* The update meter's per-read work (see nm_meter.h and decision 0966).
 *
 * Every step mirrors PyUpdateMeter in netsim/metrics/consensus.py; the comments name the
 * Python method each part stands for. A chain's open updates are a doubly linked list of
 * update slots, and a robot's place in it the slot of the first update it has not passed
 * (-1: past the end): the same as the Python list index, since taking an update out of a
 * chain moves the robots that stood on it to its successor and leaves the others where they
 * were (Python: `ptr[ptr > pos] -= 1`).
 *
 * Decision 1006: the cost of a read is its cache misses. The views are tile-major (the held
 * test and robot 0's recount read one run of memory, not one line per robot), and a reach
 * test fetches the robot's places in the tile's chains, and the first word of each state it
 * stands on, in loops of their own before it tests them (independent loads, fetched
 * together instead of one miss after another).
 */
#include "nm_meter.h"

#include <string.h>

#define NM_BLOCK 64u

/* Bit 4 and the low nibble of every byte of a 64-bit word: the guarded SWAR compare. */
#define NM_GUARD UINT64_C(0x1010101010101010)
#define NM_LOW UINT64_C(0x0F0F0F0F0F0F0F0F)

static size_t round8(size_t n) { return (n + 7u) & ~(size_t)7u; }

typedef struct {
    uint8_t *at;
    size_t left;
} nm_carve_t;

static void *carve(nm_carve_t *c, size_t bytes) {
    size_t b = round8(bytes);
    void *p;
    if (b > c->left) {
        return NULL;
    }
    p = c->at;
    c->at += b;
    c->left -= b;
    return p;
}

static uint32_t chain_cap(uint32_t n_robots, uint32_t n_tiles, uint32_t cap_updates) {
    uint64_t pairs = (uint64_t)n_robots * n_tiles;
    return pairs < cap_updates ? (uint32_t)pairs : cap_updates;
}

/* Bytes of the arena, and (when m is not NULL) the arena carved into m's arrays. */
static size_t layout(nm_meter_t *m, uint32_t n, uint32_t tiles, uint32_t cap_u, uint32_t cap_c,
                     nm_carve_t *c) {
    size_t total = 0;
    size_t sizes[27];
    void **slots[27];
    size_t k = 0, i;
    nm_meter_t dummy;
    nm_meter_t *d = m != NULL ? m : &dummy;
#define PIECE(field, count) \
    do { sizes[k] = sizeof(*d->field) * (size_t)(count); slots[k] = (void **)&d->field; k++; } while (0)
    PIECE(same0, tiles);
    PIECE(differing, tiles);
    PIECE(last_update_us, n);
    PIECE(u_key, cap_u);
    PIECE(u_t0, cap_u);
    PIECE(u_reach, (size_t)cap_u * n);
    PIECE(u_state, (size_t)cap_u * NM_BLOCK);
    PIECE(u_origin, cap_u);
    PIECE(u_tile, cap_u);
    PIECE(u_missing, cap_u);
    PIECE(u_next, cap_u);
    PIECE(u_prev, cap_u);
    PIECE(u_chain, cap_u);
    PIECE(order, cap_u);
    PIECE(free_u, cap_u);
    PIECE(c_head, cap_c);
    PIECE(c_tail, cap_c);
    PIECE(c_len, cap_c);
    PIECE(c_origin, cap_c);
    PIECE(c_next, cap_c);
    PIECE(c_ptr, (size_t)cap_c * n);
    PIECE(free_c, cap_c);
    PIECE(tile_chains, tiles);
    PIECE(changed, tiles);
    PIECE(pick_chain, cap_c);
    PIECE(pick_ptr, cap_c);
    PIECE(pick_word, cap_c);
#undef PIECE
    for (i = 0; i < k; i++) {
        total += round8(sizes[i]);
    }
    /* two scratch arrays that do not fit the table above */
    total += round8(sizeof(int32_t) * (size_t)cap_u) + round8((size_t)n);
    if (m != NULL && c != NULL) {
        for (i = 0; i < k; i++) {
            *slots[i] = carve(c, sizes[i]);
        }
        m->done = carve(c, sizeof(int32_t) * (size_t)cap_u);
        m->held = carve(c, (size_t)n);
    }
    return total;
}

size_t nm_meter_arena_bytes(uint32_t n_robots, uint32_t n_tiles, uint32_t max_tracked) {
    uint32_t cap_u;
    if (n_robots < 1 || n_tiles < 1 || max_tracked < 2 || max_tracked >= INT32_MAX - 1) {
        return 0;
    }
    cap_u = max_tracked + 1;
    return layout(NULL, n_robots, n_tiles, cap_u, chain_cap(n_robots, n_tiles, cap_u), NULL);
}

nm_err_t nm_meter_init(nm_meter_t *m, uint32_t n_robots, uint32_t n_tiles, uint32_t max_tracked,
                       uint8_t *views, uint64_t *arena, size_t arena_bytes) {
    nm_carve_t c;
    size_t need = nm_meter_arena_bytes(n_robots, n_tiles, max_tracked);
    uint32_t i;
    if (m == NULL || views == NULL || arena == NULL || need == 0 || arena_bytes < need) {
        return NM_ERR_ARG;
    }
    memset(m, 0, sizeof(*m));
    m->n_robots = n_robots;
    m->n_tiles = n_tiles;
    m->max_tracked = max_tracked;
    m->cap_updates = max_tracked + 1;
    m->cap_chains = chain_cap(n_robots, n_tiles, m->cap_updates);
    m->stride = 1;
    m->agreed = 1; /* all views start equal (zero) at time 0 */
    m->agreed_since_us = 0;
    m->views = views;
    c.at = (uint8_t *)arena;
    c.left = arena_bytes;
    (void)layout(m, n_robots, n_tiles, m->cap_updates, m->cap_chains, &c);
    for (i = 0; i < n_tiles; i++) {
        m->same0[i] = (int64_t)n_robots - 1;
        m->differing[i] = 0;
        m->tile_chains[i] = -1;
    }
    for (i = 0; i < n_robots; i++) {
        m->last_update_us[i] = -1;
    }
    /* free lists popped from the end: slot 0 first */
    m->n_free_u = m->cap_updates;
    for (i = 0; i < m->cap_updates; i++) {
        m->free_u[i] = (int32_t)(m->cap_updates - 1u - i);
    }
    m->n_free_c = m->cap_chains;
    for (i = 0; i < m->cap_chains; i++) {
        m->free_c[i] = (int32_t)(m->cap_chains - 1u - i);
    }
    return NM_OK;
}

static uint8_t *view_of(const nm_meter_t *m, uint32_t robot, uint32_t tile) {
    return m->views + ((size_t)tile * m->n_robots + robot) * NM_BLOCK;
}

static uint64_t word(const uint8_t *p) {
    uint64_t w;
    memcpy(&w, p, sizeof(w));
    return w;
}

/* The 8 cells of word x dominate those of word y (one step of `dominates`). */
static int word_dominates(uint64_t x, uint64_t y) {
    return ((((x & NM_LOW) | NM_GUARD) - (y & NM_LOW)) & NM_GUARD) == NM_GUARD
           && (((((x >> 4) & NM_LOW) | NM_GUARD) - ((y >> 4) & NM_LOW)) & NM_GUARD) == NM_GUARD;
}

/* Block a dominates block b: both nibbles of every cell >= (dominates / nibble_lanes). */
static int dominates(const uint8_t *a, const uint8_t *b) {
    size_t i;
    for (i = 0; i < NM_BLOCK; i += 8u) {
        uint64_t x = word(a + i), y = word(b + i);
        if (((((x & NM_LOW) | NM_GUARD) - (y & NM_LOW)) & NM_GUARD) != NM_GUARD) {
            return 0;
        }
        if ((((((x >> 4) & NM_LOW) | NM_GUARD) - ((y >> 4) & NM_LOW)) & NM_GUARD) != NM_GUARD) {
            return 0;
        }
    }
    return 1;
}

/* Take update `slot` out of its chain (PyUpdateMeter._close). */
static void close_update(nm_meter_t *m, int32_t slot) {
    int32_t ch = m->u_chain[slot];
    int32_t next = m->u_next[slot], prev = m->u_prev[slot];
    int32_t *ptr = m->c_ptr + (size_t)ch * m->n_robots;
    uint32_t j;
    for (j = 0; j < m->n_robots; j++) {
        if (ptr[j] == slot) {
            ptr[j] = next;
        }
    }
    if (prev >= 0) {
        m->u_next[prev] = next;
    } else {
        m->c_head[ch] = next;
    }
    if (next >= 0) {
        m->u_prev[next] = prev;
    } else {
        m->c_tail[ch] = prev;
    }
    m->u_chain[slot] = -1;
    m->n_open--;
    if (--m->c_len[ch] == 0) {
        int32_t tile = m->u_tile[slot];
        int32_t *at = &m->tile_chains[tile];
        while (*at != ch) {
            at = &m->c_next[*at];
        }
        *at = m->c_next[ch];
        m->free_c[m->n_free_c++] = ch;
    }
}

/* The reach test of one changed tile against its open chains (PyUpdateMeter._check). */
static void check(nm_meter_t *m, uint32_t robot, uint32_t tile, int64_t t_us) {
    const uint8_t *mine = view_of(m, robot, tile);
    uint32_t n = m->n_robots, n_done = 0, i, k = 0, c;
    int32_t ch;
    uint64_t mine0;
    /* Decision 1006: first every chain's place of this robot, then the tests. The places
     * lie far apart (one cache miss each); read in a loop of their own they are fetched
     * together instead of one after another between the tests. */
    for (ch = m->tile_chains[tile]; ch >= 0; ch = m->c_next[ch]) {
        m->pick_chain[k] = ch;
        m->pick_ptr[k++] = m->c_ptr[(size_t)ch * n + robot];
    }
    /* the same for the first word of each first unpassed update's state */
    for (c = 0; c < k; c++) {
        int32_t p = m->pick_ptr[c];
        m->pick_word[c] = p < 0 ? 0 : word(m->u_state + (size_t)p * NM_BLOCK);
    }
    mine0 = word(mine);
    for (c = 0; c < k; c++) {
        int32_t *ptr = &m->c_ptr[(size_t)m->pick_chain[c] * n + robot];
        int32_t p = m->pick_ptr[c];
        if (p < 0 || !word_dominates(mine0, m->pick_word[c])
            || !dominates(mine, m->u_state + (size_t)p * NM_BLOCK)) {
            continue;
        }
        do { /* mine dominates update p's state: walk on */
            int64_t *reach = &m->u_reach[(size_t)p * n + robot];
            if (*reach < 0) {
                *reach = t_us;
                if (--m->u_missing[p] == 0) {
                    m->done[n_done++] = p;
                }
            }
            p = m->u_next[p];
        } while (p >= 0 && dominates(mine, m->u_state + (size_t)p * NM_BLOCK));
        *ptr = p;
    }
    for (i = 0; i < n_done; i++) {
        close_update(m, m->done[i]);
    }
}

/* Drop the updates a doubled stride no longer selects (PyUpdateMeter._thin). */
static void thin(nm_meter_t *m) {
    uint32_t i, kept = 0;
    m->stride *= 2u;
    for (i = 0; i < m->n_tracked; i++) {
        int32_t s = m->order[i];
        if ((uint64_t)m->u_key[s] % m->stride) {
            if (m->u_chain[s] >= 0) {
                close_update(m, s);
            }
            m->free_u[m->n_free_u++] = s;
        } else {
            m->order[kept++] = s;
        }
    }
    m->n_tracked = kept;
}

/* One update of `origin` on `tile` (PyUpdateMeter._new_update); held: per robot. */
static void new_update(nm_meter_t *m, uint32_t origin, uint32_t tile, int64_t t_us) {
    uint32_t n = m->n_robots, j, n_held = 0;
    uint64_t k = m->updates_seen++;
    const uint8_t *state = view_of(m, origin, tile);
    uint8_t *held = m->held;
    int32_t slot, ch;
    int64_t *reach;
    m->last_update_us[origin] = t_us;
    if (k % m->stride) {
        return;
    }
    /* Whoever already holds the new state is reached at once (the views are final). */
    for (j = 0; j < n; j++) {
        held[j] = (uint8_t)(j == origin || dominates(view_of(m, j, tile), state));
        n_held += held[j];
    }
    slot = m->free_u[--m->n_free_u];
    m->u_key[slot] = (int64_t)k;
    m->u_t0[slot] = t_us;
    m->u_origin[slot] = (int32_t)origin;
    m->u_tile[slot] = (int32_t)tile;
    m->u_missing[slot] = (int32_t)(n - n_held);
    m->u_chain[slot] = -1;
    m->u_next[slot] = -1;
    m->u_prev[slot] = -1;
    reach = m->u_reach + (size_t)slot * n;
    for (j = 0; j < n; j++) {
        reach[j] = held[j] ? t_us : -1;
    }
    m->order[m->n_tracked++] = slot;
    if (n_held < n) {
        int32_t *ptr;
        memcpy(m->u_state + (size_t)slot * NM_BLOCK, state, NM_BLOCK);
        for (ch = m->tile_chains[tile]; ch >= 0; ch = m->c_next[ch]) {
            if (m->c_origin[ch] == (int32_t)origin) {
                break;
            }
        }
        if (ch < 0) { /* a new chain, last of its tile (the order does not matter) */
            int32_t *at = &m->tile_chains[tile];
            ch = m->free_c[--m->n_free_c];
            m->c_head[ch] = m->c_tail[ch] = -1;
            m->c_len[ch] = 0;
            m->c_origin[ch] = (int32_t)origin;
            m->c_next[ch] = -1;
            ptr = m->c_ptr + (size_t)ch * n;
            for (j = 0; j < n; j++) {
                ptr[j] = -1;
            }
            while (*at >= 0) {
                at = &m->c_next[*at];
            }
            *at = ch;
        }
        /* Robots past the chain's end that hold it already stay past it; the other robots
         * past the end now stand on it. */
        ptr = m->c_ptr + (size_t)ch * n;
        for (j = 0; j < n; j++) {
            if (ptr[j] < 0 && !held[j]) {
                ptr[j] = slot;
            }
        }
        m->u_prev[slot] = m->c_tail[ch];
        if (m->c_tail[ch] >= 0) {
            m->u_next[m->c_tail[ch]] = slot;
        } else {
            m->c_head[ch] = slot;
        }
        m->c_tail[ch] = slot;
        m->c_len[ch]++;
        m->u_chain[slot] = ch;
        m->n_open++;
    }
    if (m->n_tracked > m->max_tracked) {
        thin(m);
    }
}

nm_err_t nm_meter_read(nm_meter_t *m, uint32_t robot, int64_t t_us, int after,
                       const uint32_t *tiles, size_t n_given, const char *views) {
    const uint8_t *src = (const uint8_t *)views;
    size_t n_cand, i;
    uint32_t n, n_changed = 0, c;
    if (m == NULL || robot >= m->n_robots || views == NULL) {
        return NM_ERR_ARG;
    }
    n = m->n_robots;
    n_cand = tiles == NULL ? m->n_tiles : n_given;
    if (tiles != NULL) { /* validated before anything moves */
        for (i = 0; i < n_given; i++) {
            if (tiles[i] >= m->n_tiles || (i > 0 && tiles[i] <= tiles[i - 1])) {
                return NM_ERR_TILE;
            }
        }
    }
    /* The change test and the agreement count (PyUpdateMeter._absorb). */
    for (i = 0; i < n_cand; i++) {
        uint32_t t = tiles == NULL ? (uint32_t)i : tiles[i];
        const uint8_t *nv = src + i * NM_BLOCK;
        uint8_t *kept = view_of(m, robot, t);
        uint8_t d;
        if (memcmp(nv, kept, NM_BLOCK) == 0) {
            continue;
        }
        if (robot != 0) {
            const uint8_t *ref = view_of(m, 0, t);
            int was = memcmp(kept, ref, NM_BLOCK) == 0;
            int now = memcmp(nv, ref, NM_BLOCK) == 0;
            m->same0[t] += now - was;
            memcpy(kept, nv, NM_BLOCK);
        } else {
            uint32_t j;
            int64_t same = 0;
            memcpy(kept, nv, NM_BLOCK);
            for (j = 1; j < n; j++) {
                same += memcmp(view_of(m, j, t), kept, NM_BLOCK) == 0;
            }
            m->same0[t] = same;
        }
        d = (uint8_t)(m->same0[t] < (int64_t)n - 1);
        m->n_differing = m->n_differing + d - m->differing[t];
        m->differing[t] = d;
        m->changed[n_changed++] = (int32_t)t;
    }
    if (n_changed == 0) {
        return NM_OK;
    }
    for (c = 0; c < n_changed; c++) {
        if (m->tile_chains[m->changed[c]] >= 0) {
            check(m, robot, (uint32_t)m->changed[c], t_us);
        }
    }
    if (m->n_differing == 0) {
        if (!m->agreed) {
            m->agreed = 1;
            m->agreed_since_us = t_us;
        }
    } else {
        m->agreed = 0;
    }
    if (after) { /* PyUpdateMeter._updates */
        for (c = 0; c < n_changed; c++) {
            new_update(m, robot, (uint32_t)m->changed[c], t_us);
        }
    }
    return NM_OK;
}

nm_err_t nm_meter_tracked(const nm_meter_t *m, int64_t *keys, int32_t *slots, int64_t *origin,
                          int64_t *tile, int64_t *t0_us) {
    uint32_t i;
    if (m == NULL) {
        return NM_ERR_ARG;
    }
    for (i = 0; i < m->n_tracked; i++) {
        int32_t s = m->order[i];
        keys[i] = m->u_key[s];
        slots[i] = s;
        origin[i] = m->u_origin[s];
        tile[i] = m->u_tile[s];
        t0_us[i] = m->u_t0[s];
    }
    return NM_OK;
}

nm_err_t nm_meter_reach_rows(const nm_meter_t *m, const int32_t *slots, size_t n, int64_t *out) {
    size_t i;
    if (m == NULL) {
        return NM_ERR_ARG;
    }
    for (i = 0; i < n; i++) {
        if (slots[i] < 0 || (uint32_t)slots[i] >= m->cap_updates) {
            return NM_ERR_ARG;
        }
        memcpy(out + i * m->n_robots, m->u_reach + (size_t)slots[i] * m->n_robots,
               sizeof(int64_t) * m->n_robots);
    }
    return NM_OK;
}
