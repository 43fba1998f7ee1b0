// jsonconf: every validation rule, the exact error texts, defaults, CLI text, round trips.
#include "ground/jsonconf.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>

namespace ground::jsonconf {
namespace {

using ::testing::HasSubstr;

enum class Mode { kFast, kSafe };

struct Motor {
  double resistance_ohm = 0;
  double gear_ratio = 0;
};

struct Robot {
  double mass_kg = 0;
  std::uint16_t period_ms = 0;
  bool verbose = false;
  std::string name;
  Mode mode = Mode::kFast;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  Eigen::Matrix2d gain = Eigen::Matrix2d::Zero();
  std::optional<double> speed_mps;
  std::vector<Eigen::Vector2d> points;
  Motor motor;
};

Table<Motor> motor_table() {
  Table<Motor> t;
  t.field("resistance_ohm", &Motor::resistance_ohm)
      .unit("ohm")
      .range(0.01, 200)
      .doc("armature resistance R_a");
  t.field("gear_ratio", &Motor::gear_ratio).unit("1").min(1).def(30.0).doc("gear ratio N");
  return t;
}

const Table<Robot>& robot_table() {
  static const Table<Robot> t = [] {
    Table<Robot> r;
    r.field("mass_kg", &Robot::mass_kg)
        .unit("kg")
        .positive()
        .max(200)
        .doc("robot mass m")
        .cli("mass");
    r.field("period_ms", &Robot::period_ms).unit("ms").range(10, 1000).def(20).cli("period");
    r.field("verbose", &Robot::verbose).def(false).cli("verbose");
    r.field("name", &Robot::name).choices({"alpha", "beta"}).def("alpha");
    r.choice("mode", &Robot::mode, {{"fast", Mode::kFast}, {"safe", Mode::kSafe}})
        .def("fast")
        .cli("mode");
    r.field("centre", &Robot::centre).unit("m").range(-10, 10).optional().cli("centre");
    r.field("gain", &Robot::gain).range(-5, 5).optional().cli("gain");
    r.field("speed_mps", &Robot::speed_mps).unit("m/s").range(0, 3).cli("speed");
    r.field("points", &Robot::points).unit("m").optional();
    r.object("motor", &Robot::motor, motor_table());
    r.check([](const Robot& v, const Where& w) {
      if (v.speed_mps && *v.speed_mps > 2 && v.mode == Mode::kSafe) {
        w.child("speed_mps").fail("must be at most 2 m/s in safe mode");
      }
    });
    return r;
  }();
  return t;
}

const Source kSrc{"robot.json"};

std::string error_of(const std::string& text) {
  try {
    robot_table().read(parse(text, kSrc.name), kSrc);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(JsonConf, ReadsAllTypesAndAppliesDefaults) {
  const Robot r = robot_table().read(parse(R"({
      // comments are allowed
      "mass_kg": 1.5, /* block too */
      "centre": [1, -2],
      "gain": [[1, 2], [3, 4]],
      "points": [[0, 0], [1, 0.5]],
      "mode": "safe",
      "motor": {"resistance_ohm": 5}
    })",
                                           "t"),
                                     kSrc);
  EXPECT_EQ(r.mass_kg, 1.5);
  EXPECT_EQ(r.period_ms, 20);  // default
  EXPECT_EQ(r.name, "alpha");  // default
  EXPECT_EQ(r.mode, Mode::kSafe);
  EXPECT_EQ(r.centre, Eigen::Vector2d(1, -2));
  EXPECT_EQ(r.gain(0, 1), 2);  // row-major in JSON: [[g00, g01], [g10, g11]]
  EXPECT_EQ(r.gain(1, 0), 3);
  ASSERT_EQ(r.points.size(), 2u);
  EXPECT_EQ(r.points[1], Eigen::Vector2d(1, 0.5));
  EXPECT_FALSE(r.speed_mps.has_value());
  EXPECT_EQ(r.motor.resistance_ohm, 5);
  EXPECT_EQ(r.motor.gear_ratio, 30);  // nested default
}

TEST(JsonConf, RoundTripsThroughToJson) {
  Robot r;
  r.mass_kg = 2;
  r.period_ms = 50;
  r.name = "beta";
  r.mode = Mode::kSafe;
  r.speed_mps = 0.25;
  r.centre = {0.5, 0.25};
  r.motor = {4, 19};
  const json j = robot_table().to_json(r);
  EXPECT_EQ(j.at("mode"), "safe");
  EXPECT_EQ(j.at("motor").at("gear_ratio"), 19);
  const Robot back = robot_table().read(j, kSrc);
  EXPECT_EQ(back.mass_kg, 2);
  EXPECT_EQ(back.period_ms, 50);
  EXPECT_EQ(back.mode, Mode::kSafe);
  EXPECT_EQ(*back.speed_mps, 0.25);
  EXPECT_EQ(back.centre, r.centre);
  EXPECT_EQ(back.motor.gear_ratio, 19);
  // An empty optional is left out rather than written as null.
  r.speed_mps.reset();
  EXPECT_FALSE(robot_table().to_json(r).contains("speed_mps"));
}

TEST(JsonConf, OutOfRangeNamesFilePathValueRangeUnitAndDoc) {
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "motor": {"resistance_ohm": -1}})"),
            "robot.json: motor.resistance_ohm = -1 is out of range [0.01, 200] ohm "
            "(armature resistance R_a)");
  EXPECT_EQ(error_of(R"({"mass_kg": 0, "motor": {"resistance_ohm": 1}})"),
            "robot.json: mass_kg = 0 is out of range (0, 200] kg (robot mass m)");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "period_ms": 5, "motor": {"resistance_ohm": 1}})"),
            "robot.json: period_ms = 5 is out of range [10, 1000] ms");
  // Elements of vectors and matrices are named by index.
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "centre": [0, 11], "motor": {"resistance_ohm": 1}})"),
            "robot.json: centre[1] = 11 is out of range [-10, 10] m");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "gain": [[0, 0], [0, 6]], "motor": {"resistance_ohm": 1}})"),
            "robot.json: gain[1][1] = 6 is out of range [-5, 5]");
  EXPECT_EQ(
      error_of(R"({"mass_kg": 1, "points": [[0, 0], [0, "x"]], "motor": {"resistance_ohm": 1}})"),
      "robot.json: points[1][1]: expected a number m, got \"x\"");
}

