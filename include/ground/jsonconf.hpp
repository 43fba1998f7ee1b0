// jsonconf: parameter tables for JSON configuration, each field declared once.
//
// A Table<T> lists the fields of a configuration struct T, each declared once with its JSON
// name, unit, description, type, allowed range and default (or "required"). The same
// declaration reads and validates JSON, writes T back to JSON (run-log headers), parses
// command-line text for the field (the CLI builds its options from it) and documents the
// field (reference()).
//
//   struct Motor { double resistance_ohm; double gear_ratio; };
//   Table<Motor> t;
//   t.field("resistance_ohm", &Motor::resistance_ohm).unit("ohm").range(0.01, 200)
//       .doc("armature resistance R_a");
//   t.field("gear_ratio", &Motor::gear_ratio).unit("1").min(1).def(30.0)
//       .doc("gear ratio N");
//   Motor m = t.load("config/motor.json");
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
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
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

// Parses JSON text, comments allowed.
// @throws ConfigError "<source>: invalid JSON: <parser message with line and column>"
json parse(std::string_view text, const std::string& source);

// Reads and parses a JSON file (comments allowed).
// @throws ConfigError "<path>: cannot read: <reason>" or the errors of parse().
json load_file(const std::string& path);

// Interval of allowed values; each end inclusive unless marked open.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  bool contains(double v) const;
  std::string text() const;  // "[0.01, 200]", "(0, inf)"
};

enum class Kind { number, integer, boolean, string, vector, matrix, list, object };

// Everything declared about one field: what documentation, help and errors print.
struct FieldInfo {
  std::string name;        // JSON key
  std::string cli;         // command-line option without dashes ("" = not on the command line)
  std::string unit;        // "m", "kg m^2", "1" for dimensionless ("" for text and objects)
  std::string doc;         // one line
  Kind kind = Kind::number;
  std::optional<Range> range;        // numbers, integers, and each element of vectors/matrices
  std::vector<std::string> choices;  // strings: the allowed values (empty = any)
  std::size_t rows = 0, cols = 0;    // vector: rows (cols = 1); matrix: rows x cols
  bool required = true;              // absent -> error (unless default_value is set)
  std::optional<json> default_value; // absent -> this value, validated like any other

  // "a number in [0.01, 200] ohm", "one of: h2, kanayama_pi", "an array of 2 numbers in ..."
  std::string describe_value() const;
};

