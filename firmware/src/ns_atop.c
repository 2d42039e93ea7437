#include "ns_atop.h"

#include "ns_map_internal.h"

typedef struct {
    ns_map_t *map;
    ns_mapper_t *st;
    int32_t w_coarse; /* map width in coarse cells */
    int32_t h_coarse;
    int protect;      /* ATOP protects thin obstacles from free evidence; the baseline not */
    uint32_t last_touched; /* skip re-marking the tile every cell of a ray visits */
} ctx_t;

/* Add evidence to one cell byte, saturating; free evidence skips protected cells. Under ATOP
 * (protect) a cell whose free counter is saturated takes no occupied evidence: a stray
 * endpoint must not outlast the most free evidence a counter can hold. */
static uint8_t add_evidence(uint8_t c, unsigned d_occ, unsigned d_free, int protect)
{
    unsigned occ = ns_cell_occ(c);
    unsigned fr = ns_cell_free(c);
    if (d_free != 0u && !(protect && occ >= NS_ATOP_PROTECT_OCC)) {
        fr += d_free;
        if (fr > NS_GEOMETRY_COUNTER_MAX) {
            fr = NS_GEOMETRY_COUNTER_MAX;
        }
    }
    if (protect && fr == NS_GEOMETRY_COUNTER_MAX) {
        d_occ = 0u;
    }
    occ += d_occ;
    if (occ > NS_GEOMETRY_COUNTER_MAX) {
        occ = NS_GEOMETRY_COUNTER_MAX;
    }
    return (uint8_t)((occ << 4) | fr);
}

static void touch(ctx_t *c, uint32_t t)
{
    if (t != c->last_touched) {
        c->st->touched[t >> 3] = (uint8_t)(c->st->touched[t >> 3] | (1u << (t & 7u)));
        c->last_touched = t;
    }
}

static uint32_t tile_of_coarse(const ctx_t *c, int32_t x, int32_t y)
{
    return (uint32_t)(y >> 3) * c->map->tiles_x + (uint32_t)(x >> 3);
}

static int coarse_in_map(const ctx_t *c, int32_t x, int32_t y)
{
    /* One unsigned compare per axis: negative coordinates wrap to huge values. */
    return (uint32_t)x < (uint32_t)c->w_coarse && (uint32_t)y < (uint32_t)c->h_coarse;
}

/* Free evidence for one cell byte: unchanged when protected or saturated. */
static uint8_t carve_cell(uint8_t v, int protect)
{
    unsigned fr;
    if (protect && v >= (uint8_t)(NS_ATOP_PROTECT_OCC << 4)) {
        return v; /* occ >= protect_occ */
    }
    fr = (v & 0x0Fu) + NS_ATOP_FREE_PASS;
    if (fr > NS_GEOMETRY_COUNTER_MAX) {
        fr = NS_GEOMETRY_COUNTER_MAX;
    }
    return (uint8_t)((v & 0xF0u) | fr);
}

/* carve_cell() of the hot loop as a table per mapper kind (2 x 256 B of flash, built by the
 * preprocessor from the same constants): entry v holds the free evidence the cell takes,
 * carve_cell(v) - v (low nibble; it is also the rank increase, as only the free nibble grows),
 * and in bit 4 whether that changes the cell's class (nsi_cell_class). One load replaces the
 * protect test, the saturation and the two class computations per carved cell. */
#define CV_OCC(v) ((v) >> 4)
#define CV_FREE(v) ((v)&0x0F)
#define CV_CLASS(v)                                                                            \
    ((v) == 0 ? 0 : (CV_OCC(v) >= NS_ATOP_OCCUPIED_MIN_OCC && CV_OCC(v) >= CV_FREE(v)) ? 1 : 2)
#define CV_ROOM(v) (NS_GEOMETRY_COUNTER_MAX - CV_FREE(v))
#define CV_ADD(v, p)                                                                           \
    (((p) && CV_OCC(v) >= NS_ATOP_PROTECT_OCC)                                                 \
         ? 0                                                                                   \
         : (CV_ROOM(v) < NS_ATOP_FREE_PASS ? CV_ROOM(v) : NS_ATOP_FREE_PASS))
