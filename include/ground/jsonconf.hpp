// jsonconf: parameter tables for JSON configuration, each field declared once.
//
// A Table<T> lists the fields of a configuration struct T, each declared once with its JSON
// name, unit, description, type, allowed range and default (or "required"). The same
// declaration reads and validates JSON, writes T back to JSON (run-log headers), parses
// command-line text for the field (the CLI builds its options from it) and documents the
// field (reference(), FieldInfo::doc_text() for help).
//
//   struct Motor { double resistance_ohm; double gear_ratio; };
//   Table<Motor> t;
//   t.field("resistance_ohm", &Motor::resistance_ohm).unit("ohm").range(0.01, 200)
//       .doc("armature resistance R_a");
//   t.field("gear_ratio", &Motor::gear_ratio).unit("1").min(1).def(30.0)
//       .doc("gear ratio N");
//   Motor m = t.load("config/motor.json");
//
// Defaults, written once: .def(v) (absent -> v), .def() (absent -> the member's initializer in
// T, for structs built in code as well as from JSON), or, for a std::optional member whose
// absence the consumer must see, .fallback(v) (absent stays std::nullopt; the consumer takes
// Table::fallback<V>(name) instead, and help and errors show "(default v)").
//
// Reading an object validates every field and throws ConfigError with a message that names
// the source, the field path, the value and what is allowed:
//   config/robot.json: motor.resistance_ohm = -1 is out of range [0.01, 200] ohm (armature ...)
//   config/robot.json: motor.resistance_ohm: expected a number in [0.01, 200] ohm, got "abc"
//   config/robot.json: missing required field motor.resistance_ohm (armature ...; a number ...)
//   config/robot.json: unknown field motor.resistnce_ohm; did you mean resistance_ohm?
// Wrong JSON type, NaN or infinity, out of range, missing required, unknown field, a string
// not among the allowed choices, a vector or matrix of the wrong size: all are errors, so a
// typo never passes silently. Cross-field rules go in Table::check().
//
// Supported member types (Codec<M>): double, float, every integer type (range defaults to the
// type's limits), bool, std::string (optionally restricted to choices), enums through
// Table::choice(), Eigen fixed-size vectors (JSON [a, b]) and matrices (JSON [[a, b], [c, d]]),
// std::vector<M> (JSON array; each element validated), std::optional<M> (absent or null ->
// std::nullopt), and nested objects through Table::object() with their own Table.
//
// JSON is parsed with comments allowed (// and /* */), see parse() and load_file().
// Tables are cheap to copy (fields are shared, immutable once built); build them once, e.g. in
// a function-local static.
//
// This header is the interface; the codecs, the scalar checks and the bodies of Table's
// templates are in jsonconf_detail.hpp (included at the end), the rest in jsonconf.cpp.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ground/error.hpp"

namespace ground::jsonconf {

using json = nlohmann::json;

// Where the values come from; every error message starts with `name`.
struct Source {
  std::string name;  // "config/robot.json", "command line", "scenario reference"
  bool cli = false;  // name fields by their command-line option (--radius) where they have one
};

// Objects and arrays nest at most this deep (a config nests 3 or 4 levels).
inline constexpr std::size_t kMaxDepth = 64;

// Parses JSON text, comments allowed. Nesting is bounded (kMaxDepth) and a key given twice in
// one object is refused, both while parsing, before anything recurses over the value.
// @throws ConfigError "<source>: invalid JSON: <parser message with line and column>",
// "<source>: invalid JSON: nested deeper than 64 levels (at <field>)", "<source>: <field>:
// duplicate key ...", "<source>: invalid JSON: number overflow parsing '1e309' (out of the
// range of a double) (at <field>)".
json parse(std::string_view text, const std::string& source);

// Reads and parses a JSON file (comments allowed): a regular file of at most kMaxConfigBytes
// (ground/input_file.hpp).
// @throws ConfigError "<path>: cannot read: <reason>", "<path>: not a regular file (a FIFO)",
// "<path>: too large (...)" or the errors of parse().
json load_file(const std::string& path);

// The one parser of numbers given as text (command-line options, waypoint files, --speed):
// decimal only, "[+-]digits[.digits][e[+-]digits]", finite. NaN, infinities, hex ("0x10"),
// empty text and values beyond a double's range are refused: nullopt.
std::optional<double> parse_decimal(std::string_view text);
// An unsigned integer in decimal digits (no sign, no hex) within [0, 2^64 - 1]; else nullopt.
std::optional<std::uint64_t> parse_unsigned(std::string_view text);

// Interval of allowed values; each end inclusive unless marked open.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  bool contains(double v) const;
  std::string text() const;  // "[0.01, 200]", "(0, inf)"
};

