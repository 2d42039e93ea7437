#include "ns_node.h"

#include "ns_internal.h"
#include "ns_merge.h"

ns_err_t ns_node_config_default(ns_node_config_t *cfg, uint16_t robot_id, uint16_t tiles_x,
                                uint16_t tiles_y)
{
    if (cfg == NULL) {
        return NS_ERR_ARG;
    }
    cfg->robot_id = robot_id;
    cfg->tiles_x = tiles_x;
    cfg->tiles_y = tiles_y;
    cfg->budget_bytes = NS_CFG_BUDGET_DEFAULT_BYTES;
    cfg->mapper = NS_MAPPER_ATOP;
    cfg->refresh_every_ticks = NS_LIMITS_REFRESH_EVERY_TICKS;
    return NS_OK;
}

ns_err_t ns_node_init(ns_node_t *node, const ns_node_config_t *cfg)
{
    ns_err_t err;
    if (node == NULL || cfg == NULL || cfg->robot_id == NS_SENDER_ID_RESERVED ||
        cfg->budget_bytes < NS_LIMITS_BUDGET_MIN_BYTES ||
        cfg->budget_bytes > NS_CFG_MAX_FRAME_BYTES ||
        (cfg->mapper != NS_MAPPER_ATOP && cfg->mapper != NS_MAPPER_BRESENHAM) ||
        cfg->tiles_x == 0u || cfg->tiles_y == 0u || cfg->refresh_every_ticks == 0u ||
        (uint32_t)cfg->tiles_x * cfg->tiles_y > NS_CFG_MAX_TILES) {
        return NS_ERR_ARG;
    }
    ns_mem_copy(&node->cfg, cfg, sizeof node->cfg);
    node->tick_index = 0;
    node->seq = 0;
    ns_mem_zero(node->rejected, sizeof node->rejected);
    err = ns_pde_init(&node->pde);
    if (err == NS_OK) {
        err = ns_mapper_init(&node->mapper);
    }
    if (err == NS_OK) {
        err = ns_map_init(&node->map, cfg->tiles_x, cfg->tiles_y);
    }
    return err;
}

ns_err_t ns_node_tick(ns_node_t *node, uint32_t now_ms, const ns_pose_t *pose,
                      const ns_beam_t *beams, size_t n_beams, uint8_t *out, size_t cap,
                      size_t *out_len)
{
    ns_header_t hdr;
    ns_err_t err;
    (void)now_ms;
    if (node == NULL || pose == NULL || out == NULL || out_len == NULL ||
        n_beams > NS_CFG_MAX_BEAMS || (beams == NULL && n_beams > 0u) ||
        pose->x_cm < -32768 || pose->x_cm > 32767 || pose->y_cm < -32768 ||
        pose->y_cm > 32767 || pose->heading < 0 || pose->heading > 255) {
        return NS_ERR_ARG;
    }
    if (cap < node->cfg.budget_bytes) {
        return NS_ERR_SHORT;
    }
    node->map.now_tick = node->tick_index;
    err = ns_mapper_tick(&node->map, &node->mapper, (ns_mapper_kind_t)node->cfg.mapper, beams,
                         n_beams);
    if (err != NS_OK) {
        return err;
    }
    hdr.flags = 0;
    hdr.version = NS_PROTOCOL_VERSION;
    hdr.sender_id = node->cfg.robot_id;
    hdr.seq = node->seq;
    hdr.pose_x_cm = (int16_t)pose->x_cm;
    hdr.pose_y_cm = (int16_t)pose->y_cm;
    hdr.pose_heading = (uint8_t)pose->heading;
    hdr.record_count = 0;
    err = ns_pde_pack(&node->map, &node->pde, &hdr, node->tick_index,
                      node->cfg.refresh_every_ticks, node->cfg.budget_bytes, out, cap, out_len);
    if (err != NS_OK) {
        return err;
    }
    node->seq = (uint16_t)(node->seq + 1u);
    node->tick_index++;
    node->map.now_tick = node->tick_index;
    return NS_OK;
}

ns_err_t ns_node_on_packet(ns_node_t *node, const uint8_t *buf, size_t len, uint32_t now_ms)
{
    ns_err_t err;
    (void)now_ms;
    if (node == NULL) {
        return NS_ERR_ARG;
    }
    node->map.now_tick = node->tick_index;
    err = ns_merge_frame(&node->map, buf, len, NULL);
    /* A misuse (NS_ERR_ARG) is the caller's fault, not a frame rejected: not counted. */
    if (err != NS_OK && err != NS_ERR_ARG && -(int)err > 0 && -(int)err < NS_REJECT_SLOTS) {
        node->rejected[-(int)err]++;
    }
    return err;
}
