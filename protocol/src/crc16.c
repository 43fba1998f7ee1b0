/* CRC-16/IBM-3740: poly 0x1021, init 0xFFFF, no reflection, no final xor.
 *
 * Byte at a time without a table: with x = (crc >> 8) ^ byte, folded once (x ^= x >> 4),
 * the polynomial's remainder for those 8 bits is x << 12 ^ x << 5 ^ x, because
 * 0x1021 = x^12 + x^5 + 1 and the fold makes the top nibble's feedback exact. About a dozen
 * 16-bit operations per byte: on the dsPIC it needs no 512-byte table in ROM, and on the
 * host it is several times faster than the bit-serial loop (tests/protocol check it against
 * the check value and a bit-serial reference). */
#include "robotlink/crc16.h"

uint16_t rl_crc16_update(uint16_t crc, const uint8_t* data, size_t len) {
  size_t i;
  for (i = 0; i < len; ++i) {
    uint16_t x = (uint16_t)(((unsigned)crc >> 8) ^ (unsigned)data[i]);
    x = (uint16_t)(x ^ (x >> 4));
    crc = (uint16_t)((unsigned)(crc << 8) ^ (unsigned)(x << 12) ^ (unsigned)(x << 5) ^ x);
  }
  return crc;
}

uint16_t rl_crc16(const uint8_t* data, size_t len) {
  return rl_crc16_update(RL_CRC16_INIT, data, len);
}
