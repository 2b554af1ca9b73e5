// Tests of the parameter registry, the TOML reader, --set overrides, validation and the writers.

#include "maglev/io/config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "maglev/io/params.h"
#include "support/test_support.h"

namespace maglev {
namespace {

namespace fs = std::filesystem;
using namespace test;

/// Records everything visitScenario declares, to check the registry itself.
struct RegistryChecker {
  std::vector<std::string> keys;
  std::set<const void*> fields;
  std::vector<std::string> problems;

  void note(std::string_view key, const void* field, std::string_view doc) {
    keys.emplace_back(key);
    if (!fields.insert(field).second) problems.push_back(std::string(key) + ": field bound twice");
    if (doc.empty()) problems.push_back(std::string(key) + ": no doc");
  }
  void real(std::string_view key, double& ref, std::string_view unit, double min, double max,
            std::string_view doc) {
    note(key, &ref, doc);
    if (unit.empty()) problems.push_back(std::string(key) + ": no unit");
    if (!(min < max && ref >= min && ref <= max)) {
      problems.push_back(std::string(key) + ": default outside range");
    }
  }
  void integer(std::string_view key, std::int64_t& ref, std::string_view unit, std::int64_t min,
               std::int64_t max, std::string_view doc) {
    note(key, &ref, doc);
    if (unit.empty()) problems.push_back(std::string(key) + ": no unit");
    if (!(min < max && ref >= min && ref <= max)) {
      problems.push_back(std::string(key) + ": default outside range");
    }
  }
  void boolean(std::string_view key, bool& ref, std::string_view doc) { note(key, &ref, doc); }
  void choice(std::string_view key, std::string& ref,
              std::initializer_list<std::string_view> options, std::string_view doc) {
    note(key, &ref, doc);
    bool found = false;
    for (std::string_view o : options) found = found || o == ref;
    if (!found) problems.push_back(std::string(key) + ": default not an option");
  }
  void text(std::string_view key, std::string& ref, std::string_view doc) { note(key, &ref, doc); }
  void strings(std::string_view key, std::vector<std::string>& ref, std::string_view doc) {
    note(key, &ref, doc);
  }
};

// ---- the registry ------------------------------------------------------------------------------

TEST(Registry, EveryFieldOnceWithDocUnitAndRange) {
  Scenario s;
  RegistryChecker checker;
  visitScenario(s, checker);
  EXPECT_TRUE(checker.problems.empty()) << ::testing::PrintToString(checker.problems);
  // 148 fields in scenario.h (139 on main: issue 16 added track.irregularity.max_terms, issue 20
  // output.format, issue 17 the actuator, sensor and load tables; + the 9 guideway keys of issue
  // 19: guideway.* and track.start_position): a new field needs a line in params.h (and this count
  // bumped). (The [[fault]] list's entries are visited by visitFault: faultKeys().)
  EXPECT_EQ(checker.keys.size(), 148u);
  EXPECT_EQ(std::set<std::string>(checker.keys.begin(), checker.keys.end()).size(),
            checker.keys.size());
  EXPECT_EQ(checker.keys, allKeys());
}

TEST(Registry, KeysFollowTheStructNesting) {
  const std::vector<std::string> keys = allKeys();
  const std::set<std::string> set(keys.begin(), keys.end());
  for (const char* key :
       {"name", "sim.plant", "sim.duration", "sim.dt", "sim.control_period", "sim.max_steps",
        "force.model", "force.mu0", "force.p1", "force.p11", "force.fit_current_max",
        "eddy.time_constant", "eddy.coils", "contact.skid_gap", "single_point.step_force",
        "vehicle.leveling", "controller.type", "controller.current_max", "controller.pidsat.kp",
        "controller.pidsat.feedforward", "controller.robustpi.integral_ratio",
        "controller.robustpi.beta1", "controller.robustpi.b_hat0", "track.speed",
        "track.irregularity.seed", "track.irregularity.onset_length", "track.curve.grade_length",
        "output.every", "output.columns", "output.max_rows"}) {
    EXPECT_TRUE(set.count(key)) << key;
  }
}

TEST(Registry, DefaultsAreValid) { EXPECT_NO_THROW(validateScenario(Scenario{}, "defaults")); }

// ---- writers and round trips -------------------------------------------------------------------

TEST(Writers, JsonIsNestedAndComplete) {
  const nlohmann::json j = scenarioToJson(Scenario{});
  EXPECT_EQ(j["name"], "unnamed");
  EXPECT_EQ(j["controller"]["pidsat"]["kp"], 6000.0);
  EXPECT_EQ(j["controller"]["pidsat"]["feedforward"], true);
  EXPECT_EQ(j["force"]["p11"], 252.0050);
  EXPECT_EQ(j["track"]["irregularity"]["bands"], 2000);
  EXPECT_EQ(j["output"]["columns"], nlohmann::json::array({"default"}));
  std::size_t leaves = 0;
  auto count = [&](auto&& self, const nlohmann::json& node) -> void {
    for (const auto& item : node) {
      if (item.is_object()) {
        self(self, item);
      } else {
        ++leaves;
      }
    }
  };
  count(count, j);
  EXPECT_EQ(leaves, allKeys().size() + 1);  // and the [[fault]] list, "fault": []
  EXPECT_EQ(j["fault"], nlohmann::json::array());
}

TEST(Writers, TomlOfDefaultsRoundTrips) {
  const Scenario defaults;
  const std::string text = scenarioToToml(defaults);
  const Scenario back = parseScenario(text, "resolved.toml");
  EXPECT_EQ(scenarioToJson(back), scenarioToJson(defaults));
  TempDir dir;
  EXPECT_EQ(scenarioToJson(loadScenario(dir.write("resolved.toml", text))),
            scenarioToJson(defaults));
}

TEST(Writers, TomlOfChangedScenarioRoundTripsBitExactly) {
  Scenario s;
  s.name = "quote \" backslash \\ tab \t newline \n unicode \xc3\xa9";
  s.force.mu0 = 1.2566370614359173e-06;
  s.force.p[3] = 0.1 + 0.2;
  s.sim.duration = 10.0;
  s.controller.robustpi.zeta = 1.0 / 3.0;
  s.track.irregularity.seed = 9007199254740993;  // 2^53 + 1: not a double
  s.controller.pidsat.feedforward = false;
  s.output.columns = {"t", "gap,with comma"};
  const Scenario back = parseScenario(scenarioToToml(s), "changed.toml");
  EXPECT_EQ(scenarioToJson(back), scenarioToJson(s));
  EXPECT_EQ(back.force.p[3], 0.1 + 0.2);
  EXPECT_EQ(back.name, s.name);
}

TEST(Writers, KeysMarkdownHasOneRowPerKey) {
  const std::string md = keysMarkdown();
  const std::string header =
      "| key | default | unit | valid range | description |\n|---|---|---|---|---|\n";
  EXPECT_EQ(md.rfind(header, 0), 0u);
  EXPECT_EQ(static_cast<std::size_t>(std::count(md.begin(), md.end(), '\n')),
            allKeys().size() + faultKeys().size() + 2);
  EXPECT_NE(md.find("| `controller.pidsat.kp` | `6000.0` | A/m | [0, 1e+06] |"), std::string::npos);
  EXPECT_NE(md.find("| `force.model` | `\"saturation+eddy\"` |  | classic \\| saturation \\| "
                    "saturation+eddy |"),
            std::string::npos);
}

TEST(Writers, GetValue) {
  Scenario s;
  EXPECT_EQ(getValue(s, "sim.dt"), 1e-4);
  EXPECT_EQ(getValue(s, "controller.type"), "pidsat");
  EXPECT_THROW(getValue(s, "sim.dtt"), ConfigError);
}

// ---- reading and overrides ---------------------------------------------------------------------

TEST(Reader, ReadsNestedDottedAndInlineTables) {
  const Scenario s = parseScenario(R"(
name = "case 1"
sim.duration = 10          # integer accepted for a real
[controller]
type = "robustpi"
robustpi = { kp = 4000.5, beta1 = 120 }
[track.irregularity]
type = "random"
seed = 7.0                 # integral float accepted for an integer
)",
                                   "case1.toml");
  EXPECT_EQ(s.name, "case 1");
  EXPECT_EQ(s.sim.duration, 10.0);
  EXPECT_EQ(s.controller.type, "robustpi");
  EXPECT_EQ(s.controller.robustpi.kp, 4000.5);
  EXPECT_EQ(s.controller.robustpi.beta1, 120.0);
  EXPECT_EQ(s.track.irregularity.type, "random");
  EXPECT_EQ(s.track.irregularity.seed, 7);
  EXPECT_EQ(s.controller.pidsat.kp, 6000.0);  // untouched default
}

TEST(Reader, ScenarioFromTomlChecksKeysButNotCrossFields) {
  const toml::table table = toml::parse("[sim]\nmetrics_from = 9\n");
  const Scenario s = scenarioFromToml(table, "table");
  EXPECT_EQ(s.sim.metrics_from, 9.0);
  EXPECT_THROW(validateScenario(s, "table"), ConfigError);
  EXPECT_THROW(scenarioFromToml(toml::parse("[sim]\nmetrics = 9\n"), "table"), ConfigError);
}

TEST(Reader, EmptyKnownTableIsFine) {
  EXPECT_NO_THROW(parseScenario("[sim]\n[controller.pidsat]\n", "empty.toml"));
}

TEST(Overrides, ValueForms) {
  Scenario s;
  applyOverride(s, "controller.pidsat.kp=4000");
  EXPECT_EQ(s.controller.pidsat.kp, 4000.0);
  applyOverride(s, "controller.type=robustpi");
  EXPECT_EQ(s.controller.type, "robustpi");
  applyOverride(s, "controller.type=\"pidsat\"");
  EXPECT_EQ(s.controller.type, "pidsat");
  applyOverride(s, "output.columns=[\"t\",\"gap\"]");
  EXPECT_EQ(s.output.columns, (std::vector<std::string>{"t", "gap"}));
  applyOverride(s, "output.columns=t, gap ,current");
  EXPECT_EQ(s.output.columns, (std::vector<std::string>{"t", "gap", "current"}));
  applyOverride(s, "output.columns=t");
  EXPECT_EQ(s.output.columns, (std::vector<std::string>{"t"}));
  applyOverride(s, "name=run with spaces = and equals");
  EXPECT_EQ(s.name, "run with spaces = and equals");
  applyOverride(s, "name=42");
  EXPECT_EQ(s.name, "42");
  applyOverride(s, " sim.dt = 5e-5 ");
  EXPECT_EQ(s.sim.dt, 5e-5);
  applyOverride(s, "sim.duration=.5");
  EXPECT_EQ(s.sim.duration, 0.5);
  applyOverride(s, "track.irregularity.seed=3.0");
  EXPECT_EQ(s.track.irregularity.seed, 3);
  applyOverride(s, "controller.pidsat.feedforward=false");
  EXPECT_FALSE(s.controller.pidsat.feedforward);
}

TEST(Overrides, ApplyInOrderAfterTheFile) {
  TempDir dir;
  const std::string path = dir.write("base.toml", "[controller.pidsat]\nkp = 5000\n");
  const Scenario s = loadScenario(
      path, {"controller.pidsat.kp=4000", "controller.pidsat.kp=4500", "sim.plant=vehicle"});
  EXPECT_EQ(s.controller.pidsat.kp, 4500.0);
  EXPECT_EQ(s.sim.plant, "vehicle");
}

TEST(Overrides, SetValueTakesATomlNode) {
  Scenario s;
  setValue(s, "track.speed", toml::value<double>(25.0));
  EXPECT_EQ(s.track.speed, 25.0);
  EXPECT_THROW(setValue(s, "track.speed", toml::value<double>(-1.0)), ConfigError);
}

TEST(Errors, WhatHasTheDocumentedForm) {
  std::string text;
  for (int i = 1; i < 11; ++i) text += "# line " + std::to_string(i) + "\n";
  text += "[controller.pidsat]\nkp = -3\n";
  try {
    parseScenario(text, "scenarios/x.toml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "scenarios/x.toml:12: key 'controller.pidsat.kp': value -3 is out of range "
                 "[0, 1e+06] A/m");
    EXPECT_EQ(e.file, "scenarios/x.toml");
    EXPECT_EQ(e.line, 12);
    EXPECT_EQ(e.key, "controller.pidsat.kp");
    EXPECT_EQ(e.message, "value -3 is out of range [0, 1e+06] A/m");
  }
  try {
    parseScenario("[controller.pidsat]\nkpp = 1\n", "y.toml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_STREQ(e.what(),
                 "y.toml:2: unknown key 'controller.pidsat.kpp'; did you mean "
                 "'controller.pidsat.kp'?");
  }
}

// ---- bad inputs --------------------------------------------------------------------------------

/// One bad scenario: the TOML text (written to a file), overrides, and the expected error.
struct BadInput {
  std::string name;
  std::string toml;
  std::vector<std::string> overrides;
  std::string key;       ///< expected ConfigError::key
  int line;              ///< expected ConfigError::line
  std::string fragment;  ///< expected inside what()
  std::string absent = "";  ///< must not be inside what() (empty: no check)
};

void PrintTo(const BadInput& b, std::ostream* os) { *os << b.name; }

class BadInputs : public ::testing::TestWithParam<BadInput> {};

TEST_P(BadInputs, FailWithKeyLineAndMessage) {
  const BadInput& bad = GetParam();
  TempDir dir;
  const std::string path = dir.write(bad.name + ".toml", bad.toml);
  try {
    loadScenario(path, bad.overrides);
    FAIL() << "accepted: " << bad.name;
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(bad.fragment), std::string::npos) << what;
    if (!bad.absent.empty()) {
      EXPECT_EQ(what.find(bad.absent), std::string::npos) << what;
    }
    EXPECT_EQ(e.key, bad.key) << what;
    EXPECT_EQ(e.line, bad.line) << what;
    const bool from_set = bad.line == 0 && !bad.overrides.empty();
    EXPECT_EQ(e.file, from_set ? "--set" : path) << what;
    std::string prefix = e.file;  // "FILE:LINE: " or "FILE: "
    if (e.line > 0) prefix.append(":").append(std::to_string(e.line));
    EXPECT_EQ(what.rfind(prefix.append(": "), 0), 0u) << what;
  }
}

