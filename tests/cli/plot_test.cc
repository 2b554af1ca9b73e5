// `maglev plot` and the figures and report.html of `maglev reproduce` (docs/figures.md): each
// figure is a valid PNG of the documented size that is not blank (pixel statistics of the file
// read back from disk, in manifest.json); the spectrum is the one metrics.json's W comes from;
// a missing plotting dependency is a clear message with status 1; report.html embeds every
// figure and, opened in headless Chromium, every image loads.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/csv_reader.h"
#include "maglev/report/report.h"
#include "support/test_support.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using namespace maglev::test;
using PlotTempDir = TempDir;
using Result = CmdResult;

/// Runs a shell command in `cwd` (with `env` prefixed, e.g. "MAGLEV_PYTHON=x"), capturing output.
Result shell(const std::string& command, const fs::path& cwd, const std::string& env = "") {
  const fs::path out = cwd / ".stdout", err = cwd / ".stderr";
  Result r = runCommand(env + (env.empty() ? "" : " ") + command, cwd, out, err);
  std::error_code ec;
  fs::remove(out, ec), fs::remove(err, ec);
  return r;
}

Result maglevCmd(const std::string& args, const fs::path& cwd, const std::string& env = "") {
  return shell(maglevCommand(args), cwd, env);
}

std::string scenarioPath(const std::string& rel) { return std::string(MAGLEV_SOURCE_DIR) + "/" + rel; }

/// Width and height from a PNG's IHDR chunk; false if the signature or IHDR is wrong.
bool pngSize(const std::string& bytes, std::uint32_t& w, std::uint32_t& h) {
  static const std::string sig("\x89PNG\r\n\x1a\n", 8);
  if (bytes.size() < 33 || bytes.compare(0, 8, sig) != 0 || bytes.compare(12, 4, "IHDR") != 0) return false;
  auto be32 = [&](std::size_t i) {
    return (std::uint32_t(static_cast<unsigned char>(bytes[i])) << 24) |
           (std::uint32_t(static_cast<unsigned char>(bytes[i + 1])) << 16) |
           (std::uint32_t(static_cast<unsigned char>(bytes[i + 2])) << 8) |
           std::uint32_t(static_cast<unsigned char>(bytes[i + 3]));
  };
  if (be32(8) != 13) return false;
  w = be32(16), h = be32(20);
  return bytes.compare(bytes.size() - 8, 4, "IEND") == 0;  // complete file
}

/// Documented figure sizes (docs/figures.md): run figures 1000 x (120 + 240 rows) px.
std::pair<int, int> expectedSize(const std::string& kind, bool single_point, bool curve) {
  const std::map<std::string, int> rows = {{"overview", 3},
                                           {"gap_error", single_point ? 1 : 2},
                                           {"current", single_point ? 1 : 2},
                                           {"magnet_accel", 1},
                                           {"body_accel", 3},
                                           {"track", curve ? 2 : 1},
                                           {"adaptive", 2},
                                           {"spectrum", 2}};
  if (kind == "force_map") return {1200, 500};
  if (kind == "eddy_factor") return {1000, 500};
  if (kind == "random_profile") return {1000, 720};
  if (kind == "coil_circuit") return {1000, 500};
  if (kind == "rate_estimators") return {1000, 720};
  if (kind == "load_functions") return {1000, 500};
  const auto it = rows.find(kind);
  if (it == rows.end()) return {0, 0};
  return {1000, 120 + 240 * it->second};
}

