// A small MCAP writer (the container Foxglove and ROS 2 read; format: the MCAP specification,
// major version 0), written from the specification with the project's own code.
//
// What it writes, append-only (nothing is ever seeked back to, so the sink may be a pipe):
//   magic, Header, Metadata*, Chunk (its records compressed as the caller's Compression says,
//   or not; CRC-32 of the uncompressed records) followed by one Message Index per channel in
//   it, ..., Data End (CRC-32 of the data section), then the
//   summary section grouped by opcode: Schema*, Channel*, Statistics, Metadata Index*,
//   Chunk Index*, then Summary Offset records (one per group), Footer (summary CRC), magic.
// Schemas and channels are written into the chunk being filled when they are added (so a
// linear reader meets them before their messages) and again in the summary (so an indexed
// reader finds them). Metadata ends the chunk being filled and is written between chunks.
//
// Pure: the bytes go to a sink the caller gives (a file, a buffer); no I/O here.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <boost/crc.hpp>

namespace ground::mcap {

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};

// Record opcodes (the specification's "Records").
enum class Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

using Map = std::vector<std::pair<std::string, std::string>>;  // Map<string, string>, in order

// How a chunk's records are compressed: the specification's name for it ("zstd", "lz4"; ""
// for none) and the function that compresses them. The codec is the caller's (this module has
// no dependency on one).
struct Compression {
  std::string name;
  std::function<std::vector<std::uint8_t>(std::span<const std::uint8_t>)> compress;
};

class Writer {
 public:
  using Sink = std::function<void(std::span<const std::uint8_t>)>;

  // Writes the magic and the Header (profile, library) at once.
  // chunk_size: a chunk is closed when its records reach this many bytes.
  // compression: the chunks' (default: none).
  Writer(Sink sink, const std::string& profile, const std::string& library,
         std::size_t chunk_size = 1u << 20, Compression compression = {});
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Ids from 1, in order. encoding: "jsonschema" for JSON schemas.
  std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                           const std::string& data);
  // message_encoding: "json" for JSON messages.
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding, const Map& metadata = {});
  // A message on a channel (log_time and publish_time in ns); sequence counts per channel
  // from 1.
  void write_message(std::uint16_t channel_id, std::uint64_t log_time_ns,
                     std::span<const std::uint8_t> data);
  void write_message(std::uint16_t channel_id, std::uint64_t log_time_ns, const std::string& data);
  void add_metadata(const std::string& name, const Map& metadata);

  // Writes the rest (the chunk being filled, Data End, summary, footer, magic). Idempotent.
  void finish();

  std::uint64_t bytes_written() const { return offset_; }
  std::uint64_t message_count() const { return message_count_; }
  std::uint64_t message_count(std::uint16_t channel_id) const;

 private:
  struct Schema {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t id, schema_id;
    std::string topic, encoding;
    Map metadata;
  };
  struct ChunkIndex {
    std::uint64_t start_ns, end_ns, offset, length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;  // channel -> Message Index offset
    std::uint64_t index_length, size, compressed_size;
    std::string compression;
  };

  void emit(std::span<const std::uint8_t> bytes);  // to the sink, counted, CRC'd
  void emit_record(Op op, const std::vector<std::uint8_t>& content);
  void flush_chunk();

  Sink sink_;
  std::size_t chunk_size_;
  Compression compression_;
  std::uint64_t offset_ = 0;
  boost::crc_32_type data_crc_;  // the data section (file start .. before Data End)
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::map<std::uint16_t, std::uint64_t> counts_;
  std::map<std::uint16_t, std::uint32_t> sequence_;
  std::uint64_t message_count_ = 0, start_ns_ = 0, end_ns_ = 0;
  // The chunk being filled: its records, time range, and per channel (log_time, offset).
  std::vector<std::uint8_t> chunk_;
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<std::tuple<std::uint64_t, std::uint64_t, std::string>> metadata_index_;
  bool finished_ = false;
};

// Little-endian serialization of the specification's types, appended to out.
void put_u8(std::vector<std::uint8_t>& out, std::uint8_t v);
void put_u16(std::vector<std::uint8_t>& out, std::uint16_t v);
void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v);
void put_u64(std::vector<std::uint8_t>& out, std::uint64_t v);
void put_string(std::vector<std::uint8_t>& out, const std::string& s);  // u32 length + bytes
void put_map(std::vector<std::uint8_t>& out, const Map& m);             // u32 byte length + pairs

}  // namespace ground::mcap
