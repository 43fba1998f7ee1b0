// `ground replay`, run as the real binary in a separate process on real logs written by
// `ground tx --emulate`: the summary equals what tx printed, the CSV, the SVG (parsed as XML
// by python3's xml.etree in another process), damaged logs, re-streaming, bad input.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "support.hpp"

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using json = nlohmann::json;

using Result = ground::test::ShellResult;
using ground::test::ground;
using ground::test::scratch;
using ground::test::slurp;

void spit(const std::string& path, const std::string& bytes) {
  ground::test::write_file(path, bytes);
}

json parse_json(const Result& r) {
  json j = json::parse(r.out, nullptr, false);
  EXPECT_FALSE(j.is_discarded()) << "not JSON:\n" << r.out << "\n" << r.err;
  return j;
}

// A fresh directory per test: tx never overwrites a log.
class ReplayCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::absolute(fs::path("replay_files") /
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }

  // Runs `ground tx --emulate --json -q --log FILE <args>` and returns its JSON summary.
  // must_complete: exit 0 required; otherwise a faulted run (exit 4, e.g. an underrun on a
  // lossy link) is a run like any other.
  json record(const std::string& log, const std::string& args, bool must_complete = true) {
    const Result r = ground("tx --emulate --json -q --log '" + log + "' " + args);
    if (must_complete) {
      EXPECT_EQ(r.code, 0) << r.err;
    } else {
      EXPECT_TRUE(r.code == 0 || r.code == 4) << r.code << "\n" << r.err;
    }
    return parse_json(r);
  }

  fs::path dir_;
};

// Every key of `want` (recursively) has the same value in `got`, except those in `skip`.
void expect_same_fields(const json& want, const json& got, const std::set<std::string>& skip,
                        const std::string& at = "") {
  for (auto it = want.begin(); it != want.end(); ++it) {
    const std::string path = at.empty() ? it.key() : at + "." + it.key();
    if (skip.count(path)) continue;
    ASSERT_TRUE(got.contains(it.key())) << "missing " << path;
    if (it->is_object()) {
      expect_same_fields(*it, got[it.key()], skip, path);
    } else {
      EXPECT_EQ(*it, got[it.key()]) << path;
    }
  }
}

// What tx knows beyond the bytes of the log: the session outcome and the emulator's truth.
const std::set<std::string> kNotInTheBytes = {"outcome",
                                              "outcome_text",
                                              "exit_code",
                                              "log",
                                              "tracking.true_rms_err_m",
                                              "tracking.true_max_err_m"};

TEST_F(ReplayCli, SummaryOfAnEmulatorRunEqualsWhatTxPrinted) {
  // Nominal circle and a lossy one (CRC errors, lost frames, resends, an underrun stop), whose
  // link statistics are anything but zero.
  for (const char* args : {"--traj circle", "--traj circle --scenario lossy"}) {
    SCOPED_TRACE(args);
    const std::string log =
        file(std::string("run") +
             (std::string(args).find("lossy") != std::string::npos ? "-lossy" : "") + ".glog");
    const json tx = record(log, args, false);
    const Result r = ground("replay '" + log + "' --json");
    ASSERT_EQ(r.code, 0) << r.err;
    const json rp = parse_json(r);
    expect_same_fields(tx, rp, kNotInTheBytes);
    EXPECT_EQ(rp["outcome"], tx["outcome"]);  // taken from the recorded summary
    EXPECT_EQ(rp["matches_recorded"], true);
    EXPECT_EQ(rp["differences"].size(), 0u);
    EXPECT_EQ(rp["integrity"]["corrupt_records"], 0);
    EXPECT_EQ(rp["integrity"]["torn_tail"], false);
    EXPECT_EQ(rp["settle_s"], 2.0);
    EXPECT_GT(tx["telemetry_frames"].get<int>(), 50);
    if (std::string(args).find("lossy") != std::string::npos) {
      EXPECT_GT(tx["link"]["crc_errors"].get<int>() + tx["link"]["rx_seq_gaps"].get<int>(), 0);
    }
  }
}

TEST_F(ReplayCli, HumanSummaryHasTxRowsAndTheLogState) {
  const std::string log = file("sq.glog");
  const Result tx = ground("tx --emulate -q --traj square --log '" + log + "'");
  ASSERT_EQ(tx.code, 0) << tx.err;
  const Result r = ground("replay '" + log + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  // The rows add_summary_rows writes are the same text in both (labels padded differently).
  auto rows = [](const std::string& text) {
    std::map<std::string, std::string> m;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) {
      for (const char* label : {"duration", "tracking error (t >= 2 s)", "H2 cost J (eq. 3.1)",
                                "link", "round trip", "traffic", "robot", "converged"}) {
        const std::string l = std::string("  ") + label + " ";
        if (line.rfind(l, 0) == 0) {
          std::string v = line.substr(l.size());
          v.erase(0, v.find_first_not_of(' '));
          m[label] = v;
        }
      }
    }
    return m;
  };
  const auto want = rows(tx.out), got = rows(r.out);
  EXPECT_EQ(want.size(), 8u) << tx.out;
  EXPECT_EQ(want, got) << tx.out << "\n---\n" << r.out;
  EXPECT_THAT(r.out, HasSubstr("  run "));
  EXPECT_THAT(r.out, HasSubstr("square, H2, emulator (scenario nominal, seed 1)"));
  EXPECT_THAT(r.out, HasSubstr("outcome (recorded)"));
  EXPECT_THAT(r.out, HasSubstr("completed (trajectory completed)"));
  EXPECT_THAT(r.out, HasSubstr(", intact\n"));
  EXPECT_THAT(r.out, HasSubstr("identical to this replay"));
}

// The CSV fields of one line.
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

