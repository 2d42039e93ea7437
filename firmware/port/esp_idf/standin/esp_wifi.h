/*
 * Stand-in for ESP-IDF v5.2.3: the PROTOTYPES, types and constants the netsim port uses,
 * copied from that release so the port and the example compile in CI without an IDF
 * toolchain (decision 0895). No code: nothing here links or runs. A name missing here is one
 * the port does not call; a real IDF build uses the real header instead.
 */
#ifndef NS_STANDIN_ESP_WIFI_H
#define NS_STANDIN_ESP_WIFI_H

#include <stdint.h>

#include "esp_err.h"

typedef enum {
    WIFI_MODE_NULL = 0,
    WIFI_MODE_STA,
    WIFI_MODE_AP,
    WIFI_MODE_APSTA,
    WIFI_MODE_MAX
} wifi_mode_t;

typedef enum {
    WIFI_IF_STA = 0,
    WIFI_IF_AP = 1
} wifi_interface_t;

typedef enum {
    WIFI_STORAGE_FLASH,
    WIFI_STORAGE_RAM
} wifi_storage_t;

typedef enum {
    WIFI_SECOND_CHAN_NONE = 0,
    WIFI_SECOND_CHAN_ABOVE,
    WIFI_SECOND_CHAN_BELOW
} wifi_second_chan_t;

/* The release's struct has the radio's buffer counts and feature flags too; the port only
 * sets nvs_enable (a field of that struct) after WIFI_INIT_CONFIG_DEFAULT(). */
typedef struct {
    int static_rx_buf_num;
    int dynamic_rx_buf_num;
    int nvs_enable;
    int magic;
} wifi_init_config_t;

#define WIFI_INIT_CONFIG_MAGIC 0x1F2F3F4F
#define WIFI_INIT_CONFIG_DEFAULT()                                                          \
    {.static_rx_buf_num = 10, .dynamic_rx_buf_num = 32, .nvs_enable = 1,                    \
     .magic = WIFI_INIT_CONFIG_MAGIC}

/* Received-packet radio metadata (rssi, rate, channel, ...); the port reads none of it. */
typedef struct {
    signed rssi : 8;
    unsigned rate : 5;
    unsigned channel : 4;
} wifi_pkt_rx_ctrl_t;

esp_err_t esp_wifi_init(const wifi_init_config_t *config);
esp_err_t esp_wifi_set_mode(wifi_mode_t mode);
esp_err_t esp_wifi_set_storage(wifi_storage_t storage);
esp_err_t esp_wifi_set_channel(uint8_t primary, wifi_second_chan_t second);
esp_err_t esp_wifi_start(void);

#endif