enum class Kind { kNumber, kInteger, kBoolean, kString, kVector, kMatrix, kList, kObject };

// Everything declared about one field: what documentation, help and errors print.
struct FieldInfo {
  std::string name;  // JSON key
  std::string cli;   // command-line option without dashes ("" = not on the command line)
  std::string unit;  // "m", "kg m^2", "1" for dimensionless ("" for text and objects)
  std::string doc;   // one line
  Kind kind = Kind::kNumber;
  std::optional<Range> range;         // numbers, integers, and each element of vectors/matrices
  std::vector<std::string> choices;   // strings: the allowed values (empty = any)
  std::size_t rows = 0, cols = 0;     // vector: rows (cols = 1); matrix: rows x cols
  bool required = true;               // absent -> error (unless default_value is set)
  std::optional<json> default_value;  // absent -> this value, validated like any other
  std::optional<json> fallback;       // absent -> stays absent; what the consumer takes instead

  // "a number in [0.01, 200] ohm", "one of: h2, kanayama_pi", "an array of 2 numbers in ..."
  std::string describe_value() const;
  // The doc as help and error messages print it: with " (default <v>)" after it when the field
  // has a fallback (strings unquoted): "circle: radius (default 0.5)".
  std::string doc_text() const;
};

// A position inside a source: what errors are about.
class Where {
 public:
  explicit Where(const Source& source, std::string path = {})
      : source_(&source), path_(std::move(path)) {}

  // The field `info` inside this object: "motor.resistance_ohm", or "--radius" on the CLI.
  Where child(const FieldInfo& info) const;
  // A named member that has no FieldInfo (e.g. a cross-field check naming a field).
  Where child(std::string_view name) const;
  // Element i of an array: "centre[1]".
  Where index(std::size_t i) const;

  const Source& source() const { return *source_; }
  const std::string& path() const { return path_; }

  // @throws ConfigError "<source>: <path>: <message>" (or "<source>: <message>" at the top).
  [[noreturn]] void fail(std::string_view message) const;
  // @throws ConfigError "<source>: <path> = <value> <message>".
  [[noreturn]] void fail_value(const json& value, std::string_view message) const;

 private:
  const Source* source_;
  std::string path_;
};

// Codec<M>: how a member of type M is read from and written to JSON:
//   static void configure(FieldInfo&);  // kind, shape, type limits
//   static M read(const json&, const FieldInfo&, const Where&);  // @throws ConfigError
//   static json write(const M&);
// Specialised in jsonconf_detail.hpp for the member types listed above.
template <class M, class Enable = void>
struct Codec;