TEST_F(ReplayCli, CsvHasUnitsInTheHeaderAndOneRowPerTelemetryFrame) {
  const std::string log = file("c.glog"), csv = file("c.csv");
  const json tx = record(log, "--traj circle");
  const Result r = ground("replay '" + log + "' --csv '" + csv + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string text = slurp(csv);
  std::istringstream lines(text);
  std::string header;
  std::getline(lines, header);
  EXPECT_EQ(header,
            "t_s,robot_t_s,traj_t_s,x_m,y_m,theta_rad,v_mps,omega_radps,wheel_left_radps,wheel_"
            "right_radps,"
            "enc_left_counts,enc_right_counts,ins_yaw_rad,ins_yaw_rate_radps,ins_ax_mps2,ins_ay_"
            "mps2,volts_left_v,"
            "volts_right_v,robot_err_x_m,robot_err_y_m,next_index,free_slots,session,cx_m,cy_m,has_"
            "ref,xr_m,yr_m,vxr_mps,"
            "vyr_mps,err_m,state,flags");
  const std::vector<std::string> cols = split(header);
  ASSERT_EQ(cols.size(), 33u);
  const auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(cols.begin(), cols.end(), name) - cols.begin());
  };
  std::string line;
  std::size_t rows = 0, with_ref = 0;
  double last_t = -1, err_sq = 0;
  std::size_t err_n = 0;
  while (std::getline(lines, line)) {
    ++rows;
    ASSERT_EQ(line.find(' '), std::string::npos) << line;
    const std::vector<std::string> f = split(line);
    ASSERT_EQ(f.size(), cols.size()) << line;
    for (const std::string& cell : f) {
      // Every cell a plain number ('.' decimals) or nan where there is no reference.
      char* end = nullptr;
      std::strtod(cell.c_str(), &end);
      ASSERT_TRUE(!cell.empty() && (*end == '\0' || cell == "nan"))
          << "cell '" << cell << "' in " << line;
      ASSERT_EQ(cell.find(';'), std::string::npos);
    }
    const double t = std::stod(f[0]);
    EXPECT_GE(t, last_t);  // time first, in order
    last_t = t;
    if (f[col("has_ref")] == "1") {
      ++with_ref;
      // err_m is |C - p_r| of the columns beside it (printed to 1 um, recomputed to 0.1 um).
      const double e = std::hypot(std::stod(f[col("cx_m")]) - std::stod(f[col("xr_m")]),
                                  std::stod(f[col("cy_m")]) - std::stod(f[col("yr_m")]));
      EXPECT_NEAR(std::stod(f[col("err_m")]), e, 2e-6) << line;
      if (std::stod(f[col("traj_t_s")]) >= 2.0) {
        err_sq += std::pow(std::stod(f[col("err_m")]), 2);
        ++err_n;
      }
    } else {
      EXPECT_EQ(f[col("xr_m")], "nan");
    }
  }
  EXPECT_EQ(rows, tx["telemetry_frames"].get<std::size_t>());
  // Without a reference: the rows before START (2 s of INS alignment at rest, --align).
  EXPECT_GT(with_ref, rows * 8 / 10);
  // The RMS after settling from the CSV's own columns is the summary's (to printing precision).
  EXPECT_EQ(err_n, tx["tracking"]["samples"].get<std::size_t>());
  EXPECT_NEAR(std::sqrt(err_sq / static_cast<double>(err_n)),
              tx["tracking"]["rms_err_m"].get<double>(), 1e-7);
  EXPECT_THAT(r.out, HasSubstr("(" + std::to_string(rows) + " rows, one per telemetry frame)"));
  // "-" writes the same CSV to stdout, the summary to stderr.
  const Result s = ground("replay '" + log + "' --csv -");
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_EQ(s.out, text);
  EXPECT_THAT(s.err, HasSubstr("replay: "));
}

// Runs python3's XML parser on an SVG in another process; prints facts about it as JSON.
json svg_facts(const std::string& svg) {
  const std::string script = (fs::path(svg).parent_path() / "check_svg.py").string();
  spit(script,
       "import json, sys, xml.etree.ElementTree as ET\n"
       "ns = '{http://www.w3.org/2000/svg}'\n"
       "root = ET.parse(sys.argv[1]).getroot()\n"
       "texts = [t.text for t in root.iter(ns + 'text') if t.text]\n"
       "polys = [p for p in root.iter(ns + 'polyline')]\n"
       "strokes = {}\n"
       "for p in polys:\n"
       "    strokes[p.get('stroke')] = strokes.get(p.get('stroke'), 0) + "
       "len(p.get('points').split())\n"
       "ids = [e.get('id') for e in root.iter() if e.get('id')]\n"
       "els = []\n"
       "for i, e in enumerate(root.iter()):\n"
       "    if e.get('id') or e.get('class'):\n"
       "        t = e.find(ns + 'title')\n"
       "        els.append({'order': i, 'tag': e.tag.replace(ns, ''), 'id': e.get('id'),\n"
       "                    'class': e.get('class'), 'attrib': dict(e.attrib),\n"
       "                    'title': t.text if t is not None else None, 'text': e.text,\n"
       "                    'npoints': sum(len(p.get('points').split()) for p in "
       "e.iter(ns + 'polyline')),\n"
       "                    'rect': dict(e.find(ns + 'rect').attrib) if e.find(ns + 'rect') is "
       "not None else None})\n"
       "poly_order = {}\n"
       "for i, e in enumerate(root.iter()):\n"
       "    if e.tag == ns + 'polyline': poly_order.setdefault(e.get('stroke'), i)\n"
       "circles = [dict(c.attrib) for c in root.iter(ns + 'circle')]\n"
       "rects = [dict(c.attrib) for c in root.iter(ns + 'rect')]\n"
       "print(json.dumps({'root': root.tag, 'width': root.get('width'), 'texts': texts, 'strokes': "
       "strokes,\n"
       "                  'ids': ids, 'nested': len(root.findall(ns + 'svg')), 'els': els,\n"
       "                  'poly_order': poly_order, 'circles': circles, 'rects': rects}))\n");
  const std::string cmd = "python3 '" + script + "' '" + svg + "' > " + scratch("svg_facts.txt") +
                          " 2> " + scratch("svg_err.txt");
  const int status = std::system(cmd.c_str());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << "not well-formed XML: " << slurp(scratch("svg_err.txt"));
  json facts = json::parse(slurp(scratch("svg_facts.txt")), nullptr, false);
  std::remove(scratch("svg_facts.txt").c_str());
  std::remove(scratch("svg_err.txt").c_str());
  return facts;
}

