// The run-log record format: round trip, CRC check value, torn tails, mid-file corruption,
// and the named errors for files that are not logs or are of a newer version.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "ground/error.hpp"
#include "ground/runlog.hpp"

namespace gl = ground::runlog;

namespace {

std::vector<std::uint8_t> bytes(std::string_view s) {
  return {s.begin(), s.end()};
}

std::vector<std::uint8_t> sample_log(int records) {
  std::vector<std::uint8_t> out;
  gl::append_header(out, {{"tool", "ground"}, {"port", "test"}});
  for (int i = 0; i < records; ++i) {
    const std::vector<std::uint8_t> payload(static_cast<std::size_t>(i % 7 + 1),
                                            static_cast<std::uint8_t>(i));
    gl::append_record(out, i % 2 ? gl::RecordKind::kRx : gl::RecordKind::kTx,
                      1000u * static_cast<unsigned>(i), payload);
  }
  return out;
}

// A record with its payload copied (a Record's payload is valid until the next next()).
struct Owned {
  gl::RecordKind kind;
  std::uint64_t t_us;
  std::vector<std::uint8_t> payload;
  std::uint64_t offset;
  std::size_t size;
};

std::vector<Owned> all(gl::Parser& p) {
  std::vector<Owned> r;
  while (auto rec = p.next())
    r.push_back(
        {rec->kind, rec->t_us, {rec->payload.begin(), rec->payload.end()}, rec->offset, rec->size});
  return r;
}

}  // namespace

TEST(RunLog, Crc32CheckValue) {
  // CRC-32/ISO-HDLC check value from the CRC catalogue.
  EXPECT_EQ(gl::crc32(bytes("123456789")), 0xCBF43926u);
  EXPECT_EQ(gl::crc32({}), 0u);
  // zlib's crc32() of the pangram (the same CRC under its other name).
  EXPECT_EQ(gl::crc32(bytes("The quick brown fox jumps over the lazy dog")), 0x414FA339u);
}

TEST(RunLog, RoundTrip) {
  const auto data = sample_log(50);
  gl::Parser p(data, "mem");
  EXPECT_EQ(p.header().at("port"), "test");
  const auto recs = all(p);
  ASSERT_EQ(recs.size(), 50u);
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(recs[static_cast<std::size_t>(i)].t_us, 1000u * static_cast<unsigned>(i));
    EXPECT_EQ(recs[static_cast<std::size_t>(i)].payload.size(),
              static_cast<std::size_t>(i % 7 + 1));
    EXPECT_EQ(recs[static_cast<std::size_t>(i)].payload[0], static_cast<std::uint8_t>(i));
  }
  EXPECT_FALSE(p.stats().torn_tail);
  EXPECT_EQ(p.stats().corrupt_records, 0u);
}

TEST(RunLog, RecordLayoutByHand) {
  // One TX record of payload {0x11} at t = 2, version 2. Decoded: 01 | 01 00 | 02 00 00 00 00
  // 00 00 00 | 11 | crc32 of those 12 bytes. COBS: each 0x00 ends a group, the code byte before
  // a group is 1 + its data bytes: [03 01 01] [02 02] [01]x6 [then 11 and the CRC bytes up to
  // the next 0x00 among them], then the delimiter 0x00.
  std::vector<std::uint8_t> out;
  const std::uint8_t b = 0x11;
  gl::append_record(out, gl::RecordKind::kTx, 2, std::span(&b, 1));
  std::vector<std::uint8_t> raw = {0x01, 0x01, 0x00, 0x02, 0, 0, 0, 0, 0, 0, 0, 0x11};
  const std::uint32_t crc = gl::crc32(raw);
  for (int i = 0; i < 4; ++i) raw.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
  // Reference COBS encoding, written out here independently of the writer.
  std::vector<std::uint8_t> want;
  std::size_t code_at = 0;
  want.push_back(0);
  for (std::uint8_t x : raw) {
    if (x == 0) {
      want[code_at] = static_cast<std::uint8_t>(want.size() - code_at);
      code_at = want.size();
      want.push_back(0);
    } else {
      want.push_back(x);
    }
  }
  want[code_at] = static_cast<std::uint8_t>(want.size() - code_at);
  want.push_back(0x00);
  EXPECT_EQ(out, want);
  const std::vector<std::uint8_t> head = {0x03, 0x01, 0x01, 0x02, 0x02, 0x01,
                                          0x01, 0x01, 0x01, 0x01, 0x01};
  EXPECT_TRUE(std::equal(head.begin(), head.end(), out.begin()));
  EXPECT_EQ(std::count(out.begin(), out.end(), 0x00), 1);  // the delimiter alone
  EXPECT_EQ(out.back(), 0x00);
}

