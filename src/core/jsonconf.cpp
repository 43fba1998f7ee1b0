// jsonconf: the non-template parts (parsing, messages, scalar checks, text parsing).
#include "ground/jsonconf.hpp"

#include "ground/input_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>

namespace ground::jsonconf {

namespace {

// Tracks where the parser is (the keys of the open objects) to refuse duplicate keys and nesting
// deeper than kMaxDepth before anything recurses over the value, and to name the field an
// error is about.
class ParseGuard {
 public:
  explicit ParseGuard(const std::string& source) : source_(source) {}

  bool event(int depth, json::parse_event_t ev, json& parsed) {
    using E = json::parse_event_t;
    if (depth >= static_cast<int>(kMaxDepth)) {
      throw ConfigError(fmt::format("{}: invalid JSON: nested deeper than {} levels{}", source_,
                                    kMaxDepth, at()));
    }
    switch (ev) {
      case E::object_start:
        frames_.push_back({true, {}, {}});
        break;
      case E::array_start:
        frames_.push_back({false, {}, {}});
        break;
      case E::object_end:
      case E::array_end:
        if (!frames_.empty()) frames_.pop_back();
        break;
      case E::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (std::find(f.keys.begin(), f.keys.end(), f.key) != f.keys.end()) {
          throw ConfigError(
              fmt::format("{}: {}: duplicate key (each field may be given once)", source_, path()));
        }
        f.keys.push_back(f.key);
        break;
      }
      case E::value:
        break;
    }
    return true;
  }

  // "motor.resistance_ohm": the keys of the open objects down to the current one.
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (!f.object || f.key.empty()) continue;
      if (!p.empty()) p += '.';
      p += f.key;
    }
    return p;
  }
  std::string at() const {
    const std::string p = path();
    return p.empty() ? std::string() : " (at " + p + ")";
  }

 private:
  struct Frame {
    bool object;
    std::string key;                // the last key read in this object
    std::vector<std::string> keys;  // every key so far
  };
  const std::string& source_;
  std::vector<Frame> frames_;
};

}  // namespace

json parse(std::string_view text, const std::string& source) {
  ParseGuard guard(source);
  try {
    // allow_exceptions = true, ignore_comments = true.
    return json::parse(
        text.begin(), text.end(),
        [&](int depth, json::parse_event_t ev, json& parsed) {
          return guard.event(depth, ev, parsed);
        },
        true, true);
  } catch (const json::parse_error& e) {
    // nlohmann's message reads "[json.exception.parse_error.101] parse error at line 3,
    // column 7: syntax error ..."; keep the part after the bracketed id.
    std::string m = e.what();
    if (const auto p = m.find("] "); p != std::string::npos) m = m.substr(p + 2);
    throw ConfigError(source + ": invalid JSON: " + m);
  } catch (const json::exception& e) {
    // A number too large for a double (1e309: "number overflow parsing '1e309'"), named with the
    // field it was given for.
    std::string m = e.what();
    if (const auto p = m.find("] "); p != std::string::npos) m = m.substr(p + 2);
    if (e.id == 406) m += " (out of the range of a double)";
    throw ConfigError(source + ": invalid JSON: " + m + guard.at());
  }
}

json load_file(const std::string& path) {
  return parse(read_regular_file(path), path);
}