/// Checks every figure of a manifest: a complete PNG of the documented size, not blank. Returns
/// the kinds found.
std::set<std::string> checkFigures(const fs::path& dir, bool single_point, bool curve,
                                   bool curve_only_vcurve_sets = false) {
  const json m = json::parse(slurp(dir / "manifest.json"));
  std::set<std::string> kinds;
  for (const auto& f : m["figures"]) {
    const std::string file = f["file"].get<std::string>(), kind = f["kind"].get<std::string>();
    SCOPED_TRACE(file);
    kinds.insert(kind);
    const std::string bytes = slurp(dir / file);
    std::uint32_t w = 0, h = 0;
    if (!pngSize(bytes, w, h)) {
      ADD_FAILURE() << "not a complete PNG";
      continue;
    }
    const bool has_curve = curve_only_vcurve_sets ? f["set"].get<std::string>().rfind("vcurve", 0) == 0 : curve;
    const auto [ew, eh] = expectedSize(kind, single_point, has_curve);
    EXPECT_EQ(static_cast<int>(w), ew);
    EXPECT_EQ(static_cast<int>(h), eh);
    EXPECT_EQ(f["width"].get<int>(), static_cast<int>(w));  // the script read back this very file
    EXPECT_EQ(f["height"].get<int>(), static_cast<int>(h));
    // Not blank: a white or axes-only figure is a few kB and has almost no ink and no colour.
    EXPECT_GT(bytes.size(), 30000u);
    EXPECT_GT(f["ink_fraction"].get<double>(), 0.04);
    EXPECT_GT(f["distinct_colors"].get<int>(), 40);
    EXPECT_FALSE(f["axes"].empty());
    for (const auto& ax : f["axes"]) {
      SCOPED_TRACE(ax["title"].get<std::string>());
      EXPECT_GT(ax["points"].get<long long>(), 100) << "no data drawn";
      EXPECT_GT(ax["colored_fraction"].get<double>(), 0.003) << "no coloured data pixels in the axes";
    }
  }
  return kinds;
}

bool haveMatplotlib() {
  return std::system("/usr/bin/python3 -c 'import matplotlib, numpy' >/dev/null 2>&1") == 0 ||
         std::system("python3 -c 'import matplotlib, numpy' >/dev/null 2>&1") == 0 ||
         (std::getenv("MAGLEV_PYTHON") != nullptr);
}

#define REQUIRE_MATPLOTLIB()                                                                          \
  if (!haveMatplotlib())                                                                              \
  GTEST_SKIP() << "no Python with matplotlib (make deps, or apt-get install python3-matplotlib): "    \
                  "figures not rendered"

TEST(Plot, VehicleRunsGiveEveryFigureValidAndNotBlank) {
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  for (const char* c : {"straight_sine_pidsat", "straight_sine_robustpi"}) {
    const Result r = maglevCmd("run " + quote(scenarioPath(std::string("scenarios/paper/") + c + ".toml")) +
                                   " --out runs/" + c + " --quiet --set sim.duration=2.5",
                               tmp.path());
    ASSERT_EQ(r.status, 0) << r.err;
  }
  const Result r = maglevCmd("plot runs/straight_sine_pidsat runs/straight_sine_robustpi --quiet", tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.out, "");
  const fs::path figs = tmp.path() / "runs" / "figures";  // default: beside the runs
  const auto kinds = checkFigures(figs, false, false);
  EXPECT_EQ(kinds, (std::set<std::string>{"overview", "gap_error", "current", "magnet_accel", "body_accel",
                                          "track", "adaptive", "spectrum"}));
  for (const auto& k : kinds) EXPECT_TRUE(fs::exists(figs / ("straight_sine_" + k + ".png"))) << k;
  // The spectrum drawn is the one metrics.json's W comes from.
  const json spec = json::parse(slurp(figs / "data" / "plot_spec.json"));
  for (const auto& run : spec["jobs"][0]["runs"]) {
    const json m = json::parse(slurp(fs::path(run["dir"].get<std::string>()).is_absolute()
                                         ? fs::path(run["dir"].get<std::string>()) / "metrics.json"
                                         : tmp.path() / run["dir"].get<std::string>() / "metrics.json"));
    const double w = m["metrics"]["W"].get<double>();
    EXPECT_NEAR(run["W_spectrum"].get<double>(), w, 1e-9 * w) << run["dir"];
  }
}