TEST(JsonConf, WrongTypesAreErrors) {
  EXPECT_EQ(error_of(R"({"mass_kg": "heavy", "motor": {"resistance_ohm": 1}})"),
            "robot.json: mass_kg: expected a number in (0, 200] kg, got \"heavy\"");
  EXPECT_EQ(error_of(R"({"mass_kg": true, "motor": {"resistance_ohm": 1}})"),
            "robot.json: mass_kg: expected a number in (0, 200] kg, got true");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "period_ms": 20.5, "motor": {"resistance_ohm": 1}})"),
            "robot.json: period_ms = 20.5 is not an integer; expected an integer in [10, 1000] ms");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "verbose": 1, "motor": {"resistance_ohm": 1}})"),
            "robot.json: verbose: expected true or false, got 1");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "centre": [1], "motor": {"resistance_ohm": 1}})"),
            "robot.json: centre: expected 2 elements, got 1: [1]");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "centre": 3, "motor": {"resistance_ohm": 1}})"),
            "robot.json: centre: expected an array of 2 numbers in [-10, 10] m, got 3");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "motor": 5})"),
            "robot.json: motor: expected an object, got 5");
  EXPECT_EQ(error_of("[1, 2]"), "robot.json: expected a JSON object, got [1,2]");
}

TEST(JsonConf, IntegralDoublesAreAcceptedForIntegers) {
  const Robot r = robot_table().read(
      parse(R"({"mass_kg": 1, "period_ms": 1e2, "motor": {"resistance_ohm": 1}})", "t"), kSrc);
  EXPECT_EQ(r.period_ms, 100);
}

TEST(JsonConf, NanAndInfinityAreRejected) {
  // JSON text cannot hold NaN, but values built in code (or from the command line) can.
  json j = {{"mass_kg", std::numeric_limits<double>::quiet_NaN()},
            {"motor", {{"resistance_ohm", 1}}}};
  try {
    robot_table().read(j, kSrc);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(
        e.what(),
        "robot.json: mass_kg = nan is not a finite number; expected a number in (0, 200] kg");
  }
  j["mass_kg"] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(robot_table().read(j, kSrc), ConfigError);
}

