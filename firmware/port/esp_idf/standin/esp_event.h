/*
 * Stand-in for ESP-IDF v5.2.3: the PROTOTYPES, types and constants the netsim port uses,
 * copied from that release so the port and the example compile in CI without an IDF
 * toolchain (decision 0895). No code: nothing here links or runs. A name missing here is one
 * the port does not call; a real IDF build uses the real header instead.
 */
#ifndef NS_STANDIN_ESP_EVENT_H
#define NS_STANDIN_ESP_EVENT_H

#include "esp_err.h"

esp_err_t esp_event_loop_create_default(void);

#endif
