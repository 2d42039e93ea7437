/*
 * The static memory of one robot's firmware image, for tools/size_check.py: the node (map,
 * change masks, refinement, PDE state) and the radio buffers, held statically exactly as
 * port/esp_idf/ns_port_esp.c holds them, plus an entry point that reaches every public core
 * function so --gc-sections keeps what the robot runs. Linked, never executed.
 */
#include "ns_node.h"

void ns_image_entry(void);

static ns_node_t node;
static uint8_t tx[NS_CFG_MAX_FRAME_BYTES];
static uint8_t rx[NS_CFG_MAX_FRAME_BYTES];
static volatile size_t rx_len;
static ns_beam_t beams[NS_CFG_MAX_BEAMS];
static volatile uint32_t sink;

void ns_image_entry(void)
{
    ns_node_config_t cfg;
    ns_pose_t pose = {0, 0, 0};
    size_t len = 0;
    uint32_t now_ms = 0;
    if (ns_node_config_default(&cfg, 1, NS_CFG_MAP_TILES_X, NS_CFG_MAP_TILES_Y) != NS_OK ||
        ns_node_init(&node, &cfg) != NS_OK) {
        return;
    }
    for (;;) {
        if (ns_node_tick(&node, now_ms, &pose, beams, 16, tx, sizeof tx, &len) != NS_OK) {
            sink = 1;
        }
        if (ns_node_on_packet(&node, rx, rx_len, now_ms) != NS_OK) {
            sink = 2;
        }
        now_ms += 50u;
    }
}
