#include "ns_test_util.h"

uint32_t nst_rand(uint32_t *state)
{
    *state = *state * 1664525u + 1013904223u;
    return *state >> 8;
}

void nst_beams(uint32_t *state, ns_beam_t *beams, size_t n, int32_t w_fine, int32_t h_fine)
{
    size_t i;
    for (i = 0; i < n; i++) {
        int32_t x0 = (int32_t)(nst_rand(state) % (uint32_t)(w_fine + 8)) - 4;
        int32_t y0 = (int32_t)(nst_rand(state) % (uint32_t)(h_fine + 8)) - 4;
        beams[i].x0 = x0;
        beams[i].y0 = y0;
        beams[i].x1 = x0 + (int32_t)(nst_rand(state) % 61u) - 30;
        beams[i].y1 = y0 + (int32_t)(nst_rand(state) % 61u) - 30;
        beams[i].hit = (uint8_t)(nst_rand(state) % 5u != 0u);
    }
}

int nst_same_state(const ns_node_t *a, const ns_node_t *b)
{
    uint32_t t;
    if (a->map.n_tiles != b->map.n_tiles) {
        return 0;
    }
    for (t = 0; t < a->map.n_tiles; t++) {
        uint8_t ra, sa, rb, sb;
        uint8_t ca[256], cb[256];
        if (ns_map_tile_state(&a->map, t, &ra, &sa) != NS_OK ||
            ns_map_tile_state(&b->map, t, &rb, &sb) != NS_OK || ra != rb || sa != sb) {
            return 0;
        }
        if (sa) {
            if (ns_map_fine_cells(&a->map, t, ca) != NS_OK ||
                ns_map_fine_cells(&b->map, t, cb) != NS_OK || memcmp(ca, cb, 256) != 0) {
                return 0;
            }
        } else if (ns_map_coarse_view(&a->map, t, ca) != NS_OK ||
                   ns_map_coarse_view(&b->map, t, cb) != NS_OK || memcmp(ca, cb, 64) != 0) {
            return 0;
        }
    }
    return 1;
}
