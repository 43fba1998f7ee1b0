// The run log: one file per run, a JSON header then every byte sent and received.
//
// Format (normative description: protocol/LOGFORMAT.md), all integers little-endian:
//   file   = magic[8] "GLOG\r\n\x1a\n" | version:u16 | flags:u16 | json_len:u32 | json[json_len]
//            | crc32:u32 (over version..json) | record*
//   record = sync:u8 0xA5 | kind:u8 | len:u16 | t_us:u64 | payload[len] | crc32:u32 (over
//   sync..payload)
// CRC-32 is CRC-32/ISO-HDLC (zlib's): poly 0x04C11DB7 reflected, init and xorout 0xFFFFFFFF,
// check 0xCBF43926. t_us is the host monotonic clock in microseconds (virtual time for the
// in-process emulator). A record whose CRC fails is skipped and counted; the reader resyncs at
// the next 0xA5 that starts a valid record. An incomplete record at the end of the file (a
// writer killed mid-write) is a torn tail: detected, reported, never decoded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace ground::runlog {

inline constexpr std::uint16_t kFormatVersion = 1;
inline constexpr std::uint8_t kSync = 0xA5;
inline constexpr std::size_t kMagicSize = 8;
inline constexpr std::size_t kRecordOverhead = 1 + 1 + 2 + 8 + 4;  // sync kind len t crc
inline constexpr std::size_t kMaxRecordPayload = 0xFFFF;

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

struct Record {
  RecordKind kind;
  std::uint64_t t_us;                     // [µs]
  std::span<const std::uint8_t> payload;  // points into the parsed buffer
  std::size_t offset;                     // byte offset of the record in the file
};

// What the parser found wrong with a file, beyond the records it delivered.
struct ParseStats {
  std::size_t records = 0;          // valid records delivered
  std::size_t corrupt_records = 0;  // CRC failures or impossible lengths in the middle, skipped
  std::size_t skipped_bytes = 0;    // bytes skipped while resynchronising
  std::size_t unknown_kinds = 0;    // valid CRC but a kind this version does not know (skipped)
  bool torn_tail = false;           // the file ends inside a record
  std::size_t torn_bytes = 0;       // bytes of that incomplete record
};

// Parses a whole log held in memory. The header is checked at construction.
class Parser {
 public:
  // @throws ground::ConfigError naming `name` when the data is not a run log (bad magic), is of
  // a newer format version than this tool reads, or has a corrupt header.
  Parser(std::span<const std::uint8_t> data, std::string name);

  const nlohmann::json& header() const { return header_; }
  std::uint16_t version() const { return version_; }

  // The next valid record, or nullopt at the end. Corrupt records are skipped and counted.
  std::optional<Record> next();

  const ParseStats& stats() const { return stats_; }

 private:
  std::span<const std::uint8_t> data_;
  std::string name_;
  nlohmann::json header_;
  std::uint16_t version_ = 0;
  std::size_t pos_ = 0;
  ParseStats stats_;
};

// Reads a whole file into memory. @throws ground::ConfigError naming the path on failure.
std::vector<std::uint8_t> read_file(const std::string& path);

}  // namespace ground::runlog
