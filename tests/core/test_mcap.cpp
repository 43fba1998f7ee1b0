// The MCAP writer against the specification, read back by a small reader written here from
// the specification's tables (the independent check is tests/mcap: @mcap/core under node):
// magic, record framing, the chunk's CRC and message indexes, Data End's CRC, the summary's
// groups and their Summary Offsets, the statistics, the footer's CRC.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <boost/crc.hpp>

#include <cstdint>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "ground/mcap.hpp"
#include "ground/mcap_export.hpp"

namespace ground::mcap {
namespace {

using Bytes = std::vector<std::uint8_t>;

struct Cursor {
  const Bytes& b;
  std::size_t pos = 0;
  std::uint64_t get(int n) {  // a little-endian integer of n <= 8 bytes
    EXPECT_LE(n, 8);
    EXPECT_LE(pos + n, b.size());
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= std::uint64_t{b.at(pos + i)} << (8 * i);
    pos += n;
    return v;
  }
  std::string str() {
    const auto n = static_cast<std::size_t>(get(4));
    std::string s(b.begin() + static_cast<std::ptrdiff_t>(pos),
                  b.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
    return s;
  }
};

struct Rec {
  std::uint8_t op;
  std::size_t at, content, len;  // record start, content start, content length
};

std::vector<Rec> records(const Bytes& b, std::size_t from, std::size_t to) {
  std::vector<Rec> out;
  Cursor c{b, from};
  while (c.pos < to) {
    Rec r{};
    r.at = c.pos;
    r.op = static_cast<std::uint8_t>(c.get(1));
    r.len = static_cast<std::size_t>(c.get(8));
    r.content = c.pos;
    c.pos += r.len;
    out.push_back(r);
  }
  EXPECT_EQ(c.pos, to);
  return out;
}

std::uint32_t crc(const Bytes& b, std::size_t from, std::size_t to) {
  boost::crc_32_type c;
  c.process_bytes(b.data() + from, to - from);
  return c.checksum();
}

Bytes write(const std::function<void(Writer&)>& body, std::size_t chunk_size = 1u << 20,
            Compression compression = {}) {
  Bytes out;
  Writer w([&out](std::span<const std::uint8_t> s) { out.insert(out.end(), s.begin(), s.end()); },
           "", "test", chunk_size, std::move(compression));
  body(w);
  w.finish();
  EXPECT_EQ(w.bytes_written(), out.size());
  return out;
}

TEST(Mcap, EmptyFileIsMagicHeaderDataEndSummaryFooterMagic) {
  const Bytes b = write([](Writer&) {});
  ASSERT_GE(b.size(), 16u);
  EXPECT_EQ(std::memcmp(b.data(), kMagic, 8), 0);
  EXPECT_EQ(std::memcmp(b.data() + b.size() - 8, kMagic, 8), 0);
  const auto recs = records(b, 8, b.size() - 8);
  ASSERT_GE(recs.size(), 3u);
  EXPECT_EQ(recs.front().op, 0x01);  // Header: profile "", library "test"
  Cursor h{b, recs.front().content};
  EXPECT_EQ(h.str(), "");
  EXPECT_EQ(h.str(), "test");
  EXPECT_EQ(recs[1].op, 0x0F);  // Data End, its CRC over every byte before it
  EXPECT_EQ((Cursor{b, recs[1].content}.get(4)), crc(b, 0, recs[1].at));
  EXPECT_EQ(recs.back().op, 0x02);
  EXPECT_EQ(recs.back().len, 20u);
}

TEST(Mcap, ChunksIndexesSummaryAndFooterAgree) {
  std::uint16_t s1 = 0, c1 = 0, c2 = 0;
  // A small chunk size: the 30 messages span several chunks.
  const Bytes b = write(
      [&](Writer& w) {
        s1 = w.add_schema("ground.Test", "jsonschema", R"({"type":"object"})");
        c1 = w.add_channel(s1, "/a", "json", {{"k", "v"}});
        c2 = w.add_channel(s1, "/b", "json");
        w.add_metadata("run_header", {{"tool", "ground"}, {"seed", "7"}});
        for (int i = 0; i < 30; ++i) {
          const std::string m = "{\"i\":" + std::to_string(i) + "}";
          w.write_message(i % 3 == 0 ? c2 : c1, 1000u + 10u * static_cast<unsigned>(i), m);
        }
        EXPECT_EQ(w.message_count(), 30u);
        EXPECT_EQ(w.message_count(c2), 10u);
      },
      /*chunk_size=*/200);
  EXPECT_EQ(s1, 1);
  EXPECT_EQ(c1, 1);
  EXPECT_EQ(c2, 2);

  // Footer, from the end, as an indexed reader starts.
  const std::size_t footer_at = b.size() - 8 - 29;
  ASSERT_EQ(b[footer_at], 0x02);
  Cursor f{b, footer_at + 9};
  const auto summary_start = static_cast<std::size_t>(f.get(8));
  const auto offsets_start = static_cast<std::size_t>(f.get(8));
  const auto summary_crc = static_cast<std::uint32_t>(f.get(4));
  EXPECT_EQ(summary_crc, crc(b, summary_start, footer_at + 9 + 16));

  // Data section: Header, Metadata, then chunks each followed by its message indexes.
  const auto data = records(b, 8, summary_start);
  EXPECT_EQ(data.front().op, 0x01);
  EXPECT_EQ(data.back().op, 0x0F);
  EXPECT_EQ((Cursor{b, data.back().content}.get(4)), crc(b, 0, data.back().at));
  std::map<std::size_t, Rec> by_offset;
  for (const Rec& r : data) by_offset[r.at] = r;
  int chunks = 0, messages = 0, metadata = 0;
  std::map<std::uint16_t, std::uint32_t> last_seq;
  for (std::size_t i = 0; i < data.size(); ++i) {
    const Rec& r = data[i];
    if (r.op == 0x0C) ++metadata;  // between chunks, never inside one
    if (r.op != 0x06) {
      EXPECT_NE(r.op, 0x05) << "no message outside a chunk";
      continue;
    }
    ++chunks;
    Cursor c{b, r.content};
    const std::uint64_t start = c.get(8), end = c.get(8), size = c.get(8);
    const auto chunk_crc = static_cast<std::uint32_t>(c.get(4));
    EXPECT_EQ(c.str(), "");  // uncompressed
    EXPECT_EQ(c.get(8), size);
    const std::size_t body = c.pos;
    EXPECT_EQ(chunk_crc, crc(b, body, body + size));
    // Inside: schema and channel records before the first message, messages in time order.
    std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> seen;
    for (const Rec& in : records(b, body, body + size)) {
      if (in.op != 0x05) continue;
      Cursor m{b, in.content};
      const auto ch = static_cast<std::uint16_t>(m.get(2));
      const auto seq = static_cast<std::uint32_t>(m.get(4));
      const std::uint64_t log_time = m.get(8);
      EXPECT_EQ(m.get(8), log_time);  // publish time
      EXPECT_GE(log_time, start);
      EXPECT_LE(log_time, end);
      EXPECT_EQ(seq, last_seq[ch] + 1) << "per-channel sequence from 1";
      last_seq[ch] = seq;
      seen[ch].push_back({log_time, in.at - body});
      ++messages;
    }
    // Then one Message Index per channel, listing exactly those messages.
    std::size_t j = i + 1;
    for (; j < data.size() && data[j].op == 0x07; ++j) {
      Cursor mi{b, data[j].content};
      const auto ch = static_cast<std::uint16_t>(mi.get(2));
      const auto n = static_cast<std::size_t>(mi.get(4)) / 16;
      std::vector<std::pair<std::uint64_t, std::uint64_t>> entries;
      for (std::size_t k = 0; k < n; ++k) {
        const std::uint64_t t = mi.get(8);
        entries.push_back({t, mi.get(8)});
      }
      EXPECT_EQ(entries, seen[ch]) << "channel " << ch;
      seen.erase(ch);
    }
    EXPECT_TRUE(seen.empty()) << "a channel of the chunk has no message index";
  }
  EXPECT_GT(chunks, 1);
  EXPECT_EQ(messages, 30);
  EXPECT_EQ(metadata, 1);

  // Summary: groups by opcode, each listed by a Summary Offset.
  const auto summary = records(b, summary_start, offsets_start);
  const auto offsets = records(b, offsets_start, footer_at);
  std::map<std::uint8_t, std::pair<std::size_t, std::size_t>> groups;
  for (const Rec& o : offsets) {
    ASSERT_EQ(o.op, 0x0E);
    Cursor c{b, o.content};
    const auto op = static_cast<std::uint8_t>(c.get(1));
    const auto start = static_cast<std::size_t>(c.get(8));
    groups[op] = {start, static_cast<std::size_t>(c.get(8))};
  }
  std::map<std::uint8_t, int> count;
  for (const Rec& r : summary) {
    ++count[r.op];
    ASSERT_TRUE(groups.count(r.op)) << int(r.op);
    EXPECT_GE(r.at, groups[r.op].first);
    EXPECT_LE(r.at + 9 + r.len, groups[r.op].first + groups[r.op].second);
  }
  EXPECT_EQ(count[0x03], 1);  // schema
  EXPECT_EQ(count[0x04], 2);  // channels
  EXPECT_EQ(count[0x0B], 1);  // statistics
  EXPECT_EQ(count[0x0D], 1);  // metadata index
  EXPECT_EQ(count[0x08], chunks);
  for (const Rec& r : summary) {
    Cursor c{b, r.content};
    if (r.op == 0x0B) {
      EXPECT_EQ(c.get(8), 30u);  // messages
      EXPECT_EQ(c.get(2), 1u);   // schemas
      EXPECT_EQ(c.get(4), 2u);   // channels
      EXPECT_EQ(c.get(4), 0u);   // attachments
      EXPECT_EQ(c.get(4), 1u);   // metadata
      EXPECT_EQ(c.get(4), static_cast<std::uint64_t>(chunks));
      EXPECT_EQ(c.get(8), 1000u);
      EXPECT_EQ(c.get(8), 1290u);
      EXPECT_EQ(c.get(4), 20u);  // map byte length: 2 x (u16 + u64)
      EXPECT_EQ(c.get(2), 1u);
      EXPECT_EQ(c.get(8), 20u);
      EXPECT_EQ(c.get(2), 2u);
      EXPECT_EQ(c.get(8), 10u);
    } else if (r.op == 0x0D) {
      const auto at = static_cast<std::size_t>(c.get(8));
      const auto len = static_cast<std::size_t>(c.get(8));
      EXPECT_EQ(c.str(), "run_header");
      ASSERT_TRUE(by_offset.count(at));
      EXPECT_EQ(by_offset[at].op, 0x0C);
      EXPECT_EQ(by_offset[at].len + 9, len);
      Cursor m{b, by_offset[at].content};
      EXPECT_EQ(m.str(), "run_header");
      m.get(4);
      EXPECT_EQ(m.str(), "tool");
      EXPECT_EQ(m.str(), "ground");
    } else if (r.op == 0x08) {
      c.pos += 16;  // two u64 fields not checked here
      const auto at = static_cast<std::size_t>(c.get(8));
      const auto len = static_cast<std::size_t>(c.get(8));
      ASSERT_TRUE(by_offset.count(at));
      EXPECT_EQ(by_offset[at].op, 0x06);
      EXPECT_EQ(by_offset[at].len + 9, len);
      const auto map_len = static_cast<std::size_t>(c.get(4));
      for (std::size_t k = 0; k < map_len / 10; ++k) {
        c.get(2);
        const auto mi = static_cast<std::size_t>(c.get(8));
        ASSERT_TRUE(by_offset.count(mi));
        EXPECT_EQ(by_offset[mi].op, 0x07);
      }
    } else if (r.op == 0x04) {
      const auto id = c.get(2);
      EXPECT_EQ(c.get(2), 1u);
      EXPECT_EQ(c.str(), id == 1 ? "/a" : "/b");
      EXPECT_EQ(c.str(), "json");
    }
  }
}

TEST(Mcap, ACompressedChunkHasTheCodecsNameItsSizesAndTheCrcOfItsRecords) {
  // A toy codec (the real one, zstd, is the binary's and is read back by @mcap/core with fzstd
  // in tests/mcap): each byte XOR 0x5A, and a 3-byte tag in front, so that the compressed
  // size differs from the records' size.
  const Compression toy{"toy", [](std::span<const std::uint8_t> in) {
                          Bytes out = {'t', 'o', 'y'};
                          for (const std::uint8_t v : in) out.push_back(v ^ 0x5A);
                          return out;
                        }};
  const Bytes b = write(
      [](Writer& w) {
        const std::uint16_t ch = w.add_channel(w.add_schema("s", "jsonschema", "{}"), "/a", "json");
        for (int i = 0; i < 5; ++i) w.write_message(ch, 100u + static_cast<unsigned>(i), "{}");
      },
      1u << 20, toy);
  const std::size_t footer_at = b.size() - 8 - 29;
  Cursor f{b, footer_at + 9};
  const auto summary_start = static_cast<std::size_t>(f.get(8));
  const auto offsets_start = static_cast<std::size_t>(f.get(8));
  int chunks = 0, messages = 0;
  std::size_t chunk_at = 0, chunk_size = 0, packed_size = 0;
  for (const Rec& r : records(b, 8, summary_start)) {
    if (r.op != 0x06) continue;
    ++chunks;
    chunk_at = r.at;
    Cursor c{b, r.content};
    c.pos += 16;  // start and end times
    const auto size = static_cast<std::size_t>(c.get(8));
    const auto chunk_crc = static_cast<std::uint32_t>(c.get(4));
    EXPECT_EQ(c.str(), "toy");
    const auto packed = static_cast<std::size_t>(c.get(8));
    EXPECT_EQ(packed, size + 3);
    EXPECT_EQ(c.pos + packed, r.content + r.len);
    ASSERT_EQ(std::string(b.begin() + static_cast<std::ptrdiff_t>(c.pos),
                          b.begin() + static_cast<std::ptrdiff_t>(c.pos + 3)),
              "toy");
    Bytes plain;
    for (std::size_t k = c.pos + 3; k < c.pos + packed; ++k) plain.push_back(b[k] ^ 0x5A);
    ASSERT_EQ(plain.size(), size);
    EXPECT_EQ(chunk_crc, crc(plain, 0, plain.size())) << "the CRC is of the records, uncompressed";
    for (const Rec& in : records(plain, 0, plain.size())) messages += in.op == 0x05;
    chunk_size = size;
    packed_size = packed;
  }
  EXPECT_EQ(chunks, 1);
  EXPECT_EQ(messages, 5);
  // The Chunk Index says the same: compression, compressed size, uncompressed size.
  int indexes = 0;
  for (const Rec& r : records(b, summary_start, offsets_start)) {
    if (r.op != 0x08) continue;
    ++indexes;
    Cursor c{b, r.content};
    c.pos += 16;
    EXPECT_EQ(c.get(8), chunk_at);
    c.get(8);                                         // chunk length
    c.pos += static_cast<std::size_t>(c.get(4)) + 8;  // message index offsets, their length
    EXPECT_EQ(c.str(), "toy");
    EXPECT_EQ(c.get(8), packed_size);
    EXPECT_EQ(c.get(8), chunk_size);
  }
  EXPECT_EQ(indexes, 1);
}

TEST(Mcap, Base64IsRfc4648) {
  auto b64 = [](const std::string& s) {
    return base64(std::span(reinterpret_cast<const std::uint8_t*>(s.data()), s.size()));
  };
  EXPECT_EQ(b64(""), "");
  EXPECT_EQ(b64("f"), "Zg==");
  EXPECT_EQ(b64("fo"), "Zm8=");
  EXPECT_EQ(b64("foo"), "Zm9v");
  EXPECT_EQ(b64("foob"), "Zm9vYg==");
  EXPECT_EQ(b64("fooba"), "Zm9vYmE=");
  EXPECT_EQ(b64("foobar"), "Zm9vYmFy");
  const std::uint8_t bin[] = {0x00, 0xFF, 0x10};
  EXPECT_EQ(base64(bin), "AP8Q");
}

}  // namespace
}  // namespace ground::mcap
