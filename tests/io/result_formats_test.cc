// Result formats (issue 20, docs/formats.md 2.6-2.7): output.format = "hdf5" writes the same bits
// as the CSV, streamed across chunks; `maglev export` writes a MAT 7.3 file that matio's own
// reader loads with every column, and HDF5 / CSV conversions both ways. (h5py reads the HDF5 file
// back in tests/python/test_formats.py.)
#include <gtest/gtest.h>

#include <matio.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "maglev/io/columns.h"
#include "maglev/io/config.h"
#include "maglev/io/csv_reader.h"
#include "maglev/io/h5_writer.h"
#include "maglev/io/mat_writer.h"
#include "maglev/sim/run.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using maglev::test::TempDir;

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

/// A short single-point run with every column, once as CSV and once as HDF5.
struct TwoRuns {
  TempDir dir;
  std::string csv_dir = (dir.path() / "csv").string(), h5_dir = (dir.path() / "h5").string();
  explicit TwoRuns(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> sets = {"sim.duration=5", "output.columns=all"};
    sets.insert(sets.end(), extra.begin(), extra.end());
    const std::string file = std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_robustpi_sine.toml";
    auto sc = maglev::loadScenario(file, sets);
    maglev::sim::RunOptions a;
    a.out_dir = csv_dir;
    maglev::sim::runScenario(sc, a);
    sets.push_back("output.format=hdf5");
    sc = maglev::loadScenario(file, sets);
    maglev::sim::RunOptions b;
    b.out_dir = h5_dir;
    maglev::sim::runScenario(sc, b);
  }
};

TEST(ResultFormats, Hdf5RunHoldsTheCsvBitsWithUnits) {
  TwoRuns r;
  EXPECT_FALSE(fs::exists(r.h5_dir + "/timeseries.csv"));
  const auto csv = maglev::io::readCsv(r.csv_dir + "/timeseries.csv");
  const maglev::io::H5Reader h5(r.h5_dir + "/timeseries.h5");
  ASSERT_EQ(h5.columns(), csv.header);
  ASSERT_EQ(h5.rows(), 5001u);  // more than one 4096-row chunk
  for (std::size_t c = 0; c < csv.header.size(); ++c) {
    EXPECT_EQ(h5.units()[c], maglev::io::columnUnit(csv.header[c])) << csv.header[c];
    EXPECT_FALSE(h5.units()[c].empty()) << "no unit for " << csv.header[c];
    std::vector<double> v(h5.rows());
    h5.read(c, 0, v.size(), v.data());
    for (std::size_t i = 0; i < v.size(); ++i)
      ASSERT_TRUE(sameBits(v[i], csv.columns[c][i])) << csv.header[c] << " row " << i;
  }
  // The metrics do not depend on the format.
  const auto a = nlohmann::json::parse(maglev::test::slurp(r.csv_dir + "/metrics.json"));
  const auto b = nlohmann::json::parse(maglev::test::slurp(r.h5_dir + "/metrics.json"));
  EXPECT_EQ(a["metrics"], b["metrics"]);
  EXPECT_EQ(b["scenario"]["output"]["format"], "hdf5");
}

/// Every column a run can write has a unit for the HDF5 attribute: the plant's, RobustPI's, the
/// levitation chain's (coil actuator, real sensors) and the elastic guideway's, on the single point
/// (bare names) and the vehicle (unit-suffixed names). Only the header matters, so the runs are short.
TEST(ResultFormats, EveryColumnOfEveryModelHasAUnit) {
  TempDir dir;
  const std::vector<std::string> cases = {"single_point_robustpi_sine.toml", "paper/straight_sine_robustpi.toml"};
  for (const auto& name : cases) {
    const std::string file = std::string(MAGLEV_SOURCE_DIR) + "/scenarios/" + name;
    auto sc = maglev::loadScenario(file, {"sim.duration=0.02", "sim.metrics_from=0", "output.columns=all",
                                          "actuator.type=coil", "sensor.type=real", "sensor.rate=observer",
                                          "guideway.type=spans", "guideway.first_pier=-60"});
    maglev::sim::RunOptions o;
    o.out_dir = (dir.path() / fs::path(name).stem()).string();
    maglev::sim::runScenario(sc, o);
    const auto csv = maglev::io::readCsv(o.out_dir + "/timeseries.csv");
    ASSERT_GT(csv.header.size(), 20u) << name;
    for (const auto& c : {"voltage", "accel_meas", "girder_deflection"}) {
      bool seen = false;
      for (const auto& h : csv.header) seen = seen || h.rfind(c, 0) == 0;
      EXPECT_TRUE(seen) << name << " has no " << c << " column";
    }
    for (const auto& h : csv.header) EXPECT_FALSE(maglev::io::columnUnit(h).empty()) << name << ": no unit for " << h;
  }
}

TEST(ResultFormats, SameRunSameHdf5Bytes) {
  TwoRuns a, b;
  EXPECT_EQ(maglev::test::slurp(a.h5_dir + "/timeseries.h5"), maglev::test::slurp(b.h5_dir + "/timeseries.h5"));
}

