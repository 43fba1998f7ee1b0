// The streaming decoder under bad input: random bytes, truncation, bit flips, every body
// length, garbage between frames, arbitrary chunking. Never a crash, never a wrong message.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
#include <vector>

#include "robotlink/cobs.h"
#include "robotlink/crc16.h"
#include "robotlink/frame.h"
#include "robotlink/messages.h"
#include "vector_file.hpp"

namespace {

using Bytes = std::vector<uint8_t>;

struct Delivered {
  uint8_t version, type;
  uint16_t seq;
  Bytes payload;
  bool operator==(const Delivered&) const = default;
};

struct DecodeRun {
  std::vector<Delivered> frames;
  rl_decoder_stats stats{};
};

// Feed data in chunks of chunk bytes (0: all at once).
DecodeRun decode(const Bytes& data, size_t chunk = 0) {
  rl_decoder dec;
  rl_decoder_init(&dec);
  DecodeRun run;
  const size_t step = chunk == 0 ? std::max<size_t>(data.size(), 1) : chunk;
  for (size_t start = 0; start < data.size(); start += step) {
    const uint8_t* p = data.data() + start;
    size_t n = std::min(step, data.size() - start);
    while (n > 0) {
      rl_frame f{};
      int got = 0;
      const size_t used = rl_decoder_feed(&dec, p, n, &f, &got);
      EXPECT_LE(used, n);
      EXPECT_TRUE(used == n || got) << "stopped early without a frame";
      p += used;
      n -= used;
      if (got) {
        EXPECT_LE(f.payload_len, RL_MAX_PAYLOAD);
        run.frames.push_back(
            {f.version, f.type, f.seq, Bytes(f.payload, f.payload + f.payload_len)});
      }
    }
  }
  run.stats = dec.stats;
  return run;
}

uint32_t rejected(const rl_decoder_stats& s) {
  return s.crc_errors + s.cobs_errors + s.short_frames + s.oversize + s.bad_version +
         s.unknown_type;
}

// Non-empty segments between delimiters and their total length: each is either delivered
// or counted as exactly one error, and every byte of a rejected one counts as dropped.
struct Segments {
  uint32_t count = 0;
  uint64_t bytes = 0;
};
Segments segments(const Bytes& data) {
  Segments s;
  size_t len = 0;
  for (uint8_t b : data) {
    if (b == 0) {
      if (len > 0) ++s.count;
      s.bytes += len;
      len = 0;
    } else {
      ++len;
    }
  }
  return s;
}

Bytes body_frame(const Bytes& body) {
  Bytes out(RL_COBS_MAX_ENCODED(body.size()) + 1);
  const size_t n = rl_cobs_encode(body.data(), body.size(), out.data(), out.size());
  out.resize(n);
  out.push_back(0);
  return out;
}

// The un-stuffed body of a vector frame.
Bytes body_of(const Bytes& frame) {
  Bytes body(frame.size());
  size_t len = 0;
  EXPECT_EQ(rl_cobs_decode(frame.data(), frame.size() - 1, body.data(), body.size(), &len),
            RL_COBS_OK);
  body.resize(len);
  return body;
}

Delivered expected_of(const ground::test::VectorFile& v) {
  const Bytes body = body_of(v.frame);
  return {body[0], body[1], v.seq, Bytes(body.begin() + 4, body.end() - 2)};
}

TEST(BadInput, RandomBytesAreAccountedForAndNeverDelivered) {
  std::mt19937 rng(20240601);
  Bytes data(1 << 20);
  for (auto& b : data) b = static_cast<uint8_t>(rng());
  data.push_back(0);
  const DecodeRun run = decode(data);
  const Segments seg = segments(data);
  // With this seed no random segment passes CRC, version and type together (chance per
  // segment ~ 2^-16 * 2^-8 * 15/256).
  EXPECT_EQ(run.stats.frames_ok, 0u);
  EXPECT_TRUE(run.frames.empty());
  EXPECT_EQ(run.stats.frames_ok + rejected(run.stats), seg.count);
  EXPECT_EQ(run.stats.bytes_dropped, seg.bytes);
  EXPECT_GT(run.stats.oversize, 0u);  // 2^20 bytes, ~4096 zeros: some segments > 174
  EXPECT_GT(run.stats.crc_errors, 0u);
  EXPECT_GT(run.stats.cobs_errors, 0u);
}

TEST(BadInput, TruncatedFramesAreRejectedAndTheNextFrameIsDelivered) {
  for (const auto& v : ground::test::all_vectors()) {
    SCOPED_TRACE(v.path);
    const Delivered want = expected_of(v);
    for (size_t keep = 1; keep + 1 < v.frame.size(); ++keep) {
      Bytes data(v.frame.begin(), v.frame.begin() + static_cast<std::ptrdiff_t>(keep));
      data.push_back(0);
      data.insert(data.end(), v.frame.begin(), v.frame.end());
      const DecodeRun run = decode(data);
      ASSERT_EQ(run.frames.size(), 1u) << "kept " << keep;
      EXPECT_EQ(run.frames[0], want);
      EXPECT_EQ(rejected(run.stats), 1u);
      EXPECT_EQ(run.stats.bytes_dropped, keep);
    }
  }
}

TEST(BadInput, EverySingleBitFlipOfAWireFrameIsRejected) {
  for (const auto& v : ground::test::all_vectors()) {
    SCOPED_TRACE(v.path);
    const Delivered want = expected_of(v);
    for (size_t byte = 0; byte < v.frame.size(); ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        Bytes data = v.frame;
        data[byte] = static_cast<uint8_t>(data[byte] ^ (1u << bit));
        data.push_back(0);  // ends the frame if the flip hit the delimiter
        const DecodeRun run = decode(data);
        // A flip inside the COBS stream can move zeros and change several body bytes, so
        // the CRC guarantee does not strictly apply; the test checks that none of these
        // frames is accepted as a different message (and, for these vectors, none at all).
        for (const Delivered& d : run.frames) {
          EXPECT_EQ(d, want) << "byte " << byte << " bit " << bit << " accepted as different";
        }
        EXPECT_TRUE(run.frames.empty()) << "byte " << byte << " bit " << bit;
      }
    }
  }
}