#define CV_E(v, p) (uint8_t)(CV_ADD(v, p) | (CV_CLASS((v) + CV_ADD(v, p)) != CV_CLASS(v) ? 16 : 0))
#define CV_E4(v, p) CV_E(v, p), CV_E((v) + 1, p), CV_E((v) + 2, p), CV_E((v) + 3, p)
#define CV_E16(v, p) CV_E4(v, p), CV_E4((v) + 4, p), CV_E4((v) + 8, p), CV_E4((v) + 12, p)
#define CV_E64(v, p) CV_E16(v, p), CV_E16((v) + 16, p), CV_E16((v) + 32, p), CV_E16((v) + 48, p)
#define CV_E256(p) CV_E64(0, p), CV_E64(64, p), CV_E64(128, p), CV_E64(192, p)
#define CV_CLASS_CHANGES 16u
static const uint8_t carve_plain[256] = {CV_E256(0)};
static const uint8_t carve_protect[256] = {CV_E256(1)};

/* Free evidence for the four fine cells under coarse cell i of a tile stored in slot s. */
static void carve_fine4(ctx_t *c, unsigned s, unsigned i)
{
    static const unsigned off[4] = {0u, 1u, NS_FINE_SIDE, NS_FINE_SIDE + 1u};
    unsigned f = nsi_fine_of_coarse(i);
    unsigned k;
    for (k = 0; k < 4u; k++) {
        uint8_t v = c->map->fine[s][f + off[k]];
        uint8_t nv = carve_cell(v, c->protect);
        if (nv != v) {
            nsi_set_fine(c->map, s, f + off[k], nv);
        }
    }
}

/* Coarse cell target: the cell itself, or all four fine cells when its tile is stored. */
static void apply_coarse(ctx_t *c, int32_t x, int32_t y, unsigned d_occ, unsigned d_free)
{
    uint32_t t;
    unsigned i;
    unsigned s;
    if (!coarse_in_map(c, x, y)) {
        return;
    }
    t = tile_of_coarse(c, x, y);
    i = (unsigned)(y & 7) * 8u + (unsigned)(x & 7);
    touch(c, t);
    s = c->map->tile_slot[t];
    if (s == NS_NO_SLOT) {
        nsi_set_coarse(c->map, t, i,
                       add_evidence(c->map->coarse[t][i], d_occ, d_free, c->protect));
    } else {
        unsigned f = nsi_fine_of_coarse(i);
        unsigned k;
        static const unsigned off[4] = {0u, 1u, NS_FINE_SIDE, NS_FINE_SIDE + 1u};
        for (k = 0; k < 4u; k++) {
            nsi_set_fine(c->map, s, f + off[k],
                         add_evidence(c->map->fine[s][f + off[k]], d_occ, d_free, c->protect));
        }
    }
}

/* Fine cell target in a stored tile (the caller checked). */
static void apply_fine(ctx_t *c, int32_t x, int32_t y, unsigned d_occ)
{
    uint32_t t = tile_of_coarse(c, x >> 1, y >> 1);
    unsigned s = c->map->tile_slot[t];
    unsigned fi = (unsigned)(y & 15) * NS_FINE_SIDE + (unsigned)(x & 15);
    touch(c, t);
    nsi_set_fine(c->map, s, fi, add_evidence(c->map->fine[s][fi], d_occ, 0u, c->protect));
}

static int fine_stored(const ctx_t *c, int32_t x, int32_t y)
{
    int32_t cx = x >> 1;
    int32_t cy = y >> 1;
    return coarse_in_map(c, cx, cy) &&
           c->map->tile_slot[tile_of_coarse(c, cx, cy)] != NS_NO_SLOT;
}

/* Lobes go only to neighbours off the sensor's side of the endpoint (offset . beam direction
 * >= 0): the near-side cells are the ones the beam has just crossed as free. */
static int lobe_ahead(int32_t dx, int32_t dy, int32_t bdx, int32_t bdy)
{
    return dx * bdx + dy * bdy >= 0;
}