const std::vector<BadInput> kBadInputs = {
    // unknown keys
    {"unknown_leaf", "[controller.pidsat]\nkpp = 3\n", {}, "controller.pidsat.kpp", 2,
     "unknown key 'controller.pidsat.kpp'; did you mean 'controller.pidsat.kp'?"},
    {"unknown_table", "[controler.pidsat]\nkp = 3\n", {}, "controler.pidsat.kp", 2,
     "did you mean 'controller.pidsat.kp'?"},
    {"unknown_wrong_section", "[sim]\nspeed = 40\n", {}, "sim.speed", 2,
     "did you mean 'track.speed'?"},
    {"unknown_ambiguous_leaf", "[controller]\nkp = 3\n", {}, "controller.kp", 2,
     "did you mean one of 'controller.pidsat.kp', 'controller.robustpi.kp'?"},
    {"unknown_far", "\nbogus_parameter_xyz = 1\n", {}, "bogus_parameter_xyz", 2,
     "unknown key 'bogus_parameter_xyz'", "did you mean"},
    {"unknown_empty_table", "[foo]\n", {}, "foo", 1, "unknown key 'foo'"},
    {"unknown_transposed", "[track.irregularity]\nwavelnegth = 20\n", {},
     "track.irregularity.wavelnegth", 2, "did you mean 'track.irregularity.wavelength'?"},
    // wrong types
    {"real_from_string", "[controller.pidsat]\nkp = \"abc\"\n", {}, "controller.pidsat.kp", 2,
     "expected a number (A/m), got string \"abc\""},
    {"real_from_bool", "[sim]\ndt = true\n", {}, "sim.dt", 2,
     "expected a number (s), got boolean true"},
    {"real_from_array", "[sim]\nduration = [1, 2]\n", {}, "sim.duration", 2,
     "expected a number (s), got an array"},
    {"real_from_date", "[sim]\nduration = 1979-05-27\n", {}, "sim.duration", 2,
     "got a date or time"},
    {"real_from_table", "[sim.dt]\nx = 1\n", {}, "sim.dt", 1, "expected a number (s), got a table"},
    {"dimensionless_from_string", "[controller.robustpi]\nsigma = \"x\"\n", {},
     "controller.robustpi.sigma", 2, "expected a number, got string \"x\""},
    {"integer_from_fraction", "[track.irregularity]\nbands = 2.5\n", {}, "track.irregularity.bands",
     2, "expected an integer, got float 2.5"},
    {"integer_from_string", "[track.irregularity]\nseed = \"1\"\n", {},
     "track.irregularity.seed", 2,
     "expected an integer, got string \"1\""},
    {"integer_from_huge_float", "[track.irregularity]\nseed = 1e30\n", {},
     "track.irregularity.seed", 2, "expected an integer, got float 1e+30"},
    {"bool_from_integer", "[controller.pidsat]\nfeedforward = 1\n", {},
     "controller.pidsat.feedforward", 2, "expected true or false, got integer 1"},
    {"bool_from_string", "[controller.pidsat]\nfeedforward = \"yes\"\n", {},
     "controller.pidsat.feedforward", 2, "expected true or false, got string \"yes\""},
    {"choice_from_integer", "[sim]\nplant = 3\n", {}, "sim.plant", 2,
     "expected one of 'single_point', 'vehicle', got integer 3"},
    {"text_from_integer", "name = 42\n", {}, "name", 1, "expected a string, got integer 42"},
    {"strings_from_string", "[output]\ncolumns = \"t\"\n", {}, "output.columns", 2,
     "expected an array of strings, got string \"t\""},
    {"strings_with_number", "[output]\ncolumns = [\"t\", 3]\n", {}, "output.columns", 2,
     "element 2 is integer 3"},
    {"table_given_a_value", "sim = 5\n", {}, "sim", 1, "expected a table, got integer 5"},
    // choices
    {"choice_misspelt", "[force]\nmodel = \"saturaton\"\n", {}, "force.model", 2,
     "value 'saturaton' is not one of 'classic', 'saturation', 'saturation+eddy'; did you mean "
     "'saturation'?"},
    {"choice_unknown", "[controller]\ntype = \"lqr\"\n", {}, "controller.type", 2,
     "value 'lqr' is not one of 'pidsat', 'robustpi'"},
    {"choice_case", "[track.irregularity]\ntype = \"Sine\"\n", {}, "track.irregularity.type", 2,
     "did you mean 'sine'?"},
    // out of range
    {"range_kp_negative", "[controller.pidsat]\nkp = -3\n", {}, "controller.pidsat.kp", 2,
     "value -3 is out of range [0, 1e+06] A/m"},
    {"range_dt_large", "[sim]\ndt = 0.1\n", {}, "sim.dt", 2,
     "value 0.1 is out of range [1e-06, 0.01] s"},
    {"range_target_gap", "[sim]\ntarget_gap = 0.0005\n", {}, "sim.target_gap", 2,
     "out of range [0.001, 0.05] m"},
    {"range_speed", "[track]\nspeed = 200\n", {}, "track.speed", 2,
     "value 200 is out of range [0, 150] m/s"},
    {"range_mass_zero", "[single_point]\nmass = 0\n", {}, "single_point.mass", 2,
     "value 0 is out of range [1, 1e+06] kg"},
    {"range_bands_zero", "[track.irregularity]\nbands = 0\n", {}, "track.irregularity.bands", 2,
     "value 0 is out of range [1, 100000]"},
    {"range_seed_negative", "[track.irregularity]\nseed = -1\n", {}, "track.irregularity.seed", 2,
     "value -1 is out of range [0, 9223372036854775807]"},
    {"range_beta1", "[controller.robustpi]\nbeta1 = 6000\n", {}, "controller.robustpi.beta1", 2,
     "value 6000 is out of range [0, 5000] 1/s"},
    {"range_zeta_zero", "[controller.robustpi]\nzeta = 0\n", {}, "controller.robustpi.zeta", 2,
     "value 0 is out of range [1e-09, 1000] m/s"},
    {"range_nan", "[sim]\ngravity = nan\n", {}, "sim.gravity", 2, "value nan is out of range"},
    {"range_inf", "[contact]\nstiffness = inf\n", {}, "contact.stiffness", 2,
     "value inf is out of range"},
    {"range_body_mass", "[vehicle]\nbody_mass = -16770\n", {}, "vehicle.body_mass", 2,
     "value -16770 is out of range"},
    {"range_time_constant", "[eddy]\ntime_constant = 2\n", {}, "eddy.time_constant", 2,
     "value 2 is out of range [0, 1] s"},
    {"range_every_zero", "[output]\nevery = 0\n", {}, "output.every", 2, "out of range"},
    {"range_current_max", "[controller]\ncurrent_max = 0.5\n", {}, "controller.current_max", 2,
     "value 0.5 is out of range [1, 1000] A"},
    {"range_p_coefficient", "[force]\np6 = 2e6\n", {}, "force.p6", 2,
     "value 2e+06 is out of range [-1e+06, 1e+06] 1/m^2"},
    // malformed TOML
    {"toml_missing_value", "[sim]\ndt = \n", {}, "", 2, ""},
    {"toml_duplicate_key", "[sim]\ndt = 1e-4\ndt = 2e-4\n", {}, "", 3, "dt"},
    {"toml_unclosed_header", "[sim\nduration = 3\n", {}, "", 1, ""},
    {"toml_unclosed_string", "name = \"abc\n", {}, "", 1, ""},
    {"set_twice_via_quoted_key", "\"sim.dt\" = 1e-4\n[sim]\ndt = 1e-4\n", {}, "sim.dt", 1,
     "set twice (first at line 3)"},
    // cross-field checks (the key the file set is blamed, at its line)
    {"dt_above_control_period", "[sim]\ndt = 2e-4\n", {}, "sim.dt", 2,
     "sim.dt = 0.0002 s must not exceed sim.control_period = 0.0001 s"},
    {"control_period_not_multiple", "[sim]\ncontrol_period = 1.5e-4\n", {}, "sim.control_period", 2,
     "must be an integer multiple of sim.dt"},
    {"every_not_multiple", "[output]\nevery = 1.5e-4\n", {}, "output.every", 2,
     "output.every = 0.00015 s must be an integer multiple of sim.dt = 0.0001 s"},
    {"metrics_after_end", "[sim]\nmetrics_from = 6\n", {}, "sim.metrics_from", 2,
     "must be before the end of the run"},
    {"duration_below_period", "[sim]\nduration = 1e-4\ncontrol_period = 1e-3\n", {},
     "sim.duration", 2, "shorter than one control period"},
    {"target_outside_fit", "[sim]\ntarget_gap = 0.03\n", {}, "sim.target_gap", 2,
     "is outside the fit domain [force.fit_gap_min, force.fit_gap_max] = [0.005, 0.025] m"},
    {"initial_outside_fit", "[sim]\ninitial_gap = 0.004\n", {}, "sim.initial_gap", 2,
     "is outside the fit domain"},
    {"fit_domain_reversed", "[force]\nfit_gap_min = 0.03\n", {}, "force.fit_gap_min", 2,
     "must be below force.fit_gap_max"},
    {"skid_below_target", "[contact]\nskid_gap = 0.009\n", {}, "contact.skid_gap", 2,
     "sim.target_gap = 0.01 m must lie strictly inside (contact.rail_gap, contact.skid_gap)"},
    {"rail_above_target", "[contact]\nrail_gap = 0.012\n", {}, "contact.rail_gap", 2,
     "must lie strictly inside"},
    {"initial_above_skid", "[sim]\ninitial_gap = 0.022\n", {}, "sim.initial_gap", 2,
     "the skids hold the gap"},
    {"too_many_steps", "[sim]\nduration = 20000\n", {}, "sim.duration", 2,
     "needs 2e+08 steps, more than sim.max_steps = 1e+08; raise sim.max_steps to allow it"},
    {"too_many_rows", "[output]\nmax_rows = 1000\n", {}, "output.max_rows", 2,
     "gives 5000 rows, more than output.max_rows = 1000; raise output.max_rows to allow it"},
    {"wavelengths_reversed", "[track.irregularity]\nwavelength_min = 150\n", {},
     "track.irregularity.wavelength_min", 2, "must be below track.irregularity.wavelength_max"},
    {"grid_too_coarse", "[track.irregularity]\ntype = \"random\"\ngrid = 0.6\n", {},
     "track.irregularity.grid", 3, "must be at most half of track.irregularity.wavelength_min"},
    {"curve_too_steep", "[track.curve]\ntype = \"vertical\"\nradius = 100\n", {},
     "track.curve.radius", 3, "exceeds 0.2"},
    {"no_columns", "[output]\ncolumns = []\n", {}, "output.columns", 2,
     "must name at least one column"},
    // --set
    {"set_without_equals", "", {"foo"}, "", 0, "--set: expected KEY=VALUE, got 'foo'"},
    {"set_empty_key", "", {"=3"}, "", 0, "the key is empty"},
    {"set_unknown_key", "", {"controller.pidsat.kpp=3"}, "controller.pidsat.kpp", 0,
     "--set: unknown key 'controller.pidsat.kpp'; did you mean 'controller.pidsat.kp'?"},
    {"set_not_a_number", "", {"controller.pidsat.kp=abc"}, "controller.pidsat.kp", 0,
     "--set: key 'controller.pidsat.kp': expected a number (A/m), got string \"abc\""},
    {"set_empty_number", "", {"sim.dt="}, "sim.dt", 0, "expected a number (s), got string \"\""},
    {"set_bad_choice", "", {"sim.plant=train"}, "sim.plant", 0,
     "value 'train' is not one of 'single_point', 'vehicle'"},
    {"set_out_of_range", "", {"controller.pidsat.kp=-1"}, "controller.pidsat.kp", 0,
     "out of range"},
    {"set_fraction_integer", "", {"track.irregularity.bands=2.5"}, "track.irregularity.bands", 0,
     "expected an integer"},
    {"set_bad_bool", "", {"controller.pidsat.feedforward=yes"}, "controller.pidsat.feedforward", 0,
     "expected true or false, got string \"yes\""},
    {"set_breaks_cross_check", "[sim]\ncontrol_period = 1e-4\n", {"sim.dt=2e-4"}, "sim.dt", 0,
     "--set: key 'sim.dt': sim.dt = 0.0002 s must not exceed"},
    {"set_after_good_ones", "", {"sim.duration=10", "controller.type=lqr"}, "controller.type", 0,
     "is not one of"},
};

