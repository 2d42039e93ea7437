/*
 * ESP-IDF port (ESP32-S3, IDF >= 5.0; the API is ns_port_esp.h). What the protocol task does
 * per tick is port/common/ns_port_robot.c, host-tested; this file only wires it to esp_timer,
 * ESP-NOW, NVS and FreeRTOS. CI compiles it (and example/) against the stand-in headers of
 * standin/ (ESP-IDF v5.2.3's prototypes, decision 0895) with -Wall -Wextra -Werror, and links
 * its static buffers into the Xtensa size image (decision 0896).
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
#include "nvs.h"
#include "nvs_flash.h"

#include "ns_port_esp.h"

/* Where the boot epoch lives (docs/auth.md: incremented and committed once per boot). */
#define NS_PORT_NVS_NAMESPACE "netsim"
#define NS_PORT_NVS_EPOCH_KEY "boot_epoch"

static const char *TAG = "netsim";

typedef struct {
    uint16_t len;
    uint8_t data[NS_PORT_RADIO_MTU];
} ns_rx_frame_t;

/* Static, never on a stack: the node (map, digest state, PDE) and the robot (EKF, controller,
 * neighbour table, replay state, frame buffers) are the bulk of the RAM (decision 0896). The
 * node's per-tile map arrays live in their own static arena (decision 0885). */
static ns_node_t s_node;
static uint64_t s_node_arena[NS_NODE_STATIC_ARENA_WORDS];
static ns_port_robot_t s_port;
static const ns_port_esp_config_t *s_cfg; /* the application's, kept alive */
static ns_port_sensors_t s_sensors;
static uint8_t s_tx[NS_PORT_RADIO_MTU];
/* The task's copy of a queued frame, and the receive callback's staging copy: only the Wi-Fi
 * task calls the callback, one frame at a time, so one staging buffer is enough. */
static ns_rx_frame_t s_rx;
static ns_rx_frame_t s_rx_stage;
static uint8_t s_rx_storage[NS_PORT_RX_QUEUE * sizeof(ns_rx_frame_t)];
static StaticQueue_t s_rx_queue_cb;
static QueueHandle_t s_rx_queue;
static StackType_t s_task_stack[NS_PORT_TASK_STACK_BYTES];
static StaticTask_t s_task_tcb;
static TaskHandle_t s_task;
static esp_timer_handle_t s_timer;
static ns_port_esp_stats_t s_stats;
static uint8_t s_halted; /* a tick failed: the robot holds still (ns_robot_tick's contract) */
static const uint8_t s_broadcast[ESP_NOW_ETH_ALEN] = {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};

static uint32_t now_ms(void)
{
    /* u32 ms wraps after 49 days, as the core expects (ns_node.h). */
    return (uint32_t)(esp_timer_get_time() / 1000);
}

/* The protocol task's two wake-up reasons, as notification bits: frames are merged when
 * they arrive (as the simulator delivers them), the tick runs on the timer. */
#define NS_PORT_WAKE_RX 0x1u
#define NS_PORT_WAKE_TICK 0x2u

/* Wi-Fi task: copy and hand over, never block; frames longer than the MTU are dropped here. */
static void on_recv(const esp_now_recv_info_t *info, const uint8_t *data, int len)
{
    (void)info;
    if (data == NULL || len <= 0 || len > (int)NS_PORT_RADIO_MTU) {
        s_stats.rx_dropped++;
        return;
    }
    s_rx_stage.len = (uint16_t)len;
    memcpy(s_rx_stage.data, data, (size_t)len);
    if (xQueueSend(s_rx_queue, &s_rx_stage, 0) != pdTRUE) {
        s_stats.rx_dropped++; /* full while a tick ran: the refresh repairs it */
        return;
    }
    (void)xTaskNotify(s_task, NS_PORT_WAKE_RX, eSetBits);
}

/* esp_timer task (ESP_TIMER_TASK dispatch): wake the protocol task, nothing else. */
static void on_timer(void *arg)
{
    (void)arg;
    (void)xTaskNotify(s_task, NS_PORT_WAKE_TICK, eSetBits);
}

static void drain_rx(void)
{
    while (xQueueReceive(s_rx_queue, &s_rx, 0) == pdTRUE) {
        if (ns_port_receive(&s_port, s_rx.data, s_rx.len, now_ms()) != NS_OK) {
            s_stats.rx_refused++; /* by reason in node.rejected / port.auth_rejected */
        }
    }
}

