/*
 * The TFC frontier planner: Tfc.plan and Tfc._bfs of protocol/tfc.py in C (see ns_tfc.h and
 * ns_tfc_plan.h). The search is integer work over the map's cell classes: a breadth-first
 * search in Python's neighbour order over a bounded queue, first through cells clear of
 * obstacles, then through any free cell, and the path it found kept as 2-bit steps.
 */
#include "ns_tfc_plan.h"

#include "ns_internal.h"
#include "ns_map_internal.h"

/* Queue entries are linear cell indices cy * width + cx. */
#if NS_CFG_MAX_TILES * NS_TILE_CELLS <= 65536
typedef uint16_t tfc_cell_t;
#else
typedef uint32_t tfc_cell_t;
#endif

_Static_assert(NS_CFG_MAX_TILES <= 65535, "cell indices below 2^22 (see tfc_div)");

/* The search scratch, shared by every controller (ns_tfc.h: calls must not overlap).
 * visited is all zero between searches (each search clears the bits it set). */
static struct {
    uint8_t visited[(NS_CFG_MAX_TILES * NS_TILE_CELLS + 7) / 8];
    uint8_t parent_dir[(NS_CFG_MAX_TILES * NS_TILE_CELLS + 3) / 4]; /* step that reached it */
    tfc_cell_t queue[NS_CFG_TFC_QUEUE_CELLS];
} g_scratch;

/* ---- the map ------------------------------------------------------------------------------ */

/* 0 unknown, 1 occupied, 2 free (nsi_cell_class) of an in-map cell. */
static unsigned cls_at(const ns_map_t *m, uint32_t x, uint32_t y)
{
    return nsi_cell_class(m->coarse[(y >> 3) * m->tiles_x + (x >> 3)][((y & 7u) << 3) | (x & 7u)]);
}

#define CLS_UNKNOWN 0u
#define CLS_OCC 1u
#define CLS_FREE 2u

/* Tfc.masks()'s frontier: free with an unknown 4-neighbour inside the map. */
int ns_tfc_is_frontier(const ns_map_t *m, uint32_t w, uint32_t h, uint32_t x, uint32_t y)
{
    if (cls_at(m, x, y) != CLS_FREE) {
        return 0;
    }
    return (x + 1u < w && cls_at(m, x + 1u, y) == CLS_UNKNOWN) ||
           (x > 0u && cls_at(m, x - 1u, y) == CLS_UNKNOWN) ||
           (y + 1u < h && cls_at(m, x, y + 1u) == CLS_UNKNOWN) ||
           (y > 0u && cls_at(m, x, y - 1u) == CLS_UNKNOWN);
}

/* Tfc.masks()'s passable | frontier: free and (no occupied cell in the 8-neighbourhood inside
 * the map, or a frontier). */
