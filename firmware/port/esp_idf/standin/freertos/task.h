/*
 * Stand-in for ESP-IDF v5.2.3: the PROTOTYPES, types and constants the netsim port uses,
 * copied from that release so the port and the example compile in CI without an IDF
 * toolchain (decision 0895). No code: nothing here links or runs. A name missing here is one
 * the port does not call; a real IDF build uses the real header instead.
 */
#ifndef NS_STANDIN_FREERTOS_TASK_H
#define NS_STANDIN_FREERTOS_TASK_H

#include "freertos/FreeRTOS.h"

typedef struct tskTaskControlBlock *TaskHandle_t;
typedef void (*TaskFunction_t)(void *);

typedef enum {
    eNoAction = 0,
    eSetBits,
    eIncrement,
    eSetValueWithOverwrite,
    eSetValueWithoutOverwrite
} eNotifyAction;

#define tskDEFAULT_INDEX_TO_NOTIFY (0)

TaskHandle_t xTaskCreateStaticPinnedToCore(TaskFunction_t pxTaskCode, const char *const pcName,
                                           const uint32_t ulStackDepth,
                                           void *const pvParameters, UBaseType_t uxPriority,
                                           StackType_t *const puxStackBuffer,
                                           StaticTask_t *const pxTaskBuffer,
                                           const BaseType_t xCoreID);
BaseType_t xTaskGenericNotify(TaskHandle_t xTaskToNotify, UBaseType_t uxIndexToNotify,
                              uint32_t ulValue, eNotifyAction eAction,
                              uint32_t *pulPreviousNotificationValue);
uint32_t ulTaskGenericNotifyTake(UBaseType_t uxIndexToWaitOn, BaseType_t xClearCountOnExit,
                                 TickType_t xTicksToWait);
UBaseType_t uxTaskGetStackHighWaterMark(TaskHandle_t xTask);

#define xTaskNotifyGive(xTaskToNotify)                                                       \
    xTaskGenericNotify((xTaskToNotify), (tskDEFAULT_INDEX_TO_NOTIFY), (0), eIncrement, NULL)
#define ulTaskNotifyTake(xClearCountOnExit, xTicksToWait)                                    \
    ulTaskGenericNotifyTake((tskDEFAULT_INDEX_TO_NOTIFY), (xClearCountOnExit), (xTicksToWait))

#endif