// A position inside a source: what errors are about.
class Where {
 public:
  explicit Where(const Source& source, std::string path = {}) : source_(&source), path_(std::move(path)) {}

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

namespace detail {

// A short rendering of a JSON value for messages (numbers shortest round-trip, strings quoted,
// long values cut).
std::string show(const json& value);
// The closest candidate within a small edit distance (or a prefix plus unit suffix), or "".
std::string suggest(std::string_view key, const std::vector<std::string>& candidates);
std::string join(const std::vector<std::string>& items, std::string_view sep);
// A number read from JSON, checked: a JSON number (not bool), finite, inside info.range.
double read_number(const json& j, const FieldInfo& info, const Where& w);
// As read_number, and integral.
double read_integer(const json& j, const FieldInfo& info, const Where& w);
bool read_bool(const json& j, const FieldInfo& info, const Where& w);
std::string read_string(const json& j, const FieldInfo& info, const Where& w);
// Checks j is an array of n elements (n = 0: any length).
void expect_array(const json& j, std::size_t n, const FieldInfo& info, const Where& w);
// Parses command-line text into the JSON value for a field of this kind: numbers strictly
// (the whole text), booleans true/false/1/0/yes/no/on/off, vectors "a,b", matrices "a,b;c,d".
json from_text(std::string_view text, const FieldInfo& info, const Where& w);

template <class>
inline constexpr bool kDependentFalse = false;

}  // namespace detail

// Codec<M>: how a member of type M is read from and written to JSON. Specialised below.
template <class M, class Enable = void>
struct Codec {
  static_assert(detail::kDependentFalse<M>, "jsonconf: no Codec for this member type");
};

template <class M>
struct Codec<M, std::enable_if_t<std::is_floating_point_v<M>>> {
  static void configure(FieldInfo& info) { info.kind = Kind::number; }
  static M read(const json& j, const FieldInfo& info, const Where& w) {
    return static_cast<M>(detail::read_number(j, info, w));
  }
  static json write(const M& v) { return static_cast<double>(v); }
};

template <class M>
struct Codec<M, std::enable_if_t<std::is_integral_v<M> && !std::is_same_v<M, bool>>> {
  static void configure(FieldInfo& info) {
    info.kind = Kind::integer;
    // Doubles hold integers exactly up to 2^53: enough for every config value.
    info.range = Range{static_cast<double>(std::numeric_limits<M>::min()),
                       static_cast<double>(std::numeric_limits<M>::max())};
  }
  static M read(const json& j, const FieldInfo& info, const Where& w) {
    const double v = detail::read_integer(j, info, w);
    if (v < static_cast<double>(std::numeric_limits<M>::min()) ||
        v > static_cast<double>(std::numeric_limits<M>::max())) {
      w.fail_value(j, "does not fit the field's integer type");
    }
    return static_cast<M>(v);
  }
  static json write(const M& v) { return v; }
};

template <>
struct Codec<bool> {
  static void configure(FieldInfo& info) { info.kind = Kind::boolean; }
  static bool read(const json& j, const FieldInfo& info, const Where& w) {
    return detail::read_bool(j, info, w);
  }
  static json write(const bool& v) { return v; }
};

template <>
struct Codec<std::string> {
  static void configure(FieldInfo& info) { info.kind = Kind::string; }
  static std::string read(const json& j, const FieldInfo& info, const Where& w) {
    return detail::read_string(j, info, w);
  }
  static json write(const std::string& v) { return v; }
};

// Eigen fixed-size vectors: [a, b, ...]; matrices: [[row 0], [row 1], ...].
template <int R, int C>
struct Codec<Eigen::Matrix<double, R, C>, std::enable_if_t<(R > 0 && C > 0)>> {
  using M = Eigen::Matrix<double, R, C>;
  static void configure(FieldInfo& info) {
    info.kind = C == 1 ? Kind::vector : Kind::matrix;
    info.rows = R;
    info.cols = C;
  }
  static M read(const json& j, const FieldInfo& info, const Where& w) {
    M m;
    detail::expect_array(j, R, info, w);
    for (int r = 0; r < R; ++r) {
      const Where wr = w.index(static_cast<std::size_t>(r));
      if constexpr (C == 1) {
        m(r, 0) = detail::read_number(j[static_cast<std::size_t>(r)], info, wr);
      } else {
        const json& row = j[static_cast<std::size_t>(r)];
        detail::expect_array(row, C, info, wr);
        for (int c = 0; c < C; ++c) {
          m(r, c) = detail::read_number(row[static_cast<std::size_t>(c)], info,
                                        wr.index(static_cast<std::size_t>(c)));
        }
      }
    }
    return m;
  }
  static json write(const M& m) {
    json out = json::array();
    for (int r = 0; r < R; ++r) {
      if constexpr (C == 1) {
        out.push_back(m(r, 0));
      } else {
        json row = json::array();
        for (int c = 0; c < C; ++c) row.push_back(m(r, c));
        out.push_back(std::move(row));
      }
    }
    return out;
  }
};

// std::vector<E>: a JSON array of any length, each element read by Codec<E> (the field's range
// applies to the numbers inside).
template <class E, class A>
struct Codec<std::vector<E, A>> {
  static void configure(FieldInfo& info) {
    Codec<E>::configure(info);
    info.kind = Kind::list;
  }
  static std::vector<E, A> read(const json& j, const FieldInfo& info, const Where& w) {
    detail::expect_array(j, 0, info, w);
    std::vector<E, A> out;
    out.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) out.push_back(Codec<E>::read(j[i], info, w.index(i)));
    return out;
  }
  static json write(const std::vector<E, A>& v) {
    json out = json::array();
    for (const auto& e : v) out.push_back(Codec<E>::write(e));
    return out;
  }
};

// std::optional<E>: absent or null -> std::nullopt; never required.
template <class E>
struct Codec<std::optional<E>> {
  static void configure(FieldInfo& info) {
    Codec<E>::configure(info);
    info.required = false;
  }
  static std::optional<E> read(const json& j, const FieldInfo& info, const Where& w) {
    if (j.is_null()) return std::nullopt;
    return Codec<E>::read(j, info, w);
  }
  static json write(const std::optional<E>& v) { return v ? Codec<E>::write(*v) : json(nullptr); }
};

