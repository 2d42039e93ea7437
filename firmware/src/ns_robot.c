/* The fused robot tick: netsim_protocol.robot.Robot.on_tick's work in C, in an order with the
 * same results (the controller runs before the node tick, so it reads the map as it stood at
 * the tick start, as Robot's classify() before node.on_tick gives it). */
#include "ns_robot.h"

#include "ns_internal.h"

/* One tick's neighbour lists: the table's output, then sensing's view and, once sensing is
 * done, the controller's view in the same bytes. */
static struct {
    ns_nbr_pos_t pos[NS_CFG_TFC_MAX_NEIGHBOURS];
    union {
        ns_neighbour_pos_t sense[NS_CFG_TFC_MAX_NEIGHBOURS];
        ns_tfc_point_t tfc[NS_CFG_TFC_MAX_NEIGHBOURS];
    } u;
} g_nbr;

size_t ns_robot_arena_bytes(uint16_t tiles_x, uint16_t tiles_y)
{
    return ns_tfc_arena_bytes(tiles_x, tiles_y);
}

ns_err_t ns_robot_init(ns_robot_t *robot, const ns_robot_config_t *cfg,
                       const ns_ekf_config_t *ekf_cfg, const ns_tfc_config_t *tfc_cfg,
                       ns_node_t *node, uint64_t *arena, size_t arena_bytes, int32_t x_q,
                       int32_t y_q, int32_t th_q, int32_t var_xy_q, int32_t var_th_q)
{
    ns_err_t err;
    size_t need;
    if (robot == NULL || cfg == NULL || ekf_cfg == NULL || tfc_cfg == NULL || node == NULL ||
        arena == NULL ||
        cfg->n_beams < 1u || cfg->n_beams > NS_CFG_MAX_BEAMS || cfg->max_range_mm < 1 ||
        cfg->max_range_mm > 32767 || cfg->envelope_cm < 0 || cfg->envelope_cm > 1000) {
        return NS_ERR_ARG;
    }
    /* The controller's arena must cover the node's map: refused here, not at the first tick. */
    need = ns_robot_arena_bytes(node->cfg.tiles_x, node->cfg.tiles_y);
    if (need == 0u || arena_bytes < need) {
        return NS_ERR_ARG;
    }
    ns_mem_zero(robot, sizeof *robot);
    ns_mem_copy(&robot->cfg, cfg, sizeof robot->cfg); /* no struct assignment: no memcpy */
    robot->node = node;
    err = ns_ekf_init(&robot->ekf, ekf_cfg, x_q, y_q, th_q, var_xy_q, var_th_q);
    if (err != NS_OK) {
        return err;
    }
    err = ns_tfc_init(&robot->tfc, tfc_cfg, arena, arena_bytes);
    if (err != NS_OK) {
        return err;
    }
    return ns_nbr_init(&robot->table, node->cfg.robot_id, cfg->nbr_max_age_ms);
}

