// Trajectory options from the declared TrajectorySpec fields.
#include "traj_options.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>

#include "options.hpp"

namespace ground::cli {

const jsonconf::Source& command_line_source() {
  static const jsonconf::Source source{"command line", true};
  return source;
}

namespace {

bool looks_like_file(const std::string& s) {
  return s.find('/') != std::string::npos ||
         (s.size() > 5 && s.compare(s.size() - 5, 5, ".json") == 0);
}

std::string type_name(const jsonconf::FieldInfo& info) {
  switch (info.kind) {
    case jsonconf::Kind::kNumber:
      return "FLOAT";
    case jsonconf::Kind::kInteger:
      return "INT";
    case jsonconf::Kind::kVector:
      return "X,Y";
    case jsonconf::Kind::kString:
      return info.choices.empty() ? (info.name == "file" ? "FILE" : "TEXT")
                                  : jsonconf::detail::join(info.choices, "|");
    default:
      return "VALUE";
  }
}

// "Doc [unit] (default X, in [lo, hi])" (options.hpp's style): everything from the field's one
// declaration.
std::string help_text(const jsonconf::FieldInfo& info) {
  std::string doc = info.doc;
  if (!doc.empty()) doc[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(doc[0])));
  std::string def;
  if (info.fallback) {
    def = info.fallback->is_string() ? info.fallback->get<std::string>()
                                     : jsonconf::detail::show(*info.fallback);
  }
  const bool ranged =
      info.range && info.kind != jsonconf::Kind::kString && info.kind != jsonconf::Kind::kBoolean;
  return cli::help_text(doc, info.unit, def, ranged ? info.range->text() : "");
}

}  // namespace

CLI::Option* add_trajectory_options(CLI::App& app, TrajectorySpec& spec,
                                    const std::string& kind_name) {
  const auto& table = TrajectorySpec::table();
  const auto* kind_field = table.find("kind");
  const std::string shown = kind_name;  // how errors name the kind: "kind" or "--traj"
  CLI::Option* kind = app.add_option_function<std::string>(
      kind_name,
      [&spec, kind_field, shown](const std::string& value) {
        if (looks_like_file(value)) {
          spec = TrajectorySpec::load(value);
          return;
        }
        kind_field->read(jsonconf::json(value), spec,
                         jsonconf::Where(command_line_source(), shown));
      },
      "Trajectory kind (" + jsonconf::detail::join(kind_field->info().choices, ", ") +
          ") or a JSON spec file");
  kind->type_name("KIND|SPEC.json");
  complete_with(kind, {.words = kind_field->info().choices, .files = true});

  for (const auto& f : table.fields()) {
    const jsonconf::FieldInfo& info = f->info();
    if (info.cli.empty()) continue;
    const auto* field = f.get();
    if (info.kind == jsonconf::Kind::kBoolean) {
      app.add_flag_function(
          "--" + info.cli,
          [&spec, field](std::int64_t count) {
            field->read(jsonconf::json(count > 0), spec,
                        jsonconf::Where(command_line_source()).child(field->info()));
          },
          help_text(info));
      continue;
    }
    CLI::Option* opt = app.add_option_function<std::string>(
        "--" + info.cli,
        [&spec, field](const std::string& text) {
          field->read_text(text, spec, jsonconf::Where(command_line_source()).child(field->info()));
        },
        help_text(info));
    opt->type_name(type_name(info));
    if (info.kind == jsonconf::Kind::kString && !info.choices.empty()) {
      complete_with(opt, {.words = info.choices});
    }
  }
  return kind;
}

}  // namespace ground::cli
