// Tests of Table 4 (SPEC 8): the paper's numbers, and the claims' verdicts computed from
// synthetic run reports.

#include "maglev/metrics/table4.h"

#include <gtest/gtest.h>

#include <cctype>

#include <array>
#include <stdexcept>
#include <string>
#include <vector>

#include "maglev/metrics/run_metrics.h"

namespace maglev::metrics {
namespace {

using nlohmann::json;

struct SpecRow {
  const char* file;
  const char* case_name;
  const char* controller;
  std::array<double, 6> v;  // W, a_m,RMS, max|e| front, max|e| rear, e_RMS front, e_RMS rear
};

// SPEC 8's table, copied by hand.
const SpecRow kSpec[8] = {
    {"straight_sine_pidsat", "straight_sine", "PIDSAT", {2.01, 0.5824, 2.5337, 1.1704, 1.1215, 0.4811}},
    {"straight_sine_robustpi", "straight_sine", "RobustPI", {1.80, 0.4288, 0.5272, 0.2956, 0.1906, 0.1071}},
    {"straight_random_pidsat", "straight_random", "PIDSAT", {2.23, 1.0925, 2.4255, 1.2355, 0.8993, 0.3657}},
    {"straight_random_robustpi", "straight_random", "RobustPI", {2.38, 2.2065, 0.6971, 0.3312, 0.2083, 0.1038}},
    {"vcurve_sine_pidsat", "vcurve_sine", "PIDSAT", {1.78, 0.2491, 2.5653, 0.9935, 0.6815, 0.2262}},
    {"vcurve_sine_robustpi", "vcurve_sine", "RobustPI", {1.52, 0.2330, 0.4627, 0.2675, 0.1373, 0.0726}},
    {"vcurve_random_pidsat", "vcurve_random", "PIDSAT", {2.11, 0.8065, 2.2024, 0.9746, 0.8114, 0.3691}},
    {"vcurve_random_robustpi", "vcurve_random", "RobustPI", {2.19, 0.9482, 0.7215, 0.3253, 0.2171, 0.0972}},
};

constexpr const char* kKeys[6] = {"W", "a_m_rms", "max_e_front_mm", "max_e_rear_mm",
                                  "e_rms_front_mm", "e_rms_rear_mm"};

/// A minimal metrics.json report.
json report(double W, double a, double mf, double mr, double rf, double rr, long long contacts = 0) {
  json m = {{"W", W},
            {"W_rating", sperlingRating(W)},
            {"a_m_rms", a},
            {"a_m_rms_raw", a},
            {"max_e_front_mm", mf},
            {"max_e_rear_mm", mr},
            {"e_rms_front_mm", rf},
            {"e_rms_rear_mm", rr},
            {"contacts", contacts}};
  return {{"status", "ok"}, {"metrics", m}};
}

/// PIDSAT: max|e| 2.0 / 1.0 mm, e_RMS 0.8 / 0.4 mm; RobustPI: 20 % of each (an 80 % cut).
std::vector<json> baseline() {
  std::vector<json> r;
  for (int c = 0; c < 4; ++c) {
    r.push_back(report(2.0, 0.5, 2.0, 1.0, 0.8, 0.4));
    r.push_back(report(1.8, 0.4, 0.4, 0.2, 0.16, 0.08));
  }
  return r;
}

/// The claim whose name contains `part` (exactly one).
const json& claim(const json& t, const std::string& part) {
  const json* found = nullptr;
  int n = 0;
  for (const auto& c : t.at("claims"))
    if (c.at("name").get<std::string>().find(part) != std::string::npos) found = &c, ++n;
  EXPECT_EQ(n, 1) << "claims matching '" << part << "'";
  static const json none = {{"holds", nullptr}, {"name", ""}, {"detail", ""}};
  return found ? *found : none;
}

bool holds(const json& t, const std::string& part) {
  const json& c = claim(t, part);
  return c.at("holds").is_boolean() && c.at("holds").get<bool>();
}

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(Table4Paper, PaperNumbersEqualSpec8) {
  const auto& cases = paperCases();
  ASSERT_EQ(cases.size(), 8u);
  for (int i = 0; i < 8; ++i) {
    const auto& pc = cases[i];
    EXPECT_EQ(pc.file, kSpec[i].file);
    EXPECT_EQ(pc.case_name, kSpec[i].case_name);
    EXPECT_EQ(pc.controller, kSpec[i].controller);
    const double got[6] = {pc.paper.W, pc.paper.a_m_rms, pc.paper.max_e_front_mm,
                           pc.paper.max_e_rear_mm, pc.paper.e_rms_front_mm, pc.paper.e_rms_rear_mm};
    for (int k = 0; k < 6; ++k) EXPECT_EQ(got[k], kSpec[i].v[k]) << pc.file << " " << kKeys[k];
  }
  // ... and the same numbers land in table4.json.
  const json t = buildTable4(baseline());
  ASSERT_EQ(t.at("cases").size(), 8u);
  for (int i = 0; i < 8; ++i) {
    const auto& row = t["cases"][i];
    EXPECT_EQ(row.at("case").get<std::string>(), kSpec[i].case_name);
    EXPECT_EQ(row.at("controller").get<std::string>(), kSpec[i].controller);
    // The row names its scenario file and run folder: "<case>_<controller in lower case>".
    std::string ctrl = kSpec[i].controller;
    for (char& ch : ctrl) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    const std::string file = std::string(kSpec[i].case_name) + "_" + ctrl;
    EXPECT_EQ(row.at("run_dir").get<std::string>(), file);
    EXPECT_EQ(row.at("scenario").get<std::string>(), file + ".toml");
    for (int k = 0; k < 6; ++k)
      EXPECT_EQ(row.at("paper").at(kKeys[k]).get<double>(), kSpec[i].v[k]) << i << " " << kKeys[k];
  }
}

TEST(Table4Paper, PaperFrontRearDifferencesMatchTheText) {
  // SPEC 8: 1.5718 / 1.2278 mm (PID) -> 0.1952 / 0.3962 mm (RobustPI).
  const auto& c = paperCases();
  EXPECT_NEAR(c[4].paper.max_e_front_mm - c[4].paper.max_e_rear_mm, 1.5718, 1e-9);
  EXPECT_NEAR(c[6].paper.max_e_front_mm - c[6].paper.max_e_rear_mm, 1.2278, 1e-9);
  EXPECT_NEAR(c[5].paper.max_e_front_mm - c[5].paper.max_e_rear_mm, 0.1952, 1e-9);
  EXPECT_NEAR(c[7].paper.max_e_front_mm - c[7].paper.max_e_rear_mm, 0.3962, 1e-9);
}

TEST(Table4Claims, EightyPercentCutHoldsEverywhere) {
  const json t = buildTable4(baseline());
  EXPECT_EQ(t.at("claims").size(), 10u);
  for (const char* c : {"straight_sine", "straight_random", "vcurve_sine", "vcurve_random"})
    EXPECT_TRUE(holds(t, std::string("over 70 %, ") + c)) << c;
  EXPECT_TRUE(holds(t, "front-rear difference of max|e| in one module, vcurve_sine"));
  EXPECT_TRUE(holds(t, "front-rear difference of max|e| in one module, vcurve_random"));
  EXPECT_TRUE(holds(t, "Ride comfort"));
  EXPECT_TRUE(holds(t, "Front point worse than rear, more so under PIDSAT, straight_sine"));
  EXPECT_TRUE(holds(t, "Front point worse than rear, more so under PIDSAT, straight_random"));
  EXPECT_TRUE(holds(t, "No contact"));
  // Our numbers are carried through unchanged.
  const auto& row = t["cases"][1];
  EXPECT_DOUBLE_EQ(row["max_e_front_mm"].get<double>(), 0.4);
  EXPECT_DOUBLE_EQ(row["e_rms_rear_mm"].get<double>(), 0.08);
  EXPECT_EQ(row["status"].get<std::string>(), "ok");
  EXPECT_EQ(row["W_rating"].get<std::string>(), sperlingRating(1.8));
  EXPECT_TRUE(row["W_front_end"].is_null());
  // The detail states the reductions, ours / paper's.
  const std::string d = claim(t, "over 70 %, straight_sine").at("detail").get<std::string>();
  EXPECT_NE(d.find("max_e_front_mm 80.0 % / 79.2 %"), std::string::npos) << d;
}

TEST(Table4Claims, FortyPercentInOneFigureFailsOnlyThatCase) {
  for (const char* key : {"max_e_front_mm", "max_e_rear_mm", "e_rms_front_mm", "e_rms_rear_mm"}) {
    auto r = baseline();
    // straight_random RobustPI: 40 % of PIDSAT's figure (a 60 % cut).
    auto& m = r[3]["metrics"];
    const double pid = r[2]["metrics"][key].get<double>();
    m[key] = 0.4 * pid;
    const json t = buildTable4(r);
    EXPECT_TRUE(holds(t, "over 70 %, straight_sine")) << key;
    EXPECT_FALSE(holds(t, "over 70 %, straight_random")) << key;
    EXPECT_TRUE(holds(t, "over 70 %, vcurve_sine")) << key;
    EXPECT_TRUE(holds(t, "over 70 %, vcurve_random")) << key;
  }
  // Just over and just under 70 %.
  auto r = baseline();
  r[5]["metrics"]["e_rms_rear_mm"] = 0.4 * 0.299;  // 70.1 % cut
  EXPECT_TRUE(holds(buildTable4(r), "over 70 %, vcurve_sine"));
  r[5]["metrics"]["e_rms_rear_mm"] = 0.4 * 0.301;  // 69.9 % cut
  EXPECT_FALSE(holds(buildTable4(r), "over 70 %, vcurve_sine"));
}

TEST(Table4Claims, FrontRearDifferenceIsComputedFromTheNumbers) {
  auto r = baseline();
  {
    const json t = buildTable4(r);
    const json& c = claim(t, "front-rear difference of max|e| in one module, vcurve_sine");
    EXPECT_TRUE(c.at("holds").get<bool>());
    const std::string d = c.at("detail").get<std::string>();
    // 2.0 - 1.0 = 1.0 mm (PID) -> 0.4 - 0.2 = 0.2 mm (RobustPI); paper 1.5718 -> 0.1952.
    EXPECT_NE(d.find("PIDSAT 1.0000 mm -> RobustPI 0.2000 mm"), std::string::npos) << d;
    EXPECT_NE(d.find("paper: 1.5718 -> 0.1952 mm"), std::string::npos) << d;
    const std::string d2 = claim(t, "in one module, vcurve_random").at("detail").get<std::string>();
    EXPECT_NE(d2.find("paper: 1.2278 -> 0.3962 mm"), std::string::npos) << d2;
  }
  // vcurve_random: PID 1.2 / 1.0 (difference 0.2), RobustPI 0.3 / 0.05 (difference 0.25): the
  // difference grows although every figure is cut by over 70 %.
  r[6]["metrics"]["max_e_front_mm"] = 1.2;
  r[6]["metrics"]["max_e_rear_mm"] = 1.0;
  r[7]["metrics"]["max_e_front_mm"] = 0.3;
  r[7]["metrics"]["max_e_rear_mm"] = 0.05;
  const json t = buildTable4(r);
  EXPECT_FALSE(holds(t, "front-rear difference of max|e| in one module, vcurve_random"));
  EXPECT_TRUE(holds(t, "front-rear difference of max|e| in one module, vcurve_sine"));
  EXPECT_TRUE(holds(t, "over 70 %, vcurve_random"));
  // The absolute difference counts: rear worse than front by less is still a reduction.
  r[7]["metrics"]["max_e_front_mm"] = 0.05;
  r[7]["metrics"]["max_e_rear_mm"] = 0.2;  // -0.15 mm
  EXPECT_TRUE(holds(buildTable4(r), "front-rear difference of max|e| in one module, vcurve_random"));
}

TEST(Table4Claims, RideComfortFailsAtWThreeOrMissing) {
  auto r = baseline();
  r[6]["metrics"]["W"] = 2.99;
  EXPECT_TRUE(holds(buildTable4(r), "Ride comfort"));
  r[6]["metrics"]["W"] = 3.0;
  r[6]["metrics"]["W_rating"] = sperlingRating(3.0);
  {
    const json t = buildTable4(r);
    EXPECT_FALSE(holds(t, "Ride comfort"));
    EXPECT_TRUE(holds(t, "No contact"));
    EXPECT_NE(claim(t, "Ride comfort").at("detail").get<std::string>().find("vcurve_random_pidsat 3.00"),
              std::string::npos);
  }
  r[6]["metrics"]["W"] = nullptr;
  r[6]["metrics"]["W_rating"] = nullptr;
  const json t = buildTable4(r);
  EXPECT_FALSE(holds(t, "Ride comfort"));
  EXPECT_TRUE(t["cases"][6]["W"].is_null());
  EXPECT_NE(table4Markdown(t, 1.0, 1).find("n/a / 2.11"), std::string::npos);
}

TEST(Table4Claims, AnyContactFailsTheContactClaim) {
  auto r = baseline();
  r[2]["metrics"]["contacts"] = 3;
  const json t = buildTable4(r);
  EXPECT_FALSE(holds(t, "No contact"));
  EXPECT_NE(claim(t, "No contact").at("detail").get<std::string>().find("3"), std::string::npos);
  EXPECT_TRUE(holds(t, "Ride comfort"));
}

TEST(Table4Claims, FrontWorseThanRearClaim) {
  auto r = baseline();
  // straight_sine RobustPI with the rear worse than the front.
  r[1]["metrics"]["max_e_front_mm"] = 0.2;
  r[1]["metrics"]["max_e_rear_mm"] = 0.25;
  const json t = buildTable4(r);
  EXPECT_FALSE(holds(t, "Front point worse than rear, more so under PIDSAT, straight_sine"));
  EXPECT_TRUE(holds(t, "Front point worse than rear, more so under PIDSAT, straight_random"));
}

TEST(Table4Claims, ThePapersOwnTable) {
  // Fed the paper's own numbers, the >70 % claim holds on the straight cases and fails on the
  // vertical curve (67.9 %, 67.2 %, 66.6 %: SPEC 8).
  std::vector<json> r;
  for (const auto& s : kSpec) r.push_back(report(s.v[0], s.v[1], s.v[2], s.v[3], s.v[4], s.v[5]));
  const json t = buildTable4(r);
  EXPECT_TRUE(holds(t, "over 70 %, straight_sine"));
  EXPECT_TRUE(holds(t, "over 70 %, straight_random"));
  EXPECT_FALSE(holds(t, "over 70 %, vcurve_sine"));
  EXPECT_FALSE(holds(t, "over 70 %, vcurve_random"));
  EXPECT_TRUE(holds(t, "front-rear difference of max|e| in one module, vcurve_sine"));
  EXPECT_TRUE(holds(t, "front-rear difference of max|e| in one module, vcurve_random"));
  EXPECT_TRUE(holds(t, "Ride comfort"));
  EXPECT_TRUE(holds(t, "Front point worse than rear, more so under PIDSAT, straight_sine"));
  EXPECT_TRUE(holds(t, "Front point worse than rear, more so under PIDSAT, straight_random"));
  const std::string d = claim(t, "over 70 %, vcurve_random").at("detail").get<std::string>();
  EXPECT_NE(d.find("max_e_rear_mm 66.6 % / 66.6 %"), std::string::npos) << d;
}

TEST(Table4Markdown, ListsEveryCaseAndEachVerdict) {
  auto r = baseline();
  r[3]["metrics"]["e_rms_front_mm"] = 0.4 * 0.8;  // straight_random fails the 70 % claim
  r[0]["metrics"]["contacts"] = 1;               // the contact claim fails
  const json t = buildTable4(r);
  const std::string md = table4Markdown(t, 12.25, 4);
  for (const auto& s : kSpec) {
    const std::string row = std::string("| ") + s.case_name + " | " + s.controller + " |";
    EXPECT_EQ(count(md, row), 1) << row;
  }
  int held = 0, failed = 0;
  for (const auto& c : t["claims"]) (c["holds"].get<bool>() ? held : failed)++;
  EXPECT_EQ(failed, 2);
  EXPECT_EQ(count(md, "**holds**"), held);
  EXPECT_EQ(count(md, "**does not hold**"), failed);
  EXPECT_NE(md.find("**does not hold**: RobustPI cuts every gap-error figure by over 70 %, "
                    "straight_random"),
            std::string::npos);
  EXPECT_NE(md.find("**does not hold**: No contact"), std::string::npos);
  EXPECT_NE(md.find("**holds**: RobustPI cuts every gap-error figure by over 70 %, straight_sine"),
            std::string::npos);
  // Ours / paper's in each cell.
  EXPECT_NE(md.find("| straight_sine | PIDSAT | 2.00 / 2.01 | 0.5000 / 0.5824 | 2.0000 / 2.5337 |"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("12.25 s wall"), std::string::npos);
  EXPECT_NE(md.find("4 jobs"), std::string::npos);
}

TEST(Table4Claims, NeedsEightReports) {
  auto r = baseline();
  r.pop_back();
  EXPECT_THROW(buildTable4(r), std::invalid_argument);
}

}  // namespace
}  // namespace maglev::metrics
