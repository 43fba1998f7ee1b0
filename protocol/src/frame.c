/* Frame encoding and the streaming decoder.
 *
 * Both sides run COBS incrementally so that no second body-sized buffer is needed: the
 * encoder writes COBS straight into the caller's output (no body-sized copy), and
 * the decoder un-stuffs each byte into dec->body as it arrives. On a 2 KB dsPIC that
 * keeps 174 bytes off the stack. */
#include "robotlink/frame.h"

#include "robotlink/crc16.h"
#include "robotlink/messages.h"

/* ---- encoder -------------------------------------------------------------------------- */

typedef struct rl_cobs_writer {
  uint8_t* out;
  size_t cap;
  size_t pos;      /* next output byte */
  size_t code_pos; /* code byte of the open block */
  uint8_t code;    /* 1 + data bytes in the open block */
  int full;        /* 1 if the open block reached 254 data bytes */
  int failed;      /* 1 once out ran out of space */
} rl_cobs_writer;

static void rl_cw_init(rl_cobs_writer* w, uint8_t* out, size_t cap) {
  w->out = out;
  w->cap = cap;
  w->pos = 1;
  w->code_pos = 0;
  w->code = 1;
  w->full = 0;
  w->failed = (cap < 1u) ? 1 : 0;
}

/* Close the open block and open a new one. */
static void rl_cw_close(rl_cobs_writer* w) {
  w->out[w->code_pos] = w->code;
  if (w->pos >= w->cap) {
    w->failed = 1;
    return;
  }
  w->code_pos = w->pos++;
  w->code = 1;
  w->full = 0;
}

static void rl_cw_put(rl_cobs_writer* w, uint8_t b) {
  if (w->failed) {
    return;
  }
  /* A full run starts a new block only when another byte follows (canonical COBS). */
  if (w->full) {
    rl_cw_close(w);
    if (w->failed) {
      return;
    }
  }
  if (b == 0u) {
    rl_cw_close(w);
    return;
  }
  if (w->pos >= w->cap) {
    w->failed = 1;
    return;
  }
  w->out[w->pos++] = b;
  ++w->code;
  if (w->code == 0xFFu) {
    w->full = 1;
  }
}

/* Close the last block and append the delimiter; returns the total length or 0. */
static size_t rl_cw_finish(rl_cobs_writer* w) {
  if (w->failed) {
    return 0;
  }
  w->out[w->code_pos] = w->code;
  if (w->pos >= w->cap) {
    return 0;
  }
  w->out[w->pos++] = 0u;
  return w->pos;
}

size_t rl_frame_encode_v(uint8_t version, uint8_t type, uint16_t seq, const uint8_t* payload,
                         size_t payload_len, uint8_t* out, size_t cap) {
  rl_cobs_writer w;
  uint8_t header[RL_HEADER_SIZE];
  uint16_t crc;
  size_t i;
  if (payload_len > RL_MAX_PAYLOAD || out == NULL) {
    return 0;
  }
  header[0] = version;
  header[1] = type;
  header[2] = (uint8_t)(seq & 0xFFu);
  header[3] = (uint8_t)(seq >> 8);
  rl_cw_init(&w, out, cap);
  crc = rl_crc16_update(RL_CRC16_INIT, header, RL_HEADER_SIZE);
  for (i = 0; i < RL_HEADER_SIZE; ++i) {
    rl_cw_put(&w, header[i]);
  }
  crc = rl_crc16_update(crc, payload, payload_len);
  for (i = 0; i < payload_len; ++i) {
    rl_cw_put(&w, payload[i]);
  }
  rl_cw_put(&w, (uint8_t)(crc & 0xFFu));
  rl_cw_put(&w, (uint8_t)(crc >> 8));
  return rl_cw_finish(&w);
}

size_t rl_frame_encode(uint8_t type, uint16_t seq, const uint8_t* payload, size_t payload_len,
                       uint8_t* out, size_t cap) {
  return rl_frame_encode_v((uint8_t)RL_PROTOCOL_VERSION, type, seq, payload, payload_len, out, cap);
}

/* ---- streaming decoder ---------------------------------------------------------------- */

static void rl_inc(uint32_t* counter) {
  if (*counter != UINT32_MAX) {
    ++*counter;
  }
}

static void rl_add(uint32_t* counter, uint32_t n) {
  *counter = (UINT32_MAX - *counter < n) ? UINT32_MAX : *counter + n;
}

static void rl_dec_restart(rl_decoder* dec) {
  dec->len = 0;
  dec->raw_len = 0;
  dec->code = 0;
  dec->remaining = 0;
  dec->overflow = 0;
}

