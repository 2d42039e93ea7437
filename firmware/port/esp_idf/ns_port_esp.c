/*
 * ESP-IDF port (ESP32-S3, IDF >= 5.0): ESP-NOW broadcast as the radio, an esp_timer at 20 Hz
 * waking one FreeRTOS task that owns the node. It cannot be compiled in this repository's CI
 * (no IDF there); it is kept thin so that everything it calls is the host-tested core.
 *
 * Threads: the ESP-NOW receive callback runs in the Wi-Fi task and only copies the frame into
 * a queue; the protocol task is the only one touching the node, so the core needs no locks.
 *
 * NOT DONE here (the robot issue): the IR beam driver, odometry/IMU, the BA-EKF pose and TFC.
 * ns_port_read_beams() and ns_port_read_pose() are weak placeholders returning no beams and
 * the origin; the robot firmware overrides them.
 */
#include <string.h>

#include "esp_event.h"
#include "esp_log.h"
#include "esp_mac.h"
#include "esp_netif.h"
#include "esp_now.h"
#include "esp_timer.h"
#include "esp_wifi.h"
#include "freertos/FreeRTOS.h"
#include "freertos/queue.h"
#include "freertos/task.h"
#include "nvs_flash.h"

#include "ns_node.h"

#define NS_PORT_TICK_US 50000 /* 20 Hz */
#define NS_PORT_RX_QUEUE 8
/* ESP-NOW v1 payload limit; v2 (IDF >= 5.4) allows 1470 but v1 receivers drop longer frames. */
#define NS_PORT_RADIO_MTU 250

static const char *TAG = "netsim";

typedef struct {
    uint16_t len;
    uint8_t data[NS_PORT_RADIO_MTU];
} ns_rx_frame_t;

static ns_node_t s_node; /* static, never on a stack */
/* The node's per-tile arrays (about 50 KB at the default 25 x 25 tiles), static as well. */
static uint64_t s_node_arena[NS_NODE_STATIC_ARENA_WORDS];
static uint8_t s_tx[NS_PORT_RADIO_MTU];
static ns_beam_t s_beams[NS_CFG_MAX_BEAMS];
static QueueHandle_t s_rx_queue;
static TaskHandle_t s_task;
static const uint8_t s_broadcast[ESP_NOW_ETH_ALEN] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};

/* Placeholders for the robot issue (see the header comment). */
__attribute__((weak)) size_t ns_port_read_beams(ns_beam_t *beams, size_t max)
{
    (void)beams;
    (void)max;
    return 0;
}

__attribute__((weak)) void ns_port_read_pose(ns_pose_t *pose)
{
    pose->x_cm = 0;
    pose->y_cm = 0;
    pose->heading = 0;
}

static uint32_t now_ms(void)
{
    return (uint32_t)(esp_timer_get_time() / 1000);
}

/* Wi-Fi task context: copy and hand over; frames longer than the MTU are dropped here. */
static void on_recv(const esp_now_recv_info_t *info, const uint8_t *data, int len)
{
    ns_rx_frame_t f;
    (void)info;
    if (data == NULL || len <= 0 || len > NS_PORT_RADIO_MTU) {
        return;
    }
    f.len = (uint16_t)len;
    memcpy(f.data, data, (size_t)len);
    (void)xQueueSend(s_rx_queue, &f, 0); /* full queue: drop, the refresh repairs it */
}

static void on_timer(void *arg)
{
    (void)arg;
    xTaskNotifyGive(s_task);
}

static void protocol_task(void *arg)
{
    ns_rx_frame_t f;
    (void)arg;
    for (;;) {
        ns_pose_t pose;
        size_t n_beams;
        size_t len = 0;
        ns_err_t err;
        (void)ulTaskNotifyTake(pdTRUE, portMAX_DELAY);
        while (xQueueReceive(s_rx_queue, &f, 0) == pdTRUE) {
            (void)ns_node_on_packet(&s_node, f.data, f.len, now_ms()); /* counted in node */
        }
        ns_port_read_pose(&pose);
        n_beams = ns_port_read_beams(s_beams, NS_CFG_MAX_BEAMS);
        err = ns_node_tick(&s_node, now_ms(), &pose, s_beams, n_beams, s_tx, sizeof s_tx, &len);
        if (err != NS_OK) {
            ESP_LOGW(TAG, "tick failed: %d", (int)err);
            continue;
        }
        if (esp_now_send(s_broadcast, s_tx, len) != ESP_OK) {
            ESP_LOGW(TAG, "esp_now_send failed");
        }
    }
}

void app_main(void)
{
    ns_node_config_t cfg;
    esp_now_peer_info_t peer;
    uint8_t mac[6];
    esp_timer_handle_t timer;
    const esp_timer_create_args_t targs = {.callback = on_timer, .name = "ns_tick"};
    wifi_init_config_t wcfg = WIFI_INIT_CONFIG_DEFAULT();

    ESP_ERROR_CHECK(nvs_flash_init());
    ESP_ERROR_CHECK(esp_event_loop_create_default());
    ESP_ERROR_CHECK(esp_netif_init());
    ESP_ERROR_CHECK(esp_wifi_init(&wcfg));
    ESP_ERROR_CHECK(esp_wifi_set_mode(WIFI_MODE_STA));
    ESP_ERROR_CHECK(esp_wifi_start());
    ESP_ERROR_CHECK(esp_now_init());
    ESP_ERROR_CHECK(esp_now_register_recv_cb(on_recv));
    memset(&peer, 0, sizeof peer);
    memcpy(peer.peer_addr, s_broadcast, ESP_NOW_ETH_ALEN);
    peer.ifidx = WIFI_IF_STA;
    ESP_ERROR_CHECK(esp_now_add_peer(&peer)); /* broadcast: unencrypted, unacknowledged */

    /* Robot id from the MAC (0..254; 255 is reserved on the wire). */
    ESP_ERROR_CHECK(esp_read_mac(mac, ESP_MAC_WIFI_STA));
    if (ns_node_config_default(&cfg, (uint8_t)(mac[5] % 255u), NS_CFG_MAP_TILES_X,
                               NS_CFG_MAP_TILES_Y) != NS_OK ||
        ns_node_init(&s_node, &cfg, s_node_arena, sizeof s_node_arena) != NS_OK) {
        ESP_LOGE(TAG, "node init failed");
        return;
    }
    s_rx_queue = xQueueCreate(NS_PORT_RX_QUEUE, sizeof(ns_rx_frame_t));
    xTaskCreate(protocol_task, "ns_proto", 4096, NULL, 5, &s_task);
    ESP_ERROR_CHECK(esp_timer_create(&targs, &timer));
    ESP_ERROR_CHECK(esp_timer_start_periodic(timer, NS_PORT_TICK_US));
    ESP_LOGI(TAG, "robot %u, node %u bytes", (unsigned)cfg.robot_id, (unsigned)sizeof s_node);
}
