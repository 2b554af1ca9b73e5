// The shipped scenarios still give the metrics recorded in tests/data/regression before the
// hot path was optimised (issue 4): every number to 1e-9 relative, every event count exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "maglev/io/config.h"
#include "maglev/sim/run.h"

namespace {

using nlohmann::json;

void expectSame(const json& want, const json& got, const std::string& path) {
  if (want.is_number() && got.is_number()) {
    const double a = want.get<double>(), b = got.get<double>();
    EXPECT_LE(std::abs(a - b), 1e-9 * std::max(1.0, std::abs(a))) << path << ": " << a << " vs " << b;
  } else if (want.is_object()) {
    ASSERT_TRUE(got.is_object()) << path;
    for (auto it = want.begin(); it != want.end(); ++it) {
      ASSERT_TRUE(got.contains(it.key())) << path << "." << it.key();
      expectSame(*it, got[it.key()], path + "." + it.key());
    }
  } else {
    EXPECT_EQ(want, got) << path;
  }
}

class Regression : public ::testing::TestWithParam<std::string> {};

TEST_P(Regression, MetricsUnchanged) {
  const std::string dir = std::string(MAGLEV_SOURCE_DIR) + "/tests/data/regression/";
  std::ifstream in(dir + GetParam() + ".json");
  ASSERT_TRUE(in) << "missing baseline " << GetParam();
  const json base = json::parse(in);
  const auto sc = maglev::loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/" +
                                       base["scenario_file"].get<std::string>());
  const auto r = maglev::sim::runScenario(sc, {});
  expectSame(base["metrics"], r.report["metrics"], "metrics");
  expectSame(base["events"], r.report["events"]["counts"], "events");
}

INSTANTIATE_TEST_SUITE_P(Shipped, Regression,
                         ::testing::Values("single_point_pid_sine", "single_point_robustpi_sine",
                                           "straight_sine_pidsat", "straight_sine_robustpi",
                                           "straight_random_pidsat", "straight_random_robustpi",
                                           "vcurve_sine_pidsat", "vcurve_sine_robustpi",
                                           "vcurve_random_pidsat", "vcurve_random_robustpi"));

}  // namespace