void rl_decoder_init(rl_decoder* dec) {
  rl_decoder_stats zero = {0, 0, 0, 0, 0, 0, 0, 0};
  size_t i;
  for (i = 0; i < RL_MAX_BODY; ++i) {
    dec->body[i] = 0;
  }
  dec->stats = zero;
  rl_dec_restart(dec);
}

/* Switch to discarding the rest of an oversize frame; its bytes so far count as dropped. */
static void rl_dec_overflow(rl_decoder* dec) {
  dec->overflow = 1;
  rl_add(&dec->stats.bytes_dropped, dec->raw_len);
}

/* One non-zero byte. */
static void rl_dec_push(rl_decoder* dec, uint8_t b) {
  if (dec->overflow) {
    rl_inc(&dec->stats.bytes_dropped);
    return;
  }
  if (dec->raw_len != UINT16_MAX) {
    ++dec->raw_len;
  }
  if (dec->remaining == 0u) {
    /* A code byte. The previous short block's implied zero is only now known to be data
     * (it is not when the delimiter follows instead). */
    if (dec->code != 0u && dec->code != 0xFFu) {
      if (dec->len >= RL_MAX_BODY) {
        rl_dec_overflow(dec);
        return;
      }
      dec->body[dec->len++] = 0u;
    }
    dec->code = b;
    dec->remaining = (uint8_t)(b - 1u);
    return;
  }
  if (dec->len >= RL_MAX_BODY) {
    rl_dec_overflow(dec);
    return;
  }
  dec->body[dec->len++] = b;
  --dec->remaining;
}

/* The delimiter: check the frame. Returns 1 and fills *out if it is delivered. */
static int rl_dec_finish(rl_decoder* dec, rl_frame* out) {
  int ok = 0;
  uint16_t crc_rx;
  uint16_t crc_calc;
  uint8_t version;
  uint8_t type;
  if (dec->overflow) {
    rl_inc(&dec->stats.oversize);
  } else if (dec->raw_len == 0u) {
    /* empty frame (repeated delimiter): ignored, not an error */
  } else if (dec->remaining != 0u) {
    rl_inc(&dec->stats.cobs_errors);
    rl_add(&dec->stats.bytes_dropped, dec->raw_len);
  } else if (dec->len < RL_MIN_BODY) {
    rl_inc(&dec->stats.short_frames);
    rl_add(&dec->stats.bytes_dropped, dec->raw_len);
  } else {
    crc_rx = (uint16_t)((uint16_t)dec->body[dec->len - 2u] |
                        (uint16_t)((uint16_t)dec->body[dec->len - 1u] << 8));
    crc_calc = rl_crc16(dec->body, (size_t)(dec->len - RL_CRC_SIZE));
    version = dec->body[0];
    type = dec->body[1];
    if (crc_rx != crc_calc) {
      rl_inc(&dec->stats.crc_errors);
      rl_add(&dec->stats.bytes_dropped, dec->raw_len);
    } else if (version != RL_PROTOCOL_VERSION && type != (uint8_t)RL_MSG_HELLO &&
               type != (uint8_t)RL_MSG_NACK) {
      /* HELLO's and NACK's layouts are frozen across versions: they are delivered whatever the
       * header says so that the receiver can negotiate the version and read its refusal. */
      rl_inc(&dec->stats.bad_version);
      rl_add(&dec->stats.bytes_dropped, dec->raw_len);
    } else if (!rl_type_known(type)) {
      rl_inc(&dec->stats.unknown_type);
      rl_add(&dec->stats.bytes_dropped, dec->raw_len);
    } else {
      out->version = version;
      out->type = type;
      out->seq = (uint16_t)((uint16_t)dec->body[2] | (uint16_t)((uint16_t)dec->body[3] << 8));
      out->payload = dec->body + RL_HEADER_SIZE;
      out->payload_len = (uint16_t)(dec->len - RL_MIN_BODY);
      rl_inc(&dec->stats.frames_ok);
      ok = 1;
    }
  }
  rl_dec_restart(dec);
  return ok;
}

size_t rl_decoder_feed(rl_decoder* dec, const uint8_t* data, size_t len, rl_frame* out,
                       int* got_frame) {
  size_t i;
  *got_frame = 0;
  for (i = 0; i < len; ++i) {
    const uint8_t b = data[i];
    if (b != 0u) {
      rl_dec_push(dec, b);
    } else if (rl_dec_finish(dec, out)) {
      *got_frame = 1;
      return i + 1u;
    }
  }
  return len;
}
