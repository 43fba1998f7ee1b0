/* CRC-16/IBM-3740: poly 0x1021, init 0xFFFF, no reflection, no final xor. Bitwise: the
 * dsPIC has the cycles for 200-byte frames and this keeps 512 bytes of table out of RAM/ROM. */
#include "robotlink/crc16.h"

uint16_t rl_crc16_update(uint16_t crc, const uint8_t* data, size_t len) {
  size_t i;
  for (i = 0; i < len; ++i) {
    unsigned bit;
    crc = (uint16_t)(crc ^ (uint16_t)((uint16_t)data[i] << 8));
    for (bit = 0; bit < 8u; ++bit) {
      if (crc & 0x8000u) {
        crc = (uint16_t)((uint16_t)(crc << 1) ^ 0x1021u);
      } else {
        crc = (uint16_t)(crc << 1);
      }
    }
  }
  return crc;
}

uint16_t rl_crc16(const uint8_t* data, size_t len) {
  return rl_crc16_update(RL_CRC16_INIT, data, len);
}