static void endpoint_atop(ctx_t *c, int32_t x1, int32_t y1, int32_t bdx, int32_t bdy)
{
    int32_t dx;
    int32_t dy;
    if (fine_stored(c, x1, y1)) {
        /* Lobes falling in coarse tiles are deduplicated: two fine neighbours can share one
         * coarse cell, and each target gets its amount once. */
        int32_t seen_x[8];
        int32_t seen_y[8];
        unsigned n_seen = 0;
        apply_fine(c, x1, y1, NS_ATOP_ENDPOINT_CORE_OCC);
        for (dy = -1; dy <= 1; dy++) {
            for (dx = -1; dx <= 1; dx++) {
                int32_t nx = x1 + dx;
                int32_t ny = y1 + dy;
                if ((dx == 0 && dy == 0) || !lobe_ahead(dx, dy, bdx, bdy)) {
                    continue;
                }
                if (fine_stored(c, nx, ny)) {
                    apply_fine(c, nx, ny, NS_ATOP_ENDPOINT_LOBE_OCC);
                } else if (coarse_in_map(c, nx >> 1, ny >> 1)) {
                    unsigned k;
                    int dup = 0;
                    for (k = 0; k < n_seen; k++) {
                        dup |= (seen_x[k] == (nx >> 1) && seen_y[k] == (ny >> 1));
                    }
                    if (!dup) {
                        seen_x[n_seen] = nx >> 1;
                        seen_y[n_seen] = ny >> 1;
                        n_seen++;
                        apply_coarse(c, nx >> 1, ny >> 1, NS_ATOP_ENDPOINT_LOBE_OCC, 0u);
                    }
                }
            }
        }
    } else {
        int32_t cx = x1 >> 1;
        int32_t cy = y1 >> 1;
        apply_coarse(c, cx, cy, NS_ATOP_ENDPOINT_CORE_OCC, 0u);
        for (dy = -1; dy <= 1; dy++) {
            for (dx = -1; dx <= 1; dx++) {
                if ((dx != 0 || dy != 0) && lobe_ahead(dx, dy, bdx, bdy)) {
                    apply_coarse(c, cx + dx, cy + dy, NS_ATOP_ENDPOINT_LOBE_OCC, 0u);
                }
            }
        }
    }
}

static void endpoint_bresenham(ctx_t *c, int32_t x1, int32_t y1)
{
    if (fine_stored(c, x1, y1)) {
        apply_fine(c, x1, y1, 1u);
    } else {
        apply_coarse(c, x1 >> 1, y1 >> 1, 1u, 0u);
    }
}

/* The Bresenham state of one line, in tile (tx, ty) and in-tile (lx, ly) coordinates;
 * n cells are left to carve. */
typedef struct {
    int32_t dx;
    int32_t dy;
    int32_t sx;
    int32_t sy;
    int32_t err;
    int32_t n;
    int32_t tx;
    int32_t ty;
    int32_t lx;
    int32_t ly;
} line_t;

/* Carve the run of line *l in the tile stored coarse whose cells are `cells` (tile t): on
 * return the line is past the run (left the tile, or n == 0). The hot loop works on local
 * copies of the line's state (the cell stores, uint8_t, may alias anything behind a
 * pointer, which would force every field back to memory each cell). */
static void carve_run_coarse(ns_map_t *m, uint32_t t, uint8_t *cells, const uint8_t *carve,
                             line_t *l)
{
    int32_t dx = l->dx;
    int32_t dy = l->dy;
    int32_t sx = l->sx;
    int32_t sy = l->sy;
    int32_t err = l->err;
    int32_t n = l->n;
    int32_t lx = l->lx;
    int32_t ly = l->ly;
    uint64_t changed = 0u;
    unsigned d_rank = 0u;
    unsigned d_class = 0u;
    for (;;) {
        unsigned i = (unsigned)ly * 8u + (unsigned)lx;
        unsigned e = carve[cells[i]];
        int32_t e2;
        if (e != 0u) {
            cells[i] = (uint8_t)(cells[i] + (e & 0x0Fu));
            d_rank += e & 0x0Fu;
            d_class |= e;
            changed |= (uint64_t)1u << i;
        }
        if (--n == 0) {
            break;
        }
        e2 = 2 * err;
        if (e2 >= dy) {
            err += dy;
            lx += sx;
        }
        if (e2 <= dx) {
            err += dx;
            ly += sy;
        }
        if (((uint32_t)lx | (uint32_t)ly) > 7u) {
            break; /* left the tile (lx or ly is -1 or 8) */
        }
    }
    l->err = err;
    l->n = n;
    l->lx = lx;
    l->ly = ly;
    nsi_settle_coarse(m, t, changed, d_rank, d_class & CV_CLASS_CHANGES);
}