TEST(JsonConf, MissingRequiredFieldIsNamedWithWhatItShouldBe) {
  EXPECT_EQ(error_of(R"({"motor": {"resistance_ohm": 1}})"),
            "robot.json: missing required field mass_kg (robot mass m; a number in (0, 200] kg)");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "motor": {}})"),
            "robot.json: missing required field motor.resistance_ohm (armature resistance R_a; "
            "a number in [0.01, 200] ohm)");
  EXPECT_EQ(error_of(R"({"mass_kg": 1})"), "robot.json: missing required field motor (an object)");
}

TEST(JsonConf, UnknownFieldsAreErrorsWithSuggestions) {
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "motor": {"resistnce_ohm": 1}})"),
            "robot.json: unknown field motor.resistnce_ohm; did you mean resistance_ohm?");
  // The unit suffix left out.
  EXPECT_EQ(error_of(R"({"mass": 1, "motor": {"resistance_ohm": 1}})"),
            "robot.json: unknown field mass; did you mean mass_kg?");
  // Nothing close: list what is allowed.
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "motor": {"resistance_ohm": 1, "zzz": 0}})"),
            "robot.json: unknown field motor.zzz; expected one of: resistance_ohm, gear_ratio");
}

TEST(JsonConf, ChoicesAreChecked) {
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "mode": "sfae", "motor": {"resistance_ohm": 1}})"),
            "robot.json: mode = \"sfae\" is not one of: fast, safe; did you mean safe?");
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "name": "gamma", "motor": {"resistance_ohm": 1}})"),
            "robot.json: name = \"gamma\" is not one of: alpha, beta");
}

TEST(JsonConf, CrossFieldChecksRunAfterFields) {
  EXPECT_EQ(error_of(R"({"mass_kg": 1, "mode": "safe", "speed_mps": 2.5,
                         "motor": {"resistance_ohm": 1}})"),
            "robot.json: speed_mps: must be at most 2 m/s in safe mode");
}

TEST(JsonConf, InvalidJsonNamesTheSourceAndPosition) {
  try {
    parse("{\n  \"a\": 1,\n  \"b\": }\n", "config/x.json");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("config/x.json: invalid JSON: "));
    EXPECT_THAT(e.what(), HasSubstr("line 3"));
  }
}

TEST(JsonConf, LoadFileReportsUnreadableFiles) {
  try {
    load_file("/nonexistent/robot.json");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/robot.json: cannot read: No such file or directory");
  }
  const std::string path = "jsonconf_test_robot.json";
  {
    std::ofstream f(path);
    f << "{ \"mass_kg\": 3, // kg\n \"motor\": {\"resistance_ohm\": 2} }";
  }
  EXPECT_EQ(robot_table().load(path).mass_kg, 3);
  std::remove(path.c_str());
}