TEST(BadInput, EverySingleAndDoubleBitErrorInTheBodyIsCaughtByTheCrc) {
  // CRC-16/IBM-3740 has Hamming distance 4 up to 32751 message bits: all 1-, 2- and 3-bit
  // errors in a body of <= 174 bytes are detected. Checked exhaustively for 1 and 2 bits.
  for (const auto& v : ground::test::all_vectors()) {
    SCOPED_TRACE(v.path);
    const Bytes body = body_of(v.frame);
    const size_t bits = body.size() * 8;
    const uint16_t good = rl_crc16(body.data(), body.size() - 2);
    ASSERT_EQ(good, static_cast<uint16_t>(body[body.size() - 2] | body.back() << 8));
    auto flip = [](Bytes& b, size_t i) {
      b[i / 8] = static_cast<uint8_t>(b[i / 8] ^ (1u << (i % 8)));
    };
    auto accepted = [](const Bytes& b) {
      const uint16_t rx = static_cast<uint16_t>(b[b.size() - 2] | b.back() << 8);
      return rl_crc16(b.data(), b.size() - 2) == rx;
    };
    for (size_t i = 0; i < bits; ++i) {
      Bytes b = body;
      flip(b, i);
      ASSERT_FALSE(accepted(b)) << "bit " << i;
      // Through the decoder as well (re-stuffed so that the COBS layer is valid).
      ASSERT_TRUE(decode(body_frame(b)).frames.empty()) << "bit " << i;
      for (size_t j = i + 1; j < bits; ++j) {
        flip(b, j);
        ASSERT_FALSE(accepted(b)) << "bits " << i << ", " << j;
        flip(b, j);
      }
    }
  }
}

TEST(BadInput, EveryBodyLengthUpToAndPastTheMaximum) {
  // Bodies of every length 0..RL_MAX_BODY+10 with a valid CRC and a known type: below
  // RL_MIN_BODY short, up to RL_MAX_BODY delivered (any payload length: the decoder does
  // not know payload sizes), beyond it oversize.
  for (size_t len = 0; len <= RL_MAX_BODY + 10; ++len) {
    SCOPED_TRACE("body length " + std::to_string(len));
    Bytes body(len);
    for (size_t i = 0; i < len; ++i) body[i] = static_cast<uint8_t>(i * 7 + 3);
    if (len >= 2) body[0] = RL_PROTOCOL_VERSION;
    if (len >= 2) body[1] = RL_MSG_TELEMETRY;
    if (len >= RL_MIN_BODY) {
      const uint16_t crc = rl_crc16(body.data(), len - 2);
      body[len - 2] = static_cast<uint8_t>(crc & 0xFF);
      body[len - 1] = static_cast<uint8_t>(crc >> 8);
    }
    Bytes data = body_frame(body);
    // Then one valid ESTOP frame, to see the decoder resynchronise.
    Bytes gb = {RL_PROTOCOL_VERSION, RL_MSG_ESTOP, 1, 0};
    const uint16_t gc = rl_crc16(gb.data(), gb.size());
    gb.push_back(static_cast<uint8_t>(gc & 0xFF));
    gb.push_back(static_cast<uint8_t>(gc >> 8));
    const Bytes trailer = body_frame(gb);
    data.insert(data.end(), trailer.begin(), trailer.end());
    const DecodeRun run = decode(data);
    if (len < RL_MIN_BODY) {
      EXPECT_EQ(run.stats.short_frames, 1u);
      ASSERT_EQ(run.frames.size(), 1u);
    } else if (len <= RL_MAX_BODY) {
      ASSERT_EQ(run.frames.size(), 2u);
      EXPECT_EQ(run.frames[0].payload.size(), len - RL_MIN_BODY);
      EXPECT_EQ(rejected(run.stats), 0u);
    } else {
      EXPECT_EQ(run.stats.oversize, 1u);
      EXPECT_EQ(run.stats.bytes_dropped, data.size() - trailer.size() - 1);
      ASSERT_EQ(run.frames.size(), 1u);
    }
    EXPECT_EQ(run.frames.back().type, RL_MSG_ESTOP);  // resynchronised
  }
}

