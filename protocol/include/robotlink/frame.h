/* robotlink: frames on the wire and the streaming decoder.
 *
 * A frame on the wire is COBS(body) followed by one 0x00 delimiter, where
 *   body = version:u8 | type:u8 | seq:u16 LE | payload (0..RL_MAX_PAYLOAD bytes) | crc:u16 LE
 * and crc = CRC-16/IBM-3740 (crc16.h) over version, type, seq and payload.
 * A sender may put extra 0x00 bytes before a frame; empty frames are ignored.
 * Freestanding C99: no heap, no stdio, no floating point. */
#ifndef ROBOTLINK_FRAME_H
#define ROBOTLINK_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "robotlink/cobs.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RL_PROTOCOL_VERSION 2u /* 2: SET_PARAMS control_period_ms (PROTOCOL.md 11) */
#define RL_HEADER_SIZE 4u
#define RL_CRC_SIZE 2u
#define RL_MAX_PAYLOAD 168u
#define RL_MIN_BODY (RL_HEADER_SIZE + RL_CRC_SIZE)
#define RL_MAX_BODY (RL_HEADER_SIZE + RL_MAX_PAYLOAD + RL_CRC_SIZE)
/* Longest frame on the wire, COBS overhead and delimiter included. */
#define RL_MAX_FRAME (RL_COBS_MAX_ENCODED(RL_MAX_BODY) + 1u)

/* A decoded frame. payload points into the decoder's (or caller's) buffer and is valid
 * until the next call that feeds that decoder. */
typedef struct rl_frame {
  uint8_t version;
  uint8_t type;
  uint16_t seq;
  const uint8_t* payload;
  uint16_t payload_len;
} rl_frame;

/* Encode one frame into out (capacity cap): COBS body plus the trailing 0x00.
 * Returns the number of bytes written, or 0 if payload_len > RL_MAX_PAYLOAD or cap is
 * too small (RL_MAX_FRAME always suffices). */
size_t rl_frame_encode(uint8_t type, uint16_t seq, const uint8_t* payload, size_t payload_len,
                       uint8_t* out, size_t cap);

/* As rl_frame_encode with an explicit header version. Needed for the reply to a HELLO of
 * another version (PROTOCOL.md, version negotiation) and for tests; everything else uses
 * rl_frame_encode, which writes RL_PROTOCOL_VERSION. */
size_t rl_frame_encode_v(uint8_t version, uint8_t type, uint16_t seq, const uint8_t* payload,
                         size_t payload_len, uint8_t* out, size_t cap);

/* Counters kept by the streaming decoder. All saturate at UINT32_MAX. */
typedef struct rl_decoder_stats {
  uint32_t frames_ok;     /* frames delivered */
  uint32_t crc_errors;    /* CRC mismatch */
  uint32_t cobs_errors;   /* malformed COBS (truncated block) */
  uint32_t short_frames;  /* decoded body shorter than header + CRC */
  uint32_t oversize;      /* body longer than RL_MAX_BODY, discarded up to the next 0x00 */
  uint32_t bad_version;   /* header version byte != RL_PROTOCOL_VERSION (not HELLO, NACK) */
  uint32_t unknown_type;  /* type not defined in messages.h */
  uint32_t bytes_dropped; /* bytes that were part of a rejected frame */
} rl_decoder_stats;

/* Streaming decoder: feed bytes in chunks of any size. Decodes COBS on the fly into a
 * body buffer of RL_MAX_BODY bytes; on each 0x00 the frame is checked and either
 * delivered or counted as an error. After any garbage it resynchronises at the next 0x00. */
typedef struct rl_decoder {
  uint8_t body[RL_MAX_BODY];
  uint16_t len;      /* decoded bytes so far */
  uint16_t raw_len;  /* raw bytes since the last delimiter (for bytes_dropped) */
  uint8_t code;      /* code byte of the current COBS block, 0 before the first one */
  uint8_t remaining; /* data bytes left in the current block, 0 = next byte is a code byte */
  uint8_t overflow;  /* 1 while discarding an oversize frame */
  rl_decoder_stats stats;
} rl_decoder;

void rl_decoder_init(rl_decoder* dec);

/* Consume bytes from data[0..len) up to and including the first delimiter that completes a
 * valid frame. Returns the number of bytes consumed. If *got_frame is set to 1, *out holds
 * the frame (payload points into dec->body) and the caller should call again with the
 * rest of the data. Invalid frames are counted and skipped inside this call. */
size_t rl_decoder_feed(rl_decoder* dec, const uint8_t* data, size_t len, rl_frame* out,
                       int* got_frame);

#ifdef __cplusplus
}
#endif
#endif