/* The same run (the same Bresenham step) in a tile off the map (nothing to carve) or stored
 * fine in slot s: these are rare, so the state stays in *l. */
static void carve_run_other(ctx_t *c, int in_map, unsigned s, line_t *l)
{
    for (;;) {
        int32_t e2;
        if (in_map) {
            carve_fine4(c, s, (unsigned)l->ly * 8u + (unsigned)l->lx);
        }
        if (--l->n == 0) {
            break;
        }
        e2 = 2 * l->err;
        if (e2 >= l->dy) {
            l->err += l->dy;
            l->lx += l->sx;
        }
        if (e2 <= l->dx) {
            l->err += l->dx;
            l->ly += l->sy;
        }
        if (((uint32_t)l->lx | (uint32_t)l->ly) > 7u) {
            break;
        }
    }
}

/*
 * Step 2 of one beam: free evidence along the all-octant error-accumulating Bresenham line
 * over coarse cells from the sensor's cell to the end cell, both inclusive, the end cell
 * excluded when the beam hit (it takes the endpoint evidence instead); then the endpoint.
 *
 * The line has exactly max(dx, |dy|) steps, so the loop counts cells instead of comparing
 * both coordinates with the end each step. Why, for |dy| <= dx (the other case is the same
 * with the axes swapped: the step rules are symmetric under x <-> y, err -> -err): after u
 * x-steps and v y-steps err = dx (v + 1) - |dy| (u + 1). Induction on the steps shows
 * 2 dx (v + 1) >= |dy| (2u + 1), i.e. 2 err >= dy, so every step moves x; and a y-step is
 * taken only while dx (2v + 1) <= 2 |dy| (u + 1), so dx (2v - 1) <= 2 |dy| u and, with the
 * bound kept when y is not stepped, dx (2v + 1) >= 2 |dy| u. At u = dx these give v = |dy|:
 * the end is reached after dx steps, not before (x differs from xe until then).
 *
 * The cells are carved run by run, a run being the line's consecutive cells inside one tile.
 * The position is kept as tile (tx, ty) and in-tile (lx, ly) coordinates: a step leaves the
 * tile exactly when lx or ly leaves 0..7, and the tile's representation (off the map, coarse,
 * stored fine) is looked up once per run. In a tile stored coarse the carved cells are
 * written directly and their bookkeeping (rank sum, nonbottom, edge staleness, change mask,
 * dirty_since) is settled once when the line leaves the tile (nsi_settle_coarse): nothing
 * reads it inside a run.
 */
static void cast(ctx_t *c, const ns_beam_t *b, int atop)
{
    int32_t x = b->x0 >> 1;
    int32_t y = b->y0 >> 1;
    int32_t xe = b->x1 >> 1;
    int32_t ye = b->y1 >> 1;
    line_t l;
    ns_map_t *m = c->map;
    const uint8_t *carve = c->protect ? carve_protect : carve_plain;
    l.dx = xe > x ? xe - x : x - xe;
    l.dy = -(ye > y ? ye - y : y - ye);
    l.sx = x < xe ? 1 : -1;
    l.sy = y < ye ? 1 : -1;
    l.err = l.dx + l.dy;
    /* Cells to carve: the line's max(dx, -dy) + 1 cells, less the end cell of a hit. */
    l.n = (l.dx > -l.dy ? l.dx : -l.dy) + (b->hit ? 0 : 1);
    l.tx = x >> 3; /* floor division: the map's tiles start at coarse cell 0 */
    l.ty = y >> 3;
    l.lx = x - l.tx * 8;
    l.ly = y - l.ty * 8;
    while (l.n > 0) {
        /* One run: the line's cells in tile (tx, ty), from (lx, ly) on. */
        int in_map =
            (uint32_t)l.tx < (uint32_t)m->tiles_x && (uint32_t)l.ty < (uint32_t)m->tiles_y;
        uint32_t t = in_map ? (uint32_t)l.ty * m->tiles_x + (uint32_t)l.tx : 0u;
        unsigned s = in_map ? m->tile_slot[t] : NS_NO_SLOT;
        if (in_map) {
            touch(c, t);
        }
        if (in_map && s == NS_NO_SLOT) {
            carve_run_coarse(m, t, m->coarse[t], carve, &l);
        } else {
            carve_run_other(c, in_map, s, &l);
        }
        if (l.lx < 0 || l.lx > 7) {
            l.tx += l.sx;
            l.lx -= l.sx * 8;
        }
        if (l.ly < 0 || l.ly > 7) {
            l.ty += l.sy;
            l.ly -= l.sy * 8;
        }
    }
    if (b->hit) {
        if (atop) {
            endpoint_atop(c, b->x1, b->y1, b->x1 - b->x0, b->y1 - b->y0);
        } else {
            endpoint_bresenham(c, b->x1, b->y1);
        }
    }
}

