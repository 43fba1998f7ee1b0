// The run log: one file per run, a JSON header then every byte sent and received.
//
// Format (normative description: protocol/LOGFORMAT.md), all integers little-endian:
//   file   = magic[8] "GLOG\r\n\x1a\n" | version:u16 | flags:u16 | json_len:u32 | json[json_len]
//            | crc32:u32 (over version..json) | record*
//   record (version 2) = COBS(kind:u8 | len:u16 | t_us:u64 | payload[len] | crc32:u32 over
//            kind..payload) | 0x00
//   record (version 1, still read) = sync:u8 0xA5 | kind:u8 | len:u16 | t_us:u64 | payload[len]
//            | crc32:u32 (over sync..payload)
// CRC-32 is CRC-32/ISO-HDLC (zlib's): poly 0x04C11DB7 reflected, init and xorout 0xFFFFFFFF,
// check 0xCBF43926. t_us is the host monotonic clock in microseconds (virtual time for the
// in-process emulator). In version 2 a 0x00 byte occurs only as a record's delimiter (COBS,
// as on the wire), so a damaged record ends at the next delimiter and the reader can never
// resynchronise inside a payload, whatever bytes a robot sent. A record whose CRC fails is
// skipped and counted. An incomplete record at the end of the file (a writer killed mid-write,
// a full disk) is a torn tail: detected, reported, never decoded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ground::runlog {

inline constexpr std::uint16_t kFormatVersion = 2;
inline constexpr std::uint8_t kSync = 0xA5;  // version 1 records only
inline constexpr std::size_t kMagicSize = 8;
inline constexpr std::size_t kRecordOverheadV1 = 1 + 1 + 2 + 8 + 4;  // sync kind len t crc
inline constexpr std::size_t kRecordFields = 1 + 2 + 8 + 4;          // v2: kind len t crc
inline constexpr std::size_t kMaxRecordPayload = 0xFFFF;
// Record times (t_us) above this are corrupt (2^53 µs = 285 years, exact in a double).
inline constexpr std::uint64_t kMaxRecordTimeUs = std::uint64_t{1} << 53;
// The header's JSON is at most this long (a header is a few KiB).
inline constexpr std::size_t kMaxHeaderJson = std::size_t{16} << 20;

enum class RecordKind : std::uint8_t {
  kTx = 1,     // raw bytes the ground sent to the robot
  kRx = 2,     // raw bytes received from the robot, exactly as read
  kNote = 3,   // a JSON object: link lost/reopened, resume re-anchoring, interrupt, summary
  kTruth = 4,  // emulator truth sample (see emu truth log): binary, documented in LOGFORMAT.md
};

const char* kind_name(RecordKind kind);

// CRC-32/ISO-HDLC (boost::crc_32_type) of data; crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(std::span<const std::uint8_t> data);

// Append the file header (magic, version, JSON, CRC) to out.
void append_header(std::vector<std::uint8_t>& out, const nlohmann::json& header);

// Append one record. Payloads longer than kMaxRecordPayload are split into several records
// of the same kind and time.
void append_record(std::vector<std::uint8_t>& out, RecordKind kind, std::uint64_t t_us,
                   std::span<const std::uint8_t> payload);

// The TRUTH record's payload (LOGFORMAT.md): 10 little-endian IEEE-754 binary64 values, the
// emulator's true state in the firmware's odometry frame. ref_x, ref_y are NaN when the
// firmware had no active reference.
struct TruthValues {
  double t_s = 0;                  // emulator time [s]
  double x = 0, y = 0, theta = 0;  // true axle midpoint A [m] and heading [rad]
  double v = 0, omega = 0;         // [m/s], [rad/s]
  double cx = 0, cy = 0;           // true controlled point C [m]
  double ref_x = 0, ref_y = 0;     // the firmware's reference of C [m], NaN: none
};
inline constexpr std::size_t kTruthPayloadSize = 80;
// encode_truth: kTruthPayloadSize bytes.
std::vector<std::uint8_t> encode_truth(const TruthValues& t);
// @returns false when the payload is not kTruthPayloadSize bytes.
bool decode_truth(std::span<const std::uint8_t> payload, TruthValues& out);

struct Record {
  RecordKind kind;
  std::uint64_t t_us;                     // [µs]
  std::span<const std::uint8_t> payload;  // valid until the parser's next call to next()
  std::uint64_t offset;                   // byte offset of the record in the file
  std::size_t size;                       // bytes of the record in the file (delimiter included)
};

// What the parser found wrong with a file, beyond the records it delivered.
struct ParseStats {
  std::size_t records = 0;          // valid records delivered
  std::size_t corrupt_records = 0;  // CRC failures or impossible lengths in the middle, skipped
  std::size_t skipped_bytes = 0;    // bytes skipped while resynchronising
  std::size_t unknown_kinds = 0;    // valid CRC but a kind this version does not know (skipped)
  std::size_t bad_times = 0;        // valid CRC but t_us > kMaxRecordTimeUs, or a TX/RX record
                                    // older than the TX/RX record before it: skipped, and
                                    // counted in corrupt_records too
  bool torn_tail = false;           // the file ends inside a record
  std::size_t torn_bytes = 0;       // bytes of that incomplete record
};

// Reads a log record by record: from memory, or streamed from a file in bounded memory (a
// window of a few hundred KiB, whatever the file's size). The header is checked at
// construction.
class Parser {
 public:
  // A whole log held in memory; `name` names it in errors.
  // @throws ground::ConfigError naming `name` when the data is not a run log (bad magic), is of
  // a newer format version than this tool reads, or has a corrupt or oversized header (its
  // JSON is parsed as jsonconf::parse() does: bounded nesting, no duplicate keys).
  Parser(std::span<const std::uint8_t> data, std::string name);
  // Streams the file at `path` (a regular file: ground/input_file.hpp).
  // @throws ground::ConfigError as above, or naming the path when it cannot be read.
  explicit Parser(const std::string& path);
  ~Parser();
  Parser(const Parser&) = delete;
  Parser& operator=(const Parser&) = delete;

  const nlohmann::json& header() const { return header_; }
  std::uint16_t version() const { return version_; }

  // The next valid record, or nullopt at the end. Corrupt records are skipped and counted.
  // @throws ground::ConfigError on a read error of the file.
  std::optional<Record> next();

  const ParseStats& stats() const { return stats_; }

 private:
  void read_header();
  // Makes at least `want` bytes available at pos_ (fewer only at the end of the file).
  void fill(std::size_t want);
  std::size_t left() const { return data_.size() - pos_; }
  std::optional<Record> next_v1();
  std::optional<Record> next_v2();
  // A valid record's time: false (counted) when out of bounds or going backwards.
  bool time_ok(RecordKind kind, std::uint64_t t_us);

  std::string name_;
  int fd_ = -1;                                  // file mode
  bool eof_ = true;                              // no more bytes beyond data_
  std::vector<std::uint8_t> buf_;                // file mode: the window
  std::span<const std::uint8_t> data_;           // the window (the whole log in memory mode)
  std::uint64_t base_ = 0;                       // file offset of data_[0]
  std::size_t pos_ = 0;                          // in data_
  std::vector<std::uint8_t> rec_;                // version 2: the decoded record
  std::optional<std::uint64_t> last_link_t_us_;  // the last TX/RX record's time
  nlohmann::json header_;
  std::uint16_t version_ = 0;
  ParseStats stats_;
};

// Reads a whole regular file into memory (tests and tools; `ground replay` streams instead).
// @throws ground::ConfigError naming the path on failure.
std::vector<std::uint8_t> read_file(const std::string& path);

}  // namespace ground::runlog
