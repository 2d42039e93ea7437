/*
 * Stand-in for ESP-IDF v5.2.3: the PROTOTYPES, types and constants the netsim port uses,
 * copied from that release so the port and the example compile in CI without an IDF
 * toolchain (decision 0895). No code: nothing here links or runs. A name missing here is one
 * the port does not call; a real IDF build uses the real header instead.
 */
#ifndef NS_STANDIN_ESP_ERR_H
#define NS_STANDIN_ESP_ERR_H

#include <stdint.h>

typedef int esp_err_t;

#define ESP_OK 0
#define ESP_FAIL -1
#define ESP_ERR_NO_MEM 0x101
#define ESP_ERR_INVALID_ARG 0x102
#define ESP_ERR_INVALID_STATE 0x103
#define ESP_ERR_INVALID_SIZE 0x104
#define ESP_ERR_NOT_FOUND 0x105
#define ESP_ERR_NOT_SUPPORTED 0x106
#define ESP_ERR_WIFI_BASE 0x3000

const char *esp_err_to_name(esp_err_t code);

void _esp_error_check_failed(esp_err_t rc, const char *file, int line, const char *function,
                             const char *expression) __attribute__((__noreturn__));

/* The release's macro shape: abort with the expression's text when it is not ESP_OK. */
#define ESP_ERROR_CHECK(x)                                                                  \
    do {                                                                                    \
        esp_err_t err_rc_ = (x);                                                            \
        if (__builtin_expect(err_rc_ != ESP_OK, 0)) {                                       \
            _esp_error_check_failed(err_rc_, __FILE__, __LINE__, __func__, #x);             \
        }                                                                                   \
    } while (0)

#endif