static void run_tick(void)
{
    size_t len = 0;
    ns_tfc_real_t v = 0;
    ns_tfc_real_t w = 0;
    ns_err_t err;
    UBaseType_t free_bytes;
    int64_t start_us = esp_timer_get_time();
    uint32_t took_us;
    uint32_t t = (uint32_t)(start_us / 1000);
    if (s_cfg->read_sensors(s_cfg->user, t, &s_sensors) != ESP_OK) {
        s_stats.sensor_failures++;
        s_cfg->drive(s_cfg->user, 0, 0);
        return;
    }
    err = ns_port_tick(&s_port, t, &s_sensors, s_tx, sizeof s_tx, &len, &v, &w);
    if (err != NS_OK) {
        /* Only a driver's bad input gets here (NS_ERR_ARG): stop, keep merging. */
        ESP_LOGE(TAG, "tick %u failed: %d; holding still", (unsigned)s_stats.ticks, (int)err);
        s_halted = 1;
        s_cfg->drive(s_cfg->user, 0, 0);
        return;
    }
    s_stats.ticks++;
    s_cfg->drive(s_cfg->user, v, w);
    if (len > 0 && esp_now_send(s_broadcast, s_tx, len) != ESP_OK) {
        s_stats.send_failures++;
    }
    took_us = (uint32_t)(esp_timer_get_time() - start_us);
    if (took_us > s_stats.tick_us_max) {
        s_stats.tick_us_max = took_us;
    }
    if (took_us > NS_PORT_TICK_US) {
        s_stats.overruns++; /* the next period's wake-up was merged into this one */
    }
    free_bytes = uxTaskGetStackHighWaterMark(NULL);
    if (s_stats.stack_free_min == 0 || free_bytes < s_stats.stack_free_min) {
        s_stats.stack_free_min = (uint32_t)free_bytes;
        ESP_LOGI(TAG, "stack high-water: %u of %u bytes free", (unsigned)free_bytes,
                 (unsigned)NS_PORT_TASK_STACK_BYTES);
    }
}

static void protocol_task(void *arg)
{
    (void)arg;
    for (;;) {
        uint32_t wake = 0;
        (void)xTaskNotifyWait(0, UINT32_MAX, &wake, portMAX_DELAY);
        /* Frames first: a frame that arrived before the tick is merged before it. */
        drain_rx();
        if ((wake & NS_PORT_WAKE_TICK) != 0u && !s_halted) {
            run_tick();
        }
    }
}

/* This boot's epoch: read, increment, commit (docs/auth.md); NS_PORT_NO_EPOCH on failure. */
static uint32_t boot_epoch(void)
{
    nvs_handle_t h;
    uint32_t stored = 0;
    uint32_t next = NS_PORT_NO_EPOCH;
    esp_err_t e = nvs_open(NS_PORT_NVS_NAMESPACE, NVS_READWRITE, &h);
    if (e != ESP_OK) {
        ESP_LOGE(TAG, "nvs_open: %s", esp_err_to_name(e));
        return NS_PORT_NO_EPOCH;
    }
    e = nvs_get_u32(h, NS_PORT_NVS_EPOCH_KEY, &stored);
    if (e != ESP_OK && e != ESP_ERR_NVS_NOT_FOUND) {
        ESP_LOGE(TAG, "reading the boot epoch: %s", esp_err_to_name(e));
    } else if (ns_port_epoch_next(stored, e == ESP_OK, &next) != NS_OK) {
        ESP_LOGE(TAG, "boot epochs used up (%u): re-key the swarm", (unsigned)stored);
        next = NS_PORT_NO_EPOCH;
    } else if ((e = nvs_set_u32(h, NS_PORT_NVS_EPOCH_KEY, next)) != ESP_OK ||
               (e = nvs_commit(h)) != ESP_OK) {
        ESP_LOGE(TAG, "storing the boot epoch: %s", esp_err_to_name(e));
        next = NS_PORT_NO_EPOCH;
    }
    nvs_close(h);
    return next;
}

