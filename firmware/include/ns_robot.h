/*
 * One robot's fused on-board tick, the C twin of netsim.robot.RobotAgent after the sensor
 * read: BA-EKF step against the robot's own map -> sensing (neighbour masking) -> node tick
 * (ATOP/PDE, the frame to send); and the receive path: node merge, then the accepted frame's
 * header pose for the neighbour table.
 *
 * The neighbour table and the controller (TFC) are not in this module yet: until the C TFC
 * (ns_tfc.h) is available the caller keeps the table and passes the fresh neighbour
 * positions in, and computes the (v, omega) command itself.
 *
 * Everything is in the caller-owned ns_robot_t and the node it points to (both static on the
 * robot, one per robot in the simulator); nothing is allocated, no floats.
 */
#ifndef NS_ROBOT_H
#define NS_ROBOT_H

#include "ns_ekf.h"
#include "ns_node.h"
#include "ns_sense.h"

typedef struct {
    uint16_t n_beams;                           /* 1 .. NS_CFG_MAX_BEAMS */
    int32_t ekf_angles_crad_q[NS_CFG_MAX_BEAMS];   /* beam directions for the EKF */
    int32_t sense_angles_crad_q[NS_CFG_MAX_BEAMS]; /* beam_angles_crad_q, for sensing */
    int32_t max_range_mm;                       /* 1 .. 32767 */
    int32_t envelope_cm;                        /* 0 .. 1000 */
} ns_robot_config_t;

typedef struct {
    ns_robot_config_t cfg;
    ns_ekf_t ekf;
    ns_node_t *node; /* caller-owned and initialised (ns_node_init); the robot maps into it */
    /* What the last tick mapped, for observers: beams, per input beam the masking, the pose
     * sensing used (Q16.16) and the header pose sent. */
    ns_beam_t beams[NS_CFG_MAX_BEAMS];
    size_t n_beams_out;
    uint8_t masked[NS_CFG_MAX_BEAMS];
    int32_t pose_q[3];
    ns_pose_t header_pose;
    uint32_t ekf_applied; /* updates the last EKF step applied */
} ns_robot_t;

/*
 * Reset *robot (caller-owned): the EKF from *ekf_cfg at (x_q, y_q, th_q) with variances
 * (var_xy_q, var_th_q) (see ns_ekf_init), the beam layout from *cfg (both copied), and the
 * node: *node (caller-owned, already initialised by ns_node_init, kept alive as long as the
 * robot is used; the robot's ticks and merges go to it). NS_ERR_RANGE for NULL or any field
 * out of range.
 */
NS_CHECK_RESULT ns_err_t ns_robot_init(ns_robot_t *robot, const ns_robot_config_t *cfg,
                                       const ns_ekf_config_t *ekf_cfg, ns_node_t *node,
                                       int32_t x_q,
                                       int32_t y_q, int32_t th_q, int32_t var_xy_q,
                                       int32_t var_th_q);

/*
 * One 20 Hz tick after the sensor read. Inputs (read only): wheel travel d_left_q,
 * d_right_q (Q16.16 cm), gyro heading change dtheta_crad_q (Q16.16 crad, bias-corrected),
 * per beam (cfg.n_beams of each) the range as Q16.16 cm for the EKF and as whole mm
 * (0 .. max_range_mm) for the mapper, and the hit flags; the fresh neighbour positions in
 * id order (NULL when n_neighbours == 0); pose_override_q: NULL, or a Q16.16 pose (x_cm,
 * y_cm, theta_crad) that sensing and the header use instead of the estimate (the oracle of
 * studies; the EKF still runs). Output: exactly one frame into out[0 .. cap-1]
 * (caller-owned, cap >= the node's budget_bytes), *out_len its length; robot->beams,
 * masked, pose_q, header_pose, ekf_applied describe the tick.
 * Errors are those of ns_ekf_step, ns_sense and ns_node_tick (NS_ERR_RANGE for NULL or a
 * bad input, NS_ERR_SHORT for a small cap); after an error the tick is not complete and the
 * robot should be reset.
 */
NS_CHECK_RESULT ns_err_t ns_robot_tick(ns_robot_t *robot, uint32_t now_ms, int32_t d_left_q,
                                       int32_t d_right_q, int32_t dtheta_crad_q,
                                       const int32_t *ranges_cm_q, const int32_t *ranges_mm,
                                       const uint8_t *hits,
                                       const ns_neighbour_pos_t *neighbours,
                                       size_t n_neighbours, const int32_t *pose_override_q,
                                       uint8_t *out, size_t cap, size_t *out_len);

/*
 * A received frame buf[0 .. len-1] (read only, any bytes): ns_node_on_packet. When it is
 * accepted (NS_OK), *sender and *pose (all caller-owned) receive its header's sender id and
 * pose (x_cm, y_cm, heading), which the caller notes in its neighbour table; otherwise they
 * are untouched and the node's reason is returned. NS_ERR_RANGE for NULL robot or outputs.
 */
NS_CHECK_RESULT ns_err_t ns_robot_on_packet(ns_robot_t *robot, const uint8_t *buf, size_t len,
                                            uint32_t now_ms, uint8_t *sender, ns_pose_t *pose);

#endif /* NS_ROBOT_H */