INSTANTIATE_TEST_SUITE_P(Config, BadInputs, ::testing::ValuesIn(kBadInputs),
                         [](const ::testing::TestParamInfo<BadInput>& param_info) {
                           return param_info.param.name;
                         });

TEST(BadInputCount, AtLeastForty) { EXPECT_GE(kBadInputs.size(), 40u); }

TEST(Errors, MissingFileAndDirectory) {
  TempDir dir;
  const std::string missing = (dir.path() / "missing.toml").string();
  for (const auto& [path, why] : {std::pair{missing, std::string("No such file or directory")},
                                  std::pair{dir.path().string(), std::string("is a directory, not a regular file")}}) {
    try {
      loadScenario(path);
      FAIL() << "accepted " << path;
    } catch (const ConfigError& e) {
      EXPECT_EQ(std::string(e.what()), path + ": cannot open scenario file: " + why);
      EXPECT_EQ(e.line, 0);
      EXPECT_EQ(e.key, "");
    }
  }
}

TEST(Errors, ValidateScenarioNamesTheKey) {
  Scenario s;
  s.sim.metrics_from = 7.0;
  try {
    validateScenario(s, "python");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key, "sim.metrics_from");
    EXPECT_EQ(e.file, "python");
    EXPECT_EQ(e.line, 0);
    EXPECT_EQ(std::string(e.what()).rfind("python: key 'sim.metrics_from': ", 0), 0u) << e.what();
  }
}

TEST(Errors, InitialGapMayEqualSkidGapOutsideTheFit) {
  EXPECT_NO_THROW(parseScenario("[sim]\ninitial_gap = 0.03\n[contact]\nskid_gap = 0.03\n", "a"));
}

}  // namespace
}  // namespace maglev
