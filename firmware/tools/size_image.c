/*
 * The static memory of one robot's firmware image, for tools/size_check.py: the node (map,
 * change masks, refinement, PDE state), the authenticated mode's state and the radio buffers,
 * held statically as port/esp_idf/ns_port_esp.c holds them, plus an entry point that reaches
 * every public core function so --gc-sections keeps what the robot runs. Linked, never run.
 */
#include "ns_auth.h"
#include "ns_node.h"

void ns_image_entry(void);

/* Radio buffers as port/esp_idf holds them: ESP-NOW v1 frames (250 B), a receive queue of 8. */
#define IMAGE_RADIO_MTU 250
#define IMAGE_RX_QUEUE 8

/* The authenticated mode's state (swarm key, roster, per-sender replay counters) and the
 * sealed-frame buffer: held too, so the figure is the robot's worst case. */
static ns_auth_config_t auth_cfg;
static ns_auth_replay_t auth_replay;
static uint8_t sealed[IMAGE_RADIO_MTU];

static ns_node_t node;
/* The map's per-tile arrays, static and sized by NS_CFG_MAX_TILES as on the robot. */
static uint64_t node_arena[NS_NODE_STATIC_ARENA_WORDS];
static uint8_t tx[IMAGE_RADIO_MTU];
static uint8_t rx_queue[IMAGE_RX_QUEUE][IMAGE_RADIO_MTU + 2];
static uint8_t *const rx = rx_queue[0];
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
        ns_node_init(&node, &cfg, node_arena, sizeof node_arena) != NS_OK) {
        return;
    }
    for (;;) {
        if (ns_node_tick(&node, now_ms, &pose, beams, 16, tx, sizeof tx, &len) != NS_OK) {
            sink = 1;
        }
        if (ns_node_on_packet(&node, rx, rx_len, now_ms) != NS_OK) {
            sink = 2;
        }
        if (ns_auth_seal(&auth_cfg, now_ms, tx, len, sealed, sizeof sealed, &len) != NS_OK ||
            ns_auth_on_packet(&node, &auth_cfg, &auth_replay, rx, rx_len, now_ms) != NS_OK) {
            sink = 3;
        }
        now_ms += 50u;
    }
}