template <class T>
class Table {
 public:
  // One declared field. The builder methods return *this for chaining.
  class Field {
   public:
    Field& unit(std::string u) { info_.unit = std::move(u); return *this; }
    Field& doc(std::string d) { info_.doc = std::move(d); return *this; }
    // Command-line option name without dashes: the CLI adds --<name> for this field.
    Field& cli(std::string name) { info_.cli = std::move(name); return *this; }
    // Allowed values [lo, hi] (for vectors and matrices: every element).
    Field& range(double lo, double hi) { return range(Range{lo, hi}); }
    Field& range(Range r) { info_.range = r; return *this; }
    Field& min(double lo) { Range r = info_.range.value_or(Range{}); r.lo = lo; r.lo_open = false; return range(r); }
    Field& max(double hi) { Range r = info_.range.value_or(Range{}); r.hi = hi; r.hi_open = false; return range(r); }
    // Strictly positive: (0, current upper bound].
    Field& positive() { Range r = info_.range.value_or(Range{}); r.lo = 0; r.lo_open = true; return range(r); }
    // Allowed strings (std::string members).
    Field& choices(std::vector<std::string> c) { info_.choices = std::move(c); return *this; }
    // Value used when the field is absent (validated like a given value); makes it optional.
    template <class V>
    Field& def(const V& v) { info_.default_value = json(v); info_.required = false; return *this; }
    // Absent: the member keeps the value it already has.
    Field& optional() { info_.required = false; return *this; }

    const FieldInfo& info() const { return info_; }
    // Reads one value of this field into out; w is the field's own position.
    void read(const json& value, T& out, const Where& w) const { read_(info_, value, out, w); }
    // Reads command-line text (see detail::from_text) into out.
    void read_text(std::string_view text, T& out, const Where& w) const {
      read(detail::from_text(text, info_, w), out, w);
    }
    // The member as JSON; null for an empty std::optional.
    json write(const T& in) const { return write_(in); }

   private:
    friend class Table;
    FieldInfo info_;
    std::function<void(const FieldInfo&, const json&, T&, const Where&)> read_;
    std::function<json(const T&)> write_;
    std::function<std::string(const std::string&)> reference_;  // nested objects
  };

  using Check = std::function<void(const T&, const Where&)>;

  // A member of type M, read by Codec<M>.
  template <class M>
  Field& field(std::string name, M T::*member) {
    Field& f = add(std::move(name));
    Codec<M>::configure(f.info_);
    f.read_ = [member](const FieldInfo& info, const json& j, T& out, const Where& w) {
      M v = Codec<M>::read(j, info, w);
      if constexpr (std::is_same_v<M, std::string>) {
        check_choice(v, info, w);
      } else if constexpr (std::is_same_v<M, std::optional<std::string>>) {
        if (v) check_choice(*v, info, w);
      }
      out.*member = std::move(v);
    };
    f.write_ = [member](const T& in) { return Codec<M>::write(in.*member); };
    return f;
  }

  // An enum member, written in JSON as one of the given names.
  template <class E>
  Field& choice(std::string name, E T::*member, std::vector<std::pair<std::string, E>> names) {
    static_assert(std::is_enum_v<E>, "choice() is for enum members");
    Field& f = add(std::move(name));
    f.info_.kind = Kind::string;
    for (const auto& [text, value] : names) f.info_.choices.push_back(text);
    f.read_ = [member, names](const FieldInfo& info, const json& j, T& out, const Where& w) {
      const std::string s = detail::read_string(j, info, w);
      check_choice(s, info, w);
      for (const auto& [text, value] : names) {
        if (text == s) out.*member = value;
      }
    };
    f.write_ = [member, names](const T& in) {
      for (const auto& [text, value] : names) {
        if (value == in.*member) return json(text);
      }
      return json(nullptr);
    };
    return f;
  }

  // A nested object with its own table. Absent: required unless .optional() or .def(...).
  template <class U>
  Field& object(std::string name, U T::*member, Table<U> sub) {
    Field& f = add(std::move(name));
    f.info_.kind = Kind::object;
    f.read_ = [member, sub](const FieldInfo&, const json& j, T& out, const Where& w) {
      sub.read(j, out.*member, w);
    };
    f.write_ = [member, sub](const T& in) { return sub.to_json(in.*member); };
    f.reference_ = [sub](const std::string& prefix) { return sub.reference(prefix); };
    return f;
  }

  // A cross-field rule, run after every field of an object was read. Fail with
  // w.child("field").fail("...") so the message names the field.
  Table& check(Check fn) {
    checks_.push_back(std::move(fn));
    return *this;
  }