bool has_text(const json& facts, const std::string& text) {
  for (const auto& t : facts["texts"]) {
    if (t.get<std::string>().find(text) != std::string::npos) return true;
  }
  return false;
}

TEST_F(ReplayCli, PlotIsWellFormedSvgWithReferenceAndRobotPaths) {
  const std::string log = file("c.glog"), svg = file("c.svg");
  const json tx = record(log, "--traj circle");
  const Result r = ground("replay '" + log + "' --plot '" + svg + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("plot       " + svg));
  const json f = svg_facts(svg);
  ASSERT_FALSE(f.is_discarded());
  EXPECT_EQ(f["root"], "{http://www.w3.org/2000/svg}svg");
  EXPECT_EQ(f["nested"], 4);  // the path, the magnified path and the two error panels
  // Both paths, with about one point per telemetry frame: the reference band (#b9d3ec) while
  // running, the robot (#d62728, also the error curve) at every frame.
  const auto frames = tx["telemetry_frames"].get<int>();
  ASSERT_TRUE(f["strokes"].contains("#b9d3ec")) << f.dump();
  ASSERT_TRUE(f["strokes"].contains("#d62728")) << f.dump();
  EXPECT_GT(f["strokes"]["#b9d3ec"].get<int>(), frames * 9 / 10);
  EXPECT_GT(f["strokes"]["#d62728"].get<int>(), frames);
  for (const char* t :
       {"reference", "robot (C, estimated)", "start", "end", "x [m]", "y [m]",
        "trajectory time [s]", "error [mm]", "rms after 2 s", "circle, H2, emulator", "along-track",
        "cross-track", "deviation magnified"}) {
    EXPECT_TRUE(has_text(f, t)) << t << " in " << f["texts"].dump();
  }
  // Ids are unique in the document (each panel clips to its own area).
  std::set<std::string> ids;
  for (const auto& id : f["ids"]) EXPECT_TRUE(ids.insert(id.get<std::string>()).second) << id;
}

TEST_F(ReplayCli, CompareShowsBothRunsAndOverlaysThem) {
  const std::string a = file("h2.glog"), b = file("kan.glog"), svg = file("ab.svg");
  const json ja = record(a, "--traj square --scenario reference");
  const json jb = record(b, "--traj square --scenario reference --controller kanayama_pi");
  const Result r = ground("replay --compare '" + a + "' '" + b + "' --plot '" + svg + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("  A  " + a + ": square, H2, emulator (scenario reference"));
  EXPECT_THAT(r.out,
              HasSubstr("  B  " + b + ": square, Kanayama+PI, emulator (scenario reference"));
  EXPECT_THAT(r.out, HasSubstr("rms error after 2 s [mm] (estimated)"));
  // The emulator's truth both runs recorded, labelled, with A's and B's numbers.
  char truth_row[160];
  EXPECT_THAT(r.out, HasSubstr("rms error after 2 s [mm] (true, emulator)"));
  std::snprintf(truth_row, sizeof truth_row, " %.3f ",
                ja["tracking"]["true_rms_err_m"].get<double>() * 1e3);
  EXPECT_THAT(r.out, HasSubstr(truth_row));
  std::snprintf(truth_row, sizeof truth_row, "%.3f",
                jb["tracking"]["true_rms_err_m"].get<double>() * 1e3);
  EXPECT_THAT(r.out, HasSubstr(truth_row));
  EXPECT_THAT(r.out, HasSubstr("  H2  Kanayama+PI\n"));
  const Result js = ground("replay --compare '" + a + "' '" + b + "' --json");
  ASSERT_EQ(js.code, 0) << js.err;
  const json j = parse_json(js);
  EXPECT_EQ(j["a"]["tracking"]["rms_err_m"], ja["tracking"]["rms_err_m"]);
  EXPECT_EQ(j["b"]["tracking"]["rms_err_m"], jb["tracking"]["rms_err_m"]);
  EXPECT_NEAR(j["ratio_b_over_a"]["rms_err_m"].get<double>(),
              jb["tracking"]["rms_err_m"].get<double>() / ja["tracking"]["rms_err_m"].get<double>(),
              1e-12);
  const json f = svg_facts(svg);
  ASSERT_FALSE(f.is_discarded());
  for (const char* t : {"A robot (C, estimated)", "B robot (C, estimated)", "reference (A and B)",
                        "A error", "B error"}) {
    EXPECT_TRUE(has_text(f, t)) << t << " in " << f["texts"].dump();
  }
}

// The elements of an svg_facts() document with this id, or with this class.
std::vector<json> elements(const json& facts, const std::string& key, const std::string& value) {
  std::vector<json> out;
  for (const auto& e : facts["els"]) {
    if (e[key].is_string() && e[key] == value) out.push_back(e);
  }
  return out;
}