TEST(ResultFormats, WriterStreamsAbandonsAndRenames) {
  TempDir d;
  const std::string path = (d.path() / "x.h5").string();
  {
    maglev::io::H5Writer w(path, {"t", "gap"});
    for (int i = 0; i < 10000; ++i) {
      const double row[2] = {i * 1e-3, 0.01 + 1e-6 * i};
      w.row(row, 2);
    }
    EXPECT_FALSE(fs::exists(path));  // only the temporary name until commit()
  }  // destroyed uncommitted: the temporary file is removed
  EXPECT_TRUE(d.entries().empty());
  {
    maglev::io::H5Writer w(path, {"t", "gap"}, {"s", "m"});
    for (int i = 0; i < 10000; ++i) {
      const double row[2] = {i * 1e-3, 0.01 + 1e-6 * i};
      w.row(row, 2);
    }
    w.commit();
  }
  ASSERT_EQ(d.entries(), std::vector<std::string>{"x.h5"});
  const maglev::io::H5Reader r(path);
  EXPECT_EQ(r.rows(), 10000u);
  double v[3];
  r.read(1, 4095, 3, v);  // across the first chunk boundary
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(sameBits(v[k], 0.01 + 1e-6 * (4095 + k)));
  EXPECT_THROW(maglev::io::H5Reader((d.path() / "missing.h5").string()), maglev::io::InputError);
}

/// A .mat variable read with matio: its doubles.
std::vector<double> matColumn(mat_t* mat, const std::string& name) {
  matvar_t* v = Mat_VarRead(mat, name.c_str());
  if (!v) return {};
  std::vector<double> out;
  if (v->class_type == MAT_C_DOUBLE && v->rank == 2 && v->dims[1] == 1) {
    const auto* p = static_cast<const double*>(v->data);
    out.assign(p, p + v->dims[0]);
  }
  Mat_VarFree(v);
  return out;
}

std::vector<std::string> matCell(mat_t* mat, const char* name) {
  matvar_t* v = Mat_VarRead(mat, name);
  std::vector<std::string> out;
  if (!v) return out;
  for (std::size_t i = 0; i < v->dims[0]; ++i) {
    const matvar_t* s = Mat_VarGetCell(v, static_cast<int>(i));
    std::string text;
    for (std::size_t k = 0; k < s->dims[1]; ++k)  // MAT 7.3 chars read back as UTF-16 code units
      text += s->data_size == 2 ? static_cast<char>(static_cast<const std::uint16_t*>(s->data)[k])
                                : static_cast<const char*>(s->data)[k];
    out.push_back(text);
  }
  Mat_VarFree(v);
  return out;
}

TEST(ResultFormats, MatExportLoadsWithMatioAndCarriesEveryColumn) {
  TwoRuns r;
  const auto csv = maglev::io::readCsv(r.csv_dir + "/timeseries.csv");
  for (const std::string& dir : {r.csv_dir, r.h5_dir}) {  // from the CSV and from the HDF5 file
    const auto res = maglev::test::runCommand(maglev::test::maglevCommand("export " + maglev::test::quote(dir) + " --to mat"),
                                              dir, dir + "/out.txt", dir + "/err.txt");
    ASSERT_EQ(res.status, 0) << res.err;
    EXPECT_NE(res.out.find("timeseries.mat"), std::string::npos) << res.out;
    mat_t* mat = Mat_Open((dir + "/timeseries.mat").c_str(), MAT_ACC_RDONLY);
    ASSERT_NE(mat, nullptr);
    EXPECT_EQ(Mat_GetVersion(mat), MAT_FT_MAT73);
    EXPECT_EQ(matCell(mat, "maglev_columns"), csv.header);
    const auto units = matCell(mat, "maglev_units");
    ASSERT_EQ(units.size(), csv.header.size());
    for (std::size_t c = 0; c < csv.header.size(); ++c) {
      EXPECT_EQ(units[c], maglev::io::columnUnit(csv.header[c]));
      const auto v = matColumn(mat, csv.header[c]);
      ASSERT_EQ(v.size(), csv.columns[c].size()) << csv.header[c];
      for (std::size_t i = 0; i < v.size(); ++i)
        ASSERT_TRUE(sameBits(v[i], csv.columns[c][i])) << csv.header[c] << " row " << i;
    }
    Mat_Close(mat);
  }
}

TEST(ResultFormats, ExportConvertsBothWaysAndRejectsBadInput) {
  TwoRuns r;
  auto run = [&](const std::string& args) {
    return maglev::test::runCommand(maglev::test::maglevCommand(args), r.dir.path(), r.dir.path() / "o.txt",
                                    r.dir.path() / "e.txt");
  };
  // CSV -> HDF5 gives the very bytes of the HDF5 run; HDF5 -> CSV the very bytes of the CSV run.
  ASSERT_EQ(run("export " + r.csv_dir + " --to hdf5 --out " + (r.dir.path() / "c.h5").string()).status, 0);
  EXPECT_EQ(maglev::test::slurp(r.dir.path() / "c.h5"), maglev::test::slurp(r.h5_dir + "/timeseries.h5"));
  ASSERT_EQ(run("export " + r.h5_dir + " --to csv").status, 0);
  EXPECT_EQ(maglev::test::slurp(r.h5_dir + "/timeseries.csv"), maglev::test::slurp(r.csv_dir + "/timeseries.csv"));
  // Bad input: exit 2 with a message, nothing written.
  auto bad = run("export " + (r.dir.path() / "nope").string() + " --to mat");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("no such run folder"), std::string::npos) << bad.err;
  bad = run("export " + r.csv_dir + " --to csv");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("already csv"), std::string::npos) << bad.err;
  EXPECT_EQ(run("export " + r.csv_dir + " --to xlsx").status, 2);
  fs::create_directories(r.dir.path() / "empty");
  bad = run("export " + (r.dir.path() / "empty").string() + " --to mat");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("no metrics.json"), std::string::npos) << bad.err;
}

}  // namespace
