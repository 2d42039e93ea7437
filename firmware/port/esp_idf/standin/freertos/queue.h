/*
 * Stand-in for ESP-IDF v5.2.3: the PROTOTYPES, types and constants the netsim port uses,
 * copied from that release so the port and the example compile in CI without an IDF
 * toolchain (decision 0895). No code: nothing here links or runs. A name missing here is one
 * the port does not call; a real IDF build uses the real header instead.
 */
#ifndef NS_STANDIN_FREERTOS_QUEUE_H
#define NS_STANDIN_FREERTOS_QUEUE_H

#include "freertos/FreeRTOS.h"

typedef struct QueueDefinition *QueueHandle_t;

#define queueSEND_TO_BACK ((BaseType_t)0)
#define queueQUEUE_TYPE_BASE ((uint8_t)0U)

QueueHandle_t xQueueGenericCreateStatic(const UBaseType_t uxQueueLength,
                                        const UBaseType_t uxItemSize, uint8_t *pucQueueStorage,
                                        StaticQueue_t *pxStaticQueue, const uint8_t ucQueueType);
BaseType_t xQueueGenericSend(QueueHandle_t xQueue, const void *const pvItemToQueue,
                             TickType_t xTicksToWait, const BaseType_t xCopyPosition);
BaseType_t xQueueReceive(QueueHandle_t xQueue, void *const pvBuffer, TickType_t xTicksToWait);

#define xQueueCreateStatic(uxQueueLength, uxItemSize, pucQueueStorage, pxQueueBuffer)        \
    xQueueGenericCreateStatic((uxQueueLength), (uxItemSize), (pucQueueStorage),             \
                              (pxQueueBuffer), (queueQUEUE_TYPE_BASE))
#define xQueueSend(xQueue, pvItemToQueue, xTicksToWait)                                      \
    xQueueGenericSend((xQueue), (pvItemToQueue), (xTicksToWait), queueSEND_TO_BACK)

#endif
