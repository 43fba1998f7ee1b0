/* robotlink: CRC-16 of the wire protocol.
 *
 * Variant: CRC-16/IBM-3740 (also known as CRC-16/CCITT-FALSE, CRC-16/AUTOSAR):
 *   width 16, poly 0x1021, init 0xFFFF, refin false, refout false, xorout 0x0000,
 *   check value for ASCII "123456789" = 0x29B1.
 * Freestanding C99: no heap, no stdio. */
#ifndef ROBOTLINK_CRC16_H
#define ROBOTLINK_CRC16_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RL_CRC16_INIT ((uint16_t)0xFFFFu)
#define RL_CRC16_CHECK ((uint16_t)0x29B1u) /* CRC of "123456789" */

/* Continue a CRC over len bytes (start from RL_CRC16_INIT). */
uint16_t rl_crc16_update(uint16_t crc, const uint8_t* data, size_t len);

/* CRC over one buffer: rl_crc16_update(RL_CRC16_INIT, data, len). */
uint16_t rl_crc16(const uint8_t* data, size_t len);

#ifdef __cplusplus
}
#endif
#endif