// The CSV of a log (ground replay --csv) as columns of numbers by name.
std::map<std::string, std::vector<double>> csv_columns_of(const std::string& csv) {
  std::istringstream lines(slurp(csv));
  std::string line;
  std::getline(lines, line);
  const std::vector<std::string> names = split(line);
  std::map<std::string, std::vector<double>> cols;
  while (std::getline(lines, line)) {
    const std::vector<std::string> f = split(line);
    for (std::size_t i = 0; i < names.size() && i < f.size(); ++i)
      cols[names[i]].push_back(std::strtod(f[i].c_str(), nullptr));
  }
  return cols;
}

TEST_F(ReplayCli, PlotMagnifiesTheDeviationByARoundFactorTheDataCallsFor) {
  // A square: millimetre errors on a metre path. The magnified path's factor is the largest
  // 1, 2, 5 x 10^n with k * (largest deviation after settling) <= a tenth of the path's size,
  // recomputed here from the CSV of the same log.
  const std::string log = file("sq.glog"), svg = file("sq.svg"), csv = file("sq.csv");
  const json tx = record(log, "--traj square");
  const Result r = ground("replay '" + log + "' --plot '" + svg + "' --csv '" + csv + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const json f = svg_facts(svg);
  ASSERT_FALSE(f.is_discarded());
  auto cols = csv_columns_of(csv);
  double max_dev = 0, x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
  for (std::size_t i = 0; i < cols["t_s"].size(); ++i) {
    if (cols["has_ref"][i] != 1) continue;
    x0 = std::min(x0, cols["xr_m"][i]);
    x1 = std::max(x1, cols["xr_m"][i]);
    y0 = std::min(y0, cols["yr_m"][i]);
    y1 = std::max(y1, cols["yr_m"][i]);
    if (cols["traj_t_s"][i] >= 2.0) max_dev = std::max(max_dev, cols["err_m"][i]);
  }
  const double size = std::max(x1 - x0, y1 - y0);
  ASSERT_GT(max_dev, 1e-4);
  ASSERT_LT(max_dev, 0.01) << "millimetre errors expected";
  EXPECT_NEAR(size, 1.0, 0.05);  // the default square's side
  double want = 1;
  for (double dec = 1; dec <= 1e6; dec *= 10)
    for (double m : {1.0, 2.0, 5.0})
      if (m * dec * max_dev <= 0.1 * size) want = m * dec;
  const auto robot = elements(f, "id", "zoom-robot");
  ASSERT_EQ(robot.size(), 1u) << f["ids"].dump();
  const double k = std::stod(robot[0]["attrib"]["data-magnification"].get<std::string>());
  EXPECT_EQ(k, want) << "max deviation " << max_dev << " m, path " << size << " m";
  EXPECT_GT(k, 1);
  // (the CSV prints micrometres and below to 8 decimals of a metre)
  EXPECT_NEAR(std::stod(robot[0]["attrib"]["data-max-deviation-m"].get<std::string>()), max_dev,
              1e-7);
  // The magnified path has about one point per frame after settling; the legend and the
  // title state the factor.
  EXPECT_GT(robot[0]["npoints"].get<int>(), tx["tracking"]["samples"].get<int>() * 9 / 10);
  char k_text[32];
  std::snprintf(k_text, sizeof k_text, "%g", k);
  const std::string times = std::string("\u00d7") + k_text;
  EXPECT_TRUE(has_text(f, "deviation magnified " + times + " (from t = 2 s)")) << f["texts"].dump();
  EXPECT_TRUE(has_text(f, "robot, deviation " + times)) << f["texts"].dump();
}

TEST_F(ReplayCli, PlotErrorPanelsShowRmsAboveTheTraceEventsAndTheLegendOutside) {
  const std::string log = file("sq.glog"), svg = file("sq.svg");
  const json tx = record(log, "--traj square");
  ASSERT_EQ(ground("replay '" + log + "' --plot '" + svg + "'").code, 0);
  const json f = svg_facts(svg);
  ASSERT_FALSE(f.is_discarded());
  // The RMS line is the summary's number, drawn after (over) the error trace, and labelled.
  const auto rms = elements(f, "id", "error-rms");
  ASSERT_EQ(rms.size(), 1u) << f["ids"].dump();
  EXPECT_NEAR(std::stod(rms[0]["attrib"]["data-rms-m"].get<std::string>()),
              tx["tracking"]["rms_err_m"].get<double>(), 1e-12);
  EXPECT_GT(rms[0]["order"].get<int>(), f["poly_order"]["#d62728"].get<int>());
  const auto label = elements(f, "id", "error-rms-label");
  ASSERT_EQ(label.size(), 1u);
  EXPECT_THAT(label[0]["text"].get<std::string>(), HasSubstr("rms "));
  EXPECT_THAT(label[0]["text"].get<std::string>(), HasSubstr(" mm"));
  // The emulator's true error, from the recorded summary, labelled as such.
  const auto truth = elements(f, "id", "error-true-rms");
  ASSERT_EQ(truth.size(), 1u);
  EXPECT_NEAR(std::stod(truth[0]["attrib"]["data-rms-m"].get<std::string>()),
              tx["tracking"]["true_rms_err_m"].get<double>(), 1e-12);
  EXPECT_TRUE(has_text(f, "rms after 2 s (estimated)"));
  EXPECT_TRUE(has_text(f, "rms after 2 s (true, emulator)"));
  // Along/cross-track traces, one point per frame with a reference (at most).
  const auto frames = tx["telemetry_frames"].get<int>();
  EXPECT_TRUE(has_text(f, "along-track"));
  EXPECT_TRUE(has_text(f, "cross-track"));
  EXPECT_GT(f["strokes"]["#1f77b4"].get<int>(), frames / 2);
  // The square's corners (its lap starts just after one: three more inside the lap) on both
  // error panels, named in the legends with their number.
  const auto corners = elements(f, "class", "error-corner");
  EXPECT_EQ(corners.size(), 3u);
  EXPECT_EQ(elements(f, "class", "track-corner").size(), corners.size());
  EXPECT_TRUE(has_text(f, "corner (" + std::to_string(corners.size()) + ")"));
  // Legends below their panel's data area, never over it.
  for (const char* panel : {"path", "zoom", "error", "track"}) {
    SCOPED_TRACE(panel);
    const auto leg = elements(f, "id", std::string(panel) + "-legend");
    const auto area = elements(f, "id", std::string(panel) + "-area");
    ASSERT_EQ(leg.size(), 1u);
    ASSERT_EQ(area.size(), 1u);
    const double legend_top = std::stod(leg[0]["rect"]["y"].get<std::string>());
    const double area_bottom = std::stod(area[0]["rect"]["y"].get<std::string>()) +
                               std::stod(area[0]["rect"]["height"].get<std::string>());
    EXPECT_GT(legend_top, area_bottom);
  }
  // Start and end on a closed path: a hollow ring (r 9 px) around a smaller filled square
  // (7 px wide), so neither hides the other.
  int rings = 0;
  for (const auto& c : f["circles"])
    rings +=
        c["fill"] == "none" && c["stroke"] == "#2ca02c" && std::stod(c["r"].get<std::string>()) > 7;
  EXPECT_EQ(rings, 1);
  int ends = 0;
  for (const auto& rc : f["rects"])
    ends += rc.value("fill", "") == "#222222" && std::stod(rc["width"].get<std::string>()) < 10;
  EXPECT_EQ(ends, 2);  // the path's and its legend's
}

TEST_F(ReplayCli, PlotMarksResendsLostFramesAndRobotEventsOfALossyRun) {
  const std::string log = file("lossy.glog"), svg = file("lossy.svg");
  const json tx = record(log, "--traj circle --scenario lossy", false);
  ASSERT_EQ(ground("replay '" + log + "' --plot '" + svg + "'").code, 0);
  const json f = svg_facts(svg);
  ASSERT_FALSE(f.is_discarded());
  // Each marker's title says what happened; the counts in them never exceed the summary's.
  auto sum_of = [&](const std::string& cls, const std::string& word) {
    std::uint64_t n = 0;
    for (const auto& e : elements(f, "class", cls)) {
      const std::string t = e["title"].get<std::string>();
      EXPECT_THAT(t, HasSubstr(word));
      n += std::stoull(t);
    }
    return n;
  };
  const auto resent = sum_of("error-resend", "samples resent");
  const auto lost = sum_of("error-frames_lost", "frames lost");
  EXPECT_GT(resent + lost, 0u) << "the lossy scenario resends or loses something";
  EXPECT_LE(resent, tx["link"]["retransmitted_samples"].get<std::uint64_t>());
  EXPECT_LE(lost, tx["link"]["rx_seq_gaps"].get<std::uint64_t>());
  if (resent) EXPECT_TRUE(has_text(f, "samples resent ("));
  if (lost) EXPECT_TRUE(has_text(f, "frames lost ("));
  EXPECT_EQ(elements(f, "class", "error-robot_event").size() > 0,
            tx["robot"]["events"].get<int>() > 0);
}

TEST_F(ReplayCli, TrajPreviewHasASpeedPanelAndStatesTheFigureEightsOrientation) {
  const std::string svg = file("f8.svg");
  const Result r = ground("traj figure8 --svg '" + svg + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const json f = svg_facts(svg);
  ASSERT_FALSE(f.is_discarded());
  EXPECT_EQ(f["nested"], 2);  // the path and the speed panel
  // The default figure-eight lies diagonally: its title gives the angle of its long axis.
  EXPECT_TRUE(has_text(f, "long axis at ") && has_text(f, "\u00b0 from the x axis"))
      << f["texts"].dump();
  EXPECT_TRUE(has_text(f, "speed of the reference over time"));
  EXPECT_TRUE(has_text(f, "speed |pdot_r| [m/s]"));
  const auto speed = elements(f, "id", "speed-speed-line");
  ASSERT_EQ(speed.size(), 1u) << f["ids"].dump();
  EXPECT_GT(speed[0]["npoints"].get<int>(), 10);
}

TEST_F(ReplayCli, TornTailIsFlaggedAndTheRestSummarised) {
  const std::string log = file("c.glog");
  const json tx = record(log, "--traj circle");
  const std::string bytes = slurp(log);
  // Cut inside the last record (the summary NOTE): a torn tail, everything else intact.
  spit(file("tail.glog"), bytes.substr(0, bytes.size() - 25));
  const Result r = ground("replay '" + file("tail.glog") + "' --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse_json(r);
  EXPECT_EQ(j["integrity"]["torn_tail"], true);
  EXPECT_GT(j["integrity"]["torn_bytes"].get<int>(), 0);
  EXPECT_EQ(j["integrity"]["corrupt_records"], 0);
  EXPECT_EQ(j["recorded"], nullptr);  // the summary was the torn record
  EXPECT_EQ(j["tracking"]["rms_err_m"], tx["tracking"]["rms_err_m"]);
  EXPECT_EQ(j["telemetry_frames"], tx["telemetry_frames"]);
  // Cut at 60 %: a partial run, summarised as far as it goes. The cut must fall inside a record
  // (not just after a record's 0x00 delimiter, which is a clean end): the log's bytes move with
  // the paths in its header, so the fixed fraction alone landed on a delimiter in some checkouts.
  std::size_t cut = bytes.size() * 6 / 10 + 3;
  while (bytes[cut - 1] == '\0') ++cut;
  spit(file("half.glog"), bytes.substr(0, cut));
  const Result h = ground("replay '" + file("half.glog") + "'");
  ASSERT_EQ(h.code, 0) << h.err;
  EXPECT_THAT(h.out, HasSubstr("TORN TAIL: the last "));
  EXPECT_THAT(h.out, HasSubstr("none: the run did not write its summary"));
  const json hj = parse_json(ground("replay '" + file("half.glog") + "' --json"));
  EXPECT_LT(hj["telemetry_frames"].get<int>(), tx["telemetry_frames"].get<int>());
  EXPECT_GT(hj["telemetry_frames"].get<int>(), tx["telemetry_frames"].get<int>() / 3);
  EXPECT_GT(hj["tracking"]["samples"].get<int>(), 0);
}

TEST_F(ReplayCli, CorruptionInTheMiddleIsCountedAndSkipped) {
  const std::string log = file("c.glog");
  const json tx = record(log, "--traj circle");
  std::string bytes = slurp(log);
  // Flip bytes in three places of the middle of the file.
  for (double at : {0.3, 0.5, 0.7})
    bytes[static_cast<std::size_t>(static_cast<double>(bytes.size()) * at)] ^= 0x5A;
  spit(file("bad.glog"), bytes);
  const Result r = ground("replay '" + file("bad.glog") + "' --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = parse_json(r);
  EXPECT_EQ(j["integrity"]["corrupt_records"], 3);
  EXPECT_EQ(j["integrity"]["torn_tail"], false);
  EXPECT_GT(j["integrity"]["skipped_bytes"].get<int>(), 0);
  // Three records lost out of about a thousand: the rest is summarised (the recorded summary at
  // the end survives and now differs where the lost bytes count).
  const int frames = tx["telemetry_frames"].get<int>();
  EXPECT_GE(j["telemetry_frames"].get<int>(), frames - 6);
  EXPECT_LT(j["link"]["rx_bytes"].get<int>() + j["link"]["tx_bytes"].get<int>(),
            tx["link"]["rx_bytes"].get<int>() + tx["link"]["tx_bytes"].get<int>());
  EXPECT_NE(j["recorded"], nullptr);
  EXPECT_EQ(j["matches_recorded"], false);
  EXPECT_NEAR(j["tracking"]["rms_err_m"].get<double>(), tx["tracking"]["rms_err_m"].get<double>(),
              0.2 * tx["tracking"]["rms_err_m"].get<double>());
  const Result h = ground("replay '" + file("bad.glog") + "'");
  EXPECT_THAT(h.out, HasSubstr("3 corrupt records skipped"));
  EXPECT_THAT(h.out, HasSubstr("recorded summary"));
  EXPECT_THAT(h.out, HasSubstr("differs in "));
}

TEST_F(ReplayCli, RestreamingToTheEmulatorReproducesTheRun) {
  // The reference scenario (friction, inertia mismatch, sensor noise and a Bluetooth-like link,
  // seeded): the recorded params, gains and setpoints sent again reproduce the RMS error.
  // Tolerance: 2 % of the original RMS plus 0.01 mm (measured: identical to the last digit, as
  // the same seed gives the same draws and the setpoints are the same bytes).
  const std::string a = file("orig.glog"), b = file("again.glog");
  const json orig = record(a, "--traj square --scenario reference");
  const Result r = ground("replay '" + a + "' --emulate --speed max --json -q --log '" + b + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const json again = parse_json(r);
  EXPECT_EQ(again["outcome"], "completed");
  const double rms0 = orig["tracking"]["rms_err_m"].get<double>();
  const double rms1 = again["tracking"]["rms_err_m"].get<double>();
  EXPECT_GT(rms0, 1e-4);
  EXPECT_NEAR(rms1, rms0, 0.02 * rms0 + 1e-5);
  EXPECT_EQ(again["setpoint_samples"], orig["setpoint_samples"]);
  EXPECT_EQ(again["traj_duration_s"], orig["traj_duration_s"]);
  // The new log names its origin, and replaying it gives what the re-stream printed.
  const Result rp = ground("replay '" + b + "' --json");
  ASSERT_EQ(rp.code, 0) << rp.err;
  const json jb = parse_json(rp);
  expect_same_fields(again, jb, kNotInTheBytes);
  EXPECT_EQ(jb["run"]["replay_of"]["log"], a);
  EXPECT_EQ(jb["run"]["replay_of"]["speed"], "max");
  EXPECT_THAT(jb["run"]["title"].get<std::string>(), HasSubstr("replay of orig.glog at speed max"));
  // --to emulate is the same as --emulate.
  const Result to = ground("replay '" + a + "' --to emulate --speed max --json -q --no-log");
  ASSERT_EQ(to.code, 0) << to.err;
  EXPECT_EQ(parse_json(to)["tracking"]["rms_err_m"], again["tracking"]["rms_err_m"]);
}

TEST_F(ReplayCli, RestreamingToARealPortReachesTheEmulatorProcess) {
  // `ground emu --pty` as a separate process (stops by itself after 20 s), the recorded run
  // re-streamed to its pseudo-terminal in real time through the kernel's tty layer: the same
  // setpoints, the run completes, and the error is the recorded one within 0.05 mm + 30 %
  // (real-time scheduling on a loaded machine moves the sampling phase; measured 0.11 vs 0.12 mm).
  const std::string a = file("line.glog"), b = file("pty.glog"), out = file("emu.txt"),
                    pid = file("emu.pid");
  const json orig = record(a, "--traj line --length 0.2");
  const std::string start = std::string("'") + GROUND_BINARY + "' emu --pty --duration 20 -q > '" +
                            out + "' 2>&1 & echo $! > '" + pid + "'";
  ASSERT_EQ(std::system(start.c_str()), 0);
  std::string port;
  for (int i = 0; i < 100 && port.empty(); ++i) {
    const std::string text = slurp(out);
    const std::size_t at = text.find("/dev/");
    if (at != std::string::npos && text.find('\n', at) != std::string::npos) {
      port = text.substr(at, text.find('\n', at) - at);
    } else {
      std::system("sleep 0.05");
    }
  }
  ASSERT_FALSE(port.empty()) << "ground emu --pty printed no path: " << slurp(out);
  const Result r = ground("replay '" + a + "' --to '" + port + "' --json -q --log '" + b + "'");
  std::system(("kill $(cat '" + pid + "') 2>/dev/null").c_str());
  ASSERT_EQ(r.code, 0) << r.err;
  const json again = parse_json(r);
  EXPECT_EQ(again["outcome"], "completed");
  EXPECT_EQ(again["setpoint_samples"], orig["setpoint_samples"]);
  const double rms0 = orig["tracking"]["rms_err_m"].get<double>();
  EXPECT_NEAR(again["tracking"]["rms_err_m"].get<double>(), rms0, 5e-5 + 0.3 * rms0);
  const json jb = parse_json(ground("replay '" + b + "' --json"));
  EXPECT_EQ(jb["run"]["port"], port);
  EXPECT_EQ(jb["run"]["replay_of"]["speed"], "1");
  EXPECT_EQ(jb["matches_recorded"], true);
}

TEST_F(ReplayCli, RestreamingAtASpeedFactorScalesTheReference) {
  // A 0.2 m line (about 2 s) played twice as fast, paced to the wall clock: the reference
  // lasts half as long; the new samples are every 20 ms of the faster reference, so
  // n' = ceil((n - 1) / 2) + 1 = floor(n / 2) + 1 samples.
  const std::string a = file("line.glog"), b = file("fast.glog");
  const json orig = record(a, "--traj line --length 0.2");
  const Result r = ground("replay '" + a + "' --emulate --speed 2 --json -q --log '" + b + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const json fast = parse_json(r);
  const auto n = orig["setpoint_samples"].get<long>();
  EXPECT_EQ(fast["setpoint_samples"].get<long>(), n / 2 + 1);
  EXPECT_NEAR(fast["traj_duration_s"].get<double>(), orig["traj_duration_s"].get<double>() / 2,
              0.0201);
  EXPECT_EQ(fast["outcome"], "completed");
}

TEST_F(ReplayCli, ResumedRunIsSummarisedPlottedPerSessionAndNotRestreamed) {
  // 300 ms outages with a 0.3 s link timeout and --resume: the link is lost and the run resumed
  // at least once for one of these seeds (each resume is a new session: a HELLO, the robot's
  // odometry restarting at the origin, a re-anchored rest of the reference).
  std::string log;
  json tx;
  for (int seed = 1; seed <= 8 && log.empty(); ++seed) {
    const std::string f = file("resumed-" + std::to_string(seed) + ".glog");
    const json j = record(f,
                          "--traj circle --scenario outages --resume --link-timeout 0.3 --seed " +
                              std::to_string(seed),
                          false);
    if (j["segments"].get<int>() > 1) {
      log = f;
      tx = j;
    }
  }
  ASSERT_FALSE(log.empty()) << "no seed gave a resumed run";
  const json j = parse_json(ground("replay '" + log + "' --json"));
  expect_same_fields(tx, j, kNotInTheBytes);
  // The CSV's session column counts the sessions; the plot does not join their paths.
  const Result r =
      ground("replay '" + log + "' --csv '" + file("r.csv") + "' --plot '" + file("r.svg") + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream lines(slurp(file("r.csv")));
  std::string line;
  std::getline(lines, line);
  const std::vector<std::string> cols = split(line);
  const auto at =
      static_cast<std::size_t>(std::find(cols.begin(), cols.end(), "session") - cols.begin());
  std::set<std::string> sessions;
  while (std::getline(lines, line)) sessions.insert(split(line)[at]);
  EXPECT_GE(sessions.size(), static_cast<std::size_t>(tx["segments"].get<int>()));
  const json f = svg_facts(file("r.svg"));
  ASSERT_FALSE(f.is_discarded());
  EXPECT_TRUE(has_text(f, "segments (resumed; each in its own odometry frame)"));
  // Its reference is pieces: not something to send again.
  const Result re = ground("replay '" + log + "' --emulate --speed max --no-log");
  EXPECT_EQ(re.code, 2);
  EXPECT_THAT(re.err,
              HasSubstr("cannot re-stream: the recorded reference was not streamed to its end"));
  EXPECT_THAT(re.err, HasSubstr("then resumed with a new reference"));
}

TEST_F(ReplayCli, TruthLogIsSummarisedFromItsRecordsNotAsARunThatWasKilled) {
  // A truth log holds TRUTH records only: its replay said "none: the run did not write its
  // summary (killed, or the log is cut short)" and a duration of 0 s with no telemetry, as of
  // a broken run. It now says what the records hold, checked against python3 reading the
  // same file (tests/tools/glog.py, LOGFORMAT.md's 10 binary64 values).
  const std::string log = file("line.glog"), truth = file("line.truth.glog");
  const json tx = record(log, "--traj line --length 0.6 --speed 0.2 --truth-log '" + truth + "'");
  const Result r = ground("replay '" + truth + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("an emulator truth log"));
  EXPECT_THAT(r.out, HasSubstr("line, H2, emulator (scenario nominal"));  // the header's gains
  EXPECT_THAT(r.out, HasSubstr("not in a truth log: the run's own log (--log) has it"));
  EXPECT_THAT(r.out, HasSubstr("with an active reference (settling included): rms "));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("killed")));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("no telemetry")));
  const Result rj = ground("replay '" + truth + "' --json");
  ASSERT_EQ(rj.code, 0) << rj.err;
  const json j = parse_json(rj);
  EXPECT_EQ(j["truth_log"], true);
  const std::string script = file("truth_facts.py");
  spit(script, std::string("import json, math, struct, sys\n"
                           "sys.path.insert(0, '") +
                   GROUND_SOURCE_DIR +
                   "/tests/tools')\n"
                   "import glog\n"
                   "log = glog.read(sys.argv[1])\n"
                   "vals = [struct.unpack('<10d', p) for k, t, p in log.records if k == 4]\n"
                   "errs = [math.hypot(v[6] - v[8], v[7] - v[9]) for v in vals\n"
                   "        if not math.isnan(v[8])]\n"
                   "print(json.dumps({'records': len(vals), 'first': vals[0][0],\n"
                   "                  'last': vals[-1][0], 'with_ref': len(errs),\n"
                   "                  'rms': math.sqrt(sum(e * e for e in errs) / len(errs)),\n"
                   "                  'max': max(errs)}))\n");
  const std::string facts = file("truth_facts.json");
  ASSERT_EQ(std::system(("python3 '" + script + "' '" + truth + "' > '" + facts + "'").c_str()), 0);
  const json py = json::parse(slurp(facts));
  const json& t = j["truth"];
  EXPECT_EQ(t["records"], py["records"]);
  EXPECT_EQ(t["malformed"], 0);
  EXPECT_EQ(t["with_reference"], py["with_ref"]);
  EXPECT_GT(py["with_ref"].get<int>(), 100);
  EXPECT_LT(py["with_ref"].get<int>(), py["records"].get<int>());  // before START: none
  EXPECT_DOUBLE_EQ(t["first_t_s"].get<double>(), py["first"].get<double>());
  EXPECT_DOUBLE_EQ(t["last_t_s"].get<double>(), py["last"].get<double>());
  EXPECT_NEAR(t["rms_err_m"].get<double>(), py["rms"].get<double>(), 1e-12);
  EXPECT_DOUBLE_EQ(t["max_err_m"].get<double>(), py["max"].get<double>());
  // The run's own true error counts from the settling time only: at most the truth log's max.
  EXPECT_LE(tx["tracking"]["true_max_err_m"].get<double>(), py["max"].get<double>());
  // The run's own log has no TRUTH records.
  const Result rl = ground("replay '" + log + "' --json");
  ASSERT_EQ(rl.code, 0) << rl.err;
  EXPECT_EQ(parse_json(rl)["truth"], nullptr);
  EXPECT_EQ(parse_json(rl)["truth_log"], false);
}

TEST_F(ReplayCli, BadInputGetsNamedErrorsAndExit2) {
  const std::string missing = file("nosuch.glog");
  Result r = ground("replay '" + missing + "'");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("ground: error: " + missing + ": cannot read: No such file or directory"));

  spit(file("notes.txt"), "t_s,x_m\n0,0\n");
  r = ground("replay '" + file("notes.txt") + "'");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr(file("notes.txt") + ": not a ground run log (bad magic)"));

  const std::string log = file("c.glog");
  record(log, "--traj circle");
  std::string bytes = slurp(log);
  std::string newer = bytes;
  newer[8] = 3;  // format version 3 (u16 little-endian at offset 8)
  spit(file("v3.glog"), newer);
  r = ground("replay '" + file("v3.glog") + "'");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err,
              HasSubstr(file("v3.glog") +
                        ": run log format version 3 is newer than this tool reads (up to 2); "
                        "upgrade ground"));

  std::string header = bytes;
  header[20] ^= 0x01;  // inside the header JSON
  spit(file("hdr.glog"), header);
  r = ground("replay '" + file("hdr.glog") + "'");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr(file("hdr.glog") + ": run log header is corrupt (CRC mismatch)"));

  for (const char* speed : {"fast", "0", "1000", "-2"}) {
    r = ground("replay '" + log + "' --emulate --speed=" + speed + " --no-log");
    EXPECT_EQ(r.code, 2) << speed;
    EXPECT_THAT(r.err, HasSubstr("--speed")) << speed;
  }
  r = ground("replay '" + log + "' --emulate --speed fast --no-log");
  EXPECT_THAT(
      r.err,
      HasSubstr(
          "--speed: 'fast' is not a speed: give a factor in (0, 100] (1 = as recorded) or 'max'"));
  r = ground("replay '" + log + "' --emulate --speed 1000 --no-log");
  EXPECT_THAT(r.err, HasSubstr("--speed: 1000 is out of range: the factor must be in (0, 100]"));
  r = ground("replay '" + log + "' --to tcp://127.0.0.1:9 --speed max --no-log");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(
      r.err,
      HasSubstr("--speed max runs the in-process emulator as fast as it goes: it needs --emulate"));
  r = ground("replay '" + log + "' --speed 2");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("--speed applies to re-streaming"));
  // A reference too fast for the robot at that factor (limits.max_speed_mps 0.8, cruise 0.2 m/s).
  r = ground("replay '" + log + "' --emulate --speed 5 --no-log");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("re-streamed reference at --speed 5 exceeds limits.max_speed_mps"));
  // A cut log cannot be re-streamed: its reference stops part way.
  spit(file("half.glog"), bytes.substr(0, bytes.size() / 2));
  r = ground("replay '" + file("half.glog") + "' --emulate --speed max --no-log");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("cannot re-stream: the recorded reference was not streamed to its end"));
  r = ground("replay");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, HasSubstr("no log: give LOG"));
  r = ground("replay --compare '" + log + "'");
  EXPECT_EQ(r.code, 2);
}

}  // namespace
