#include "ground/runlog.hpp"

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include <fmt/core.h>
#include <boost/crc.hpp>

#include "ground/error.hpp"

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

void append_record(std::vector<std::uint8_t>& out, RecordKind kind, std::uint64_t t_us,
                   std::span<const std::uint8_t> payload) {
  do {
    const std::size_t n = std::min(payload.size(), kMaxRecordPayload);
    const std::size_t start = out.size();
    out.push_back(kSync);
    out.push_back(static_cast<std::uint8_t>(kind));
    put_u16(out, static_cast<std::uint16_t>(n));
    put_u64(out, t_us);
    out.insert(out.end(), payload.begin(), payload.begin() + static_cast<std::ptrdiff_t>(n));
    put_u32(out, crc32(std::span(out).subspan(start)));
    payload = payload.subspan(n);
  } while (!payload.empty());
}

Parser::Parser(std::span<const std::uint8_t> data, std::string name)
    : data_(data), name_(std::move(name)) {
  if (data_.size() < kMagicSize || !std::equal(kMagic.begin(), kMagic.end(), data_.begin())) {
    throw ConfigError(fmt::format("{}: not a ground run log (bad magic)", name_));
  }
  constexpr std::size_t fixed = kMagicSize + 2 + 2 + 4;
  if (data_.size() < fixed + 4) {
    throw ConfigError(
        fmt::format("{}: run log header is truncated ({} bytes)", name_, data_.size()));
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
  if (json_len > data_.size() - fixed - 4) {
    throw ConfigError(fmt::format("{}: run log header is truncated (JSON of {} bytes announced)",
                                  name_, json_len));
  }
  const std::uint32_t crc = get_u32(&data_[fixed + json_len]);
  if (crc32(data_.subspan(kMagicSize, fixed - kMagicSize + json_len)) != crc) {
    throw ConfigError(fmt::format("{}: run log header is corrupt (CRC mismatch)", name_));
  }
  const auto* text = reinterpret_cast<const char*>(&data_[fixed]);
  header_ = nlohmann::json::parse(text, text + json_len, nullptr, false);
  if (header_.is_discarded() || !header_.is_object()) {
    throw ConfigError(fmt::format("{}: run log header is not a JSON object", name_));
  }
  pos_ = fixed + json_len + 4;
}

namespace {

// A whole record with a valid CRC starts at data[pos].
bool valid_record_at(std::span<const std::uint8_t> data, std::size_t pos) {
  if (data.size() - pos < kRecordOverhead || data[pos] != kSync) return false;
  const std::size_t total = kRecordOverhead + get_u16(&data[pos + 2]);
  if (total > data.size() - pos) return false;
  return crc32(data.subspan(pos, total - 4)) == get_u32(&data[pos + total - 4]);
}

}  // namespace

std::optional<Record> Parser::next() {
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
  while (pos_ < data_.size()) {
    const std::size_t left = data_.size() - pos_;
    const std::uint8_t* p = &data_[pos_];
    if (p[0] != kSync) {
      // A record should start here (the previous one ended here, or we are resynchronising):
      // a damaged sync byte is a corrupt record too. Scan for the next sync byte.
      skip_corrupt_byte();
      continue;
    }
    if (left < kRecordOverhead) {
      stats_.torn_tail = true;
      stats_.torn_bytes = left;
      pos_ = data_.size();
      return std::nullopt;
    }
    const std::size_t len = get_u16(p + 2);
    const std::size_t total = kRecordOverhead + len;
    if (total > left) {
      // Past the end of the file: a torn tail, unless a valid record follows, in which case
      // this length is damaged (a corrupt record in the middle). The scan is bounded: a torn
      // record is shorter than kRecordOverhead + kMaxRecordPayload.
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
    const std::size_t offset = pos_;
    pos_ += total;
    if (!known_kind(p[1])) {
      ++stats_.unknown_kinds;
      resyncing = false;
      continue;
    }
    ++stats_.records;
    return Record{static_cast<RecordKind>(p[1]), get_u64(p + 4), std::span(p + 12, len), offset};
  }
  if (resyncing) {
    // Corruption ran to the end of the file without another valid record: that is a torn or
    // damaged tail, already counted as one corrupt record.
    stats_.torn_tail = true;
  }
  return std::nullopt;
}

std::vector<std::uint8_t> read_file(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw ConfigError(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  std::vector<std::uint8_t> data;
  // Read straight into the vector, sized from the file (a log is read whole, often tens of MB):
  // no chunk copies, no regrowth. A file that grows meanwhile is read to its end all the same.
  std::error_code size_ec;
  const auto size = std::filesystem::file_size(path, size_ec);
  data.resize(size_ec ? std::size_t{1} << 16 : static_cast<std::size_t>(size) + 1);
  std::size_t used = 0, n;
  while ((n = std::fread(data.data() + used, 1, data.size() - used, f.get())) > 0) {
    used += n;
    if (used == data.size()) data.resize(data.size() * 2);
  }
  data.resize(used);
  if (std::ferror(f.get()))
    throw ConfigError(fmt::format("{}: read error: {}", path, std::strerror(errno)));
  return data;
}

}  // namespace ground::runlog