#define B80 0x80808080u
#define B7F 0x7F7F7F7Fu
#define B0F 0x0F0F0F0Fu

/* 4 cells at once (SWAR on 32 bits, cell k in byte k): bits 0..3 of the result mark the
 * occupied cells (occ >= occupied_min_occ and occ >= free), bits 4..7 the free ones (any other
 * non-zero cell). Every byte difference stays in 113..143, so no borrow crosses a byte. */
/* Cells v[0..3] as one word, cell k in byte k (one load where the target allows it). */
static uint32_t load_u32(const uint8_t *v)
{
    return (uint32_t)v[0] | ((uint32_t)v[1] << 8) | ((uint32_t)v[2] << 16) |
           ((uint32_t)v[3] << 24);
}

static unsigned classify4(const uint8_t *v)
{
    uint32_t w = load_u32(v);
    uint32_t hi = (w >> 4) & B0F;
    uint32_t lo = w & B0F;
    uint32_t ge_free = ((hi | B80) - lo) & B80;
    uint32_t ge_min = ((hi | B80) - (B0F / 15u) * NS_ATOP_OCCUPIED_MIN_OCC) & B80;
    uint32_t nonzero = (((w & B7F) + B7F) | w) & B80;
    uint32_t occ = ge_free & ge_min;
    uint32_t fr = nonzero & ~occ;
    /* Gather bit 7 of each byte into 4 adjacent bits (see the multiplier's comment). */
    /* x * 0x00204081 puts byte k's bit 0 at bit 21 + k, with no carries. */
    unsigned o = (unsigned)((((occ >> 7) * 0x00204081u) >> 21) & 0x0Fu);
    unsigned f = (unsigned)((((fr >> 7) * 0x00204081u) >> 21) & 0x0Fu);
    return o | (f << 4);
}

/* Occupied cells of tile t's coarse view with a free 4-neighbour inside the tile, counted up
 * to `enough` (the trigger only asks whether edge >= refine_edge_cells). Row by row with 8-bit
 * masks (no 64-bit shifts: those are library calls on the lx106): a free cell's row mask
 * shifted by one column, or the rows above and below, mark its neighbours. */
static unsigned count_edge_cells(const ns_map_t *map, uint32_t t, unsigned enough)
{
    const uint8_t *v = map->coarse[t]; /* the coarse view, also for stored tiles */
    unsigned occ[8];
    unsigned fr[10];
    unsigned y;
    unsigned n = 0;
    unsigned any_occ = 0;
    uint32_t any = 0;
    /* An occupied cell has occ >= occupied_min_occ, and the OR of all occ nibbles is at
     * least each of them: below the minimum, there is no occupied cell and no edge. Most
     * recounts are of tiles being carved free, which end here. */
    for (y = 0; y < NS_TILE_CELLS; y += 4u) {
        any |= load_u32(v + y);
    }
    any |= any >> 16;
    any |= any >> 8;
    if (((any & 0xFFu) >> 4) < NS_ATOP_OCCUPIED_MIN_OCC) {
        return 0;
    }
    fr[0] = 0;
    fr[9] = 0;
    for (y = 0; y < 8u; y++) {
        unsigned a = classify4(v + y * 8u);
        unsigned b = classify4(v + y * 8u + 4u);
        occ[y] = (a & 0x0Fu) | ((b & 0x0Fu) << 4);
        fr[y + 1u] = (a >> 4) | (b & 0xF0u);
        any_occ |= occ[y];
    }
    if (any_occ == 0u) {
        return 0;
    }
    for (y = 0; y < 8u && n < enough; y++) {
        unsigned f = fr[y + 1u];
        unsigned near = (f >> 1) | ((f << 1) & 0xFFu) | fr[y] | fr[y + 2u];
        unsigned hit = occ[y] & near;
        while (hit != 0u) {
            hit &= hit - 1u;
            n++;
        }
    }
    return n;
}

