// jsonconf internals: the scalar checks and messages the templates share, the codecs of the
// supported member types, and the bodies of Table's templates. Include ground/jsonconf.hpp,
// which includes this file at its end.
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <type_traits>

#include "ground/jsonconf.hpp"

namespace ground::jsonconf {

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

template <class M>
inline constexpr bool kIsOptional = false;
template <class E>
inline constexpr bool kIsOptional<std::optional<E>> = true;

}  // namespace detail

// ---- codecs ------------------------------------------------------------------------------

template <class M, class Enable>
struct Codec {
  static_assert(detail::kDependentFalse<M>, "jsonconf: no Codec for this member type");
};

template <class M>
struct Codec<M, std::enable_if_t<std::is_floating_point_v<M>>> {
  static void configure(FieldInfo& info) { info.kind = Kind::kNumber; }
  static M read(const json& j, const FieldInfo& info, const Where& w) {
    return static_cast<M>(detail::read_number(j, info, w));
  }
  static json write(const M& v) { return static_cast<double>(v); }
};

template <class M>
struct Codec<M, std::enable_if_t<std::is_integral_v<M> && !std::is_same_v<M, bool>>> {
  static void configure(FieldInfo& info) {
    info.kind = Kind::kInteger;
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
  static void configure(FieldInfo& info) { info.kind = Kind::kBoolean; }
  static bool read(const json& j, const FieldInfo& info, const Where& w) {
    return detail::read_bool(j, info, w);
  }
  static json write(const bool& v) { return v; }
};

template <>
struct Codec<std::string> {
  static void configure(FieldInfo& info) { info.kind = Kind::kString; }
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
    info.kind = C == 1 ? Kind::kVector : Kind::kMatrix;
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
    info.kind = Kind::kList;
  }
  static std::vector<E, A> read(const json& j, const FieldInfo& info, const Where& w) {
    detail::expect_array(j, 0, info, w);
    std::vector<E, A> out;
    out.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) {
      out.push_back(Codec<E>::read(j[i], info, w.index(i)));
    }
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

// ---- Table::Field ------------------------------------------------------------------------

template <class T>
typename Table<T>::Field& Table<T>::Field::unit(std::string u) {
  info_.unit = std::move(u);
  return *this;
}

template <class T>
typename Table<T>::Field& Table<T>::Field::doc(std::string d) {
  info_.doc = std::move(d);
  return *this;
}

template <class T>
typename Table<T>::Field& Table<T>::Field::cli(std::string name) {
  info_.cli = std::move(name);
  return *this;
}

template <class T>
typename Table<T>::Field& Table<T>::Field::range(Range r) {
  info_.range = r;
  return *this;
}

template <class T>
typename Table<T>::Field& Table<T>::Field::min(double lo) {
  Range r = info_.range.value_or(Range{});
  r.lo = lo;
  r.lo_open = false;
  return range(r);
}

template <class T>
typename Table<T>::Field& Table<T>::Field::max(double hi) {
  Range r = info_.range.value_or(Range{});
  r.hi = hi;
  r.hi_open = false;
  return range(r);
}

template <class T>
typename Table<T>::Field& Table<T>::Field::positive() {
  Range r = info_.range.value_or(Range{});
  r.lo = 0;
  r.lo_open = true;
  return range(r);
}

template <class T>
typename Table<T>::Field& Table<T>::Field::choices(std::vector<std::string> c) {
  info_.choices = std::move(c);
  return *this;
}

template <class T>
template <class V>
typename Table<T>::Field& Table<T>::Field::def(const V& v) {
  info_.default_value = json(v);
  info_.required = false;
  return *this;
}

template <class T>
typename Table<T>::Field& Table<T>::Field::def() {
  if (nullable_) {
    throw ConfigError("jsonconf: field " + info_.name +
                      ": def() takes the member's initializer, which a std::optional member "
                      "does not have; use fallback()");
  }
  return def(write_(T{}));
}

template <class T>
template <class V>
typename Table<T>::Field& Table<T>::Field::fallback(const V& v) {
  if (!nullable_) {
    throw ConfigError("jsonconf: field " + info_.name +
                      ": fallback() is for std::optional members; use def()");
  }
  info_.fallback = json(v);
  return *this;
}

template <class T>
typename Table<T>::Field& Table<T>::Field::optional() {
  info_.required = false;
  return *this;
}

template <class T>
void Table<T>::Field::read_text(std::string_view text, T& out, const Where& w) const {
  read(detail::from_text(text, info_, w), out, w);
}

// ---- Table -------------------------------------------------------------------------------

template <class T>
template <class M>
typename Table<T>::Field& Table<T>::field(std::string name, M T::*member) {
  Field& f = add(std::move(name));
  Codec<M>::configure(f.info_);
  f.nullable_ = detail::kIsOptional<M>;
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

template <class T>
template <class E>
typename Table<T>::Field& Table<T>::choice(std::string name, E T::*member,
                                           std::vector<std::pair<std::string, E>> names) {
  static_assert(std::is_enum_v<E>, "choice() is for enum members");
  Field& f = add(std::move(name));
  f.info_.kind = Kind::kString;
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

template <class T>
template <class U>
typename Table<T>::Field& Table<T>::object(std::string name, U T::*member, Table<U> sub) {
  Field& f = add(std::move(name));
  f.info_.kind = Kind::kObject;
  f.read_ = [member, sub](const FieldInfo&, const json& j, T& out, const Where& w) {
    sub.read(j, out.*member, w);
  };
  f.write_ = [member, sub](const T& in) { return sub.to_json(in.*member); };
  f.reference_ = [sub](const std::string& prefix) { return sub.reference(prefix); };
  return f;
}

template <class T>
Table<T>& Table<T>::check(Check fn) {
  checks_.push_back(std::move(fn));
  return *this;
}

template <class T>
void Table<T>::read(const json& j, T& out, const Where& w) const {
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

template <class T>
T Table<T>::read(const json& j, const Source& source, T init) const {
  read(j, init, Where(source));
  return init;
}

template <class T>
T Table<T>::load(const std::string& path, T init) const {
  const json j = load_file(path);
  return read(j, Source{path}, std::move(init));
}

template <class T>
void Table<T>::run_checks(const T& value, const Where& w) const {
  for (const auto& c : checks_) c(value, w);
}

template <class T>
json Table<T>::to_json(const T& in) const {
  json out = json::object();
  for (const auto& f : fields_) {
    json v = f->write(in);
    if (!v.is_null()) out[f->info_.name] = std::move(v);
  }
  return out;
}

template <class T>
const typename Table<T>::Field* Table<T>::find(std::string_view name) const {
  for (const auto& f : fields_) {
    if (f->info_.name == name) return f.get();
  }
  return nullptr;
}

template <class T>
const typename Table<T>::Field* Table<T>::find_cli(std::string_view cli) const {
  for (const auto& f : fields_) {
    if (!f->info_.cli.empty() && f->info_.cli == cli) return f.get();
  }
  return nullptr;
}

template <class T>
template <class V>
V Table<T>::fallback(std::string_view name) const {
  const Field* f = find(name);
  if (f == nullptr || !f->info_.fallback) {
    throw ConfigError("jsonconf: field " + std::string(name) + " has no fallback");
  }
  static const Source declared{"jsonconf: declared fallback"};
  return Codec<V>::read(*f->info_.fallback, f->info_, Where(declared).child(f->info_));
}

template <class T>
std::string Table<T>::reference(const std::string& prefix) const {
  std::string out;
  for (const auto& f : fields_) {
    const FieldInfo& i = f->info_;
    const std::string name = prefix.empty() ? i.name : prefix + "." + i.name;
    if (i.kind == Kind::kObject) {
      out += name + ": object" + (i.doc.empty() ? "" : " - " + i.doc) +
             (i.required || i.default_value ? "" : " (optional)") + "\n";
      if (f->reference_) out += f->reference_(name);
      continue;
    }
    out += name + ": " + i.describe_value();
    if (!i.doc.empty()) out += " - " + i.doc;
    if (i.default_value) {
      out += " (default " + detail::show(*i.default_value) + ")";
    } else if (i.fallback) {
      out += " (default " + detail::show(*i.fallback) + ")";
    } else if (!i.required) {
      out += " (optional)";
    }
    out += "\n";
  }
  return out;
}

template <class T>
typename Table<T>::Field& Table<T>::add(std::string name) {
  for (const auto& f : fields_) {
    if (f->info_.name == name) throw ConfigError("jsonconf: field " + name + " declared twice");
  }
  fields_.push_back(std::make_shared<Field>());
  fields_.back()->info_.name = std::move(name);
  return *fields_.back();
}

template <class T>
void Table<T>::check_choice(const std::string& s, const FieldInfo& info, const Where& w) {
  if (info.choices.empty()) return;
  for (const auto& c : info.choices) {
    if (c == s) return;
  }
  const std::string near = detail::suggest(s, info.choices);
  w.fail_value(json(s), "is not one of: " + detail::join(info.choices, ", ") +
                            (near.empty() ? "" : "; did you mean " + near + "?"));
}

template <class T>
std::string Table<T>::unknown_message(const Where& w, const std::string& near,
                                      const std::vector<std::string>& names) {
  std::string m = w.source().name + ": unknown field " + w.path();
  if (!near.empty()) return m + "; did you mean " + near + "?";
  return m + "; expected one of: " + detail::join(names, ", ");
}

template <class T>
std::string Table<T>::missing_message(const Where& w, const FieldInfo& info) {
  std::string m = w.source().name + ": missing required field " + w.path() + " (";
  const std::string doc = info.doc_text();
  if (!doc.empty()) m += doc + "; ";
  return m + info.describe_value() + ")";
}

}  // namespace ground::jsonconf
