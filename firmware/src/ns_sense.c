/* Sensing: protocol/sensing.py `sense` and `heading_256` in the same int operations. */
#include "ns_sense.h"

#define HUNDRED_Q ((int32_t)(100 * 65536))

_Static_assert((NS_SENSE_FINE_CM_Q & 0xFFFF) == 0 && NS_SENSE_FINE_CM_Q > 0,
               "the fine cell is a whole number of cm: its division is ns_fx_div_int");

/* a / b for a divisor that is a nonzero constant. */
static int32_t div_c(int32_t a, int32_t b)
{
    int32_t q = 0;
    if (ns_fx_div(a, b, &q) != NS_OK) {
        return 0; /* unreachable: b is a nonzero constant */
    }
    return q;
}

/* sensing._fine: the fine cell of a Q16.16 cm coordinate (floor). Dividing by the whole
 * number of cm is ns_fx_div_int (identical to ns_fx_div, without the 64-bit division). */
static int32_t fine_of(int32_t v_cm_q)
{
    return ns_fx_floor_int(ns_fx_div_int(v_cm_q, (uint32_t)(NS_SENSE_FINE_CM_Q >> 16)));
}

ns_err_t ns_sense(int32_t x_cm_q, int32_t y_cm_q, int32_t theta_crad_q, const int32_t *ranges_mm,
                  const uint8_t *hits, const int32_t *angles_crad_q, size_t n,
                  int32_t max_range_mm, const ns_neighbour_pos_t *neighbours,
                  size_t n_neighbours, int32_t envelope_cm, ns_beam_t *beams, size_t cap,
                  size_t *n_out, uint8_t *masked)
{
    int32_t x0;
    int32_t y0;
    int64_t env2;
    size_t k;
    size_t out = 0;
    if (n_out == NULL || n > NS_CFG_MAX_BEAMS ||
        (n > 0u && (ranges_mm == NULL || hits == NULL || angles_crad_q == NULL ||
                    beams == NULL || masked == NULL)) ||
        (n_neighbours > 0u && neighbours == NULL)) {
        return NS_ERR_ARG;
    }
    if (max_range_mm < 1 || max_range_mm > 32767 || envelope_cm < 0 || envelope_cm > 1000) {
        return NS_ERR_ARG;
    }
    if (cap < n) {
        return NS_ERR_SHORT;
    }
    x0 = fine_of(x_cm_q);
    y0 = fine_of(y_cm_q);
    env2 = (int64_t)envelope_cm * envelope_cm;
    for (k = 0; k < n; k++) {
        int32_t r_mm = ranges_mm[k];
        uint8_t hit = hits[k] ? 1u : 0u;
        int32_t phi;
        int32_t c;
        int32_t s;
        int32_t r_cm;
        int32_t ex;
        int32_t ey;
        uint8_t on_robot = 0;
        if (r_mm < 0 || r_mm > max_range_mm) {
            return NS_ERR_ARG;
        }
        if (!hit) {
            r_mm = max_range_mm;
        }
        phi = ns_fx_div_int(ns_fx_add(theta_crad_q, angles_crad_q[k]), 100u); /* radians */
        c = ns_fx_cos(phi);
        s = ns_fx_sin(phi);
        r_cm = ns_fx_div_int(ns_fx_from_int(r_mm), 10u);
        if (hit && n_neighbours > 0u) {
            /* Masking tests the measured point itself. */
            int64_t ex_cm;
            int64_t ey_cm;
            size_t j;
            ex = ns_fx_add(x_cm_q, ns_fx_mul(r_cm, c));
            ey = ns_fx_add(y_cm_q, ns_fx_mul(r_cm, s));
            ex_cm = ns_fx_to_int_round(ex);
            ey_cm = ns_fx_to_int_round(ey);
            for (j = 0; j < n_neighbours; j++) {
                int64_t dx = ex_cm - neighbours[j].x_cm;
                int64_t dy = ey_cm - neighbours[j].y_cm;
                if (dx * dx + dy * dy <= env2) {
                    on_robot = 1;
                    break;
                }
            }
        }
        masked[k] = on_robot;
        if (on_robot) {
            /* A robot, not a wall: keep the free space in front of it, or nothing. */
            int32_t keep_cm = ns_fx_sub(r_cm, ns_fx_from_int(envelope_cm));
            if (keep_cm < NS_SENSE_FINE_CM_Q) {
                continue;
            }
            ex = ns_fx_add(x_cm_q, ns_fx_mul(keep_cm, c));
            ey = ns_fx_add(y_cm_q, ns_fx_mul(keep_cm, s));
            hit = 0;
        } else {
            /* A kept hit is mapped half a fine cell inside the obstacle (sensing.py). */
            int32_t along_cm = hit ? ns_fx_add(r_cm, NS_SENSE_HIT_DEPTH_CM_Q) : r_cm;
            ex = ns_fx_add(x_cm_q, ns_fx_mul(along_cm, c));
            ey = ns_fx_add(y_cm_q, ns_fx_mul(along_cm, s));
        }
        beams[out].x0 = x0;
        beams[out].y0 = y0;
        beams[out].x1 = fine_of(ex);
        beams[out].y1 = fine_of(ey);
        beams[out].hit = hit;
        out++;
    }
    *n_out = out;
    return NS_OK;
}

ns_err_t ns_heading_256(int32_t theta_crad_q, int32_t *heading)
{
    int32_t turn;
    int32_t v;
    if (heading == NULL) {
        return NS_ERR_ARG;
    }
    turn = ns_fx_mul(div_c(theta_crad_q, ns_fx_mul(NS_FX_TWO_PI, HUNDRED_Q)),
                     ns_fx_from_int(256));
    v = ns_fx_to_int_round(turn) % 256;
    *heading = v < 0 ? v + 256 : v; /* Python's % floors */
    return NS_OK;
}
