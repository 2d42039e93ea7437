/*
 * The TFC frontier planner: Tfc._begin, Tfc._step and Tfc._finish of protocol/tfc.py in C
 * (see ns_tfc.h and ns_tfc_plan.h). The search is integer work over the map's cell classes: a
 * breadth-first search in Python's neighbour order over a bounded ring queue, first through
 * cells clear of obstacles, then through any free cell, then a walk back along the parents
 * that keeps the first NS_TFC_PATH_KEEP cells of the path; every unit of work (a cell taken
 * from the queue, a pass started, a step walked back) counts against the tick's budget, and
 * the state stays in ns_tfc_t between ticks (docs/decisions/0891-budgeted-frontier-search.md).
 */
#include "ns_tfc_plan.h"

#include "ns_internal.h"
#include "ns_map_internal.h"

_Static_assert(NS_CFG_MAX_TILES <= 65535, "cell indices below 2^22 (see tfc_div)");

#define PH_CLEAR 0u
#define PH_FREE 1u
#define PH_TRACE 2u

/* ---- the map ------------------------------------------------------------------------------ */

/* The map as the search reads it: the coarse cells' base and the geometry, copied into locals
 * once per call. The search's own stores (visited bits, parent steps: uint8_t writes, which C
 * lets alias any object) would otherwise make the compiler reload m->coarse and m->tiles_x
 * before every cell read, and since the coarse cells moved behind a pointer (decision 0885)
 * gcc no longer inlined the cell read at all: a search unit cost 612 x86 instructions instead
 * of 459 (decision 0943). The values are the same, so the results are the same bits. */
typedef struct {
    const uint8_t (*coarse)[NS_TILE_CELLS];
    uint32_t tiles_x;
    uint32_t w;
    uint32_t h;
} view_t;

static inline view_t view_of(const ns_map_t *m, uint32_t w, uint32_t h)
{
    view_t v;
    v.coarse = (const uint8_t (*)[NS_TILE_CELLS])m->coarse;
    v.tiles_x = m->tiles_x;
    v.w = w;
    v.h = h;
    return v;
}

/* The class of every cell byte as one bit, so that a neighbourhood's test is an OR of table
 * reads instead of a chain of compares and branches (decision 0943). CB_OF is
 * nsi_cell_class's rule (0 unknown; occupied when occ >= NS_ATOP_OCCUPIED_MIN_OCC and
 * occ >= free; else free); tests/test_tfc.c holds the table to nsi_cell_class for all 256
 * bytes through ns_tfc_is_frontier. */
#define CB_UNKNOWN 1u
#define CB_OCC 2u
#define CB_FREE 4u
#define CB_OF(c)                                                                            \
    ((c) == 0u ? CB_UNKNOWN                                                                 \
               : ((((c) >> 4) >= NS_ATOP_OCCUPIED_MIN_OCC && ((c) >> 4) >= ((c) & 15u))   \
                      ? CB_OCC                                                              \
                      : CB_FREE))
#define CB4(c) CB_OF(c), CB_OF((c) + 1u), CB_OF((c) + 2u), CB_OF((c) + 3u)
#define CB16(c) CB4(c), CB4((c) + 4u), CB4((c) + 8u), CB4((c) + 12u)
#define CB64(c) CB16(c), CB16((c) + 16u), CB16((c) + 32u), CB16((c) + 48u)
static const uint8_t k_cb[256] = {CB64(0u), CB64(64u), CB64(128u), CB64(192u)};

/* A cell and the offsets of its four neighbours in the coarse array. The address of (x, y)
 * is a sum of a part in x and a part in y (tiles are row-major runs of 64 bytes, tile rows
 * tiles_x * 64 apart), so a diagonal neighbour is the sum of two offsets. A neighbour off the
 * map gets offset 0, the cell itself: the tests below OR over a neighbourhood, and the cell
 * is already in it, so a repeat changes nothing and no pointer leaves the array. */
