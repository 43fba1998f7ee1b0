/* Outgoing byte ring, drained through hal->uart_write without ever blocking.
 *
 * Frames go in whole or not at all. A push may be told to leave `reserve` bytes free, so
 * low-priority frames (telemetry) cannot take the room that ACK/NACK/EVENT need. */
#ifndef GROUND_FIRMWARE_FW_TXQ_H
#define GROUND_FIRMWARE_FW_TXQ_H

#include <stdint.h>

#include "firmware/fw_config.h"
#include "firmware/hal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct fw_txq {
  uint8_t buf[FW_TXQ_SIZE];
  uint16_t head;  /* index of the oldest queued byte */
  uint16_t count; /* bytes queued */
} fw_txq;

void fw_txq_init(fw_txq* q);

uint16_t fw_txq_free(const fw_txq* q);

/* Queue len bytes if at least len + reserve are free; returns 1 if queued, 0 if not
 * (nothing queued then). */
int fw_txq_push(fw_txq* q, const uint8_t* data, uint16_t len, uint16_t reserve);

/* Offer the queued bytes to hal->uart_write (at most two calls: the ring may wrap) and
 * drop what it accepted. Returns the bytes accepted. */
uint16_t fw_txq_drain(fw_txq* q, const fw_hal* hal);

#ifdef __cplusplus
}
#endif
#endif