TEST(JsonConf, CommandLineTextIsParsedAndNamedByOption) {
  const Source cli{"command line", true};
  Robot r;
  const auto& t = robot_table();
  t.find_cli("mass")->read_text("2.5", r, Where(cli).child(t.find_cli("mass")->info()));
  EXPECT_EQ(r.mass_kg, 2.5);
  t.find_cli("period")->read_text("40", r, Where(cli).child(t.find_cli("period")->info()));
  EXPECT_EQ(r.period_ms, 40);
  t.find_cli("centre")->read_text("1.5,-2", r, Where(cli).child(t.find_cli("centre")->info()));
  EXPECT_EQ(r.centre, Eigen::Vector2d(1.5, -2));
  t.find_cli("gain")->read_text("1,2;3,4", r, Where(cli).child(t.find_cli("gain")->info()));
  EXPECT_EQ(r.gain(1, 0), 3);
  t.find_cli("verbose")->read_text("yes", r, Where(cli).child(t.find_cli("verbose")->info()));
  EXPECT_TRUE(r.verbose);
  t.find_cli("mode")->read_text("safe", r, Where(cli).child(t.find_cli("mode")->info()));
  EXPECT_EQ(r.mode, Mode::kSafe);

  auto err = [&](const char* option, const char* text) -> std::string {
    try {
      const auto* f = t.find_cli(option);
      f->read_text(text, r, Where(cli).child(f->info()));
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_EQ(err("mass", "abc"),
            "command line: --mass = \"abc\" is not a number; expected a number in (0, 200] kg");
  EXPECT_EQ(err("mass", "1.5x"),
            "command line: --mass = \"1.5x\" is not a number; expected a number in (0, 200] kg");
  EXPECT_EQ(err("mass", "nan"),
            "command line: --mass = \"nan\" is not a number; expected a number in (0, 200] kg");
  EXPECT_EQ(err("mass", "300"),
            "command line: --mass = 300 is out of range (0, 200] kg (robot mass m)");
  EXPECT_EQ(err("centre", "1"), "command line: --centre: expected 2 elements, got 1: [1.0]");
  EXPECT_EQ(err("mode", "slow"), "command line: --mode = \"slow\" is not one of: fast, safe");
  EXPECT_EQ(err("verbose", "maybe"),
            "command line: --verbose = \"maybe\" is not a boolean; expected true or false");
}

TEST(JsonConf, SuggestFindsTyposOnly) {
  const std::vector<std::string> names{"radius", "speed", "corner_radius", "laps"};
  EXPECT_EQ(detail::suggest("raduis", names), "radius");
  EXPECT_EQ(detail::suggest("Speed", names), "speed");
  EXPECT_EQ(detail::suggest("corner_radus", names), "corner_radius");
  EXPECT_EQ(detail::suggest("colour", names), "");
}

TEST(JsonConf, ReferenceDocumentsEveryField) {
  const std::string ref = robot_table().reference();
  EXPECT_THAT(ref, HasSubstr("mass_kg: a number in (0, 200] kg - robot mass m\n"));
  EXPECT_THAT(ref, HasSubstr("period_ms: an integer in [10, 1000] ms (default 20)\n"));
  EXPECT_THAT(ref, HasSubstr("mode: one of: fast, safe (default \"fast\")\n"));
  EXPECT_THAT(ref, HasSubstr("motor: object\nmotor.resistance_ohm: a number in [0.01, 200] ohm"));
  EXPECT_THAT(
      motor_table().reference("motor"),
      HasSubstr("motor.resistance_ohm: a number in [0.01, 200] ohm - armature resistance R_a\n"));
}

// Defaults written once: a fallback for an optional member, def() from the initializer.
struct Spec {
  std::optional<double> radius_m;
  std::optional<std::string> turn;
  double scale = 1.5;
  std::optional<double> plain;
};

Table<Spec> spec_table() {
  Table<Spec> t;
  t.field("radius_m", &Spec::radius_m)
      .unit("m")
      .range(0.01, 10)
      .fallback(0.5)
      .cli("radius")
      .doc("circle radius");
  t.field("turn", &Spec::turn).choices({"ccw", "cw"}).fallback("ccw").doc("direction");
  t.field("scale", &Spec::scale).unit("1").range(0, 10).def().doc("scale");
  t.field("plain", &Spec::plain).range(0, 1);
  return t;
}

TEST(JsonConf, FallbackLeavesTheFieldAbsentAndIsShownAsItsDefault) {
  const Table<Spec> t = spec_table();
  const Spec s = t.read(parse("{}", "s.json"), Source{"s.json"});
  // Absent stays absent (the consumer can tell "not given") and is not written back.
  EXPECT_FALSE(s.radius_m);
  EXPECT_FALSE(s.turn);
  EXPECT_FALSE(t.to_json(s).contains("radius_m"));
  // What the consumer takes instead.
  EXPECT_EQ(t.fallback<double>("radius_m"), 0.5);
  EXPECT_EQ(t.fallback<std::string>("turn"), "ccw");
  // Help and error texts: the doc with the default after it (strings unquoted); without a
  // fallback the doc alone (a def() default is applied on read; reference() shows it).
  EXPECT_EQ(t.find("radius_m")->info().doc_text(), "circle radius (default 0.5)");
  EXPECT_EQ(t.find("turn")->info().doc_text(), "direction (default ccw)");
  EXPECT_EQ(t.find("scale")->info().doc_text(), "scale");
  try {
    t.read(parse(R"({"radius_m": 20})", "s.json"), Source{"s.json"});
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(
        e.what(),
        "s.json: radius_m = 20 is out of range [0.01, 10] m (circle radius (default 0.5))");
  }
  const std::string ref = t.reference();
  EXPECT_THAT(ref, HasSubstr("radius_m: a number in [0.01, 10] m - circle radius (default 0.5)\n"));
  EXPECT_THAT(ref, HasSubstr("turn: one of: ccw, cw - direction (default \"ccw\")\n"));
  EXPECT_THAT(ref, HasSubstr("plain: a number in [0, 1] (optional)\n"));
}

TEST(JsonConf, DefWithoutAValueTakesTheMembersInitializer) {
  const Table<Spec> t = spec_table();
  Spec init;
  init.scale = 7;
  // Absent: the initializer's 1.5, as def(1.5) would give, whatever init held.
  EXPECT_EQ(t.read(parse("{}", "s.json"), Source{"s.json"}, init).scale, 1.5);
  EXPECT_EQ(t.read(parse(R"({"scale": 2})", "s.json"), Source{"s.json"}).scale, 2);
  EXPECT_THAT(t.reference(), HasSubstr("scale: a number in [0, 10] - scale (default 1.5)\n"));
}

TEST(JsonConf, MisusedDefaultsAreProgrammingErrors) {
  Table<Spec> t;
  // A fallback needs a std::optional member, def() an initializer.
  EXPECT_THROW(t.field("scale", &Spec::scale).fallback(1.0), ConfigError);
  EXPECT_THROW(t.field("plain", &Spec::plain).def(), ConfigError);
  // No fallback declared, or one outside the field's range.
  EXPECT_THROW(t.fallback<double>("plain"), ConfigError);
  t.field("radius_m", &Spec::radius_m).range(0, 1).fallback(2.0);
  EXPECT_THROW(t.fallback<double>("radius_m"), ConfigError);
}

TEST(JsonConf, DuplicateDeclarationIsAProgrammingError) {
  Table<Motor> t;
  t.field("a", &Motor::gear_ratio);
  EXPECT_THROW(t.field("a", &Motor::resistance_ohm), ConfigError);
}

// Issue 10 items 5, 8, 13: parse() bounds nesting, refuses duplicate keys and names the field
// of a number a double cannot hold; one number parser for text.
std::string parse_error(const std::string& text) {
  try {
    (void)parse(text, "f.json");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(JsonConf, ParseBoundsNestingAndRefusesDuplicatesAndOverflow) {
  // 64 levels are allowed, 65 are not: [[...]] nested k deep has depth k.
  EXPECT_EQ(parse_error(std::string(64, '[') + std::string(64, ']')), "(accepted)");
  EXPECT_EQ(parse_error(std::string(65, '[') + std::string(65, ']')),
            "f.json: invalid JSON: nested deeper than 64 levels");
  // 100 000 deep (the crash of the issue): the same named error, no recursion.
  EXPECT_THAT(parse_error(R"({"a": {"b": )" + std::string(100000, '[')),
              HasSubstr("f.json: invalid JSON: nested deeper than 64 levels (at a.b)"));
  EXPECT_EQ(parse_error(R"({"motor": {"r": 1, "r": 2}})"),
            "f.json: motor.r: duplicate key (each field may be given once)");
  EXPECT_EQ(parse_error(R"({"r": 1, "s": {"r": 2}})"), "(accepted)");  // other objects
  EXPECT_EQ(parse_error(R"({"motor": {"mass_kg": 1e309}})"),
            "f.json: invalid JSON: number overflow parsing '1e309' (out of the range of a "
            "double) (at motor.mass_kg)");
}

TEST(JsonConf, ParseDecimalIsStrict) {
  EXPECT_EQ(parse_decimal("1.5"), 1.5);
  EXPECT_EQ(parse_decimal("-2e3"), -2000.0);
  EXPECT_EQ(parse_decimal("+.5"), 0.5);
  EXPECT_EQ(parse_decimal("7."), 7.0);
  for (const char* bad : {"", "nan", "NaN", "inf", "-inf", "infinity", "0x10", "0x1", "1e309", "1e",
                          ".", "-", "1.5x", " 1", "1,5", "e5"}) {
    EXPECT_FALSE(parse_decimal(bad).has_value()) << bad;
  }
  EXPECT_EQ(parse_unsigned("18446744073709551615"), 18446744073709551615ull);
  for (const char* bad : {"18446744073709551616", "-1", "+1", "0x10", "", "1.0"}) {
    EXPECT_FALSE(parse_unsigned(bad).has_value()) << bad;
  }
}

}  // namespace
}  // namespace ground::jsonconf