template <class T>
class Table {
 public:
  // One declared field. The builder methods return *this for chaining.
  class Field {
   public:
    Field& unit(std::string u);
    Field& doc(std::string d);
    // Command-line option name without dashes: the CLI adds --<name> for this field.
    Field& cli(std::string name);
    // Allowed values [lo, hi] (for vectors and matrices: every element).
    Field& range(double lo, double hi) { return range(Range{lo, hi}); }
    Field& range(Range r);
    Field& min(double lo);
    Field& max(double hi);
    // Strictly positive: (0, current upper bound].
    Field& positive();
    // Allowed strings (std::string members).
    Field& choices(std::vector<std::string> c);
    // Value used when the field is absent (validated like a given value); makes it optional.
    template <class V>
    Field& def(const V& v);
    // As def(v) with the value the member has in a default-constructed T: its initializer is
    // then the one place that default is written. Not for std::optional members.
    // @throws ConfigError for a std::optional member.
    Field& def();
    // std::optional members only: absent stays std::nullopt (so that the consumer can tell
    // "not given", e.g. a parameter that does not apply), and v is what the consumer takes
    // instead (Table::fallback()). Shown in help and errors through FieldInfo::doc_text() and
    // by reference() as "(default v)".
    // @throws ConfigError for a member that is not a std::optional.
    template <class V>
    Field& fallback(const V& v);
    // Absent: the member keeps the value it already has.
    Field& optional();

    const FieldInfo& info() const { return info_; }
    // Reads one value of this field into out; w is the field's own position.
    void read(const json& value, T& out, const Where& w) const { read_(info_, value, out, w); }
    // Reads command-line text (see detail::from_text) into out.
    void read_text(std::string_view text, T& out, const Where& w) const;
    // The member as JSON; null for an empty std::optional.
    json write(const T& in) const { return write_(in); }

   private:
    friend class Table;
    FieldInfo info_;
    bool nullable_ = false;  // a std::optional member
    std::function<void(const FieldInfo&, const json&, T&, const Where&)> read_;
    std::function<json(const T&)> write_;
    std::function<std::string(const std::string&)> reference_;  // nested objects
  };

  using Check = std::function<void(const T&, const Where&)>;

  // A member of type M, read by Codec<M>.
  template <class M>
  Field& field(std::string name, M T::*member);

  // An enum member, written in JSON as one of the given names.
  template <class E>
  Field& choice(std::string name, E T::*member, std::vector<std::pair<std::string, E>> names);

  // A nested object with its own table. Absent: required unless .optional() or .def(...).
  template <class U>
  Field& object(std::string name, U T::*member, Table<U> sub);

  // A cross-field rule, run after every field of an object was read. Fail with
  // w.child("field").fail("...") so the message names the field.
  Table& check(Check fn);

  // Reads the object j into out: unknown keys, missing required fields and every invalid
  // value throw ConfigError (see the header comment). Absent optional fields keep out's value.
  void read(const json& j, T& out, const Where& w) const;
  void read(const json& j, T& out, const Source& source) const { read(j, out, Where(source)); }

  // A T built from `init` (default-constructed) with j read over it.
  T read(const json& j, const Source& source, T init = T{}) const;
  // Loads a JSON file (comments allowed) and reads it; errors name the path.
  T load(const std::string& path, T init = T{}) const;

  // Runs the cross-field checks alone (e.g. after command-line overrides).
  void run_checks(const T& value, const Where& w) const;

  // Every field as JSON (empty optionals left out).
  json to_json(const T& in) const;

  const std::vector<std::shared_ptr<Field>>& fields() const { return fields_; }
  const Field* find(std::string_view name) const;
  const Field* find_cli(std::string_view cli) const;

  // The declared fallback of field `name` (see Field::fallback()) as a V, the member's value
  // type, checked against the field's range.
  // @throws ConfigError for a field without a fallback or a fallback outside the range.
  template <class V>
  V fallback(std::string_view name) const;

  // Documentation: one line per field, nested objects expanded:
  //   "prefix.name: <value description> - <doc> (default <value>)".
  std::string reference(const std::string& prefix = {}) const;

 private:
  Field& add(std::string name);
  static void check_choice(const std::string& s, const FieldInfo& info, const Where& w);
  static std::string unknown_message(const Where& w, const std::string& near,
                                     const std::vector<std::string>& names);
  static std::string missing_message(const Where& w, const FieldInfo& info);

  std::vector<std::shared_ptr<Field>> fields_;
  std::vector<Check> checks_;
};

}  // namespace ground::jsonconf

#include "ground/jsonconf_detail.hpp"
