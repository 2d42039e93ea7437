/*
 * Host-only helpers for the Python binding (netsim._firmware): copy a node's lattice state
 * out in the layout protocol/grid.py uses, and decode one frame into flat arrays. Not part of
 * the firmware image.
 */
#ifndef NS_BINDING_H
#define NS_BINDING_H

#include "ns_node.h"
#include "ns_robot.h"

/*
 * Copy the state of node's map: coarse[0 .. n_tiles*64-1] the coarse view (down(fine) for
 * stored tiles), fine[0 .. refine_slots*256-1] the stored tiles' fine cells quadrant-major
 * (quadrant q at q*64, cell y*8+x), fine_tiles[0 .. refine_slots-1] their ids ascending,
 * *n_stored their count, refined[0 .. (n_tiles+7)/8-1] the R bitmap (bit t%8 of byte t/8).
 * All buffers are caller-owned; *_cap give their sizes and too small a buffer is NS_ERR_SHORT.
 */
NS_CHECK_RESULT ns_err_t ns_bind_export(const ns_node_t *node, uint8_t *coarse, size_t coarse_cap,
                               uint8_t *fine, size_t fine_cap, uint16_t *fine_tiles,
                               size_t fine_tiles_cap, uint32_t *n_stored, uint8_t *refined,
                               size_t refined_cap);

/*
 * Decode a frame whole. hdr receives the header; recs[0 .. cap-1] the records (records beyond
 * cap are still validated but not stored); *n the record count; digest[0 .. digest_cap-1] the
 * digest entries and *n_digest their count (likewise). Returns the decoder's reason.
 */
NS_CHECK_RESULT ns_err_t ns_bind_decode(const uint8_t *buf, size_t len, ns_header_t *hdr,
                               ns_record_t *recs, size_t cap, size_t *n,
                               ns_digest_entry_t *digest, size_t digest_cap, size_t *n_digest);

/* Frame encoder over flat arrays, for the vectors: recs[i].cells hold the 64-cell block,
 * recs[i].cover the cells to carry; digest[0 .. n_digest-1] the digest section (none when
 * n_digest is 0). */
NS_CHECK_RESULT ns_err_t ns_bind_encode(const ns_header_t *hdr, const ns_record_t *recs, size_t n,
                               const ns_digest_entry_t *digest, size_t n_digest,
                               uint8_t *out, size_t cap, size_t *len);

/*
 * The simulator's end of one frame (netsim.cstack.reception): the frame buf[0 .. len-1] was
 * heard by stations receivers[0 .. n_rx-1] with the medium's outcomes[0 .. n_rx-1] (0:
 * delivered). For each delivered receiver r, in that order, robots[r] takes the frame as
 * ns_robot_on_packet(robots[r], buf, len, now_ms) would (merge, rejection counts, neighbour
 * table, frames_accepted); a NULL robots[r] is a station that is not this batch's and is
 * skipped. The frame is decoded and checked once (ns_frame_check), and only when someone
 * receives it. A frame a robot refuses is that robot's count, not an error here. Returns
 * NS_ERR_ARG for NULL arrays (with a count > 0) or a receiver >= n_robots, checked before
 * anything changes; else NS_OK.
 */
NS_CHECK_RESULT ns_err_t ns_bind_deliver(ns_robot_t *const *robots, size_t n_robots,
                                         const uint8_t *buf, size_t len, uint32_t now_ms,
                                         const uint32_t *receivers, const uint8_t *outcomes,
                                         size_t n_rx);

/*
 * ns_node_take_changed then ns_node_coarse_views of the tiles taken, in one call: the ids into
 * tiles[0 .. *n-1] (ascending, at most cap) and their views into views[0 .. 64 * *n - 1].
 * The simulator's meters read what moved at every tick this way (decision 0910).
 */
NS_CHECK_RESULT ns_err_t ns_bind_take_views(ns_node_t *node, uint16_t *tiles, size_t cap,
                                            size_t *n, uint8_t *views);

/* What a robot's fused tick (ns_bind_tick) writes to and reads from, set up once per robot by
 * its agent: out[0 .. cap-1] the frame buffer; out_len the frame's length (written);
 * cmd_out[0], cmd_out[1] the command (v m/s, omega rad/s; written); odo_acc[0 .. 1] and
 * gyro_acc[0] the world's odometry and gyro accumulators of this robot (World.odometry/gyro;
 * NULL: none bound); cycles_delta (written) = the filter's cycles charged by the tick +
 * cycles_per_beam * the beams mapped + base_cycles (the agent's energy count). */
typedef struct {
    uint8_t *out;
    size_t cap;
    size_t out_len;
    double *cmd_out;
    double *odo_acc;
    double *gyro_acc;
    int64_t cycles_per_beam;
    int64_t base_cycles;
    int64_t cycles_delta;
} ns_bind_tick_io_t;

/*
 * The simulator's whole robot tick in one call (netsim.agents.firmware, decision 1010):
 * ns_robot_tick with the agent's float boundary done here, bit for bit as the Python glue
 * did it. The wheel travel d_left_m, d_right_m (m) and the gyro reading gyro_rad (rad,
 * calibrated) are converted as netsim_protocol.fixed.from_float(d * 100) and
 * from_float(gyro * 100) (|x| * 65536, + 0.5, truncation, ties away from zero, saturating;
 * -ffp-contract=off, so every operation rounds as Python's). With from_acc the motion is read
 * from io's accumulators instead: d_left_m = odo_acc[0], d_right_m = odo_acc[1], gyro_rad =
 * gyro_acc[0] - bias_rad_s * dt_s (GyroCalibration.correct), and the three are set to 0.0,
 * as the world's reads do. The ranges, hits and pose_override_q as ns_robot_tick. Afterwards
 * io's outputs are written and mask_out, when not NULL, receives the robot's n_beams mask
 * bytes. NS_ERR_ARG for a NaN input (nothing changed), a NULL robot, io or cmd_out, or
 * from_acc without accumulators; else ns_robot_tick's result.
 */
NS_CHECK_RESULT ns_err_t ns_bind_tick(ns_robot_t *robot, ns_bind_tick_io_t *io, uint32_t now_ms,
                                      double d_left_m, double d_right_m, double gyro_rad,
                                      int from_acc, double bias_rad_s, double dt_s,
                                      const int32_t *ranges_cm_q, const int32_t *ranges_mm,
                                      const int32_t *ranges_m, const uint8_t *hits,
                                      const int32_t *pose_override_q, uint8_t *mask_out);

/* out[k] = netsim_protocol.fixed.from_float(in[k]) for k < n, as ns_bind_tick converts (the
 * tests hold the two to the same ints). NS_ERR_ARG for a NaN (out unchanged from there on) or
 * NULL arrays with n > 0. */
NS_CHECK_RESULT ns_err_t ns_bind_q16(const double *in, size_t n, int32_t *out);

#endif /* NS_BINDING_H */
