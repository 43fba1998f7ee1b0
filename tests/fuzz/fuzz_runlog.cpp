// libFuzzer target: the run-log reader (runlog::Parser, versions 1 and 2) and the analyzer
// (analyze_log: the NOTE, TX and RX records through RunAnalyzer).
//
// The first byte picks the mode:
//   even: the rest is a log file as it is (magic, header, records): mutations of real logs
//         (the seed corpus) exercise resynchronisation, torn tails and damaged headers;
//   odd:  CRC fix-up: the rest describes a log that is written with valid CRCs and framing,
//         so mutations reach past the checksums into the header JSON, the records' times and
//         the payloads the analyzer decodes: a JSON header text up to the first 0x00, then
//         records [kind:u8][t_delta:u8][len:u8][payload...]. Bit 1 of the first byte writes
//         version 1 framing instead of version 2.
// Checks beyond "no crash, no sanitizer report": every record delivered has a known kind, a
// time within kMaxRecordTimeUs, TX/RX times monotonic; errors are ConfigError only.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <string>
#include <vector>

#include "ground/analysis.hpp"
#include "ground/error.hpp"
#include "ground/runlog.hpp"

namespace {

void require(bool ok) {
  if (!ok) std::abort();
}

void put32(std::vector<std::uint8_t>& out, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i)
    out[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
}

// A log with valid CRCs from the description in `in` (see above).
std::vector<std::uint8_t> fixed_up(std::span<const std::uint8_t> in, bool v1) {
  std::size_t i = 0;
  std::string json;
  while (i < in.size() && in[i] != 0) json.push_back(static_cast<char>(in[i++]));
  ++i;
  std::vector<std::uint8_t> out;
  ground::runlog::append_header(out, nlohmann::json::object());
  // Replace the header's JSON text ("{}") with the input's, and fix the length and the CRC.
  out.resize(ground::runlog::kMagicSize + 8);
  if (v1) out[ground::runlog::kMagicSize] = 1;
  out.insert(out.end(), json.begin(), json.end());
  put32(out, ground::runlog::kMagicSize + 4, static_cast<std::uint32_t>(json.size()));
  const std::uint32_t crc =
      ground::runlog::crc32(std::span(out).subspan(ground::runlog::kMagicSize));
  out.resize(out.size() + 4);
  put32(out, out.size() - 4, crc);
  std::uint64_t t = 1000;
  while (i + 3 <= in.size()) {
    const std::uint8_t kind = in[i];
    t += in[i + 1] * 997u;
    const std::size_t len = std::min<std::size_t>(in[i + 2], in.size() - i - 3);
    const std::span<const std::uint8_t> payload = in.subspan(i + 3, len);
    i += 3 + len;
    if (!v1) {
      ground::runlog::append_record(out, static_cast<ground::runlog::RecordKind>(kind), t, payload);
      continue;
    }
    const std::size_t start = out.size();
    out.push_back(ground::runlog::kSync);
    out.push_back(kind);
    out.push_back(static_cast<std::uint8_t>(len));
    out.push_back(0);
    for (int b = 0; b < 8; ++b) out.push_back(static_cast<std::uint8_t>(t >> (8 * b)));
    out.insert(out.end(), payload.begin(), payload.end());
    const std::uint32_t rc = ground::runlog::crc32(std::span(out).subspan(start));
    out.resize(out.size() + 4);
    put32(out, out.size() - 4, rc);
  }
  return out;
}

void check_parser(std::span<const std::uint8_t> log) {
  try {
    ground::runlog::Parser p(log, "fuzz");
    std::uint64_t last = 0;
    while (const auto r = p.next()) {
      const auto k = static_cast<unsigned>(r->kind);
      require(k >= 1 && k <= 4);
      require(r->t_us <= ground::runlog::kMaxRecordTimeUs);
      if (r->kind == ground::runlog::RecordKind::kTx ||
          r->kind == ground::runlog::RecordKind::kRx) {
        require(r->t_us >= last);
        last = r->t_us;
      }
      require(r->offset + r->size <= log.size());
    }
  } catch (const ground::ConfigError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::span<const std::uint8_t> in(data + 1, size - 1);
  const std::vector<std::uint8_t> log = (data[0] & 1)
                                            ? fixed_up(in, (data[0] & 2) != 0)
                                            : std::vector<std::uint8_t>(in.begin(), in.end());
  check_parser(log);
  try {
    // One parser: the options come from its header, then the analysis reads its records (as
    // `ground replay` does with a streamed log).
    ground::runlog::Parser parser(log, "fuzz");
    ground::AnalyzerOptions opt = ground::analyzer_options_for(parser.header());
    opt.keep_points = (data[0] & 4) != 0;
    const ground::LogAnalysis a = ground::analyze_log(parser, "fuzz", opt);
    (void)a.summary.to_json().dump();
  } catch (const ground::ConfigError&) {
  }
  return 0;
}
