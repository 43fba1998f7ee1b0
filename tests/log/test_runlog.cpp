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

std::vector<gl::Record> all(gl::Parser& p) {
  std::vector<gl::Record> r;
  while (auto rec = p.next()) r.push_back(*rec);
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
  // One TX record of payload {0x11}: A5 01 | 01 00 | t = 2 as u64 | 11 | crc32 of the 13 bytes.
  std::vector<std::uint8_t> out;
  const std::uint8_t b = 0x11;
  gl::append_record(out, gl::RecordKind::kTx, 2, std::span(&b, 1));
  ASSERT_EQ(out.size(), gl::kRecordOverhead + 1);
  const std::vector<std::uint8_t> head = {0xA5, 0x01, 0x01, 0x00, 0x02, 0, 0, 0, 0, 0, 0, 0, 0x11};
  EXPECT_TRUE(std::equal(head.begin(), head.end(), out.begin()));
  const std::uint32_t crc = gl::crc32(std::span(out.data(), 13));
  EXPECT_EQ(out[13], crc & 0xFF);
  EXPECT_EQ(out[16], crc >> 24);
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
  data[8] = 2;  // version 2
  try {
    gl::Parser p(data, "future.glog");
    FAIL();
  } catch (const ground::ConfigError& e) {
    EXPECT_NE(
        std::string(e.what()).find("format version 2 is newer than this tool reads (up to 1)"),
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
    EXPECT_STREQ(e.what(), "/nonexistent/run.glog: cannot open: No such file or directory");
  }
}
