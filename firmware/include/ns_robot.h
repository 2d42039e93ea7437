/*
 * One robot's fused on-board tick, the C twin of netsim_protocol.robot.Robot after the sensor
 * read: BA-EKF step against the robot's own map -> sensing with neighbour masking -> TFC
 * command (ns_tfc.h, reading the map as it stands at the tick start) -> node tick (ATOP/PDE,
 * the frame to send); and the receive path: node merge, then, for an accepted frame, the
 * sender's header pose into the neighbour table (Robot.on_packet).
 *
 * The sensor boundary: the simulator's reading of one IR beam reaches the robot in the three
 * forms the Python stack consumes (Q16.16 cm for the EKF, whole mm for the mapper, Q16.16
 * metres, ns_tfc_real_t, for the controller), so that both stacks see identical numbers
 * (docs/decisions/0311-fused-robot-tick.md). The gyro start-up calibration is the caller's.
 *
 * Memory: everything per robot is in the caller-owned ns_robot_t, the controller's search
 * arena (ns_robot_arena_bytes(tiles_x, tiles_y), decision 0905) and the node it points to,
 * with the node's arena (all static on the robot, one per robot in the simulator, sized by
 * the run's map); the neighbour lists of one tick
 * are a static scratch in ns_robot.c shared by all robots (ticks must not run concurrently,
 * as ns_tfc's sort scratch). Nothing is allocated and nothing computes a float: the
 * controller is Q16.16 too (ns_tfc_real_t, decision 0890).
 */
#ifndef NS_ROBOT_H
#define NS_ROBOT_H

#include "ns_ekf.h"
#include "ns_nbr.h"
#include "ns_node.h"
#include "ns_sense.h"
#include "ns_tfc.h"

typedef struct {
    uint16_t n_beams;                              /* 1 .. NS_CFG_MAX_BEAMS */
    int32_t ekf_angles_crad_q[NS_CFG_MAX_BEAMS];   /* beam directions for the EKF */
    int32_t sense_angles_crad_q[NS_CFG_MAX_BEAMS]; /* beam_angles_crad_q, for sensing */
    ns_tfc_real_t tfc_angles_rad[NS_CFG_MAX_BEAMS]; /* for the controller, Q16.16 rad */
    int32_t max_range_mm;                          /* 1 .. 32767 */
    int32_t envelope_cm;                           /* 0 .. 1000 */
    uint32_t calibration_ticks; /* the command is (0, 0) while tick < this (holding still) */
    uint32_t nbr_max_age_ms;    /* neighbour entries older than this are ignored, 1 .. 10^9 */
} ns_robot_config_t;

typedef struct {
    ns_robot_config_t cfg;
    ns_ekf_t ekf;
    ns_tfc_t tfc;
    ns_nbr_table_t table;
    ns_node_t *node; /* caller-owned and initialised (ns_node_init); the robot maps into it */
    uint32_t tick;   /* ticks completed */
    /* What the last tick did, for observers: beams mapped, per input beam the masking, the
     * pose sensing used (Q16.16), the header pose sent, EKF updates applied, neighbours
     * heard, and the command. */
    ns_beam_t beams[NS_CFG_MAX_BEAMS];
    size_t n_beams_out;
    uint8_t masked[NS_CFG_MAX_BEAMS];
    int32_t pose_q[3];
    ns_pose_t header_pose;
    uint32_t ekf_applied;
    size_t n_neighbours;
    ns_tfc_real_t v_m_s;       /* Q16.16 */
    ns_tfc_real_t omega_rad_s; /* Q16.16 */
    uint32_t frames_accepted; /* received frames the node accepted (and the table noted) */
} ns_robot_t;

/* Bytes of the arena a robot on a tiles_x x tiles_y map needs (its controller's search
 * arrays, ns_tfc_arena_bytes: 24 B per tile); 0 for an empty map or one beyond
 * NS_CFG_MAX_TILES. A static robot uses NS_TFC_STATIC_ARENA_WORDS uint64_t words. */
size_t ns_robot_arena_bytes(uint16_t tiles_x, uint16_t tiles_y);