// Version 1 files (sync byte framing) are still read.
TEST(RunLog, Version1IsStillRead) {
  std::vector<std::uint8_t> data;
  gl::append_header(data, {{"tool", "ground"}});
  data[8] = 1;  // version 1; fix the header CRC
  const std::size_t json_len = data.size() - 16 - 4;
  data.resize(data.size() - 4);
  const std::uint32_t hcrc = gl::crc32(std::span(data).subspan(8));
  for (int i = 0; i < 4; ++i) data.push_back(static_cast<std::uint8_t>(hcrc >> (8 * i)));
  ASSERT_EQ(data.size(), 16 + json_len + 4);
  for (std::uint64_t t : {10u, 20u}) {
    const std::size_t start = data.size();
    const std::vector<std::uint8_t> rec = {0xA5, 0x02, 0x02, 0x00};
    data.insert(data.end(), rec.begin(), rec.end());
    for (int i = 0; i < 8; ++i) data.push_back(static_cast<std::uint8_t>(t >> (8 * i)));
    data.push_back(0x00);
    data.push_back(0x41);
    const std::uint32_t crc = gl::crc32(std::span(data).subspan(start));
    for (int i = 0; i < 4; ++i) data.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
  }
  gl::Parser p(data, "v1.glog");
  EXPECT_EQ(p.version(), 1);
  const auto recs = all(p);
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_EQ(recs[1].t_us, 20u);
  EXPECT_EQ(recs[1].payload.size(), 2u);
  EXPECT_EQ(recs[1].payload[1], 0x41);
  EXPECT_EQ(p.stats().corrupt_records, 0u);
}

// Issue 10 item 2: robot bytes shaped like a whole, valid record inside an RX payload are never
// delivered as a record, whatever single bit of the RX record is damaged (every bit tried).
TEST(RunLog, ForgedRecordInsideAPayloadIsNeverDelivered) {
  std::vector<std::uint8_t> forged;
  gl::append_record(forged, gl::RecordKind::kNote, 1500, bytes(R"({"text": "FORGED"})"));
  std::vector<std::uint8_t> payload(5, 0x11);
  payload.insert(payload.end(), forged.begin(), forged.end());
  // The version 1 form of a forged record, too (a robot does not know which version it is in).
  const std::vector<std::uint8_t> v1 = {0xA5, 0x03, 0x02, 0x00, 1, 0, 0, 0, 0, 0, 0, 0, '{', '}'};
  payload.insert(payload.end(), v1.begin(), v1.end());
  payload.resize(payload.size() + 5, 0x22);
  std::vector<std::uint8_t> log;
  gl::append_header(log, {{"tool", "ground"}});
  gl::append_record(log, gl::RecordKind::kTx, 1000, bytes("a"));
  const std::size_t rx_at = log.size();
  gl::append_record(log, gl::RecordKind::kRx, 2000, payload);
  const std::size_t rx_end = log.size();
  gl::append_record(log, gl::RecordKind::kNote, 3000, bytes(R"({"text": "genuine"})"));
  std::size_t tried = 0;
  for (std::size_t at = rx_at; at < rx_end; ++at) {
    for (int bit = 0; bit < 8; ++bit) {
      std::vector<std::uint8_t> d = log;
      d[at] ^= static_cast<std::uint8_t>(1u << bit);
      gl::Parser p(d, "forged.glog");
      bool genuine = false;
      while (const auto r = p.next()) {
        const std::string text(r->payload.begin(), r->payload.end());
        ASSERT_EQ(text.find("FORGED"), std::string::npos) << "byte " << at << " bit " << bit;
        ASSERT_NE(r->kind, gl::RecordKind::kRx) << "a damaged record delivered";
        genuine = genuine || text.find("genuine") != std::string::npos;
      }
      // Damage to the RX record's delimiter merges it with the next record: both are lost
      // (one corrupt block); anywhere else the genuine NOTE after it survives.
      if (at != rx_end - 1) EXPECT_TRUE(genuine) << "byte " << at << " bit " << bit;
      ++tried;
    }
  }
  EXPECT_EQ(tried, (rx_end - rx_at) * 8);
}

// Issue 10 item 9: times over 2^53 and TX/RX times going backwards are corrupt records.
TEST(RunLog, BadTimesAreCorruptRecords) {
  std::vector<std::uint8_t> log;
  gl::append_header(log, {{"tool", "ground"}});
  gl::append_record(log, gl::RecordKind::kTx, 1000, bytes("a"));
  gl::append_record(log, gl::RecordKind::kRx, std::uint64_t{1} << 63, bytes("b"));
  gl::append_record(log, gl::RecordKind::kRx, 500, bytes("c"));     // before the TX at 1000
  gl::append_record(log, gl::RecordKind::kNote, 400, bytes("{}"));  // notes: bound only
  gl::append_record(log, gl::RecordKind::kRx, 2000, bytes("d"));
  gl::Parser p(log, "times.glog");
  const auto recs = all(p);
  ASSERT_EQ(recs.size(), 3u);
  EXPECT_EQ(recs[0].t_us, 1000u);
  EXPECT_EQ(recs[1].kind, gl::RecordKind::kNote);
  EXPECT_EQ(recs[2].t_us, 2000u);
  EXPECT_EQ(p.stats().bad_times, 2u);
  EXPECT_EQ(p.stats().corrupt_records, 2u);
}