typedef struct {
    const uint8_t *p;
    ptrdiff_t e; /* +x */
    ptrdiff_t w; /* -x */
    ptrdiff_t n; /* +y */
    ptrdiff_t s; /* -y */
} nbhd_t;

static inline nbhd_t nbhd_of(view_t v, uint32_t x, uint32_t y)
{
    nbhd_t b;
    const uint32_t lx = x & 7u;
    const uint32_t ly = y & 7u;
    const ptrdiff_t tile_row = (ptrdiff_t)v.tiles_x * NS_TILE_CELLS;
    b.p = &v.coarse[(y >> 3) * v.tiles_x + (x >> 3)][(ly << 3) | lx];
    b.e = x + 1u >= v.w ? 0 : (lx < 7u ? 1 : NS_TILE_CELLS - 7);
    b.w = x == 0u ? 0 : (lx > 0u ? -1 : 7 - NS_TILE_CELLS);
    b.n = y + 1u >= v.h ? 0 : (ly < 7u ? 8 : tile_row - 56);
    b.s = y == 0u ? 0 : (ly > 0u ? -8 : 56 - tile_row);
    return b;
}

/* Tfc.masks()'s frontier: free with an unknown 4-neighbour inside the map. */
static inline int frontier_of(nbhd_t b)
{
    if (k_cb[*b.p] != CB_FREE) {
        return 0;
    }
    return ((k_cb[b.p[b.e]] | k_cb[b.p[b.w]] | k_cb[b.p[b.n]] | k_cb[b.p[b.s]]) &
            CB_UNKNOWN) != 0u;
}

static inline int frontier_at(view_t v, uint32_t x, uint32_t y)
{
    return frontier_of(nbhd_of(v, x, y));
}

int ns_tfc_is_frontier(const ns_map_t *m, uint32_t w, uint32_t h, uint32_t x, uint32_t y)
{
    return frontier_at(view_of(m, w, h), x, y);
}

/* Free (nsi_cell_class 2), in the map. */
static inline int is_free(view_t v, uint32_t x, uint32_t y)
{
    return k_cb[v.coarse[(y >> 3) * v.tiles_x + (x >> 3)][((y & 7u) << 3) | (x & 7u)]] ==
           CB_FREE;
}

/* Tfc.masks()'s passable | frontier: free and (no occupied cell in the 8-neighbourhood inside
 * the map, or a frontier). */
static inline int is_clear(view_t v, uint32_t x, uint32_t y)
{
    const nbhd_t b = nbhd_of(v, x, y);
    const uint8_t *r;
    unsigned any;
    if (k_cb[*b.p] != CB_FREE) {
        return 0;
    }
    r = b.p + b.n;
    any = k_cb[r[b.w]] | k_cb[r[0]] | k_cb[r[b.e]];
    any |= k_cb[b.p[b.w]] | k_cb[b.p[b.e]];
    r = b.p + b.s;
    any |= k_cb[r[b.w]] | k_cb[r[0]] | k_cb[r[b.e]];
    if ((any & CB_OCC) == 0u) {
        return 1;
    }
    return ((k_cb[b.p[b.e]] | k_cb[b.p[b.w]] | k_cb[b.p[b.n]] | k_cb[b.p[b.s]]) &
            CB_UNKNOWN) != 0u;
}

/* ---- the frontier search ------------------------------------------------------------------ */

static void put2(uint8_t *bits, uint32_t i, unsigned v)
{
    unsigned sh = (i & 3u) * 2u;
    bits[i >> 2] = (uint8_t)((bits[i >> 2] & ~(3u << sh)) | (v << sh));
}

/* c / w without a division (the lx106 has no divide instruction or libgcc helper for it). */
static uint32_t tfc_div(const ns_tfc_geom_t *g, uint32_t c)
{
    return (uint32_t)(((uint64_t)c * g->inv_w) >> 42);
}

