// `maglev robustness` end to end on a tiny study (issue 17): one case (the single point, both
// controllers), three conditions, 2.5-s runs; the table files, the verdicts, and bad input.

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "support/test_support.h"

namespace {

using namespace maglev::test;
namespace fs = std::filesystem;

TEST(RobustnessStudy, TinyStudyEndToEnd) {
  const TempDir tmp;
  const std::string src = MAGLEV_SOURCE_DIR;
  const std::string study = tmp.write(
      "tiny.toml",
      "name = \"tiny\"\n[[case]]\nname = \"sp\"\nlabel = \"single point\"\n"
      "pidsat = \"" + src + "/scenarios/single_point_pid_sine.toml\"\n"
      "robustpi = \"" + src + "/scenarios/single_point_robustpi_sine.toml\"\n"
      "[[condition]]\nname = \"baseline\"\n"
      "[[condition]]\nname = \"realistic\"\nset = [\"actuator.type=coil\", \"sensor.type=real\", \"sensor.rate=observer\"]\n"
      "[[condition]]\nname = \"amp\"\nset = ['fault=[{kind=\"amplifier_off\", unit=\"unit\", time=2.2}]']\n"
      "[[condition]]\nname = \"heavy\"\nnominal_model = true\nset = [\"single_point.mass=800\"]\n");
  const fs::path out = tmp.path() / "out";
  const auto res = runCommand(maglevCommand("robustness --study " + quote(study) + " --out " + quote(out.string()) +
                                            " --no-figures --quiet --jobs 2 --set sim.duration=2.5"),
                              tmp.path(), tmp.path() / "o.txt", tmp.path() / "e.txt");
  ASSERT_EQ(res.status, 0) << slurp(tmp.path() / "e.txt");
  const auto j = nlohmann::json::parse(slurp(out / "robustness.json"));
  ASSERT_EQ(j["rows"].size(), 8u);
  for (const auto& row : j["rows"]) {
    EXPECT_TRUE(fs::exists(fs::path(row["run"].get<std::string>()) / "metrics.json"));
    const std::string v = row["verdict"];
    EXPECT_TRUE(v == "holds" || v == "degrades" || v == "fails") << v;
  }
  // The amplifier failure takes the single point onto its skids: a failure for both.
  for (const auto& row : j["rows"])
    if (row["condition"] == "amp") {
      EXPECT_EQ(row["verdict"], "fails");
    }
  for (const auto& row : j["rows"])
    if (row["condition"] == "realistic") {
      EXPECT_TRUE(row["peak_voltage_V"].is_number());
    }
  // The nominal model: the heavier magnet runs with the 750-kg feedforward and beta1.
  const auto heavy = nlohmann::json::parse(slurp(out / "runs" / "sp__heavy__pidsat" / "metrics.json"));
  EXPECT_NEAR(heavy["metrics"]["controller"]["feedforward_current"].get<double>(), 28.38, 0.01);
  const std::string md = slurp(out / "robustness.md");
  EXPECT_NE(md.find("| amp | robustpi |"), std::string::npos) << md;
  EXPECT_NE(slurp(out / "robustness.csv").find("sp,heavy,pidsat,ok,"), std::string::npos);
  // A bad study: exit 2.
  const std::string bad = tmp.write("bad.toml", "[[case]]\nname = \"x\"\n[[condition]]\nname = \"b\"\n");
  EXPECT_EQ(runCommand(maglevCommand("robustness --study " + quote(bad) + " --out " + quote((tmp.path() / "o2").string()) +
                                     " --no-figures --quiet"),
                       tmp.path(), tmp.path() / "o.txt", tmp.path() / "e.txt")
                .status,
            2);
}

}  // namespace
