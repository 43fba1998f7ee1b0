/* libFuzzer target: the streaming decoder, unpack and the COBS decoder on arbitrary bytes.
 *
 * Checks, beyond "no crash, no sanitizer report":
 *  - every delivered frame is well-formed (payload <= RL_MAX_PAYLOAD, known type, version 1
 *    unless HELLO) and its CRC really matches;
 *  - a payload that unpacks packs back to the same bytes, and re-encoding the frame and
 *    decoding it gives the same frame (bytes -> fields -> bytes is the identity);
 *  - feeding the input in chunks (size from the first byte) gives the same frames and the
 *    same counters as feeding it at once;
 *  - rl_cobs_decode output re-encodes and decodes to itself.
 * Build: -DGROUND_BUILD_FUZZ=ON with clang; run: build/tests/fuzz/fuzz_decoder -max_total_time=60
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "robotlink/cobs.h"
#include "robotlink/crc16.h"
#include "robotlink/frame.h"
#include "robotlink/messages.h"

#define MAX_FRAMES 64

typedef struct seen {
  size_t n;
  uint32_t digest[MAX_FRAMES]; /* CRC of version..payload of each delivered frame */
} seen;

static void require(int cond) {
  if (!cond) {
    abort();
  }
}

static void check_frame(const rl_frame* f) {
  uint8_t payload[RL_MAX_PAYLOAD];
  uint8_t wire[RL_MAX_FRAME];
  size_t len = 0;
  rl_msg m;
  uint8_t field;
  require(f->payload_len <= RL_MAX_PAYLOAD);
  require(rl_type_known(f->type));
  require(f->version == RL_PROTOCOL_VERSION || f->type == RL_MSG_HELLO || f->type == RL_MSG_NACK);
  if (rl_msg_unpack(f->type, f->payload, f->payload_len, &m) != RL_OK) {
    return;
  }
  require(rl_msg_pack(&m, payload, sizeof payload, &len) == RL_OK);
  require(len == f->payload_len && memcmp(payload, f->payload, len) == 0);
  require(rl_msg_payload_size(&m) == len);
  if (m.type == RL_MSG_SET_PARAMS) {
    (void)rl_check_params(&m.u.set_params, &field);
  } else if (m.type == RL_MSG_SET_GAINS) {
    (void)rl_check_gains(&m.u.set_gains, &field);
  }
  {
    const size_t n =
        rl_frame_encode_v(f->version, f->type, f->seq, payload, len, wire, sizeof wire);
    rl_decoder d;
    rl_frame g;
    int got = 0;
    require(n > 0 && n <= RL_MAX_FRAME);
    rl_decoder_init(&d);
    require(rl_decoder_feed(&d, wire, n, &g, &got) == n && got);
    require(g.type == f->type && g.seq == f->seq && g.version == f->version);
    require(g.payload_len == len && memcmp(g.payload, payload, len) == 0);
  }
}

static void run(const uint8_t* data, size_t size, size_t chunk, seen* s, rl_decoder_stats* stats) {
  static rl_decoder dec; /* static: keeps ASan's stack frames small */
  size_t start = 0;
  rl_decoder_init(&dec);
  s->n = 0;
  while (start < size) {
    const uint8_t* p = data + start;
    size_t n = (size - start < chunk) ? size - start : chunk;
    start += n;
    while (n > 0) {
      rl_frame f;
      int got = 0;
      const size_t used = rl_decoder_feed(&dec, p, n, &f, &got);
      require(used <= n && (used == n || got));
      p += used;
      n -= used;
      if (got) {
        uint16_t crc = rl_crc16(dec.body, (size_t)f.payload_len + RL_HEADER_SIZE);
        require(dec.body[f.payload_len + RL_HEADER_SIZE] == (uint8_t)(crc & 0xFFu));
        require(dec.body[f.payload_len + RL_HEADER_SIZE + 1u] == (uint8_t)(crc >> 8));
        check_frame(&f);
        if (s->n < MAX_FRAMES) {
          s->digest[s->n] = ((uint32_t)crc << 16) | ((uint32_t)f.payload_len << 8) | f.type;
        }
        ++s->n;
      }
    }
  }
  *stats = dec.stats;
}

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  seen whole, chunked;
  rl_decoder_stats s1, s2;
  size_t chunk;
  if (size == 0) {
    return 0;
  }
  chunk = (size_t)data[0] % 17u + 1u;
  run(data + 1, size - 1, size, &whole, &s1);
  run(data + 1, size - 1, chunk, &chunked, &s2);
  require(whole.n == chunked.n);
  require(memcmp(whole.digest, chunked.digest,
                 sizeof(uint32_t) * (whole.n < MAX_FRAMES ? whole.n : MAX_FRAMES)) == 0);
  require(memcmp(&s1, &s2, sizeof s1) == 0);
  {
    static uint8_t out[4096], again[4096 + 4096 / 254 + 2], back[4096];
    size_t len = 0, n, len2 = 0;
    if (rl_cobs_decode(data + 1, size - 1, out, sizeof out, &len) == RL_COBS_OK) {
      n = rl_cobs_encode(out, len, again, sizeof again);
      require(n > 0);
      require(rl_cobs_decode(again, n, back, sizeof back, &len2) == RL_COBS_OK);
      require(len2 == len && memcmp(back, out, len) == 0);
    }
  }
  return 0;
}