ns_err_t ns_tfc_geom(const ns_tfc_t *tfc, const ns_map_t *m, ns_tfc_geom_t *g)
{
    g->w = (uint32_t)m->tiles_x * NS_TILE_SIDE;
    g->h = (uint32_t)m->tiles_y * NS_TILE_SIDE;
    /* max_tiles <= NS_CFG_MAX_TILES (ns_tfc_init): the arena covers the map, cell indices
     * fit ns_tfc_cell_t and tfc_div. */
    if (m->tiles_x == 0u || m->tiles_y == 0u ||
        (uint32_t)m->tiles_x * m->tiles_y > tfc->search.max_tiles) {
        return NS_ERR_ARG;
    }
    g->inv_w = (UINT64_C(1) << 42) / g->w + 1u;
    return NS_OK;
}

/* A pass from the start: nothing visited, the start queued (Python's fresh deque and dict).
 * Only this map's cells are cleared (the scratch may cover a larger map). */
static void pass_start(ns_tfc_search_t *s, const ns_tfc_geom_t *g)
{
    ns_mem_zero(s->visited, ((size_t)g->w * g->h + 7u) / 8u);
    s->head = 0;
    s->count = 1;
    s->queue[0] = (ns_tfc_cell_t)s->start;
    nsi_bit_set(s->visited, s->start);
    s->visited_n = 1;
}

void ns_tfc_search_begin(ns_tfc_t *tfc, const ns_tfc_geom_t *g, int64_t sx, int64_t sy)
{
    ns_tfc_search_t *s = &tfc->search;
    tfc->searches++;
    if (sx < 0 || sy < 0 || sx >= (int64_t)g->w || sy >= (int64_t)g->h) {
        s->active = 0;
        tfc->has_target = 0;
        tfc->path_len = 0;
        tfc->path_off = 0;
        return;
    }
    s->active = 1;
    s->phase = PH_CLEAR;
    s->w = g->w;
    s->start = (uint32_t)sy * g->w + (uint32_t)sx;
    s->found = 0;
    s->trace = 0;
    s->kept_n = 0;
    s->kept_pos = 0;
    pass_start(s, g);
}

/* Tfc._finish: the search ends; take its path and target, or count an empty plan. */
static void search_finish(ns_tfc_t *tfc, const ns_tfc_geom_t *g, int found, int exhausted,
                          uint32_t visited)
{
    ns_tfc_search_t *s = &tfc->search;
    uint32_t i;
    uint32_t idx;
    uint32_t prev;
    s->active = 0;
    tfc->path_len = 0;
    tfc->path_off = 0;
    if (!found) {
        tfc->has_target = 0;
        if (exhausted && visited >= tfc->cfg.min_known_cells) {
            tfc->empty_plans++;
            tfc->done = tfc->empty_plans >= tfc->cfg.done_after_plans;
        }
        return;
    }
    tfc->empty_plans = 0;
    tfc->has_target = 1;
    tfc->target_cy = (int32_t)tfc_div(g, s->found);
    tfc->target_cx = (int32_t)(s->found - (uint32_t)tfc->target_cy * g->w);
    /* reversed(kept): the newest cell walked (nearest the start) first. */
    idx = (s->kept_pos + NS_TFC_PATH_KEEP - 1u) % NS_TFC_PATH_KEEP;
    prev = s->kept[idx];
    tfc->path_cy = (int32_t)tfc_div(g, prev);
    tfc->path_cx = (int32_t)(prev - (uint32_t)tfc->path_cy * g->w);
    for (i = 1; i < s->kept_n; i++) {
        uint32_t c;
        unsigned d;
        idx = (idx + NS_TFC_PATH_KEEP - 1u) % NS_TFC_PATH_KEEP;
        c = s->kept[idx];
        d = c == prev + 1u ? 0u : (c == prev + g->w ? 1u : (c + 1u == prev ? 2u : 3u));
        put2(tfc->path_steps, i - 1u, d);
        prev = c;
    }
    tfc->path_len = s->kept_n;
}