TEST(Plot, SpectrumOnAVerticalCurveIsTheRidePartThatWRates) {
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  // The body centre enters the sag inside the window (x = 25..37.5 m): a step of the geometric
  // acceleration that W removes and W_raw keeps.
  const Result run = maglevCmd("run " + quote(scenarioPath("scenarios/paper/vcurve_sine_robustpi.toml")) +
                                   " --out vc --quiet --set sim.duration=2.5 --set track.curve.start=30",
                               tmp.path());
  ASSERT_EQ(run.status, 0) << run.err;
  const Result r = maglevCmd("plot vc --out figs --format png --quiet", tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto kinds = checkFigures(tmp.path() / "figs", false, true);
  EXPECT_TRUE(kinds.count("track"));
  const json m = json::parse(slurp(tmp.path() / "vc" / "metrics.json"))["metrics"];
  ASSERT_GT(std::abs(m["W"].get<double>() - m["W_raw"].get<double>()), 1e-3) << "the curve must matter here";
  const json spec = json::parse(slurp(tmp.path() / "figs" / "data" / "plot_spec.json"));
  const double w = m["W"].get<double>();
  EXPECT_NEAR(spec["jobs"][0]["runs"][0]["W_spectrum"].get<double>(), w, 1e-9 * w);
}

TEST(Plot, SinglePointRunHasNoBodyFigure) {
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  const Result run = maglevCmd("run " + quote(scenarioPath("scenarios/single_point_robustpi_sine.toml")) +
                                   " --out sp --quiet --set sim.duration=2.5",
                               tmp.path());
  ASSERT_EQ(run.status, 0) << run.err;
  const Result r = maglevCmd("plot sp --out figs --name sp", tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("wrote 7 figures to figs"), std::string::npos) << r.out;
  const auto kinds = checkFigures(tmp.path() / "figs", true, false);
  EXPECT_EQ(kinds, (std::set<std::string>{"overview", "gap_error", "current", "magnet_accel", "track", "adaptive",
                                          "spectrum"}));
  EXPECT_TRUE(fs::exists(tmp.path() / "figs" / "sp_overview.png"));
}

TEST(Plot, LongRunIsDrawnFromItsMinMaxEnvelope) {
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  // 70,001 rows (every RK4 step for 7 s): more than maglev::report::kDrawWholeRows = 65,536.
  const Result run = maglevCmd("run " + quote(scenarioPath("scenarios/single_point_robustpi_sine.toml")) +
                                   " --out sp --quiet --set sim.duration=7 --set output.every=1e-4",
                               tmp.path());
  ASSERT_EQ(run.status, 0) << run.err;
  const Result r = maglevCmd("plot sp --out figs --name sp --quiet", tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("drawn from a min/max envelope of its 70001 rows"), std::string::npos) << r.err;
  checkFigures(tmp.path() / "figs", true, false);
  const json spec = json::parse(slurp(tmp.path() / "figs" / "data" / "plot_spec.json"));
  const json& sp = spec["jobs"][0]["runs"][0];
  EXPECT_EQ(sp["rows"].get<std::size_t>(), 70001u);
  // Before the metrics window (t < 2 s) 20,000 rows in 2,500 buckets of 8; in it 50,001 rows in
  // 3,125 buckets of 16 and one of 1: two drawn rows per bucket, one for the last.
  EXPECT_EQ(sp["series_rows_per_bucket"].get<std::size_t>(), 16u);
  EXPECT_EQ(sp["series_rows"].get<std::size_t>(), 2u * 2500u + 2u * 3125u + 1u);
  const std::string series = sp["series"].get<std::string>();
  ASSERT_NE(series, sp["timeseries"].get<std::string>());
  const auto whole = maglev::io::readCsv((tmp.path() / "sp" / "timeseries.csv").string());
  const auto drawn = maglev::io::readCsv(fs::path(series).is_absolute() ? series : (tmp.path() / series).string());
  EXPECT_EQ(drawn.columns.front().size(), 11251u);
  // Every column drawn keeps the series' extremes, over the whole run and over the metrics
  // window alone (the figures' y limits: no bucket straddles the window's start), and its first
  // and last time.
  const auto tw = maglev::io::column(whole, "t"), td = maglev::io::column(drawn, "t");
  auto range = [](std::span<const double> t, std::span<const double> v, double from) {
    double lo = 1e300, hi = -1e300;
    for (std::size_t i = 0; i < v.size(); ++i)
      if (t[i] >= from) lo = std::min(lo, v[i]), hi = std::max(hi, v[i]);
    return std::pair{lo, hi};
  };
  for (const std::string name : {"gap", "current", "accel", "z_r", "b_hat", "adaptive_gain"}) {
    SCOPED_TRACE(name);
    const auto a = maglev::io::column(whole, name), b = maglev::io::column(drawn, name);
    EXPECT_EQ(range(tw, a, -1.0), range(td, b, -1.0));
    EXPECT_EQ(range(tw, a, 2.0), range(td, b, 2.0));
  }
  EXPECT_EQ(td.front(), tw.front());
  EXPECT_EQ(td.back(), tw.back());
  // The spectrum is still the one W comes from.
  const double w = json::parse(slurp(tmp.path() / "sp" / "metrics.json"))["metrics"]["W"].get<double>();
  EXPECT_NEAR(sp["W_spectrum"].get<double>(), w, 1e-9 * w);
}

TEST(Plot, ModelFigures) {
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  const Result r = maglevCmd("plot --force-map --out m --quiet", tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const auto kinds = checkFigures(tmp.path() / "m", false, false);
  EXPECT_EQ(kinds, (std::set<std::string>{"force_map", "eddy_factor", "random_profile", "coil_circuit",
                                          "rate_estimators", "load_functions"}));
  // The numbers drawn are written by the C++ model, beside the figures.
  for (const char* f : {"model_force_classic.csv", "model_force_saturation.csv", "model_force_saturation_eddy.csv",
                        "model_eddy_factor.csv", "model_random_profile.csv", "model_random_psd.csv",
                        "model_coil_inductance.csv", "model_current_loop.csv", "model_rate_estimators.csv",
                        "model_load_functions.csv"})
    EXPECT_TRUE(fs::exists(tmp.path() / "m" / "data" / f)) << f;
}

TEST(Plot, SvgFormat) {
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  const Result r = maglevCmd("plot --force-map --out m --format svg --quiet", tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string svg = slurp(tmp.path() / "m" / "model_eddy_factor.svg");
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_NE(svg.find("eddy factor"), std::string::npos);  // text kept as text
}

TEST(Plot, MissingMatplotlibIsAClearErrorWithStatus1) {
  const PlotTempDir tmp;
  const Result run = maglevCmd("run " + quote(scenarioPath("scenarios/single_point_pid_sine.toml")) +
                                   " --out sp --quiet --set sim.duration=0.1 --set sim.metrics_from=0",
                               tmp.path());
  ASSERT_EQ(run.status, 0) << run.err;
  // An interpreter that cannot import matplotlib, as a Python without it would say.
  const fs::path fake = tmp.path() / "python-without-matplotlib";
  std::ofstream(fake) << "#!/bin/sh\necho \"ModuleNotFoundError: No module named 'matplotlib'\" >&2\nexit 1\n";
  fs::permissions(fake, fs::perms::owner_all);
  Result r = maglevCmd("plot sp --out figs", tmp.path(), "MAGLEV_PYTHON=" + quote(fake.string()));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("matplotlib"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("No module named 'matplotlib'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("make deps"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("apt-get install python3-matplotlib"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path() / "figs")) << "nothing is written without a renderer";
  // A path that does not exist.
  r = maglevCmd("plot sp --out figs", tmp.path(), "MAGLEV_PYTHON=/nonexistent/python3");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("/nonexistent/python3: not found"), std::string::npos) << r.err;
  // The simulation itself never needs Python.
  r = maglevCmd("run " + quote(scenarioPath("scenarios/single_point_pid_sine.toml")) +
                    " --out sp2 --quiet --set sim.duration=0.1 --set sim.metrics_from=0",
                tmp.path(), "MAGLEV_PYTHON=/nonexistent/python3 PATH=/nonexistent");
  EXPECT_EQ(r.status, 0) << r.err;
}

TEST(Plot, BadInputIsStatus2) {
  const PlotTempDir tmp;
  Result r = maglevCmd("plot nosuchdir", tmp.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("maglev plot: nosuchdir: no timeseries.csv"), std::string::npos) << r.err;
  r = maglevCmd("plot", tmp.path());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--force-map"), std::string::npos) << r.err;
  r = maglevCmd("plot --force-map --format gif", tmp.path());
  EXPECT_EQ(r.status, 2);
  fs::create_directories(tmp.path() / "broken");
  std::ofstream(tmp.path() / "broken" / "timeseries.csv") << "t,gap\n0,0.01\n";
  std::ofstream(tmp.path() / "broken" / "metrics.json") << "{not json";
  r = maglevCmd("plot broken --out figs", tmp.path());
  if (haveMatplotlib()) {
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_NE(r.err.find("metrics.json: not valid JSON"), std::string::npos) << r.err;
  }
}

TEST(Report, Base64AndEscaping) {
  using maglev::report::base64;
  EXPECT_EQ(base64(""), "");
  EXPECT_EQ(base64("f"), "Zg==");
  EXPECT_EQ(base64("fo"), "Zm8=");
  EXPECT_EQ(base64("foo"), "Zm9v");
  EXPECT_EQ(base64("foobar"), "Zm9vYmFy");
  EXPECT_EQ(base64(std::string("\x89PNG\r\n\x1a\n", 8)), "iVBORw0KGgo=");
  EXPECT_EQ(maglev::report::htmlEscape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
}

/// Decodes standard base64 (for checking the embedded images).
std::string unbase64(const std::string& s) {
  std::string out;
  int val = 0, bits = -8;
  for (char c : s) {
    int d;
    if (c >= 'A' && c <= 'Z') d = c - 'A';
    else if (c >= 'a' && c <= 'z') d = c - 'a' + 26;
    else if (c >= '0' && c <= '9') d = c - '0' + 52;
    else if (c == '+') d = 62;
    else if (c == '/') d = 63;
    else break;
    val = (val << 6) + d, bits += 6;
    if (bits >= 0) out.push_back(static_cast<char>((val >> bits) & 0xFF)), bits -= 8;
  }
  return out;
}

std::string findChromium() {
  if (const char* c = std::getenv("MAGLEV_CHROMIUM"); c && *c) return c;
  for (const char* name : {"chromium", "chromium-browser", "google-chrome"}) {
    const std::string cmd = std::string("command -v ") + name + " >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return name;
  }
  return "";
}

/// `maglev reproduce` with short runs into tmp/rep; returns its result.
Result shortReproduce(const fs::path& tmp, const std::string& extra = "") {
  return maglevCmd("reproduce --out rep --quiet --set sim.duration=2.2 " + extra, tmp);
}

TEST(Reproduce, WritesFiguresAndASelfContainedReport) {
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  const Result r = shortReproduce(tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "") << "--quiet: no progress, no messages";
  const fs::path rep = tmp.path() / "rep";
  const auto kinds = checkFigures(rep / "figures", false, true, true);
  EXPECT_EQ(kinds.size(), 14u);  // 8 run kinds + 6 model figures
  const json manifest = json::parse(slurp(rep / "figures" / "manifest.json"));
  EXPECT_EQ(manifest["figures"].size(), 4u * 8u + 6u);
  const std::string html = slurp(rep / "report.html");
  ASSERT_FALSE(html.empty());
  // Self-contained: no external resources at all.
  for (const char* bad : {"src=\"http", "href=\"http", "<link", "@import", "url("})
    EXPECT_EQ(html.find(bad), std::string::npos) << bad;
  // Every figure embedded, byte for byte.
  std::size_t imgs = 0;
  for (const auto& f : manifest["figures"]) {
    const std::string file = f["file"].get<std::string>();
    const std::string tag = "<img alt=\"" + file + "\" src=\"data:image/png;base64,";
    const auto at = html.find(tag);
    ASSERT_NE(at, std::string::npos) << file;
    const auto end = html.find('"', at + tag.size());
    EXPECT_EQ(unbase64(html.substr(at + tag.size(), end - at - tag.size())), slurp(rep / "figures" / file))
        << file;
    ++imgs;
  }
  std::size_t count = 0;
  for (std::size_t p = html.find("<img"); p != std::string::npos; p = html.find("<img", p + 1)) ++count;
  EXPECT_EQ(count, imgs);
  // Table 4 beside the paper's, the claims with verdicts, the parameters.
  const json t4 = json::parse(slurp(rep / "table4.json"));
  for (const auto& c : t4["claims"]) EXPECT_NE(html.find(maglev::report::htmlEscape(c["name"].get<std::string>())),
                                               std::string::npos);
  EXPECT_NE(html.find("<span class=\"paper\">2.5337</span>"), std::string::npos) << "paper's max|e| front";
  EXPECT_NE(html.find("does not hold"), std::string::npos);
  EXPECT_NE(html.find("controller.robustpi.kp"), std::string::npos);
  EXPECT_NE(html.find("sim.duration"), std::string::npos);
  EXPECT_NE(html.find("--set sim.duration=2.2"), std::string::npos);
}

TEST(Reproduce, NoFiguresSkipsFiguresAndReport) {
  const PlotTempDir tmp;
  const Result r = shortReproduce(tmp.path(), "--no-figures");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp.path() / "rep" / "table4.json"));
  EXPECT_FALSE(fs::exists(tmp.path() / "rep" / "figures"));
  EXPECT_FALSE(fs::exists(tmp.path() / "rep" / "report.html"));
}

TEST(Reproduce, WithoutMatplotlibTheTableIsWrittenAndTheStatusIs1) {
  const PlotTempDir tmp;
  const Result nr = maglevCmd("reproduce --out rep2 --quiet --set sim.duration=2.1", tmp.path(),
                              "MAGLEV_PYTHON=/nonexistent/python3");
  EXPECT_EQ(nr.status, 1);
  EXPECT_NE(nr.err.find("apt-get install python3-matplotlib"), std::string::npos) << nr.err;
  EXPECT_NE(nr.err.find("--no-figures"), std::string::npos) << nr.err;
  EXPECT_TRUE(fs::exists(tmp.path() / "rep2" / "table4.json"));
  const std::string html = slurp(tmp.path() / "rep2" / "report.html");
  EXPECT_NE(html.find("No figures"), std::string::npos);
}

TEST(Reproduce, ReportOpensInHeadlessChromiumWithEveryImageLoaded) {
  const std::string chromium = findChromium();
  if (chromium.empty())
    GTEST_SKIP() << "chromium is not installed (apt-get install chromium; .ci/run installs it): "
                    "report.html was not opened in a browser";
  REQUIRE_MATPLOTLIB();
  const PlotTempDir tmp;
  const Result r = shortReproduce(tmp.path());
  ASSERT_EQ(r.status, 0) << r.err;
  const fs::path html = tmp.path() / "rep" / "report.html";
  const std::string flags =
      " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking"
      " --disable-component-update --disable-sync --hide-scrollbars";
  const std::string url = quote("file://" + html.string());
  // A screenshot of the page top.
  fs::create_directories(tmp.path() / "profile1");
  const fs::path shot = tmp.path() / "shot.png";
  Result s = shell("timeout 180 " + chromium + flags + " --user-data-dir=" + quote((tmp.path() / "profile1").string()) +
                       " --window-size=1200,2400 --screenshot=" + quote(shot.string()) + " " + url,
                   tmp.path());
  ASSERT_EQ(s.status, 0) << s.err;
  std::uint32_t w = 0, h = 0;
  ASSERT_TRUE(pngSize(slurp(shot), w, h)) << "no screenshot";
  EXPECT_EQ(w, 1200u);
  EXPECT_EQ(h, 2400u);
  EXPECT_GT(fs::file_size(shot), 50000u) << "a blank page";
  // The DOM after load: the page's own script marks every image whose naturalWidth is 0.
  fs::create_directories(tmp.path() / "profile2");
  s = shell("timeout 180 " + chromium + flags + " --user-data-dir=" + quote((tmp.path() / "profile2").string()) +
                " --dump-dom " + url,
            tmp.path());
  ASSERT_EQ(s.status, 0) << s.err;
  const json manifest = json::parse(slurp(tmp.path() / "rep" / "figures" / "manifest.json"));
  EXPECT_NE(s.out.find("data-checked=\"yes\""), std::string::npos) << "the load handler did not run";
  EXPECT_NE(s.out.find("data-images=\"" + std::to_string(manifest["figures"].size()) + "\""), std::string::npos)
      << s.out.substr(0, 2000);
  EXPECT_NE(s.out.find("data-images-broken=\"0\""), std::string::npos) << "some image did not load";
}

}  // namespace