/*
 * Reset *robot (caller-owned): the EKF from *ekf_cfg at (x_q, y_q, th_q) with variances
 * (var_xy_q, var_th_q) (see ns_ekf_init), the controller from *tfc_cfg (ns_tfc_init) with its
 * search arrays in arena[0 .. arena_bytes-1] (caller-owned, kept alive, used by no other
 * robot; at least ns_robot_arena_bytes of the node's map), the neighbour table for
 * node->cfg.robot_id, the beam layout from *cfg (all copied), and the node: *node
 * (caller-owned, already initialised by ns_node_init, kept alive as long as the robot is
 * used; the robot's ticks and merges go to it). NS_ERR_ARG for NULL, a short arena or any
 * field out of range.
 */
NS_CHECK_RESULT ns_err_t ns_robot_init(ns_robot_t *robot, const ns_robot_config_t *cfg,
                                       const ns_ekf_config_t *ekf_cfg,
                                       const ns_tfc_config_t *tfc_cfg, ns_node_t *node,
                                       uint64_t *arena, size_t arena_bytes, int32_t x_q,
                                       int32_t y_q, int32_t th_q, int32_t var_xy_q,
                                       int32_t var_th_q);

/*
 * One 20 Hz tick after the sensor read. Inputs (read only): wheel travel d_left_q,
 * d_right_q (Q16.16 cm), gyro heading change dtheta_crad_q (Q16.16 crad, bias-corrected),
 * per beam (cfg.n_beams of each) the range as Q16.16 cm (EKF), as whole mm in
 * 0 .. max_range_mm (mapper) and as Q16.16 metres (controller, fixed.from_float of the
 * reading), and the hit flags (0/1);
 * pose_override_q: NULL, or a Q16.16 pose (x_cm, y_cm, theta_crad) that sensing, the header
 * and the controller use instead of the estimate (the oracle of studies; the EKF still runs).
 * Outputs: exactly one frame into out[0 .. cap-1] (caller-owned, cap >= the node's
 * budget_bytes), *out_len its length, the command in *v_m_s and *omega_rad_s (Q16.16); the robot's
 * last-tick fields describe the tick.
 * Errors are those of ns_ekf_step, ns_sense, ns_tfc_command and ns_node_tick (NS_ERR_ARG
 * for NULL or a bad input, NS_ERR_SHORT for a small cap); after an error the tick is not
 * complete and the robot should be reset.
 */
NS_CHECK_RESULT ns_err_t ns_robot_tick(ns_robot_t *robot, uint32_t now_ms, int32_t d_left_q,
                                       int32_t d_right_q, int32_t dtheta_crad_q,
                                       const int32_t *ranges_cm_q, const int32_t *ranges_mm,
                                       const ns_tfc_real_t *ranges_m, const uint8_t *hits,
                                       const int32_t *pose_override_q, uint8_t *out, size_t cap,
                                       size_t *out_len, ns_tfc_real_t *v_m_s,
                                       ns_tfc_real_t *omega_rad_s);

/*
 * A received frame buf[0 .. len-1] (read only, any bytes): ns_node_on_packet; when it is
 * accepted (NS_OK) the header's sender and pose are noted in the neighbour table (a refused
 * frame plants no neighbour). Returns the node's reason; NS_ERR_ARG for a NULL robot.
 */
NS_CHECK_RESULT ns_err_t ns_robot_on_packet(ns_robot_t *robot, const uint8_t *buf, size_t len,
                                            uint32_t now_ms);

/*
 * ns_robot_on_packet for a frame whose codec checks ns_frame_check made (chk, from the same
 * bytes): the same results, without decoding the frame again. NS_ERR_ARG for NULL.
 */
NS_CHECK_RESULT ns_err_t ns_robot_on_checked(ns_robot_t *robot, const ns_frame_check_t *chk,
                                             uint32_t now_ms);

#if NS_CFG_DECODED_RX
/* ns_robot_on_checked over records decoded once (ns_node_on_decoded's rules; decision 1010). */
NS_CHECK_RESULT ns_err_t ns_robot_on_decoded(ns_robot_t *robot, const ns_frame_check_t *chk,
                                             const ns_record_t *recs, size_t n_recs,
                                             uint32_t now_ms);
#endif

/* Bytes of the static scratch inside ns_robot.c (for size reports). NS_ERR_ARG for NULL. */
NS_CHECK_RESULT ns_err_t ns_robot_scratch_bytes(size_t *bytes);

#endif /* NS_ROBOT_H */