void ns_tfc_search_step(ns_tfc_t *tfc, const ns_map_t *m, const ns_tfc_geom_t *g,
                        uint64_t budget)
{
    ns_tfc_search_t *s = &tfc->search;
    uint64_t spent = 0;
    const uint32_t limit = tfc->cfg.bfs_max_cells;
    const uint32_t cap = tfc->cfg.queue_cells;
    /* The pass's hot state in locals, stored back before anything else reads *s (a pass
     * start, the finish, the return): see view_t for why. */
    const view_t v = view_of(m, g->w, g->h);
    const uint64_t inv_w = g->inv_w;
    const uint32_t start = s->start;
    uint8_t *const visited = s->visited;
    uint8_t *const parent_dir = s->parent_dir;
    ns_tfc_cell_t *const queue = s->queue;
    uint32_t head;
    uint32_t count;
    uint32_t visited_n;
    if (s->w != g->w) { /* not the map it started on: it ends, finding nothing */
        s->active = 0;
        tfc->has_target = 0;
        tfc->path_len = 0;
        tfc->path_off = 0;
        return;
    }
    while (spent < budget) {
        int clear_only;
        if (s->phase == PH_TRACE) {
            uint32_t k = s->trace;
            unsigned d;
            if (k == start) {
                search_finish(tfc, g, 1, 0, 0);
                break;
            }
            s->kept[s->kept_pos] = k;
            s->kept_pos = (s->kept_pos + 1u) % NS_TFC_PATH_KEEP;
            if (s->kept_n < NS_TFC_PATH_KEEP) {
                s->kept_n++;
            }
            d = get2(parent_dir, k);
            s->trace = (uint32_t)((int64_t)k - k_dx[d] - (int64_t)k_dy[d] * g->w);
            spent++;
            continue;
        }
        clear_only = s->phase == PH_CLEAR;
        head = s->head;
        count = s->count;
        visited_n = s->visited_n;
        /* One pass's units until the budget, a frontier, or the pass's end. */
        while (spent < budget && count != 0u && visited_n <= limit && count <= cap) {
            uint32_t c = queue[head];
            uint32_t cy;
            uint32_t cx;
            unsigned d;
            head = head + 1u == NS_CFG_TFC_QUEUE_CELLS ? 0u : head + 1u;
            count--;
            spent++;
            cy = (uint32_t)(((uint64_t)c * inv_w) >> 42); /* tfc_div */
            cx = c - cy * v.w;
            if (c != start && frontier_at(v, cx, cy)) {
                s->found = c;
                s->trace = c;
                s->phase = PH_TRACE;
                break;
            }
            for (d = 0; d < 4u; d++) {
                /* Off-map neighbours wrap to huge unsigned values and fail the bound check. */
                uint32_t nx = (uint32_t)((int32_t)cx + k_dx[d]);
                uint32_t ny = (uint32_t)((int32_t)cy + k_dy[d]);
                uint32_t n;
                uint32_t tail;
                if (nx >= v.w || ny >= v.h) {
                    continue;
                }
                n = ny * v.w + nx;
                if ((visited[n >> 3] >> (n & 7u)) & 1u) {
                    continue;
                }
                if (clear_only ? !is_clear(v, nx, ny) : !is_free(v, nx, ny)) {
                    continue;
                }
                nsi_bit_set(visited, n);
                visited_n++;
                put2(parent_dir, n, d);
                /* count <= cap + 3 here (cap + 4 <= the ring: ns_tfc_init) */
                tail = head + count;
                if (tail >= NS_CFG_TFC_QUEUE_CELLS) {
                    tail -= NS_CFG_TFC_QUEUE_CELLS;
                }
                queue[tail] = (ns_tfc_cell_t)n;
                count++;
            }
        }
        s->head = head;
        s->count = count;
        s->visited_n = visited_n;
        if (s->phase == PH_TRACE || spent >= budget) {
            continue; /* the walk back, or the loop's end */
        }
        {
            int exhausted = count == 0u;
            if (s->phase == PH_CLEAR) {
                s->phase = PH_FREE;
                pass_start(s, g);
                spent++;
                continue;
            }
            search_finish(tfc, g, 0, exhausted, visited_n);
            break;
        }
    }
    tfc->search_cells += spent;
}
