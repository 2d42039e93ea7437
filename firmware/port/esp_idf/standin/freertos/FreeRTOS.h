/*
 * Stand-in for ESP-IDF v5.2.3: the PROTOTYPES, types and constants the netsim port uses,
 * copied from that release so the port and the example compile in CI without an IDF
 * toolchain (decision 0895). No code: nothing here links or runs. A name missing here is one
 * the port does not call; a real IDF build uses the real header instead.
 */
#ifndef NS_STANDIN_FREERTOS_H
#define NS_STANDIN_FREERTOS_H

#include <stddef.h>
#include <stdint.h>

/* The Xtensa port's types (portmacro.h). ESP-IDF's StackType_t is a byte: stack depths passed
 * to xTaskCreate* are in bytes, not words as in vanilla FreeRTOS. */
typedef int BaseType_t;
typedef unsigned int UBaseType_t;
typedef uint32_t TickType_t;
typedef uint8_t StackType_t;

#define pdFALSE ((BaseType_t)0)
#define pdTRUE ((BaseType_t)1)
#define pdPASS (pdTRUE)
#define pdFAIL (pdFALSE)
#define portMAX_DELAY ((TickType_t)0xffffffffUL)
#define tskNO_AFFINITY ((BaseType_t)0x7FFFFFFF)

/* The static control blocks: opaque here, and only FreeRTOS reads them. The release's
 * layouts (dummy fields) are not copied; these sizes (84 and 352 bytes) are an estimate of
 * the ESP32-S3's, so the size check's line for them is approximate (decision 0896). */
typedef struct xSTATIC_QUEUE {
    void *pvDummy1[21];
} StaticQueue_t;
typedef struct xSTATIC_TCB {
    void *pxDummy1[88];
} StaticTask_t;

#endif