#define PORT_TRY(call)                                                                     \
    do {                                                                                   \
        esp_err_t try_rc_ = (call);                                                        \
        if (try_rc_ != ESP_OK) {                                                           \
            ESP_LOGE(TAG, "%s: %s", #call, esp_err_to_name(try_rc_));                      \
            return try_rc_;                                                                \
        }                                                                                  \
    } while (0)

esp_err_t ns_port_esp_start(const ns_port_esp_config_t *cfg)
{
    ns_node_config_t ncfg;
    esp_now_peer_info_t peer;
    uint8_t mac[6];
    uint32_t epoch = NS_PORT_NO_EPOCH;
    int nvs_ok;
    esp_err_t e;
    ns_err_t err;
    const esp_timer_create_args_t targs = {
        .callback = on_timer, .arg = NULL, .dispatch_method = ESP_TIMER_TASK, .name = "ns_tick",
        .skip_unhandled_events = false};
    wifi_init_config_t wcfg = WIFI_INIT_CONFIG_DEFAULT();

    if (cfg == NULL || cfg->read_sensors == NULL || cfg->drive == NULL) {
        return ESP_ERR_INVALID_ARG;
    }
    if (s_task != NULL) {
        return ESP_ERR_INVALID_STATE;
    }
    s_cfg = cfg;

    /* NVS: a partition that needs erasing is erased only in plain mode; with auth an erase
     * would reset the epoch and make every receiver drop our frames as replays, so the robot
     * then runs without sending (and Wi-Fi without its NVS calibration store). */
    e = nvs_flash_init();
    if ((e == ESP_ERR_NVS_NO_FREE_PAGES || e == ESP_ERR_NVS_NEW_VERSION_FOUND) &&
        cfg->auth == NULL) {
        PORT_TRY(nvs_flash_erase());
        e = nvs_flash_init();
    }
    nvs_ok = e == ESP_OK;
    if (!nvs_ok) {
        ESP_LOGE(TAG, "nvs_flash_init: %s", esp_err_to_name(e));
        wcfg.nvs_enable = 0;
    }
    if (cfg->auth != NULL && nvs_ok) {
        epoch = boot_epoch();
    }
    if (cfg->auth != NULL && epoch == NS_PORT_NO_EPOCH) {
        ESP_LOGE(TAG, "no boot epoch: authenticated frames are withheld");
    }

    PORT_TRY(esp_netif_init());
    PORT_TRY(esp_event_loop_create_default());
    PORT_TRY(esp_wifi_init(&wcfg));
    PORT_TRY(esp_wifi_set_storage(WIFI_STORAGE_RAM));
    PORT_TRY(esp_wifi_set_mode(WIFI_MODE_STA));
    PORT_TRY(esp_wifi_start());
    PORT_TRY(esp_now_init());
    memset(&peer, 0, sizeof peer);
    memcpy(peer.peer_addr, s_broadcast, ESP_NOW_ETH_ALEN);
    peer.ifidx = WIFI_IF_STA;
    PORT_TRY(esp_now_add_peer(&peer)); /* broadcast: unencrypted, unacknowledged */

    /* Robot id from the MAC's low 16 bits (0..65534; 65535 is reserved on the wire). */
    PORT_TRY(esp_read_mac(mac, ESP_MAC_WIFI_STA));
    err = ns_node_config_default(&ncfg, (uint16_t)((((uint32_t)mac[4] << 8) | mac[5]) % 65535u),
                                 NS_CFG_MAP_TILES_X, NS_CFG_MAP_TILES_Y);
    if (err == NS_OK) {
        err = ns_node_init(&s_node, &ncfg, s_node_arena, sizeof s_node_arena);
    }
    if (err == NS_OK) {
        err = ns_port_robot_init(&s_port, &s_node, &cfg->robot, &cfg->ekf, &cfg->tfc,
                                 s_cfg->auth, epoch, s_cfg->x_q, s_cfg->y_q, s_cfg->th_q,
                                 s_cfg->var_xy_q, s_cfg->var_th_q);
    }
    if (err != NS_OK) {
        ESP_LOGE(TAG, "robot init refused the configuration: %d", (int)err);
        return ESP_ERR_INVALID_ARG;
    }

    s_rx_queue = xQueueCreateStatic(NS_PORT_RX_QUEUE, sizeof(ns_rx_frame_t), s_rx_storage,
                                    &s_rx_queue_cb);
    s_task = xTaskCreateStaticPinnedToCore(protocol_task, "ns_proto", NS_PORT_TASK_STACK_BYTES,
                                           NULL, NS_PORT_TASK_PRIORITY, s_task_stack,
                                           &s_task_tcb, NS_PORT_TASK_CORE);
    if (s_rx_queue == NULL || s_task == NULL) {
        return ESP_FAIL;
    }
    /* The callback needs the queue; register it only now. */
    PORT_TRY(esp_now_register_recv_cb(on_recv));
    PORT_TRY(esp_timer_create(&targs, &s_timer));
    PORT_TRY(esp_timer_start_periodic(s_timer, NS_PORT_TICK_US));
    ESP_LOGI(TAG, "robot %u: node %u B, robot %u B, auth %s, epoch %ld",
             (unsigned)ncfg.robot_id, (unsigned)sizeof s_node, (unsigned)sizeof s_port,
             cfg->auth != NULL ? "on" : "off", epoch == NS_PORT_NO_EPOCH ? -1L : (long)epoch);
    return ESP_OK;
}

void ns_port_esp_stats(ns_port_esp_stats_t *out)
{
    if (out != NULL) {
        memcpy(out, &s_stats, sizeof *out);
    }
}
