/* robotlink: Consistent Overhead Byte Stuffing (Cheshire & Baker 1999).
 *
 * The encoded form contains no 0x00 byte; 0x00 is the frame delimiter on the wire and is
 * not written by these functions. Encoding n bytes yields at most RL_COBS_MAX_ENCODED(n)
 * bytes: one code byte per started run of 254 non-zero bytes.
 * Freestanding C99: no heap, no stdio. */
#ifndef ROBOTLINK_COBS_H
#define ROBOTLINK_COBS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RL_COBS_MAX_ENCODED(n) ((n) + (n) / 254u + 1u)

/* Encode len bytes of in into out (capacity cap). Returns the encoded length, or 0 when
 * cap is too small (nothing meaningful is left in out). in and out must not overlap. */
size_t rl_cobs_encode(const uint8_t* in, size_t len, uint8_t* out, size_t cap);

typedef enum rl_cobs_status {
  RL_COBS_OK = 0,
  RL_COBS_ZERO_BYTE = 1, /* a 0x00 inside the encoded data */
  RL_COBS_TRUNCATED = 2, /* a code byte announces more bytes than remain */
  RL_COBS_OVERFLOW = 3   /* decoded data does not fit in cap */
} rl_cobs_status;

/* Decode len bytes (without the delimiter) into out (capacity cap); *out_len receives the
 * decoded length on success. */
rl_cobs_status rl_cobs_decode(const uint8_t* in, size_t len, uint8_t* out, size_t cap,
                              size_t* out_len);

#ifdef __cplusplus
}
#endif
#endif