static unsigned edge_cells(ns_map_t *map, ns_mapper_t *st, uint32_t t)
{
    if (((map->edge_stale[t >> 3] >> (t & 7u)) & 1u) != 0u) {
        st->edge[t] = (uint8_t)count_edge_cells(map, t, NS_ATOP_REFINE_EDGE_CELLS);
        map->edge_stale[t >> 3] = (uint8_t)(map->edge_stale[t >> 3] & ~(1u << (t & 7u)));
    }
    return st->edge[t];
}

size_t ns_mapper_arena_bytes(uint32_t n_tiles)
{
    if (n_tiles == 0u || n_tiles > NS_CFG_MAX_TILES) {
        return 0;
    }
    return NS_MAPPER_ARENA_BYTES(n_tiles);
}

ns_err_t ns_mapper_init(ns_mapper_t *st, uint32_t n_tiles, uint64_t *arena, size_t arena_bytes)
{
    size_t need = ns_mapper_arena_bytes(n_tiles);
    uint8_t *p = (uint8_t *)arena;
    if (st == NULL || arena == NULL || need == 0u || arena_bytes < need) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(arena, need);
    st->n_tiles = n_tiles;
    st->persist = p;
    st->edge = p + NS_ARENA_ALIGN8(n_tiles);
    st->touched = p + 2u * NS_ARENA_ALIGN8(n_tiles);
    return NS_OK;
}

static int coord_ok(int32_t v)
{
    return v >= -NS_BEAM_COORD_LIMIT && v <= NS_BEAM_COORD_LIMIT;
}

ns_err_t ns_mapper_tick(ns_map_t *map, ns_mapper_t *st, ns_mapper_kind_t kind,
                        const ns_beam_t *beams, size_t n_beams)
{
    ctx_t c;
    size_t k;
    uint32_t byte;
    uint32_t t;
    if (map == NULL || st == NULL || (beams == NULL && n_beams > 0u) ||
        st->n_tiles != map->n_tiles ||
        (kind != NS_MAPPER_ATOP && kind != NS_MAPPER_BRESENHAM)) {
        return NS_ERR_ARG;
    }
    for (k = 0; k < n_beams; k++) {
        if (!coord_ok(beams[k].x0) || !coord_ok(beams[k].y0) || !coord_ok(beams[k].x1) ||
            !coord_ok(beams[k].y1) || beams[k].hit > 1u) {
            return NS_ERR_ARG;
        }
    }
    c.map = map;
    c.st = st;
    c.w_coarse = (int32_t)map->tiles_x * NS_TILE_SIDE;
    c.h_coarse = (int32_t)map->tiles_y * NS_TILE_SIDE;
    c.protect = (kind == NS_MAPPER_ATOP);
    c.last_touched = UINT32_MAX;
    ns_mem_zero(st->touched, (map->n_tiles + 7u) / 8u);
    for (k = 0; k < n_beams; k++) {
        cast(&c, &beams[k], kind == NS_MAPPER_ATOP);
    }
    if (kind != NS_MAPPER_ATOP) {
        return NS_OK;
    }
    /* The touched tiles in id order: byte by byte, then bit by bit within a non-zero byte. */
    for (byte = 0; byte < (map->n_tiles + 7u) / 8u; byte++) {
        unsigned bits = st->touched[byte];
        for (t = byte * 8u; bits != 0u; t++, bits >>= 1) {
            /* Tiles already in R cannot join it again: their persistence is not tracked (the
             * same choice as protocol/atop.py, and nothing observable depends on it). */
            if ((bits & 1u) == 0u || nsi_in_r(map, t)) {
                continue;
            }
            if (edge_cells(map, st, t) >= NS_ATOP_REFINE_EDGE_CELLS) {
                if (st->persist[t] < 255u) {
                    st->persist[t]++;
                }
            } else {
                st->persist[t] = 0;
            }
            if (st->persist[t] >= NS_ATOP_REFINE_PERSIST_TICKS) {
                if (ns_map_refine(map, t) != NS_OK) {
                    return NS_ERR_ARG;
                }
            }
        }
    }
    return NS_OK;
}
