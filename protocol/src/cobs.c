/* COBS encode/decode of one contiguous buffer (Cheshire & Baker 1999).
 *
 * A block is a code byte c (1..255) followed by c-1 non-zero data bytes; a block with
 * c < 0xFF stands for its data followed by one 0x00, except the last block of the
 * buffer, whose implied 0x00 is not part of the data. A full 254-byte run (c = 0xFF)
 * implies no 0x00. The encoder starts a new block after a full run only when more input
 * follows, which yields the canonical (shortest) encoding and matches the published
 * example table (e.g. 254 non-zero bytes -> FF + data, no trailing 01). */
#include "robotlink/cobs.h"

size_t rl_cobs_encode(const uint8_t* in, size_t len, uint8_t* out, size_t cap) {
  size_t code_pos = 0; /* where the code byte of the open block goes */
  size_t pos = 1;      /* next output byte */
  uint8_t code = 1;    /* 1 + data bytes in the open block */
  size_t i;
  if (cap < 1u) {
    return 0;
  }
  for (i = 0; i < len; ++i) {
    if (in[i] == 0u) {
      out[code_pos] = code;
      if (pos >= cap) {
        return 0;
      }
      code_pos = pos++;
      code = 1;
    } else {
      if (pos >= cap) {
        return 0;
      }
      out[pos++] = in[i];
      ++code;
      if (code == 0xFFu && i + 1u < len) {
        out[code_pos] = code;
        if (pos >= cap) {
          return 0;
        }
        code_pos = pos++;
        code = 1;
      }
    }
  }
  out[code_pos] = code;
  return pos;
}

rl_cobs_status rl_cobs_decode(const uint8_t* in, size_t len, uint8_t* out, size_t cap,
                              size_t* out_len) {
  size_t i = 0;
  size_t n = 0;
  *out_len = 0;
  while (i < len) {
    const uint8_t code = in[i++];
    size_t k;
    if (code == 0u) {
      return RL_COBS_ZERO_BYTE;
    }
    if ((size_t)(code - 1u) > len - i) {
      return RL_COBS_TRUNCATED;
    }
    for (k = 1; k < code; ++k) {
      const uint8_t b = in[i++];
      if (b == 0u) {
        return RL_COBS_ZERO_BYTE;
      }
      if (n >= cap) {
        return RL_COBS_OVERFLOW;
      }
      out[n++] = b;
    }
    /* The implied zero of a short block, unless this was the last block. */
    if (code != 0xFFu && i < len) {
      if (n >= cap) {
        return RL_COBS_OVERFLOW;
      }
      out[n++] = 0u;
    }
  }
  *out_len = n;
  return RL_COBS_OK;
}
