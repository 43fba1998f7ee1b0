// MCAP writer: records as the MCAP specification lays them out (see ground/mcap.hpp).
#include "ground/mcap.hpp"

#include <algorithm>
#include <tuple>

namespace ground::mcap {

void put_u8(std::vector<std::uint8_t>& out, std::uint8_t v) {
  out.push_back(v);
}
void put_u16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_u64(std::vector<std::uint8_t>& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_string(std::vector<std::uint8_t>& out, const std::string& s) {
  put_u32(out, static_cast<std::uint32_t>(s.size()));
  out.insert(out.end(), s.begin(), s.end());
}
void put_map(std::vector<std::uint8_t>& out, const Map& m) {
  std::vector<std::uint8_t> body;
  for (const auto& [k, v] : m) {
    put_string(body, k);
    put_string(body, v);
  }
  put_u32(out, static_cast<std::uint32_t>(body.size()));
  out.insert(out.end(), body.begin(), body.end());
}

namespace {

void put_record(std::vector<std::uint8_t>& out, Op op, const std::vector<std::uint8_t>& content) {
  put_u8(out, static_cast<std::uint8_t>(op));
  put_u64(out, content.size());
  out.insert(out.end(), content.begin(), content.end());
}

std::vector<std::uint8_t> schema_content(std::uint16_t id, const std::string& name,
                                         const std::string& encoding, const std::string& data) {
  std::vector<std::uint8_t> c;
  put_u16(c, id);
  put_string(c, name);
  put_string(c, encoding);
  put_string(c, data);  // uint32 length-prefixed bytes: the same layout as a String
  return c;
}

std::vector<std::uint8_t> channel_content(std::uint16_t id, std::uint16_t schema_id,
                                          const std::string& topic, const std::string& encoding,
                                          const Map& metadata) {
  std::vector<std::uint8_t> c;
  put_u16(c, id);
  put_u16(c, schema_id);
  put_string(c, topic);
  put_string(c, encoding);
  put_map(c, metadata);
  return c;
}

}  // namespace

Writer::Writer(Sink sink, const std::string& profile, const std::string& library,
               std::size_t chunk_size, Compression compression)
    : sink_(std::move(sink)), chunk_size_(chunk_size), compression_(std::move(compression)) {
  emit(kMagic);
  std::vector<std::uint8_t> c;
  put_string(c, profile);
  put_string(c, library);
  emit_record(Op::kHeader, c);
}

void Writer::emit(std::span<const std::uint8_t> bytes) {
  if (bytes.empty()) return;
  if (!finished_) data_crc_.process_bytes(bytes.data(), bytes.size());
  offset_ += bytes.size();
  sink_(bytes);
}

void Writer::emit_record(Op op, const std::vector<std::uint8_t>& content) {
  std::vector<std::uint8_t> r;
  r.reserve(9 + content.size());
  put_record(r, op, content);
  emit(r);
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding,
                                 const std::string& data) {
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);
  schemas_.push_back({id, name, encoding, data});
  put_record(chunk_, Op::kSchema, schema_content(id, name, encoding, data));
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                  const std::string& message_encoding, const Map& metadata) {
  const auto id = static_cast<std::uint16_t>(channels_.size() + 1);
  channels_.push_back({id, schema_id, topic, message_encoding, metadata});
  put_record(chunk_, Op::kChannel,
             channel_content(id, schema_id, topic, message_encoding, metadata));
  counts_[id] = 0;
  return id;
}

void Writer::write_message(std::uint16_t channel_id, std::uint64_t log_time_ns,
                           std::span<const std::uint8_t> data) {
  std::vector<std::uint8_t> c;
  c.reserve(22 + data.size());
  put_u16(c, channel_id);
  put_u32(c, ++sequence_[channel_id]);
  put_u64(c, log_time_ns);
  put_u64(c, log_time_ns);  // publish time: the log time (the spec's rule when unknown)
  c.insert(c.end(), data.begin(), data.end());
  chunk_index_[channel_id].push_back({log_time_ns, chunk_.size()});
  put_record(chunk_, Op::kMessage, c);
  if (!chunk_has_messages_) {
    chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
    chunk_has_messages_ = true;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (message_count_ == 0) start_ns_ = end_ns_ = log_time_ns;
  start_ns_ = std::min(start_ns_, log_time_ns);
  end_ns_ = std::max(end_ns_, log_time_ns);
  ++message_count_;
  ++counts_[channel_id];
  if (chunk_.size() >= chunk_size_) flush_chunk();
}

void Writer::write_message(std::uint16_t channel_id, std::uint64_t log_time_ns,
                           const std::string& data) {
  write_message(channel_id, log_time_ns,
                std::span(reinterpret_cast<const std::uint8_t*>(data.data()), data.size()));
}

void Writer::add_metadata(const std::string& name, const Map& metadata) {
  flush_chunk();  // metadata never goes inside a chunk
  std::vector<std::uint8_t> c;
  put_string(c, name);
  put_map(c, metadata);
  const std::uint64_t at = offset_;
  emit_record(Op::kMetadata, c);
  metadata_index_.emplace_back(at, offset_ - at, name);
}

std::uint64_t Writer::message_count(std::uint16_t channel_id) const {
  const auto it = counts_.find(channel_id);
  return it == counts_.end() ? 0 : it->second;
}

void Writer::flush_chunk() {
  if (chunk_.empty()) return;
  boost::crc_32_type crc;
  crc.process_bytes(chunk_.data(), chunk_.size());
  std::vector<std::uint8_t> packed;
  const bool compress = !compression_.name.empty() && compression_.compress;
  if (compress) packed = compression_.compress(chunk_);
  const std::vector<std::uint8_t>& records = compress ? packed : chunk_;
  std::vector<std::uint8_t> c;
  c.reserve(records.size() + 48);
  put_u64(c, chunk_has_messages_ ? chunk_start_ns_ : 0);
  put_u64(c, chunk_has_messages_ ? chunk_end_ns_ : 0);
  put_u64(c, chunk_.size());   // uncompressed size
  put_u32(c, crc.checksum());  // of the uncompressed records
  put_string(c, compress ? compression_.name : std::string());
  put_u64(c, records.size());
  c.insert(c.end(), records.begin(), records.end());
  ChunkIndex ci{};
  ci.compression = compress ? compression_.name : std::string();
  ci.compressed_size = records.size();
  ci.start_ns = chunk_has_messages_ ? chunk_start_ns_ : 0;
  ci.end_ns = chunk_has_messages_ ? chunk_end_ns_ : 0;
  ci.offset = offset_;
  emit_record(Op::kChunk, c);
  ci.length = offset_ - ci.offset;
  ci.size = chunk_.size();
  // One Message Index per channel with messages in the chunk, right after it.
  const std::uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::vector<std::uint8_t> m;
    put_u16(m, channel);
    put_u32(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      put_u64(m, t);
      put_u64(m, off);
    }
    ci.index_offsets[channel] = offset_;
    emit_record(Op::kMessageIndex, m);
  }
  ci.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void Writer::finish() {
  if (finished_) return;
  flush_chunk();
  {
    std::vector<std::uint8_t> c;
    put_u32(c, data_crc_.checksum());  // every byte before the Data End record
    emit_record(Op::kDataEnd, c);
  }
  finished_ = true;  // data_crc_ is complete; the summary has a CRC of its own
  // The summary section, grouped by opcode, each group's place kept for its Summary Offset.
  boost::crc_32_type summary_crc;
  const std::uint64_t summary_start = offset_;
  std::vector<std::tuple<Op, std::uint64_t, std::uint64_t>> groups;
  std::vector<std::uint8_t> out;
  auto group = [&](Op op, const std::vector<std::vector<std::uint8_t>>& contents) {
    if (contents.empty()) return;
    const std::uint64_t start = summary_start + out.size();
    for (const auto& c : contents) put_record(out, op, c);
    groups.emplace_back(op, start, summary_start + out.size() - start);
  };
  std::vector<std::vector<std::uint8_t>> contents;
  for (const Schema& s : schemas_)
    contents.push_back(schema_content(s.id, s.name, s.encoding, s.data));
  group(Op::kSchema, contents);
  contents.clear();
  for (const Channel& ch : channels_) {
    contents.push_back(channel_content(ch.id, ch.schema_id, ch.topic, ch.encoding, ch.metadata));
  }
  group(Op::kChannel, contents);
  {
    std::vector<std::uint8_t> c;
    put_u64(c, message_count_);
    put_u16(c, static_cast<std::uint16_t>(schemas_.size()));
    put_u32(c, static_cast<std::uint32_t>(channels_.size()));
    put_u32(c, 0);  // attachments
    put_u32(c, static_cast<std::uint32_t>(metadata_index_.size()));
    put_u32(c, static_cast<std::uint32_t>(chunk_indexes_.size()));
    put_u64(c, message_count_ ? start_ns_ : 0);
    put_u64(c, message_count_ ? end_ns_ : 0);
    std::vector<std::uint8_t> counts;
    for (const auto& [id, n] : counts_) {
      put_u16(counts, id);
      put_u64(counts, n);
    }
    put_u32(c, static_cast<std::uint32_t>(counts.size()));
    c.insert(c.end(), counts.begin(), counts.end());
    group(Op::kStatistics, {c});
  }
  contents.clear();
  for (const auto& [at, length, name] : metadata_index_) {
    std::vector<std::uint8_t> c;
    put_u64(c, at);
    put_u64(c, length);
    put_string(c, name);
    contents.push_back(std::move(c));
  }
  group(Op::kMetadataIndex, contents);
  contents.clear();
  for (const ChunkIndex& ci : chunk_indexes_) {
    std::vector<std::uint8_t> c;
    put_u64(c, ci.start_ns);
    put_u64(c, ci.end_ns);
    put_u64(c, ci.offset);
    put_u64(c, ci.length);
    std::vector<std::uint8_t> offsets;
    for (const auto& [channel, at] : ci.index_offsets) {
      put_u16(offsets, channel);
      put_u64(offsets, at);
    }
    put_u32(c, static_cast<std::uint32_t>(offsets.size()));
    c.insert(c.end(), offsets.begin(), offsets.end());
    put_u64(c, ci.index_length);
    put_string(c, ci.compression);
    put_u64(c, ci.compressed_size);
    put_u64(c, ci.size);
    contents.push_back(std::move(c));
  }
  group(Op::kChunkIndex, contents);
  const std::uint64_t summary_offset_start = summary_start + out.size();
  for (const auto& [op, start, length] : groups) {
    std::vector<std::uint8_t> c;
    put_u8(c, static_cast<std::uint8_t>(op));
    put_u64(c, start);
    put_u64(c, length);
    put_record(out, Op::kSummaryOffset, c);
  }
  // Footer: its CRC covers the summary, the summary offsets and the footer up to its last
  // offset field.
  put_u8(out, static_cast<std::uint8_t>(Op::kFooter));
  put_u64(out, 20);
  put_u64(out, summary_start);
  put_u64(out, summary_offset_start);
  summary_crc.process_bytes(out.data(), out.size());
  put_u32(out, summary_crc.checksum());
  out.insert(out.end(), std::begin(kMagic), std::end(kMagic));
  emit(out);
}

}  // namespace ground::mcap