TEST(BadInput, BadVersionAndUnknownTypeAreCountedNotDelivered_ExceptHelloAndNack) {
  auto frame = [](uint8_t version, uint8_t type, const Bytes& payload) {
    Bytes out(RL_MAX_FRAME);
    const size_t n =
        rl_frame_encode_v(version, type, 9, payload.data(), payload.size(), out.data(), out.size());
    out.resize(n);
    return out;
  };
  Bytes data;
  auto add = [&](const Bytes& f) { data.insert(data.end(), f.begin(), f.end()); };
  static_assert(RL_PROTOCOL_VERSION == 2);
  add(frame(1, RL_MSG_TELEMETRY, Bytes(62)));  // bad version (an older robot's telemetry)
  add(frame(0, RL_MSG_ACK, Bytes(3)));         // bad version
  add(frame(2, 0x7F, Bytes(3)));               // unknown type
  add(frame(2, 0x00, {}));                     // type 0 (RL_MSG_NONE) is not a message
  add(frame(3, 0x7F, {}));                     // both: counted once, as a bad version
  add(frame(7, RL_MSG_HELLO, Bytes(8)));       // HELLO: delivered whatever its version
  add(frame(1, RL_MSG_NACK, Bytes(5)));        // NACK too (an older robot refusing a HELLO)
  const DecodeRun run = decode(data);
  EXPECT_EQ(run.stats.bad_version, 3u);
  EXPECT_EQ(run.stats.unknown_type, 2u);
  ASSERT_EQ(run.frames.size(), 2u);
  EXPECT_EQ(run.frames[0].type, RL_MSG_HELLO);
  EXPECT_EQ(run.frames[0].version, 7u);
  EXPECT_EQ(run.frames[1].type, RL_MSG_NACK);
  EXPECT_EQ(run.frames[1].version, 1u);
}

// A stream of every vector with garbage between frames (each garbage run ends in 0x00, as
// a resynchronising sender would send it), some empty frames, and a few byte values that
// are stray COBS codes.
Bytes noisy_stream(std::vector<Delivered>& expected) {
  std::mt19937 rng(777);
  Bytes data;
  for (int round = 0; round < 3; ++round) {
    for (const auto& v : ground::test::all_vectors()) {
      const size_t garbage = rng() % 40;
      for (size_t i = 0; i < garbage; ++i) data.push_back(static_cast<uint8_t>(rng() | 1u));
      data.push_back(0);
      if (rng() % 3 == 0) data.push_back(0);  // empty frame
      data.insert(data.end(), v.frame.begin(), v.frame.end());
      expected.push_back(expected_of(v));
    }
  }
  return data;
}

TEST(BadInput, GarbageBetweenFramesIsSkipped) {
  std::vector<Delivered> expected;
  const Bytes data = noisy_stream(expected);
  const DecodeRun run = decode(data);
  EXPECT_EQ(run.frames, expected);
  EXPECT_EQ(run.stats.frames_ok, expected.size());
  const Segments seg = segments(data);
  EXPECT_EQ(run.stats.frames_ok + rejected(run.stats), seg.count);
}

TEST(BadInput, ChunkSizeDoesNotChangeTheResult) {
  std::vector<Delivered> expected;
  const Bytes data = noisy_stream(expected);
  const DecodeRun whole = decode(data);
  for (size_t chunk = 1; chunk <= 300; ++chunk) {
    const DecodeRun run = decode(data, chunk);
    ASSERT_EQ(run.frames, whole.frames) << "chunk " << chunk;
    ASSERT_EQ(0, std::memcmp(&run.stats, &whole.stats, sizeof run.stats)) << "chunk " << chunk;
  }
}

TEST(BadInput, CountersSaturate) {
  rl_decoder dec;
  rl_decoder_init(&dec);
  dec.stats.short_frames = UINT32_MAX;
  dec.stats.bytes_dropped = UINT32_MAX - 1;
  const Bytes data = {0x02, 0x11, 0x00};  // one short frame of 2 raw bytes
  rl_frame f{};
  int got = 0;
  rl_decoder_feed(&dec, data.data(), data.size(), &f, &got);
  EXPECT_EQ(dec.stats.short_frames, UINT32_MAX);
  EXPECT_EQ(dec.stats.bytes_dropped, UINT32_MAX);
}

}  // namespace
