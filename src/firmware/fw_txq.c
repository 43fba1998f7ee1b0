/* TX byte ring. */
#include "firmware/fw_txq.h"

void fw_txq_init(fw_txq* q) {
  q->head = 0;
  q->count = 0;
}

uint16_t fw_txq_free(const fw_txq* q) {
  return (uint16_t)(FW_TXQ_SIZE - q->count);
}

int fw_txq_push(fw_txq* q, const uint8_t* data, uint16_t len, uint16_t reserve) {
  uint16_t i;
  uint16_t tail;
  if ((uint32_t)len + (uint32_t)reserve > (uint32_t)fw_txq_free(q)) {
    return 0;
  }
  tail = (uint16_t)((q->head + q->count) % FW_TXQ_SIZE);
  for (i = 0; i < len; ++i) {
    q->buf[tail] = data[i];
    tail = (uint16_t)((tail + 1u) % FW_TXQ_SIZE);
  }
  q->count = (uint16_t)(q->count + len);
  return 1;
}

uint16_t fw_txq_drain(fw_txq* q, const fw_hal* hal) {
  uint16_t total = 0;
  int pass;
  for (pass = 0; pass < 2 && q->count > 0u; ++pass) {
    /* The contiguous run from head: up to the end of the buffer or of the data. */
    const uint16_t run =
        (uint16_t)((FW_TXQ_SIZE - q->head) < q->count ? (FW_TXQ_SIZE - q->head) : q->count);
    size_t n = hal->uart_write(hal->ctx, &q->buf[q->head], run);
    if (n > run) {
      n = run; /* a misbehaving HAL cannot make us drop bytes we still hold */
    }
    q->head = (uint16_t)((q->head + n) % FW_TXQ_SIZE);
    q->count = (uint16_t)(q->count - n);
    total = (uint16_t)(total + n);
    if (n < run) {
      break; /* the UART is full: try again on the next service */
    }
  }
  if (q->count == 0u) {
    q->head = 0;
  }
  return total;
}
