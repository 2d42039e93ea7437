/* The fused robot tick: netsim.robot.RobotAgent.on_tick's order of work, in C. */
#include "ns_robot.h"

#include "ns_internal.h"

ns_err_t ns_robot_init(ns_robot_t *robot, const ns_robot_config_t *cfg,
                       const ns_ekf_config_t *ekf_cfg, ns_node_t *node,
                       int32_t x_q, int32_t y_q, int32_t th_q, int32_t var_xy_q,
                       int32_t var_th_q)
{
    if (robot == NULL || cfg == NULL || ekf_cfg == NULL || node == NULL ||
        cfg->n_beams < 1u || cfg->n_beams > NS_CFG_MAX_BEAMS || cfg->max_range_mm < 1 ||
        cfg->max_range_mm > 32767 || cfg->envelope_cm < 0 || cfg->envelope_cm > 1000) {
        return NS_ERR_RANGE;
    }
    ns_mem_zero(robot, sizeof *robot);
    robot->cfg = *cfg;
    robot->node = node;
    return ns_ekf_init(&robot->ekf, ekf_cfg, x_q, y_q, th_q, var_xy_q, var_th_q);
}

ns_err_t ns_robot_tick(ns_robot_t *robot, uint32_t now_ms, int32_t d_left_q, int32_t d_right_q,
                       int32_t dtheta_crad_q, const int32_t *ranges_cm_q,
                       const int32_t *ranges_mm, const uint8_t *hits,
                       const ns_neighbour_pos_t *neighbours, size_t n_neighbours,
                       const int32_t *pose_override_q, uint8_t *out, size_t cap,
                       size_t *out_len)
{
    ns_err_t err;
    size_t n;
    int32_t heading = 0;
    ns_pose_t pose;
    if (robot == NULL || robot->node == NULL || ranges_cm_q == NULL || ranges_mm == NULL || hits == NULL ||
        out == NULL || out_len == NULL || (n_neighbours > 0u && neighbours == NULL)) {
        return NS_ERR_RANGE;
    }
    n = robot->cfg.n_beams;
    /* The estimator reads the merged map as it stands (merges since the last tick in). */
    err = ns_ekf_step(&robot->ekf, d_left_q, d_right_q, dtheta_crad_q, ranges_cm_q, hits,
                      robot->cfg.ekf_angles_crad_q, n, &robot->node->map, &robot->ekf_applied);
    if (err != NS_OK) {
        return err;
    }
    if (pose_override_q != NULL) {
        robot->pose_q[0] = pose_override_q[0];
        robot->pose_q[1] = pose_override_q[1];
        robot->pose_q[2] = pose_override_q[2];
    } else {
        robot->pose_q[0] = robot->ekf.x_q;
        robot->pose_q[1] = robot->ekf.y_q;
        robot->pose_q[2] = robot->ekf.th_q;
    }
    err = ns_sense(robot->pose_q[0], robot->pose_q[1], robot->pose_q[2], ranges_mm, hits,
                   robot->cfg.sense_angles_crad_q, n, robot->cfg.max_range_mm, neighbours,
                   n_neighbours, robot->cfg.envelope_cm, robot->beams, NS_CFG_MAX_BEAMS,
                   &robot->n_beams_out, robot->masked);
    if (err != NS_OK) {
        return err;
    }
    err = ns_heading_256(robot->pose_q[2], &heading);
    if (err != NS_OK) {
        return err;
    }
    /* The header carries int16 centimetres: clamp as RobotAgent's _i16 does. */
    pose.x_cm = ns_fx_to_int_round(robot->pose_q[0]);
    pose.y_cm = ns_fx_to_int_round(robot->pose_q[1]);
    pose.x_cm = pose.x_cm > 32767 ? 32767 : (pose.x_cm < -32768 ? -32768 : pose.x_cm);
    pose.y_cm = pose.y_cm > 32767 ? 32767 : (pose.y_cm < -32768 ? -32768 : pose.y_cm);
    pose.heading = heading;
    robot->header_pose = pose;
    return ns_node_tick(robot->node, now_ms, &pose, robot->beams, robot->n_beams_out, out, cap,
                        out_len);
}

ns_err_t ns_robot_on_packet(ns_robot_t *robot, const uint8_t *buf, size_t len, uint32_t now_ms,
                            uint8_t *sender, ns_pose_t *pose)
{
    ns_err_t err;
    if (robot == NULL || robot->node == NULL || sender == NULL || pose == NULL) {
        return NS_ERR_RANGE;
    }
    err = ns_node_on_packet(robot->node, buf, len, now_ms);
    if (err != NS_OK) {
        return err;
    }
    /* Accepted: the frame decoded whole, so its header (little endian, decision 0101:
     * flags/version, sender, seq u16, x i16, y i16, heading u8, count u8) is valid. */
    *sender = buf[1];
    pose->x_cm = (int16_t)ns_get_u16(buf + 4);
    pose->y_cm = (int16_t)ns_get_u16(buf + 6);
    pose->heading = buf[8];
    return NS_OK;
}
