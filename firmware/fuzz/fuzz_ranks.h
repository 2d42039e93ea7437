/* Shared by the fuzz targets that check "an accepted frame never lowers a tile's rank". */
#ifndef NS_FUZZ_RANKS_H
#define NS_FUZZ_RANKS_H

#include <stdint.h>
#include <stdlib.h>

#include "ns_map.h"

/* Every tile's rank of *m into out[0 .. n_tiles-1]; aborts (a finding) if one is refused. */
static void fuzz_ranks(const ns_map_t *m, uint16_t *out)
{
    uint32_t t;
    for (t = 0; t < m->n_tiles; t++) {
        if (ns_map_rank(m, t, &out[t]) != NS_OK) {
            abort();
        }
    }
}

#endif