static int is_clear(const ns_map_t *m, uint32_t w, uint32_t h, uint32_t x, uint32_t y)
{
    uint32_t x0 = x > 0u ? x - 1u : 0u;
    uint32_t y0 = y > 0u ? y - 1u : 0u;
    uint32_t x1 = x + 1u < w ? x + 1u : x;
    uint32_t y1 = y + 1u < h ? y + 1u : y;
    uint32_t yy;
    uint32_t xx;
    if (cls_at(m, x, y) != CLS_FREE) {
        return 0;
    }
    for (yy = y0; yy <= y1; yy++) {
        for (xx = x0; xx <= x1; xx++) {
            if (cls_at(m, xx, yy) == CLS_OCC) {
                return ns_tfc_is_frontier(m, w, h, x, y);
            }
        }
    }
    return 1;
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

typedef struct {
    int found;
    uint32_t found_cell;
    uint32_t visited; /* len(parent) */
    int exhausted;    /* the queue ran empty */
} tfc_bfs_t;

/* Tfc._bfs from start over clear cells (clear_only) or any free cell. Leaves parent_dir of
 * every visited cell and clears the visited bits it set. */
static void tfc_bfs(const ns_map_t *m, const ns_tfc_geom_t *g, uint32_t limit, uint32_t sx,
                    uint32_t sy, int clear_only, tfc_bfs_t *out)
{
    uint32_t head = 0;
    uint32_t tail = 0;
    uint32_t start = sy * g->w + sx;
    uint32_t k;
    out->found = 0;
    out->found_cell = 0;
    g_scratch.queue[tail++] = (tfc_cell_t)start;
    nsi_bit_set(g_scratch.visited, start);
    while (head < tail && tail <= limit) {
        uint32_t c = g_scratch.queue[head++];
        uint32_t cy = tfc_div(g, c);
        uint32_t cx = c - cy * g->w;
        unsigned d;
        if (c != start && ns_tfc_is_frontier(m, g->w, g->h, cx, cy)) {
            out->found = 1;
            out->found_cell = c;
            break;
        }
        for (d = 0; d < 4u; d++) {
            /* Off-map neighbours wrap to huge unsigned values and fail the bound check. */
            uint32_t nx = (uint32_t)((int32_t)cx + k_dx[d]);
            uint32_t ny = (uint32_t)((int32_t)cy + k_dy[d]);
            uint32_t n;
            if (nx >= g->w || ny >= g->h) {
                continue;
            }
            n = ny * g->w + nx;
            if ((g_scratch.visited[n >> 3] >> (n & 7u)) & 1u) {
                continue;
            }
            if (clear_only ? !is_clear(m, g->w, g->h, nx, ny)
                           : cls_at(m, nx, ny) != CLS_FREE) {
                continue;
            }
            nsi_bit_set(g_scratch.visited, n);
            put2(g_scratch.parent_dir, n, d);
            g_scratch.queue[tail++] = (tfc_cell_t)n;
        }
    }
    out->visited = tail;
    out->exhausted = !out->found && head == tail;
    for (k = 0; k < tail; k++) {
        uint32_t c = g_scratch.queue[k];
        g_scratch.visited[c >> 3] = (uint8_t)(g_scratch.visited[c >> 3] & ~(1u << (c & 7u)));
    }
}

/* Room the scratch needs for this map: a search visits at most min(cells, limit + 4). */
ns_err_t ns_tfc_geom(const ns_tfc_t *tfc, const ns_map_t *m, ns_tfc_geom_t *g)
{
    uint32_t cells;
    uint64_t need;
    g->w = (uint32_t)m->tiles_x * NS_TILE_SIDE;
    g->h = (uint32_t)m->tiles_y * NS_TILE_SIDE;
    cells = g->w * g->h;
    need = (uint64_t)tfc->cfg.bfs_max_cells + 4u;
    if (need > cells) {
        need = cells;
    }
    if (m->tiles_x == 0u || m->tiles_y == 0u ||
        (uint32_t)m->tiles_x * m->tiles_y > NS_CFG_MAX_TILES || need > NS_CFG_TFC_QUEUE_CELLS ||
        need > (uint64_t)NS_CFG_TFC_PATH_MAX_STEPS + 1u) {
        return NS_ERR_ARG;
    }
    g->inv_w = (UINT64_C(1) << 42) / g->w + 1u;
    return NS_OK;
}

void ns_tfc_search(ns_tfc_t *tfc, const ns_map_t *m, const ns_tfc_geom_t *g, int64_t sx,
                   int64_t sy)
{
    tfc_bfs_t r;
    uint32_t start;
    uint32_t c;
    uint32_t len;
    uint32_t i;
    tfc->searches++;
    tfc->has_target = 0;
    tfc->path_len = 0;
    tfc->path_off = 0;
    if (sx < 0 || sy < 0 || sx >= (int64_t)g->w || sy >= (int64_t)g->h) {
        return;
    }
    /* First through cells clear of obstacles; if that finds nothing, through any free
     * cell (a gap narrower than the clearance may still lead to a frontier). */
    tfc_bfs(m, g, tfc->cfg.bfs_max_cells, (uint32_t)sx, (uint32_t)sy, 1, &r);
    if (!r.found) {
        tfc_bfs(m, g, tfc->cfg.bfs_max_cells, (uint32_t)sx, (uint32_t)sy, 0, &r);
    }
    if (!r.found) {
        if (r.exhausted && r.visited >= tfc->cfg.min_known_cells) {
            tfc->empty_plans++;
            tfc->done = tfc->empty_plans >= tfc->cfg.done_after_plans;
        }
        return;
    }
    tfc->empty_plans = 0;
    /* The path is every cell from the first step to the frontier: walk the parents back
     * once to count it, once more to write the steps. */
    start = (uint32_t)sy * g->w + (uint32_t)sx;
    len = 0;
    for (c = r.found_cell; c != start; len++) {
        unsigned d = get2(g_scratch.parent_dir, c);
        c = (uint32_t)((int64_t)c - k_dx[d] - (int64_t)k_dy[d] * g->w);
    }
    c = r.found_cell;
    for (i = len - 1u; i > 0u; i--) {
        unsigned d = get2(g_scratch.parent_dir, c);
        put2(tfc->path_steps, i - 1u, d);
        c = (uint32_t)((int64_t)c - k_dx[d] - (int64_t)k_dy[d] * g->w);
    }
    tfc->path_len = len;
    tfc->path_cy = (int32_t)tfc_div(g, c);
    tfc->path_cx = (int32_t)(c - (uint32_t)tfc->path_cy * g->w);
    tfc->has_target = 1;
    tfc->target_cy = (int32_t)tfc_div(g, r.found_cell);
    tfc->target_cx = (int32_t)(r.found_cell - (uint32_t)tfc->target_cy * g->w);
}
ns_err_t ns_tfc_plan(ns_tfc_t *tfc, const ns_node_t *node, int64_t start_cx, int64_t start_cy)
{
    ns_tfc_geom_t g;
    ns_err_t err;
    if (tfc == NULL || node == NULL) {
        return NS_ERR_ARG;
    }
    err = ns_tfc_geom(tfc, &node->map, &g);
    if (err != NS_OK) {
        return err;
    }
    ns_tfc_search(tfc, &node->map, &g, start_cx, start_cy);
    return NS_OK;
}

size_t ns_tfc_search_scratch_bytes(void)
{
    return sizeof g_scratch;
}