std::optional<double> parse_decimal(std::string_view t) {
  std::size_t i = 0;
  if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
  std::size_t digits = 0;
  for (; i < t.size() && std::isdigit(static_cast<unsigned char>(t[i])); ++i) ++digits;
  if (i < t.size() && t[i] == '.') {
    ++i;
    for (; i < t.size() && std::isdigit(static_cast<unsigned char>(t[i])); ++i) ++digits;
  }
  if (digits == 0) return std::nullopt;
  if (i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
    ++i;
    if (i < t.size() && (t[i] == '+' || t[i] == '-')) ++i;
    std::size_t exp_digits = 0;
    for (; i < t.size() && std::isdigit(static_cast<unsigned char>(t[i])); ++i) ++exp_digits;
    if (exp_digits == 0) return std::nullopt;
  }
  if (i != t.size()) return std::nullopt;
  double v = 0;
  const char* first = t.data() + (t[0] == '+' ? 1 : 0);
  const auto [ptr, ec] = std::from_chars(first, t.data() + t.size(), v);
  if (ec != std::errc() || ptr != t.data() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<std::uint64_t> parse_unsigned(std::string_view t) {
  if (t.empty() || !std::all_of(t.begin(), t.end(), [](char c) {
        return std::isdigit(static_cast<unsigned char>(c)) != 0;
      })) {
    return std::nullopt;
  }
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (ec != std::errc() || ptr != t.data() + t.size()) return std::nullopt;
  return v;
}

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;
}

namespace {

std::string number_text(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return fmt::format("{}", v);
}

// " in [lo, hi] unit", or less when there is no range or no unit.
std::string range_unit(const FieldInfo& info) {
  std::string d;
  if (info.range) {
    const Range& r = *info.range;
    const bool any = std::isinf(r.lo) && std::isinf(r.hi);
    if (!any) d += " in " + r.text();
  }
  if (!info.unit.empty() && info.unit != "1") d += " " + info.unit;
  return d;
}

std::string number_description(const FieldInfo& info, bool integer) {
  return (integer ? "an integer" : "a number") + range_unit(info);
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Levenshtein distance, case-insensitive: enough to catch typos in field names.
std::size_t edit_distance(std::string_view a_in, std::string_view b_in) {
  const std::string a = lower(a_in), b = lower(b_in);
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t sub = prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1);
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, sub});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

}  // namespace

std::string Range::text() const {
  return fmt::format("{}{}, {}{}", lo_open ? "(" : "[", number_text(lo), number_text(hi),
                     hi_open ? ")" : "]");
}

std::string FieldInfo::describe_value() const {
  switch (kind) {
    case Kind::kNumber:
      return number_description(*this, false);
    case Kind::kInteger:
      return number_description(*this, true);
    case Kind::kBoolean:
      return "true or false";
    case Kind::kString:
      if (!choices.empty()) return "one of: " + detail::join(choices, ", ");
      return "a string";
    case Kind::kVector:
      return fmt::format("an array of {} numbers", rows) + range_unit(*this);
    case Kind::kMatrix:
      return fmt::format("a {}x{} matrix [[...], ...] of numbers", rows, cols) + range_unit(*this);
    case Kind::kList:
      if (rows > 0)
        return fmt::format("an array of arrays of {} numbers", rows) + range_unit(*this);
      return "an array of numbers" + range_unit(*this);
    case Kind::kObject:
      return "an object";
  }
  return "a value";
}

std::string FieldInfo::doc_text() const {
  if (!fallback) return doc;
  const std::string value =
      fallback->is_string() ? fallback->get<std::string>() : detail::show(*fallback);
  return doc.empty() ? "default " + value : doc + " (default " + value + ")";
}

Where Where::child(const FieldInfo& info) const {
  if (source_->cli && !info.cli.empty()) return Where(*source_, "--" + info.cli);
  return child(std::string_view(info.name));
}

Where Where::child(std::string_view name) const {
  return Where(*source_, path_.empty() ? std::string(name) : path_ + "." + std::string(name));
}

Where Where::index(std::size_t i) const {
  return Where(*source_, fmt::format("{}[{}]", path_, i));
}

void Where::fail(std::string_view message) const {
  if (path_.empty()) throw ConfigError(fmt::format("{}: {}", source_->name, message));
  throw ConfigError(fmt::format("{}: {}: {}", source_->name, path_, message));
}

void Where::fail_value(const json& value, std::string_view message) const {
  throw ConfigError(fmt::format("{}: {} = {} {}", source_->name,
                                path_.empty() ? std::string("value") : path_, detail::show(value),
                                message));
}

namespace detail {

std::string show(const json& value) {
  std::string s;
  if (value.is_number_float()) {
    s = number_text(value.get<double>());
    if (std::isnan(value.get<double>())) s = "nan";
  } else {
    s = value.dump();
  }
  constexpr std::size_t kMax = 60;
  if (s.size() > kMax) s = s.substr(0, kMax - 3) + "...";
  return s;
}

std::string suggest(std::string_view key, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = std::string::npos;
  const std::string k = lower(key);
  for (const auto& c : candidates) {
    const std::string lc = lower(c);
    // "resistance" for "resistance_ohm": the unit suffix was left out (or added).
    if (lc.rfind(k + "_", 0) == 0 || k.rfind(lc + "_", 0) == 0) return c;
    const std::size_t d = edit_distance(k, lc);
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  const std::size_t limit = std::max<std::size_t>(2, key.size() / 4);
  return best_d <= limit ? best : std::string();
}

std::string join(const std::vector<std::string>& items, std::string_view sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i) out += sep;
    out += items[i];
  }
  return out;
}

