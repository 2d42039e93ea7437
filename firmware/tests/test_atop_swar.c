/* The mapper's 4-cells-at-once classifier against the scalar rule, every byte value in every
 * position. It is static in ns_atop.c, so this test compiles that file in (and links the map
 * module, not ns_core, to keep one definition of each function). */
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_classify4_matches_scalar_rule),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