// The file is streamed: the same records as from memory, whatever the size.
TEST(RunLog, StreamedFromAFileAsFromMemory) {
  const auto data = sample_log(20000);  // ~0.5 MB: several refills of the window
  const std::string path = testing::TempDir() + "/streamed.glog";
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::fwrite(data.data(), 1, data.size(), f);
    std::fclose(f);
  }
  gl::Parser mem(data, "mem");
  gl::Parser file(path);
  std::size_t n = 0;
  while (const auto a = mem.next()) {
    const auto b = file.next();
    ASSERT_TRUE(b.has_value());
    EXPECT_EQ(a->t_us, b->t_us);
    EXPECT_EQ(a->offset, b->offset);
    EXPECT_TRUE(
        std::equal(a->payload.begin(), a->payload.end(), b->payload.begin(), b->payload.end()));
    ++n;
  }
  EXPECT_FALSE(file.next().has_value());
  EXPECT_EQ(n, 20000u);
  try {
    gl::Parser dir(testing::TempDir());
    FAIL();
  } catch (const ground::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("not a regular file (a directory)"), std::string::npos);
  }
}

TEST(RunLog, LongPayloadSplitIntoRecords) {
  std::vector<std::uint8_t> out;
  gl::append_header(out, nlohmann::json::object());
  const std::vector<std::uint8_t> big(gl::kMaxRecordPayload + 10, 0x42);
  gl::append_record(out, gl::RecordKind::kRx, 7, big);
  gl::Parser p(out, "mem");
  const auto recs = all(p);
  ASSERT_EQ(recs.size(), 2u);  // 65535 + 10
  EXPECT_EQ(recs[0].payload.size() + recs[1].payload.size(), big.size());
}

TEST(RunLog, TornTailAtEveryCutIsDetectedNotMisread) {
  const auto full = sample_log(10);
  gl::Parser whole(full, "mem");
  const auto ref = all(whole);
  const std::size_t last_start = ref.back().offset;
  // Cut the file anywhere inside the last record: 9 records survive, the tail is torn.
  for (std::size_t cut = last_start + 1; cut < full.size(); ++cut) {
    std::vector<std::uint8_t> data(full.begin(), full.begin() + static_cast<std::ptrdiff_t>(cut));
    gl::Parser p(data, "mem");
    const auto recs = all(p);
    EXPECT_EQ(recs.size(), 9u) << "cut at " << cut;
    EXPECT_TRUE(p.stats().torn_tail) << "cut at " << cut;
  }
  // Cut exactly at a record boundary: nothing is torn.
  std::vector<std::uint8_t> data(full.begin(),
                                 full.begin() + static_cast<std::ptrdiff_t>(last_start));
  gl::Parser p(data, "mem");
  EXPECT_EQ(all(p).size(), 9u);
  EXPECT_FALSE(p.stats().torn_tail);
}

TEST(RunLog, CorruptRecordInTheMiddleIsSkippedAndCounted) {
  auto data = sample_log(20);
  gl::Parser whole(data, "mem");
  const auto ref = all(whole);
  // Flip a payload byte of record 5 and the length of record 12.
  data[ref[5].offset + 12] ^= 0x40;
  data[ref[12].offset + 2] ^= 0x10;
  gl::Parser p(data, "mem");
  const auto recs = all(p);
  EXPECT_EQ(recs.size(), 18u);
  EXPECT_EQ(p.stats().corrupt_records, 2u);
  EXPECT_FALSE(p.stats().torn_tail);
  for (const auto& r : recs) {
    EXPECT_NE(r.offset, ref[5].offset);
    EXPECT_NE(r.offset, ref[12].offset);
  }
}

TEST(RunLog, NotALogIsANamedError) {
  const auto text = bytes("t_s,x_m\n0,0\n");
  try {
    gl::Parser p(text, "run.csv");
    FAIL() << "accepted a CSV file";
  } catch (const ground::ConfigError& e) {
    EXPECT_STREQ(e.what(), "run.csv: not a ground run log (bad magic)");
  }
}

TEST(RunLog, NewerVersionIsANamedError) {
  auto data = sample_log(1);
  data[8] = 3;  // version 3
  try {
    gl::Parser p(data, "future.glog");
    FAIL();
  } catch (const ground::ConfigError& e) {
    EXPECT_NE(
        std::string(e.what()).find("format version 3 is newer than this tool reads (up to 2)"),
        std::string::npos)
        << e.what();
  }
}

TEST(RunLog, CorruptHeaderIsANamedError) {
  auto data = sample_log(1);
  data[20] ^= 0x01;  // inside the JSON
  try {
    gl::Parser p(data, "bad.glog");
    FAIL();
  } catch (const ground::ConfigError& e) {
    EXPECT_STREQ(e.what(), "bad.glog: run log header is corrupt (CRC mismatch)");
  }
}

TEST(RunLog, MissingFileIsANamedError) {
  try {
    (void)gl::read_file("/nonexistent/run.glog");
    FAIL();
  } catch (const ground::ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/run.glog: cannot read: No such file or directory");
  }
}