namespace {
double checked_number(const json& j, const FieldInfo& info, const Where& w, bool integer) {
  if (!j.is_number()) {
    w.fail("expected " + number_description(info, integer) + ", got " + show(j));
  }
  const double v = j.get<double>();
  if (!std::isfinite(v)) {
    w.fail_value(j, "is not a finite number; expected " + number_description(info, integer));
  }
  if (integer && !j.is_number_integer() && v != std::floor(v)) {
    w.fail_value(j, "is not an integer; expected " + number_description(info, integer));
  }
  if (info.range && !info.range->contains(v)) {
    std::string m = "is out of range " + info.range->text();
    if (!info.unit.empty() && info.unit != "1") m += " " + info.unit;
    if (const std::string doc = info.doc_text(); !doc.empty()) m += " (" + doc + ")";
    w.fail_value(j, m);
  }
  return v;
}
}  // namespace

double read_number(const json& j, const FieldInfo& info, const Where& w) {
  return checked_number(j, info, w, false);
}

double read_integer(const json& j, const FieldInfo& info, const Where& w) {
  return checked_number(j, info, w, true);
}

bool read_bool(const json& j, const FieldInfo& info, const Where& w) {
  if (!j.is_boolean()) w.fail("expected " + info.describe_value() + ", got " + show(j));
  return j.get<bool>();
}

std::string read_string(const json& j, const FieldInfo& info, const Where& w) {
  if (!j.is_string()) w.fail("expected " + info.describe_value() + ", got " + show(j));
  return j.get<std::string>();
}

void expect_array(const json& j, std::size_t n, const FieldInfo& info, const Where& w) {
  if (!j.is_array()) w.fail("expected " + info.describe_value() + ", got " + show(j));
  if (n != 0 && j.size() != n) {
    w.fail(fmt::format("expected {} elements, got {}: {}", n, j.size(), show(j)));
  }
}

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

json number_from_text(std::string_view text, const FieldInfo& info, const Where& w) {
  const std::string_view t = trim(text);
  const std::optional<double> parsed = parse_decimal(t);
  if (!parsed) {
    w.fail_value(
        json(std::string(text)),
        "is not a number; expected " + number_description(info, info.kind == Kind::kInteger));
  }
  const double v = *parsed;
  // Integers stay integers in JSON so that integer fields accept them as such.
  if (info.kind == Kind::kInteger && v == std::floor(v) && std::fabs(v) < 9.0e15) {
    return json(static_cast<long long>(v));
  }
  return json(v);
}

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const std::size_t p = s.find(sep, start);
    parts.push_back(
        s.substr(start, p == std::string_view::npos ? std::string_view::npos : p - start));
    if (p == std::string_view::npos) break;
    start = p + 1;
  }
  return parts;
}

}  // namespace

json from_text(std::string_view text, const FieldInfo& info, const Where& w) {
  switch (info.kind) {
    case Kind::kNumber:
    case Kind::kInteger:
      return number_from_text(text, info, w);
    case Kind::kBoolean: {
      const std::string t = lower(trim(text));
      if (t == "true" || t == "1" || t == "yes" || t == "on") return true;
      if (t == "false" || t == "0" || t == "no" || t == "off") return false;
      w.fail_value(json(std::string(text)), "is not a boolean; expected true or false");
    }
    case Kind::kString:
      return std::string(text);
    case Kind::kVector: {
      json out = json::array();
      for (const auto part : split(text, ',')) out.push_back(number_from_text(part, info, w));
      return out;
    }
    case Kind::kMatrix: {
      json out = json::array();
      for (const auto row : split(text, ';')) {
        json r = json::array();
        for (const auto part : split(row, ',')) r.push_back(number_from_text(part, info, w));
        out.push_back(std::move(r));
      }
      return out;
    }
    case Kind::kList:
    case Kind::kObject:
      break;
  }
  w.fail("cannot be given as command-line text");
}

}  // namespace detail
}  // namespace ground::jsonconf
