#include "ground/runlog.hpp"

#include <array>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include <unistd.h>

#include <fmt/core.h>
#include <boost/crc.hpp>

#include "ground/error.hpp"
#include "ground/input_file.hpp"
#include "ground/jsonconf.hpp"

namespace ground::runlog {
namespace {

constexpr std::array<std::uint8_t, kMagicSize> kMagic = {'G',  'L',  'O',  'G',
                                                         '\r', '\n', 0x1A, '\n'};

void put_u16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put_u64(std::vector<std::uint8_t>& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
std::uint16_t get_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
std::uint64_t get_u64(const std::uint8_t* p) {
  return static_cast<std::uint64_t>(get_u32(p)) |
         (static_cast<std::uint64_t>(get_u32(p + 4)) << 32);
}

bool known_kind(std::uint8_t k) {
  return k >= 1 && k <= 4;
}

}  // namespace

const char* kind_name(RecordKind kind) {
  switch (kind) {
    case RecordKind::kTx:
      return "tx";
    case RecordKind::kRx:
      return "rx";
    case RecordKind::kNote:
      return "note";
    case RecordKind::kTruth:
      return "truth";
  }
  return "?";
}

std::uint32_t crc32(std::span<const std::uint8_t> data) {
  // CRC-32/ISO-HDLC: poly 0x04C11DB7 reflected, init and xorout 0xFFFFFFFF.
  boost::crc_32_type crc;
  crc.process_bytes(data.data(), data.size());
  return crc.checksum();
}

void append_header(std::vector<std::uint8_t>& out, const nlohmann::json& header) {
  const std::string text = header.dump();
  out.insert(out.end(), kMagic.begin(), kMagic.end());
  const std::size_t start = out.size();
  put_u16(out, kFormatVersion);
  put_u16(out, 0);
  put_u32(out, static_cast<std::uint32_t>(text.size()));
  out.insert(out.end(), text.begin(), text.end());
  put_u32(out, crc32(std::span(out).subspan(start)));
}

namespace {

// COBS (as on the wire, protocol/PROTOCOL.md): `in` encoded without 0x00 bytes, appended to out.
void cobs_encode(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out) {
  std::size_t code_at = out.size();
  out.push_back(0);
  std::uint8_t code = 1;
  for (const std::uint8_t b : in) {
    if (b != 0) {
      out.push_back(b);
      ++code;
    }
    if (b == 0 || code == 0xFF) {
      out[code_at] = code;
      code_at = out.size();
      out.push_back(0);
      code = 1;
    }
  }
  out[code_at] = code;
}

// Decodes one COBS block (no 0x00 in it) into out; false when it is malformed.
bool cobs_decode(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out) {
  out.clear();
  std::size_t i = 0;
  while (i < in.size()) {
    const std::uint8_t code = in[i++];
    if (code == 0 || code - 1u > in.size() - i) return false;
    out.insert(out.end(), in.begin() + static_cast<std::ptrdiff_t>(i),
               in.begin() + static_cast<std::ptrdiff_t>(i + code - 1u));
    i += code - 1u;
    if (code != 0xFF && i < in.size()) out.push_back(0);
  }
  return true;
}

// The longest encoded record: the fields and the largest payload, one COBS code byte per 254
// bytes and one more, the delimiter.
constexpr std::size_t kMaxEncodedRecord =
    kRecordFields + kMaxRecordPayload + (kRecordFields + kMaxRecordPayload) / 254 + 2;
// Version 1: a damaged length is told from a torn tail by looking for a valid record after it,
// within the longest record.
constexpr std::size_t kWindowV1 = 2 * (kRecordOverheadV1 + kMaxRecordPayload);
constexpr std::size_t kReadChunk = std::size_t{256} << 10;

}  // namespace

void append_record(std::vector<std::uint8_t>& out, RecordKind kind, std::uint64_t t_us,
                   std::span<const std::uint8_t> payload) {
  std::vector<std::uint8_t> raw;
  do {
    const std::size_t n = std::min(payload.size(), kMaxRecordPayload);
    raw.clear();
    raw.push_back(static_cast<std::uint8_t>(kind));
    put_u16(raw, static_cast<std::uint16_t>(n));
    put_u64(raw, t_us);
    raw.insert(raw.end(), payload.begin(), payload.begin() + static_cast<std::ptrdiff_t>(n));
    put_u32(raw, crc32(raw));
    cobs_encode(raw, out);
    out.push_back(0x00);
    payload = payload.subspan(n);
  } while (!payload.empty());
}

Parser::Parser(std::span<const std::uint8_t> data, std::string name)
    : name_(std::move(name)), data_(data) {
  read_header();
}

Parser::Parser(const std::string& path) : name_(path), fd_(open_regular_file(path)), eof_(false) {
  try {
    read_header();
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

Parser::~Parser() {
  if (fd_ >= 0) ::close(fd_);
}

void Parser::fill(std::size_t want) {
  if (eof_ || left() >= want) return;
  // Keep the unread bytes, at the front of the window.
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(pos_));
  base_ += pos_;
  pos_ = 0;
  while (!eof_ && buf_.size() < want) {
    const std::size_t have = buf_.size();
    buf_.resize(have + std::max(kReadChunk, want - have));
    const ssize_t n = ::read(fd_, buf_.data() + have, buf_.size() - have);
    if (n < 0 && errno == EINTR) {
      buf_.resize(have);
      continue;
    }
    if (n < 0) {
      const int e = errno;
      buf_.resize(have);
      throw ConfigError(fmt::format("{}: read error: {}", name_, std::strerror(e)));
    }
    buf_.resize(have + static_cast<std::size_t>(n));
    if (n == 0) eof_ = true;
  }
  data_ = buf_;
}

void Parser::read_header() {
  constexpr std::size_t fixed = kMagicSize + 2 + 2 + 4;
  fill(fixed + 4);
  if (left() < kMagicSize || !std::equal(kMagic.begin(), kMagic.end(), data_.begin())) {
    throw ConfigError(fmt::format("{}: not a ground run log (bad magic)", name_));
  }
  if (left() < fixed + 4) {
    throw ConfigError(fmt::format("{}: run log header is truncated ({} bytes)", name_, left()));
  }
  version_ = get_u16(&data_[kMagicSize]);
  if (version_ > kFormatVersion) {
    throw ConfigError(fmt::format(
        "{}: run log format version {} is newer than this tool reads (up to {}); upgrade ground",
        name_, version_, kFormatVersion));
  }
  if (version_ == 0)
    throw ConfigError(fmt::format("{}: run log format version 0 is invalid", name_));
  const std::uint32_t json_len = get_u32(&data_[kMagicSize + 4]);
  if (json_len > kMaxHeaderJson) {
    throw ConfigError(
        fmt::format("{}: run log header is corrupt (JSON of {} bytes announced, "
                    "more than the {} MiB a header may have)",
                    name_, json_len, kMaxHeaderJson >> 20));
  }
  fill(fixed + json_len + 4);
  if (json_len > left() - fixed - 4) {
    throw ConfigError(fmt::format("{}: run log header is truncated (JSON of {} bytes announced)",
                                  name_, json_len));
  }
  const std::uint32_t crc = get_u32(&data_[fixed + json_len]);
  if (crc32(data_.subspan(kMagicSize, fixed - kMagicSize + json_len)) != crc) {
    throw ConfigError(fmt::format("{}: run log header is corrupt (CRC mismatch)", name_));
  }
  const auto* text = reinterpret_cast<const char*>(&data_[fixed]);
  header_ = jsonconf::parse(std::string_view(text, json_len), name_ + " (header)");
  if (!header_.is_object()) {
    throw ConfigError(fmt::format("{}: run log header is not a JSON object", name_));
  }
  pos_ = fixed + json_len + 4;
}

bool Parser::time_ok(RecordKind kind, std::uint64_t t_us) {
  const bool link = kind == RecordKind::kTx || kind == RecordKind::kRx;
  if (t_us > kMaxRecordTimeUs || (link && last_link_t_us_ && t_us < *last_link_t_us_)) {
    ++stats_.bad_times;
    ++stats_.corrupt_records;
    return false;
  }
  if (link) last_link_t_us_ = t_us;
  return true;
}

std::optional<Record> Parser::next() {
  return version_ == 1 ? next_v1() : next_v2();
}

std::optional<Record> Parser::next_v2() {
  while (true) {
    fill(kMaxEncodedRecord);
    if (left() == 0) return std::nullopt;
    const std::uint8_t* p = &data_[pos_];
    const auto* zero =
        static_cast<const std::uint8_t*>(std::memchr(p, 0, std::min(left(), kMaxEncodedRecord)));
    if (!zero) {
      if (eof_ && left() < kMaxEncodedRecord) {
        // The file ends inside a record: a torn tail, never decoded.
        stats_.torn_tail = true;
        stats_.torn_bytes = left();
        pos_ = data_.size();
        return std::nullopt;
      }
      // Longer than any record without a delimiter: damage. Skip it; the next 0x00 ends it.
      ++stats_.corrupt_records;
      stats_.skipped_bytes += kMaxEncodedRecord;
      pos_ += kMaxEncodedRecord;
      continue;
    }
    const std::size_t n = static_cast<std::size_t>(zero - p);
    const std::uint64_t offset = base_ + pos_;
    pos_ += n + 1;
    if (n == 0) {
      // Two delimiters in a row: a damaged byte turned 0x00 (the damaged record after it is
      // the one counted as corrupt).
      ++stats_.skipped_bytes;
      continue;
    }
    const bool decoded = n > 0 && cobs_decode(std::span(p, n), rec_);
    if (!decoded || rec_.size() < kRecordFields ||
        get_u16(&rec_[1]) != rec_.size() - kRecordFields ||
        crc32(std::span(rec_).first(rec_.size() - 4)) != get_u32(&rec_[rec_.size() - 4])) {
      ++stats_.corrupt_records;
      stats_.skipped_bytes += n + 1;
      continue;
    }
    if (!known_kind(rec_[0])) {
      ++stats_.unknown_kinds;
      continue;
    }
    const auto kind = static_cast<RecordKind>(rec_[0]);
    const std::uint64_t t_us = get_u64(&rec_[3]);
    if (!time_ok(kind, t_us)) {
      stats_.skipped_bytes += n + 1;
      continue;
    }
    ++stats_.records;
    return Record{kind, t_us, std::span(rec_).subspan(11, rec_.size() - kRecordFields), offset,
                  n + 1};
  }
}

namespace {

// Version 1: a whole record with a valid CRC starts at data[pos].
bool valid_record_at(std::span<const std::uint8_t> data, std::size_t pos) {
  if (data.size() - pos < kRecordOverheadV1 || data[pos] != kSync) return false;
  const std::size_t total = kRecordOverheadV1 + get_u16(&data[pos + 2]);
  if (total > data.size() - pos) return false;
  return crc32(data.subspan(pos, total - 4)) == get_u32(&data[pos + total - 4]);
}

}  // namespace

std::optional<Record> Parser::next_v1() {
  bool resyncing = false;
  // One byte of a corrupt record: counted once per corrupt stretch, skipped byte by byte.
  auto skip_corrupt_byte = [&] {
    if (!resyncing) {
      ++stats_.corrupt_records;
      resyncing = true;
    }
    ++stats_.skipped_bytes;
    ++pos_;
  };
  while (true) {
    // The window holds two of the longest records unless the file ends sooner, so "past the
    // end of the window" below means past the end of the file.
    fill(kWindowV1);
    if (left() == 0) break;
    const std::size_t left = this->left();
    const std::uint8_t* p = &data_[pos_];
    if (p[0] != kSync) {
      // A record should start here (the previous one ended here, or we are resynchronising):
      // a damaged sync byte is a corrupt record too. Scan for the next sync byte.
      skip_corrupt_byte();
      continue;
    }
    if (left < kRecordOverheadV1) {
      stats_.torn_tail = true;
      stats_.torn_bytes = left;
      pos_ = data_.size();
      return std::nullopt;
    }
    const std::size_t len = get_u16(p + 2);
    const std::size_t total = kRecordOverheadV1 + len;
    if (total > left) {
      // Past the end of the file: a torn tail, unless a valid record follows, in which case
      // this length is damaged (a corrupt record in the middle). The scan is bounded: a torn
      // record is shorter than kRecordOverheadV1 + kMaxRecordPayload.
      bool later = resyncing;
      for (std::size_t q = pos_ + 1; !later && q < data_.size(); ++q)
        later = valid_record_at(data_, q);
      if (!later) {
        // The last record runs past the end of the file: a torn tail.
        stats_.torn_tail = true;
        stats_.torn_bytes = left;
        pos_ = data_.size();
        return std::nullopt;
      }
      skip_corrupt_byte();
      continue;
    }
    const std::uint32_t crc = get_u32(p + total - 4);
    if (crc32(std::span(p, total - 4)) != crc) {
      skip_corrupt_byte();
      continue;
    }
    const std::uint64_t offset = base_ + pos_;
    pos_ += total;
    if (!known_kind(p[1])) {
      ++stats_.unknown_kinds;
      resyncing = false;
      continue;
    }
    const auto kind = static_cast<RecordKind>(p[1]);
    if (!time_ok(kind, get_u64(p + 4))) {
      resyncing = false;
      continue;
    }
    ++stats_.records;
    return Record{kind, get_u64(p + 4), std::span(p + 12, len), offset, total};
  }
  if (resyncing) {
    // Corruption ran to the end of the file without another valid record: that is a torn or
    // damaged tail, already counted as one corrupt record.
    stats_.torn_tail = true;
  }
  return std::nullopt;
}

std::vector<std::uint8_t> read_file(const std::string& path) {
  const int fd = open_regular_file(path);
  std::vector<std::uint8_t> data;
  std::size_t used = 0;
  while (true) {
    if (used == data.size()) data.resize(std::max<std::size_t>(1 << 16, data.size() * 2));
    const ssize_t n = ::read(fd, data.data() + used, data.size() - used);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const int e = errno;
      ::close(fd);
      throw ConfigError(fmt::format("{}: read error: {}", path, std::strerror(e)));
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  ::close(fd);
  data.resize(used);
  return data;
}

std::vector<std::uint8_t> encode_truth(const TruthValues& t) {
  std::vector<std::uint8_t> out;
  out.reserve(kTruthPayloadSize);
  for (const double v : {t.t_s, t.x, t.y, t.theta, t.v, t.omega, t.cx, t.cy, t.ref_x, t.ref_y})
    put_u64(out, std::bit_cast<std::uint64_t>(v));
  return out;
}

bool decode_truth(std::span<const std::uint8_t> payload, TruthValues& out) {
  if (payload.size() != kTruthPayloadSize) return false;
  const auto at = [&](std::size_t i) { return std::bit_cast<double>(get_u64(&payload[8 * i])); };
  out = TruthValues{at(0), at(1), at(2), at(3), at(4), at(5), at(6), at(7), at(8), at(9)};
  return true;
}

}  // namespace ground::runlog