ns_err_t ns_robot_tick(ns_robot_t *robot, uint32_t now_ms, int32_t d_left_q, int32_t d_right_q,
                       int32_t dtheta_crad_q, const int32_t *ranges_cm_q,
                       const int32_t *ranges_mm, const ns_tfc_real_t *ranges_m,
                       const uint8_t *hits, const int32_t *pose_override_q, uint8_t *out,
                       size_t cap, size_t *out_len, ns_tfc_real_t *v_m_s,
                       ns_tfc_real_t *omega_rad_s)
{
    ns_err_t err;
    size_t n;
    size_t n_nbr = 0;
    size_t k;
    int32_t heading = 0;
    ns_pose_t pose;
    ns_tfc_pose_t tpose;
    if (robot == NULL || robot->node == NULL || ranges_cm_q == NULL || ranges_mm == NULL ||
        ranges_m == NULL || hits == NULL || out == NULL || out_len == NULL || v_m_s == NULL ||
        omega_rad_s == NULL) {
        return NS_ERR_ARG;
    }
    if (cap < robot->node->cfg.budget_bytes) {
        return NS_ERR_SHORT; /* before anything changes */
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
    err = ns_nbr_positions(&robot->table, now_ms, g_nbr.pos, NS_CFG_TFC_MAX_NEIGHBOURS, &n_nbr);
    if (err != NS_OK) {
        return err;
    }
    for (k = 0; k < n_nbr; k++) {
        g_nbr.u.sense[k].x_cm = g_nbr.pos[k].x_cm;
        g_nbr.u.sense[k].y_cm = g_nbr.pos[k].y_cm;
    }
    robot->n_neighbours = n_nbr;
    err = ns_sense(robot->pose_q[0], robot->pose_q[1], robot->pose_q[2], ranges_mm, hits,
                   robot->cfg.sense_angles_crad_q, n, robot->cfg.max_range_mm, g_nbr.u.sense,
                   n_nbr, robot->cfg.envelope_cm, robot->beams, NS_CFG_MAX_BEAMS,
                   &robot->n_beams_out, robot->masked);
    if (err != NS_OK) {
        return err;
    }
    err = ns_heading_256(robot->pose_q[2], &heading);
    if (err != NS_OK) {
        return err;
    }
    /* The controller steers by the pose the robot maps with, in Q16.16 metres and radians:
     * cm and crad divided by 100, rounded once (Robot's _per100). */
    tpose.x_m = ns_fx_div_int(robot->pose_q[0], 100u);
    tpose.y_m = ns_fx_div_int(robot->pose_q[1], 100u);
    tpose.heading_rad = ns_fx_div_int(robot->pose_q[2], 100u);
    for (k = 0; k < n_nbr; k++) {
        /* Robot passes _per100(from_int(cm)): header centimetres fit int16. */
        g_nbr.u.tfc[k].x_m = ns_fx_div_int(ns_fx_from_int(g_nbr.pos[k].x_cm), 100u);
        g_nbr.u.tfc[k].y_m = ns_fx_div_int(ns_fx_from_int(g_nbr.pos[k].y_cm), 100u);
    }
    /* The settle phase: the node no longer maps, so the controller wanders (decision 0900). */
    robot->tfc.wander = (uint8_t)((robot->node->observing != 0u) ? 0u : 1u);
    err = ns_tfc_command(&robot->tfc, robot->node, robot->tick, &tpose, ranges_m, hits,
                         robot->cfg.tfc_angles_rad, n, g_nbr.u.tfc, n_nbr, &robot->v_m_s,
                         &robot->omega_rad_s);
    if (err != NS_OK) {
        return err;
    }
    if (robot->tick < robot->cfg.calibration_ticks) {
        robot->v_m_s = 0; /* holding still while the gyro bias is averaged */
        robot->omega_rad_s = 0;
    }
    /* The header carries int16 centimetres: clamp as Robot's _i16 does. */
    pose.x_cm = ns_fx_to_int_round(robot->pose_q[0]);
    pose.y_cm = ns_fx_to_int_round(robot->pose_q[1]);
    pose.x_cm = pose.x_cm > 32767 ? 32767 : (pose.x_cm < -32768 ? -32768 : pose.x_cm);
    pose.y_cm = pose.y_cm > 32767 ? 32767 : (pose.y_cm < -32768 ? -32768 : pose.y_cm);
    pose.heading = heading;
    ns_mem_copy(&robot->header_pose, &pose, sizeof pose);
    err = ns_node_tick(robot->node, now_ms, &pose, robot->beams, robot->n_beams_out, out, cap,
                       out_len);
    if (err != NS_OK) {
        return err;
    }
    robot->tick++;
    *v_m_s = robot->v_m_s;
    *omega_rad_s = robot->omega_rad_s;
    return NS_OK;
}

ns_err_t ns_robot_on_packet(ns_robot_t *robot, const uint8_t *buf, size_t len, uint32_t now_ms)
{
    ns_frame_check_t chk;
    if (robot == NULL || robot->node == NULL) {
        return NS_ERR_ARG;
    }
    ns_frame_check(buf, len, &chk); /* its verdict is chk.err */
    return ns_robot_on_checked(robot, &chk, now_ms);
}

/* An accepted frame: it decoded whole, so its header (decision 0101: sender, pose) is the
 * decoded one. */
static ns_err_t note_sender(ns_robot_t *robot, const ns_frame_check_t *chk, uint32_t now_ms)
{
    robot->frames_accepted++;
    return ns_nbr_note(&robot->table, chk->h.sender_id, chk->h.pose_x_cm, chk->h.pose_y_cm,
                       chk->h.pose_heading, now_ms);
}

ns_err_t ns_robot_on_checked(ns_robot_t *robot, const ns_frame_check_t *chk, uint32_t now_ms)
{
    ns_err_t err;
    if (robot == NULL || robot->node == NULL || chk == NULL) {
        return NS_ERR_ARG;
    }
    err = ns_node_on_checked(robot->node, chk);
    if (err != NS_OK) {
        return err;
    }
    return note_sender(robot, chk, now_ms);
}

#if NS_CFG_DECODED_RX
ns_err_t ns_robot_on_decoded(ns_robot_t *robot, const ns_frame_check_t *chk,
                             const ns_record_t *recs, size_t n_recs, uint32_t now_ms)
{
    ns_err_t err;
    if (robot == NULL || robot->node == NULL || chk == NULL) {
        return NS_ERR_ARG;
    }
    err = ns_node_on_decoded(robot->node, chk, recs, n_recs);
    if (err != NS_OK) {
        return err;
    }
    return note_sender(robot, chk, now_ms);
}
#endif

ns_err_t ns_robot_scratch_bytes(size_t *bytes)
{
    if (bytes == NULL) {
        return NS_ERR_ARG;
    }
    *bytes = sizeof g_nbr;
    return NS_OK;
}