  // Reads the object j into out: unknown keys, missing required fields and every invalid
  // value throw ConfigError (see the header comment). Absent optional fields keep out's value.
  void read(const json& j, T& out, const Where& w) const {
    if (!j.is_object()) {
      if (w.path().empty()) w.fail("expected a JSON object, got " + detail::show(j));
      w.fail("expected an object, got " + detail::show(j));
    }
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (find(it.key()) == nullptr) {
        std::vector<std::string> names;
        for (const auto& f : fields_) names.push_back(f->info_.name);
        const std::string near = detail::suggest(it.key(), names);
        const Where wk = w.child(std::string_view(it.key()));
        throw ConfigError(unknown_message(wk, near, names));
      }
    }
    for (const auto& f : fields_) {
      const Where wf = w.child(f->info_);
      auto it = j.find(f->info_.name);
      if (it != j.end()) {
        f->read(*it, out, wf);
      } else if (f->info_.default_value) {
        f->read(*f->info_.default_value, out, wf);
      } else if (f->info_.required) {
        throw ConfigError(missing_message(wf, f->info_));
      }
    }
    for (const auto& c : checks_) c(out, w);
  }
  void read(const json& j, T& out, const Source& source) const { read(j, out, Where(source)); }

  // A T built from `init` (default-constructed) with j read over it.
  T read(const json& j, const Source& source, T init = T{}) const {
    read(j, init, Where(source));
    return init;
  }
  // Loads a JSON file (comments allowed) and reads it; errors name the path.
  T load(const std::string& path, T init = T{}) const {
    const json j = load_file(path);
    return read(j, Source{path}, std::move(init));
  }

  // Runs the cross-field checks alone (e.g. after command-line overrides).
  void run_checks(const T& value, const Where& w) const {
    for (const auto& c : checks_) c(value, w);
  }

  // Every field as JSON (empty optionals left out).
  json to_json(const T& in) const {
    json out = json::object();
    for (const auto& f : fields_) {
      json v = f->write(in);
      if (!v.is_null()) out[f->info_.name] = std::move(v);
    }
    return out;
  }

  const std::vector<std::shared_ptr<Field>>& fields() const { return fields_; }
  const Field* find(std::string_view name) const {
    for (const auto& f : fields_) {
      if (f->info_.name == name) return f.get();
    }
    return nullptr;
  }
  const Field* find_cli(std::string_view cli) const {
    for (const auto& f : fields_) {
      if (!f->info_.cli.empty() && f->info_.cli == cli) return f.get();
    }
    return nullptr;
  }

  // Documentation: one line per field, nested objects expanded:
  //   "prefix.name: <value description> - <doc> (default <value>)".
  std::string reference(const std::string& prefix = {}) const;

 private:
  Field& add(std::string name) {
    for (const auto& f : fields_) {
      if (f->info_.name == name) throw ConfigError("jsonconf: field " + name + " declared twice");
    }
    fields_.push_back(std::make_shared<Field>());
    fields_.back()->info_.name = std::move(name);
    return *fields_.back();
  }
  static void check_choice(const std::string& s, const FieldInfo& info, const Where& w) {
    if (info.choices.empty()) return;
    for (const auto& c : info.choices) {
      if (c == s) return;
    }
    const std::string near = detail::suggest(s, info.choices);
    w.fail_value(json(s), "is not one of: " + detail::join(info.choices, ", ") +
                              (near.empty() ? "" : "; did you mean " + near + "?"));
  }
  static std::string unknown_message(const Where& w, const std::string& near,
                                     const std::vector<std::string>& names) {
    std::string m = w.source().name + ": unknown field " + w.path();
    if (!near.empty()) return m + "; did you mean " + near + "?";
    return m + "; expected one of: " + detail::join(names, ", ");
  }
  static std::string missing_message(const Where& w, const FieldInfo& info) {
    std::string m = w.source().name + ": missing required field " + w.path() + " (";
    if (!info.doc.empty()) m += info.doc + "; ";
    return m + info.describe_value() + ")";
  }

  std::vector<std::shared_ptr<Field>> fields_;
  std::vector<Check> checks_;
};

template <class T>
std::string Table<T>::reference(const std::string& prefix) const {
  std::string out;
  for (const auto& f : fields_) {
    const FieldInfo& i = f->info_;
    const std::string name = prefix.empty() ? i.name : prefix + "." + i.name;
    if (i.kind == Kind::object) {
      out += name + ": object" + (i.doc.empty() ? "" : " - " + i.doc) +
             (i.required || i.default_value ? "" : " (optional)") + "\n";
      if (f->reference_) out += f->reference_(name);
      continue;
    }
    out += name + ": " + i.describe_value();
    if (!i.doc.empty()) out += " - " + i.doc;
    if (i.default_value) {
      out += " (default " + detail::show(*i.default_value) + ")";
    } else if (!i.required) {
      out += " (optional)";
    }
    out += "\n";
  }
  return out;
}

}  // namespace ground::jsonconf
