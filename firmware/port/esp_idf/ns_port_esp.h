/*
 * The ESP-IDF port's API (ESP32-S3, IDF >= 5.0): the application (it owns app_main; see
 * example/) fills an ns_port_esp_config_t with its sensor and drive hooks and the robot's
 * configuration, and calls ns_port_esp_start once. From then on a 20 Hz esp_timer wakes one
 * FreeRTOS task that reads the sensors through the hook, runs ns_port_tick (port/common: the fused ns_robot_tick, sealed when authenticated),
 * broadcasts the frame with esp_now_send and hands the command to the drive hook.
 *
 * Threads: the ESP-NOW receive callback runs in the Wi-Fi task and only copies the frame into
 * a FreeRTOS queue and notifies; the esp_timer callback (task dispatch) only notifies; the
 * protocol task merges queued frames as they arrive (ns_port_receive) and ticks on the timer.
 * It is the only one touching the robot and its node, so the core needs no locks. Both hooks
 * are called on the protocol task.
 *
 * Memory: everything is static (ns_port_esp.c): the node, the robot, the queue's storage and
 * control block, the task's stack and TCB; nothing is allocated after boot but what ESP-IDF's
 * own Wi-Fi and timer services allocate in ns_port_esp_start.
 */
#ifndef NS_PORT_ESP_H
#define NS_PORT_ESP_H

#include "esp_err.h"
#include "ns_port_robot.h"

/* 20 Hz: the tick period of the protocol (netsim's tick_s). */
#define NS_PORT_TICK_US 50000
/* Received frames waiting for the protocol task, which merges them as they arrive: the queue
 * fills only while a tick runs (20 neighbours at 20 Hz send 8 frames in 20 ms); a full queue
 * drops, counted (the refresh repairs it). tools/size_image.c holds as many. */
#ifndef NS_PORT_RX_QUEUE
#define NS_PORT_RX_QUEUE 8
#endif
/* The protocol task's stack in bytes (ESP-IDF counts bytes), checked at run time by the high
 * water mark the task logs. */
#ifndef NS_PORT_TASK_STACK_BYTES
#define NS_PORT_TASK_STACK_BYTES 6144
#endif
#ifndef NS_PORT_TASK_PRIORITY
#define NS_PORT_TASK_PRIORITY 5
#endif
/* The app core: ESP-IDF pins its Wi-Fi task to core 0. */
#ifndef NS_PORT_TASK_CORE
#define NS_PORT_TASK_CORE 1
#endif

typedef struct {
    /* One sensor read for this tick (cfg.robot.n_beams beams), on the protocol task. Not
     * ESP_OK: the tick is skipped (counted) and the robot is told to hold still. */
    esp_err_t (*read_sensors)(void *user, uint32_t now_ms, ns_port_sensors_t *out);
    /* The tick's command (m/s, rad/s), on the protocol task. */
    void (*drive)(void *user, ns_tfc_real_t v_m_s, ns_tfc_real_t omega_rad_s);
    void *user;
    ns_robot_config_t robot;
    ns_ekf_config_t ekf;
    ns_tfc_config_t tfc;
    /* Start pose (Q16.16 cm, crad) and its variances, as ns_robot_init. */
    int32_t x_q;
    int32_t y_q;
    int32_t th_q;
    int32_t var_xy_q;
    int32_t var_th_q;
    /* NULL: plain frames. Else the swarm key and roster (kept alive by the caller): frames are
     * sealed, and the boot epoch is read, incremented and committed in NVS first. */
    const ns_auth_config_t *auth;
} ns_port_esp_config_t;

/* What the task has counted since boot (read from any task: each is one aligned word). */
typedef struct {
    uint32_t ticks;
    uint32_t overruns;        /* ticks that ran longer than the 50 ms period */
    uint32_t tick_us_max;     /* the longest tick (sensor read to send), microseconds */
    uint32_t sensor_failures; /* read_sensors did not return ESP_OK */
    uint32_t rx_dropped;      /* frames the full queue or their length refused */
    uint32_t rx_refused;      /* queued frames the robot refused (malformed, replayed, ...) */
    uint32_t send_failures;   /* esp_now_send did not return ESP_OK */
    uint32_t stack_free_min;  /* the task stack's high-water mark, bytes never used */
} ns_port_esp_stats_t;

/*
 * Bring up NVS, Wi-Fi (station, no connection) and ESP-NOW with a broadcast peer, the node
 * (robot id from the station MAC, the NS_CFG_MAP_TILES_X x _Y map) and the robot from *cfg
 * (the application's, kept alive: the task reads its hooks; static in example/), then start the task and the timer. Returns ESP_OK, ESP_ERR_INVALID_ARG for a NULL
 * config or hook or a configuration the core refuses, ESP_ERR_INVALID_STATE when called twice,
 * or the first failing IDF call's error. With cfg->auth set and no epoch stored (NVS failed),
 * the robot maps and merges but sends nothing (docs/auth.md).
 */
esp_err_t ns_port_esp_start(const ns_port_esp_config_t *cfg);

/* A copy of the counters. */
void ns_port_esp_stats(ns_port_esp_stats_t *out);

#endif /* NS_PORT_ESP_H */
