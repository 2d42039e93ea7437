/*
 * On-robot sensing, the C twin of protocol/sensing.py, bit for bit: one IR scan (whole mm
 * ranges, hit flags) and the Q16.16 pose estimate become ATOP beams in fine cells, masking
 * returns that land within envelope_cm of a neighbour's reported position; and the header
 * heading (1/256 turn) of a Q16.16 centiradian heading.
 */
#ifndef NS_SENSE_H
#define NS_SENSE_H

#include "ns_atop.h"
#include "ns_fixed.h"

/* Fine cell side in Q16.16 cm: sensing.FINE_CM_Q (1 cm at 2 cm cells, 2x refinement). */
#define NS_SENSE_FINE_CM_Q ((int32_t)65536)
/* How far behind the measured surface a kept return is mapped: sensing.HIT_DEPTH_CM_Q. */
#define NS_SENSE_HIT_DEPTH_CM_Q (NS_SENSE_FINE_CM_Q / 2)

/* A neighbour's position as heard in a packet header (whole cm). */
typedef struct {
    int32_t x_cm;
    int32_t y_cm;
} ns_neighbour_pos_t;

/*
 * Convert one scan into beams. Inputs (read only): pose (x_cm_q, y_cm_q, theta_crad_q),
 * ranges_mm[0 .. n-1] in 0 .. max_range_mm, hits[0 .. n-1] (0/1), angles_crad_q[0 .. n-1]
 * (netsim_protocol.sensing.beam_angles_crad_q), neighbours[0 .. n_neighbours-1] in id order (NULL
 * allowed when n_neighbours == 0). Outputs (caller-owned): beams[0 .. cap-1] with *n_out
 * written, masked[0 .. n-1] (1 where the return fell on a neighbour). n <= NS_CFG_MAX_BEAMS,
 * cap >= n. NS_ERR_ARG for NULL, max_range_mm outside 1 .. 32767, envelope_cm outside
 * 0 .. 1000 or a range outside 0 .. max_range_mm (outputs then unspecified); NS_ERR_SHORT
 * for cap < n.
 */
NS_CHECK_RESULT ns_err_t ns_sense(int32_t x_cm_q, int32_t y_cm_q, int32_t theta_crad_q,
                                  const int32_t *ranges_mm, const uint8_t *hits,
                                  const int32_t *angles_crad_q, size_t n, int32_t max_range_mm,
                                  const ns_neighbour_pos_t *neighbours, size_t n_neighbours,
                                  int32_t envelope_cm, ns_beam_t *beams, size_t cap,
                                  size_t *n_out, uint8_t *masked);

/* *heading receives the header heading 0 .. 255 of theta_crad_q. NS_ERR_ARG for NULL. */
NS_CHECK_RESULT ns_err_t ns_heading_256(int32_t theta_crad_q, int32_t *heading);

#endif /* NS_SENSE_H */
