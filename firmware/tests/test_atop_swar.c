/* The mapper's static helpers against their scalar rules: the 4-cells-at-once classifier for
 * every byte value in every position, the carve tables for every cell value, and the step
 * count of the Bresenham line that cast() relies on. They are static in ns_atop.c, so this
 * test compiles that file in (and links the map module, not ns_core, to keep one definition
 * of each function). */
#include "ns_test_util.h"

#include "../src/ns_atop.c"

static void test_classify4_matches_scalar_rule(void **state)
{
    uint8_t v[4];
    unsigned pos, c, other, k;
    (void)state;
    for (pos = 0; pos < 4u; pos++) {
        for (c = 0; c < 256u; c++) {
            for (other = 0; other < 256u; other += 17u) {
                unsigned r;
                for (k = 0; k < 4u; k++) {
                    v[k] = (uint8_t)(k == pos ? c : (other * (k + 3u)) & 255u);
                }
                r = classify4(v);
                for (k = 0; k < 4u; k++) {
                    unsigned x = v[k];
                    unsigned occ = (x >> 4) >= NS_ATOP_OCCUPIED_MIN_OCC && (x >> 4) >= (x & 15u);
                    unsigned fr = x != 0u && !occ;
                    assert_int_equal((r >> k) & 1u, occ);
                    assert_int_equal((r >> (4u + k)) & 1u, fr);
                }
            }
        }
    }
}

/* carve_plain / carve_protect[v]: the free evidence carve_cell() adds to v (low nibble) and,
 * in bit 4, whether the cell's class changes; nothing else. */
static void test_carve_tables_match_carve_cell(void **state)
{
    unsigned p;
    unsigned v;
    (void)state;
    for (p = 0; p < 2u; p++) {
        const uint8_t *table = p ? carve_protect : carve_plain;
        for (v = 0; v < 256u; v++) {
            uint8_t nv = carve_cell((uint8_t)v, (int)p);
            unsigned changes = nsi_cell_class(nv) != nsi_cell_class((uint8_t)v);
            assert_int_equal(table[v] & 0x0Fu, (unsigned)nv - v);
            assert_int_equal((table[v] >> 4) & 1u, changes);
            assert_int_equal(table[v] >> 5, 0u);
        }
    }
}

/* cast() counts max(|dx|, |dy|) steps instead of stopping when both coordinates reach the
 * end: the stopping rule of the reference loop (protocol/atop.py line()) gives the same
 * count, in every octant. */
static void test_line_has_max_axis_steps(void **state)
{
    int32_t ex;
    int32_t ey;
    (void)state;
    for (ex = -120; ex <= 120; ex++) {
        for (ey = -120; ey <= 120; ey++) {
            int32_t dx = ex < 0 ? -ex : ex;
            int32_t dy = -(ey < 0 ? -ey : ey);
            int32_t sx = ex > 0 ? 1 : -1;
            int32_t sy = ey > 0 ? 1 : -1;
            int32_t err = dx + dy;
            int32_t x = 0;
            int32_t y = 0;
            int32_t steps = 0;
            while (!(x == ex && y == ey)) {
                int32_t e2 = 2 * err;
                if (e2 >= dy) {
                    err += dy;
                    x += sx;
                }
                if (e2 <= dx) {
                    err += dx;
                    y += sy;
                }
                steps++;
                assert_true(steps <= 120);
            }
            assert_int_equal(steps, dx > -dy ? dx : -dy);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_classify4_matches_scalar_rule),
        cmocka_unit_test(test_carve_tables_match_carve_cell),
        cmocka_unit_test(test_line_has_max_axis_steps),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
