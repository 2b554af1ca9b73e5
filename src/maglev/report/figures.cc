#include "maglev/report/figures.h"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <numbers>
#include <span>
#include <sstream>

#include <toml++/toml.h>

#include <complex>

#include "maglev/actuator/coil.h"
#include "maglev/guideway/spans.h"
#include "maglev/io/config.h"
#include "maglev/io/csv_reader.h"
#include "maglev/load/time_function.h"
#include "maglev/sensor/sensors.h"
#include "maglev/io/csv_writer.h"
#include "maglev/io/files.h"
#include "maglev/io/series_writer.h"
#include "maglev/magnet/force.h"
#include "maglev/metrics/sperling.h"
#include "maglev/report/envelope.h"
#include "maglev/sweep/sweep.h"
#include "maglev/track/random_profile.h"
#include "maglev/track/track.h"

namespace maglev::report {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// ---------------------------------------------------------------- child processes

/// Runs argv[0] (searched on PATH) with `argv`; its standard output is passed line by line to
/// `on_line`; its standard error goes to `err_text` if not null (else it is inherited).
/// Returns the exit status, 127 if it could not be started, 128 + N if killed by signal N.
int runChild(const std::vector<std::string>& argv, const std::function<void(const std::string&)>& on_line,
             std::string* err_text) {
  int out_pipe[2], err_pipe[2] = {-1, -1};
  if (pipe(out_pipe) != 0) return 127;
  if (err_text && pipe(err_pipe) != 0) {
    close(out_pipe[0]), close(out_pipe[1]);
    return 127;
  }
  std::vector<char*> cargv;
  for (const auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) return 127;
  if (pid == 0) {
    dup2(out_pipe[1], STDOUT_FILENO);
    close(out_pipe[0]), close(out_pipe[1]);
    if (err_text) {
      dup2(err_pipe[1], STDERR_FILENO);
      close(err_pipe[0]), close(err_pipe[1]);
    }
    execvp(cargv[0], cargv.data());
    const std::string msg = std::string("cannot execute ") + cargv[0] + ": " + std::strerror(errno) + "\n";
    if (write(STDERR_FILENO, msg.data(), msg.size()) < 0) _exit(127);
    _exit(127);
  }
  close(out_pipe[1]);
  if (err_text) close(err_pipe[1]);
  // Read stdout to its end (lines to the callback), then stderr (small: an import error).
  std::string pending;
  char buf[4096];
  for (;;) {
    const ssize_t n = read(out_pipe[0], buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    pending.append(buf, static_cast<std::size_t>(n));
    for (std::size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
      if (on_line) on_line(pending.substr(0, nl));
      pending.erase(0, nl + 1);
    }
  }
  if (!pending.empty() && on_line) on_line(pending);
  close(out_pipe[0]);
  if (err_text) {
    for (;;) {
      const ssize_t n = read(err_pipe[0], buf, sizeof buf);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) break;
      err_text->append(buf, static_cast<std::size_t>(n));
    }
    close(err_pipe[0]);
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return 127;
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return 127;
}

/// The last non-empty line of a text (an interpreter's error message).
std::string lastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line))
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  return last;
}

/// Full path of `name` on PATH, or "" (for messages only).
std::string onPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return "";
  std::stringstream ss(path);
  for (std::string dir; std::getline(ss, dir, ':');) {
    const fs::path p = fs::path(dir.empty() ? "." : dir) / name;
    if (access(p.c_str(), X_OK) == 0) return p.string();
  }
  return "";
}

// ---------------------------------------------------------------- CSV output

/// Writes columns of equal length as CSV (header row first).
void writeColumns(const std::string& path, const std::vector<std::string>& header,
                  const std::vector<std::vector<double>>& cols) {
  try {
    io::writeColumnsCsv(path, header, cols);
  } catch (const std::exception& e) {
    throw PlotSetupError("cannot write " + path + ": " + e.what());
  }
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// ---------------------------------------------------------------- JSON -> TOML

toml::array tomlArray(const json& j);

toml::table tomlTable(const json& j) {
  toml::table t;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const json& v = it.value();
    if (v.is_object()) t.insert(it.key(), tomlTable(v));
    else if (v.is_array()) t.insert(it.key(), tomlArray(v));
    else if (v.is_boolean()) t.insert(it.key(), v.get<bool>());
    else if (v.is_number_integer()) t.insert(it.key(), v.get<std::int64_t>());
    else if (v.is_number()) t.insert(it.key(), v.get<double>());
    else if (v.is_string()) t.insert(it.key(), v.get<std::string>());
  }
  return t;
}

toml::array tomlArray(const json& j) {
  toml::array a;
  for (const json& v : j) {
    if (v.is_string()) a.push_back(v.get<std::string>());
    else if (v.is_number_integer()) a.push_back(v.get<std::int64_t>());
    else if (v.is_number()) a.push_back(v.get<double>());
    else if (v.is_boolean()) a.push_back(v.get<bool>());
  }
  return a;
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

// ---------------------------------------------------------------- per-run data

/// The last component of a folder path, also with a trailing slash ("runs/x/" -> "x").
std::string folderName(const std::string& dir) {
  fs::path p = fs::path(dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

/// Where each plotted quantity lives in a run's columns (plant naming, docs/formats.md 2.2-2.4).
json columnRoles(const Scenario& sc) {
  if (sc.sim.plant == "single_point")
    return {{"gap_front", "gap"},         {"gap_rear", "gap"},         {"current_front", "current"},
            {"current_rear", "current"},  {"z_r_front", "z_r"},        {"z_r_rear", "z_r"},
            {"magnet_accel", "accel"},    {"b_hat_front", "b_hat"},    {"b_hat_rear", "b_hat"},
            {"adaptive_gain_front", "adaptive_gain"}, {"adaptive_gain_rear", "adaptive_gain"}};
  return {{"gap_front", "gap_1L_front"},
          {"gap_rear", "gap_1L_rear"},
          {"current_front", "current_1L_front"},
          {"current_rear", "current_1L_rear"},
          {"z_r_front", "z_r_1L_front"},
          {"z_r_rear", "z_r_1L_rear"},
          {"magnet_accel", "module_accel_1L_front"},
          {"body_accel_center", "body_accel_center"},
          {"body_accel_front", "body_accel_front"},
          {"body_accel_rear", "body_accel_rear"},
          {"b_hat_front", "b_hat_1L_front"},
          {"b_hat_rear", "b_hat_1L_rear"},
          {"adaptive_gain_front", "adaptive_gain_1L_front"},
          {"adaptive_gain_rear", "adaptive_gain_1L_rear"}};
}

/// The elastic guideway's columns a run may have (docs/formats.md): drawn as roles of their own
/// name, so that long runs keep them in the envelope.
json withGirderRoles(const Scenario& sc, json roles) {
  if (!usesSpans(sc)) return roles;
  roles["girder_deflection"] = "girder_deflection";
  roles["girder_accel"] = "girder_accel";
  for (int j = 0; j < guideway::kSlots; ++j) {
    const std::string a = "girder_slot" + std::to_string(j) + "_span";
    const std::string b = "girder_slot" + std::to_string(j) + "_midspan";
    roles[a] = a;
    roles[b] = b;
  }
  return roles;
}

double jnum(const json& m, const char* key) {
  return m.contains(key) && m[key].is_number() ? m[key].get<double>() : std::nan("");
}

/// One run of a set: reads it, writes its derived data, returns its entry of the job.
json prepareRun(const std::string& dir, const std::string& data_prefix) {
  // The pair must be one run's (io::commitTogether): metrics.json and the series file it records
  // (timeseries.csv or timeseries.h5), with the size and digest it records.
  io::RunPair pair;
  try {
    pair = io::openRunPair(dir);
  } catch (const io::InputError& e) {
    throw PlotInputError(e.what());
  }
  const fs::path csv = pair.series, mj = pair.metrics_path;
  const bool from_h5 = csv.extension() == ".h5";
  json report = std::move(pair.report);
  Scenario sc;
  try {
    sc = scenarioFromJson(report["scenario"]);
  } catch (const ConfigError& e) {
    throw PlotInputError(mj.string() + ": scenario: " + e.what());
  }
  const json& m = report["metrics"];
  const json roles = withGirderRoles(sc, columnRoles(sc));
  const std::string sig = m.value("W_signal", "");

  // Vertical-curve geometry z_geo = -h(s) under the units (mean of their coils, as the z_r
  // columns) and the geometric acceleration v^2 z_geo''(s) at the W signal's point.
  const track::VerticalCurve curve(sc.track.curve);
  const double v = sc.track.speed;
  // Positions relative to the reference point x(t) = v (t - t_track) (the body centre, or the
  // single point's magnet): the coils of the front and rear units of module 1L, the front unit
  // point (magnet acceleration) and the body ends (docs/formats.md 2.3).
  std::vector<double> coil_front = {0.0}, coil_rear = {0.0};
  double magnet_point = 0.0, body_end = 0.0;
  if (sc.sim.plant == "vehicle") {
    const double bogie = 2.0 * sc.vehicle.bogie_spacing, p = sc.vehicle.coil_pitch;
    coil_front = {bogie + 1.5 * p, bogie + 0.5 * p};
    coil_rear = {bogie - 0.5 * p, bogie - 1.5 * p};
    magnet_point = bogie + p;
    body_end = bogie + sc.vehicle.spring_offset;
  }
  auto zgeo = [&](double s, const std::vector<double>& offs) {
    double sum = 0.0;
    for (double o : offs) {
      double h, dh, ddh;
      curve.eval(s + o, h, dh, ddh);
      sum += -h;
    }
    return sum / static_cast<double>(offs.size());
  };
  auto accel_geo = [&](double s) {
    double h, dh, ddh;
    curve.eval(s, h, dh, ddh);
    return v * v * -ddh;
  };
  auto position = [&](double time) {
    return sc.track.start_position + v * (time - sc.track.start_time);
  };

  // One pass over timeseries.csv, which is not held (docs/figures.md "Long runs"): the window
  // rows of the W signal for the spectrum (8 bytes per row each, like the run's own metrics),
  // the times while the series is short enough to be drawn whole, and the min/max envelope of
  // the columns the figures draw for when it is not.
  std::vector<std::size_t> drawn;  // the envelope's columns: t, then each drawn role's column
  std::vector<std::string> drawn_names;
  std::size_t t_col = 0, sig_col = 0;
  bool have_sig = false;
  // Two envelopes, before and inside the metrics window, so that no bucket straddles its start
  // (the figures take their y limits from the rows inside it: a bucket's pre-window extreme
  // must not be drawn at a time inside).
  std::unique_ptr<Envelope> env_pre, env_win;
  std::vector<double> t_all, tw, x, row;
  // A timeseries.h5 is not read by the script: while the run is short enough to be drawn whole,
  // its drawn columns are kept here and written to the data folder as CSV.
  std::vector<std::vector<double>> whole_cols;
  const double window_from = sc.sim.metrics_from - 1e-12;
  try {
    io::streamSeries(
        csv.string(),
        [&](const std::vector<std::string>& names) {
          auto find = [&](const std::string& name) {
            return static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
          };
          t_col = find("t");
          if (t_col == names.size()) throw PlotInputError(csv.string() + ": no t column");
          drawn = {t_col};
          drawn_names = {"t"};
          for (auto it = roles.begin(); it != roles.end(); ++it) {
            const std::string name = it.value().get<std::string>();
            const std::size_t j = find(name);
            if (j < names.size() &&
                std::find(drawn_names.begin(), drawn_names.end(), name) == drawn_names.end()) {
              drawn.push_back(j);
              drawn_names.push_back(name);
            }
          }
          sig_col = find(sig);
          have_sig = !sig.empty() && sig_col < names.size();
          if (have_sig) {
            // The window's rows as the scenario gives them (no reallocation peak for an hour's
            // run), bounded by what the file can hold (a row of k fields has at least 2k bytes).
            std::error_code ec;
            const auto bytes = fs::file_size(csv, ec);
            const double expected =
                std::max(0.0, (sc.sim.duration - sc.sim.metrics_from) / sc.output.every) + 2.0;
            const double fits =
                ec ? 0.0 : static_cast<double>(bytes) / (2.0 * static_cast<double>(names.size()));
            tw.reserve(static_cast<std::size_t>(std::min(expected, fits)));
            x.reserve(static_cast<std::size_t>(std::min(expected, fits)));
          }
          env_pre = std::make_unique<Envelope>(drawn.size(), kDrawBuckets);
          env_win = std::make_unique<Envelope>(drawn.size(), kDrawBuckets);
          row.resize(drawn.size());
          if (from_h5) whole_cols.assign(drawn.size(), {});
        },
        [&](std::span<const double> r) {
          const double t = r[t_col];
          if (t_all.size() <= kDrawWholeRows) t_all.push_back(t);
          for (std::size_t k = 0; k < drawn.size(); ++k) row[k] = r[drawn[k]];
          if (from_h5 && t_all.size() <= kDrawWholeRows)
            for (std::size_t k = 0; k < drawn.size(); ++k) whole_cols[k].push_back(row[k]);
          // The figures' own test of the window (maglev_plot.py: t >= metrics_from).
          (t >= sc.sim.metrics_from ? env_win : env_pre)->add(row);
          if (have_sig && t >= window_from) {
            tw.push_back(t);
            x.push_back(r[sig_col] - accel_geo(position(t)));
          }
        });
  } catch (const io::CsvError& e) {
    throw PlotInputError(e.what());
  } catch (const io::InputError& e) {
    throw PlotInputError(e.what());
  }

  // Drawn whole when short (the figures then read timeseries.csv itself); else the envelopes.
  const std::size_t rows = env_pre->rows() + env_win->rows();
  const bool whole = rows <= kDrawWholeRows;
  std::string series = csv.string();
  std::vector<double> t_drawn;
  if (whole) {
    t_drawn = std::move(t_all);
    if (from_h5) {  // the script reads CSV: the drawn columns, every row
      series = data_prefix + "_series.csv";
      writeColumns(series, drawn_names, whole_cols);
    }
  } else {
    auto cols = env_pre->columns();
    const auto win = env_win->columns();
    for (std::size_t j = 0; j < cols.size(); ++j) cols[j].insert(cols[j].end(), win[j].begin(), win[j].end());
    t_drawn = cols[0];
    series = data_prefix + "_series.csv";
    writeColumns(series, drawn_names, cols);
  }
  t_all = {};
  whole_cols = {};

  json run = {{"dir", dir},
              {"timeseries", csv.string()},
              {"series", series},
              {"rows", rows},
              {"series_rows", t_drawn.size()},
              {"series_rows_per_bucket", whole ? std::size_t{1} : env_win->bucketRows()},
              {"name", folderName(dir)},
              {"scenario_name", sc.name},
              {"case", describeCase(sc)},
              {"controller", sc.controller.type == "robustpi" ? "RobustPI" : "PIDSAT"},
              {"plant", sc.sim.plant},
              {"status", report.value("status", "")},
              {"metrics_from", sc.sim.metrics_from},
              {"target_gap", sc.sim.target_gap},
              {"current_max", sc.controller.current_max},
              {"speed", sc.track.speed},
              {"start_time", sc.track.start_time},
              {"start_position", sc.track.start_position},
              {"front_unit", m.value("front_unit", "")},
              {"rear_unit", m.value("rear_unit", "")},
              {"W_signal", sig},
              {"W", m.contains("W") ? m["W"] : json(nullptr)},
              {"max_e_front_mm", jnum(m, "max_e_front_mm")},
              {"max_e_rear_mm", jnum(m, "max_e_rear_mm")},
              {"e_rms_front_mm", jnum(m, "e_rms_front_mm")},
              {"e_rms_rear_mm", jnum(m, "e_rms_rear_mm")},
              {"W_front_end", m.contains("W_front_end") ? m["W_front_end"] : json(nullptr)},
              {"W_rear_end", m.contains("W_rear_end") ? m["W_rear_end"] : json(nullptr)},
              {"a_m_rms", jnum(m, "a_m_rms")},
              {"contacts", m.value("contacts", 0)},
              {"columns", roles},
              {"geometry", nullptr},
              {"spectrum", nullptr},
              {"notes", json::array()}};
  if (m.contains("guideway")) {
    const json& g = m["guideway"];
    run["girder"] = {{"first_pier", sc.guideway.first_pier},
                     {"span_length", sc.guideway.span_length},
                     {"slots", guideway::kSlots},
                     {"static_midspan_mm", g.value("static_midspan_mm", 0.0)},
                     {"max_midspan_mm", g.value("max_midspan_mm", 0.0)},
                     {"daf", g.value("daf", 0.0)}};
    if (!whole)
      run["notes"].push_back("girder: the deflection along the track is drawn only for runs drawn whole "
                             "(at most " + std::to_string(kDrawWholeRows) + " rows)");
  }
  if (!whole)
    run["notes"].push_back("drawn from a min/max envelope of its " + std::to_string(rows) + " rows (" +
                           std::to_string(env_pre->buckets()) + " buckets of " +
                           std::to_string(env_pre->bucketRows()) + " before the metrics window, " +
                           std::to_string(env_win->buckets()) + " of " +
                           std::to_string(env_win->bucketRows()) + " in it; " + series + ")");

  if (curve.enabled()) {
    const std::size_t n = t_drawn.size();
    std::vector<double> gf(n), gr(n), ac(n), am(n), abf(n), abr(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double s = position(t_drawn[i]);
      gf[i] = zgeo(s, coil_front), gr[i] = zgeo(s, coil_rear);
      ac[i] = accel_geo(s), am[i] = accel_geo(s + magnet_point);
      abf[i] = accel_geo(s + body_end), abr[i] = accel_geo(s - body_end);
    }
    const std::string path = data_prefix + "_geometry.csv";
    writeColumns(path,
                 {"t", "z_geo_front", "z_geo_rear", "accel_geo_center", "accel_geo_magnet",
                  "accel_geo_body_front", "accel_geo_body_rear"},
                 {t_drawn, gf, gr, ac, am, abf, abr});
    run["geometry"] = path;
  }

  // Spectrum of the ride acceleration (W signal minus its geometric part) over the metrics
  // window rows: the exact input of metrics.W (single FFT, rectangular window). Records longer
  // than metrics::kSperlingBandAbove keep the bins up to kSpectrumLongUpTo only, from the
  // banded transform (memory of the band, not of the record).
  if (!have_sig) {
    run["notes"].push_back("no spectrum: the W signal column '" + sig + "' is not recorded");
  } else if (x.size() < 4) {
    run["notes"].push_back("no spectrum: fewer than 4 rows in the metrics window");
  } else {
    try {
      const double fs_hz = io::sampleRateFromTime(tw);
      tw = {};
      const bool long_record = x.size() > metrics::kSperlingBandAbove;
      const auto sp = metrics::amplitudeSpectrumUpTo(
          x, fs_hz, long_record ? kSpectrumLongUpTo : std::numeric_limits<double>::infinity());
      std::vector<double> weight(sp.freq.size()), wcum(sp.freq.size());
      double sum = 0.0;
      for (std::size_t i = 0; i < sp.freq.size(); ++i) {
        const double f = sp.freq[i], amp = sp.amplitude[i];
        weight[i] = metrics::sperlingWeightVertical(f);
        if (f >= 0.5 && f <= 40.0) sum += amp * amp * amp / f * weight[i];
        wcum[i] = sum > 0.0 ? 3.57 * std::pow(sum, 0.1) : 0.0;
      }
      const std::string path = data_prefix + "_spectrum.csv";
      writeColumns(path, {"freq", "amplitude", "sperling_weight", "W_cumulative"},
                   {sp.freq, sp.amplitude, weight, wcum});
      run["spectrum"] = path;
      if (long_record)
        run["notes"].push_back("spectrum: the bins up to " + fmt("%g", kSpectrumLongUpTo) +
                               " Hz only (a record of " + std::to_string(x.size()) + " rows)");
      // 1/6-octave band RMS of the bin amplitudes, a readable curve over the noisy bins.
      std::vector<double> fb, ab;
      for (std::size_t i = 0; i < sp.freq.size();) {
        const double hi = sp.freq[i] * std::pow(2.0, 1.0 / 6.0);
        double lf = 0.0, a2 = 0.0;
        std::size_t k = 0;
        for (; i < sp.freq.size() && sp.freq[i] < hi; ++i, ++k)
          lf += std::log(sp.freq[i]), a2 += sp.amplitude[i] * sp.amplitude[i];
        fb.push_back(std::exp(lf / static_cast<double>(k)));
        ab.push_back(std::sqrt(a2 / static_cast<double>(k)));
      }
      const std::string bpath = data_prefix + "_spectrum_bands.csv";
      writeColumns(bpath, {"freq", "amplitude_rms"}, {fb, ab});
      run["spectrum_bands"] = bpath;
      run["W_spectrum"] = sum > 0.0 ? 3.57 * std::pow(sum, 0.1) : 0.0;
      run["spectrum_signal"] = sig;
      run["spectrum_rows"] = x.size();
      run["sample_rate"] = fs_hz;
    } catch (const std::invalid_argument& e) {
      run["notes"].push_back(std::string("no spectrum: ") + e.what());
    }
  }
  return run;
}

}  // namespace

// ---------------------------------------------------------------- public functions

int runProcess(const std::vector<std::string>& argv, std::string* err_text) {
  return runChild(argv, [](const std::string& line) { std::printf("%s\n", line.c_str()); }, err_text);
}

Renderer findRenderer() {
  Renderer r;
  const char* probe = "import matplotlib, numpy";
  std::vector<std::pair<std::string, std::string>> tried;  // (candidate, why it failed)
  std::vector<std::string> candidates;
  const char* env = std::getenv("MAGLEV_PYTHON");
  const bool explicit_choice = env && *env;
  if (explicit_choice) {
    candidates.push_back(env);
  } else {
    candidates = {"/usr/bin/python3", "python3"};
  }
  for (const auto& c : candidates) {
    if (c.find('/') != std::string::npos && access(c.c_str(), X_OK) != 0) {
      tried.emplace_back(c, "not found");
      continue;
    }
    std::string err;
    const int st = runChild({c, "-c", probe}, nullptr, &err);
    if (st == 0) {
      r.python = c;
      break;
    }
    std::string why = st == 127 && err.find("cannot execute") != std::string::npos ? "not found"
                                                                                   : lastLine(err);
    if (why.empty()) why = "exit status " + std::to_string(st);
    std::string shown = c;
    if (c.find('/') == std::string::npos) {
      const std::string full = onPath(c);
      shown = "python3 on PATH" + (full.empty() ? std::string() : " (" + full + ")");
    }
    if (explicit_choice) shown = "MAGLEV_PYTHON=" + c;
    tried.emplace_back(shown, why);
  }
  if (r.python.empty()) {
    std::string msg = "figures need Python 3 with matplotlib and numpy, and none was found:";
    for (const auto& [c, why] : tried) msg += "\n  " + c + ": " + why;
    msg += "\nInstall them with `make deps` or `sudo apt-get install python3-matplotlib python3-numpy`";
    msg += explicit_choice ? ", or unset MAGLEV_PYTHON / point it at a Python 3 that has them."
                           : ", or set MAGLEV_PYTHON to a Python 3 that has them.";
    msg += " (The simulation itself does not need Python.)";
    throw PlotSetupError(msg);
  }
  std::vector<std::string> scripts;
  if (const char* s = std::getenv("MAGLEV_PLOT_SCRIPT"); s && *s) scripts.push_back(s);
  scripts.push_back(std::string(MAGLEV_SOURCE_DIR) + "/scripts/maglev_plot.py");
  scripts.push_back("scripts/maglev_plot.py");
  for (const auto& s : scripts)
    if (fs::is_regular_file(s)) {
      r.script = s;
      return r;
    }
  std::string msg = "the plot script scripts/maglev_plot.py was not found (looked at";
  for (std::size_t i = 0; i < scripts.size(); ++i) msg += (i ? ", " : " ") + scripts[i];
  msg += "); set MAGLEV_PLOT_SCRIPT to its path";
  throw PlotSetupError(msg);
}

Scenario scenarioFromJson(const json& scenario) {
  Scenario sc = scenarioFromToml(tomlTable(scenario), "metrics.json");
  return sc;
}

std::string describeCase(const Scenario& sc) {
  std::string track = sc.track.curve.type == "vertical"
                          ? "vertical curve (R = " + fmt("%g", sc.track.curve.radius) + " m, " +
                                fmt("%.3g", 100.0 * sc.track.curve.transition_length / sc.track.curve.radius) +
                                " % grade)"
                          : "straight track";
  const auto& ir = sc.track.irregularity;
  std::string irr;
  if (ir.type == "sine")
    irr = fmt("%g", ir.amplitude * 1e3) + " mm / " + fmt("%g", ir.wavelength) + " m sine";
  else if (ir.type == "random")
    irr = "random irregularity (German low PSD, " + fmt("%g", ir.amplitude * 1e3) + " mm peak)";
  else
    irr = "no irregularity";
  return track + ", " + irr + ", " + fmt("%g", sc.track.speed) + " m/s (" +
         fmt("%g", sc.track.speed * 3.6) + " km/h), " +
         (sc.sim.plant == "vehicle" ? "vehicle" : "single point") + ", " + sc.force.model;
}

std::string caseStem(const std::string& run_dir) {
  const std::string s = folderName(run_dir);
  for (const std::string suffix : {"_pidsat", "_robustpi"})
    if (s.size() > suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0)
      return s.substr(0, s.size() - suffix.size());
  return s;
}

json prepareRunSet(const std::vector<std::string>& run_dirs, const std::string& name,
                   const std::string& data_dir) {
  if (run_dirs.empty()) throw PlotInputError("no run folder given");
  try {
    fs::create_directories(data_dir);
  } catch (const fs::filesystem_error& e) {
    throw PlotSetupError("cannot create " + data_dir + ": " + e.code().message());
  }
  json runs = json::array();
  for (std::size_t k = 0; k < run_dirs.size(); ++k)
    runs.push_back(prepareRun(run_dirs[k], data_dir + "/" + name + "_run" + std::to_string(k + 1)));
  // Labels: the controller, plus what tells the runs apart where that alone is ambiguous: a
  // sweep run's parameter values (its sweep_run.json, docs/sweeps.md), else the folder name.
  for (std::size_t k = 0; k < runs.size(); ++k) {
    auto& r = runs[k];
    int same = 0;
    for (const auto& o : runs) same += o["controller"] == r["controller"];
    std::string what = r["name"].get<std::string>();
    if (const fs::path info = fs::path(run_dirs[k]) / "sweep_run.json"; fs::exists(info)) {
      try {
        what = json::parse(io::readRegularFile(info.string())).at("label").get<std::string>();
      } catch (const std::exception&) {
        // not a sweep run's file (or not a regular one): keep the folder name
      }
    }
    r["label"] = same > 1 ? r["controller"].get<std::string>() + " (" + what + ")" : r["controller"].get<std::string>();
  }
  bool one_case = true;
  for (const auto& r : runs) one_case = one_case && r["case"] == runs[0]["case"];
  std::string description = one_case ? runs[0]["case"].get<std::string>()
                                     : std::to_string(runs.size()) + " runs of different cases (see the legends)";
  return {{"kind", "runs"}, {"name", name}, {"description", description}, {"runs", runs}};
}

namespace {
/// The header line of dir/results.csv. Throws PlotInputError.
std::string resultsHeader(const std::string& dir) {
  try {
    const std::string text = io::readRegularFile((fs::path(dir) / "results.csv").string());
    return text.substr(0, text.find('\n'));
  } catch (const io::InputError& e) {
    throw PlotInputError(e.what());
  }
}
bool headerHas(const std::string& header, const std::string& c) {
  std::stringstream ss(header);
  for (std::string cell; std::getline(ss, cell, ',');)
    if (cell == c || cell == "\"" + c + "\"") return true;
  return false;
}
}  // namespace

bool isGuidewaySpeedSweep(const std::string& dir) {
  if (!isSweepDir(dir)) return false;
  const std::string header = resultsHeader(dir);
  return headerHas(header, "daf") && headerHas(header, "track.speed");
}

json prepareSpeedSweepFigures(const std::string& dir, const std::string& name, const Scenario& sc) {
  const fs::path results = fs::path(dir) / "results.csv";
  const std::string header = resultsHeader(dir);
  auto has = [&](const std::string& c) { return headerHas(header, c); };
  if (!has("daf"))
    throw PlotInputError(dir + ": results.csv has no guideway columns (daf, max_midspan_mm): not a sweep on "
                         "the elastic guideway (docs/guideway.md)");
  if (!has("track.speed")) throw PlotInputError(dir + ": results.csv has no track.speed column: not a speed sweep");
  // Where the bogie-passing frequency v / d (and its half and third) and the coil-passing
  // frequency v / p meet the girder's first frequency.
  const auto m = guideway::spanModelOf(sc.guideway);
  const double f1 = m.frequencyHz(1), d = sc.vehicle.bogie_spacing, p = sc.vehicle.coil_pitch;
  json markers = json::array();
  for (int k = 1; k <= 3; ++k)
    markers.push_back({{"speed_kmh", 3.6 * d * f1 / k},
                       {"label", k == 1 ? "v/d = f_1" : "v/d = f_1/" + std::to_string(k)},
                       {"color", "#2ca02c"}});
  markers.push_back({{"speed_kmh", 3.6 * p * f1}, {"label", "v/p = f_1"}, {"color", "#9467bd"}});
  return {{"kind", "speed_sweep"}, {"name", name}, {"results", results.string()}, {"speed_column", "track.speed"},
          {"group_columns", [&] {
             json g = json::array();
             for (const char* c : {"controller.type", "guideway.type"})
               if (has(c)) g.push_back(c);
             return g;
           }()},
          {"markers", markers},
          {"description", "f_1 = " + fmt("%.3f", f1) + " Hz (unloaded girder), bogie spacing d = " + fmt("%g", d) +
                              " m, coil pitch p = " + fmt("%g", p) + " m; span " + fmt("%g", m.length) + " m"}};
}

json prepareModelFigures(const Scenario& sc, const std::string& data_dir) {
  try {
    fs::create_directories(data_dir);
  } catch (const fs::filesystem_error& e) {
    throw PlotSetupError("cannot create " + data_dir + ": " + e.code().message());
  }
  json job = {{"kind", "model"}, {"name", "model"}};

  // Force against current at several gaps, for each force model (paper Fig. 2).
  const double phi = magnet::eddyFactorLead(sc.track.speed, sc.eddy.time_constant, sc.eddy.coil_length);
  const std::vector<double> gaps = {0.006, 0.008, 0.010, 0.012, 0.016, 0.020};
  const double i_top = 1.2 * sc.force.fit_current_max;
  std::vector<double> current;
  for (int i = 0; i <= 480; ++i) current.push_back(i_top * i / 480.0);
  json models = json::array();
  for (const std::string model : {"classic", "saturation", "saturation+eddy"}) {
    ForceParams fp = sc.force;
    fp.model = model;
    const magnet::LevitationForce law(fp);
    const double ph = law.usesEddy() ? phi : 1.0;
    std::vector<std::vector<double>> cols = {current};
    std::vector<std::string> header = {"current"};
    json peaks = json::array();
    for (double g : gaps) {
      std::vector<double> f;
      for (double c : current) f.push_back(law.force(g, c, ph));
      cols.push_back(f);
      header.push_back("force_gap_" + fmt("%g", g * 1e3) + "mm");
      const double ip = law.peakCurrent(g);
      peaks.push_back(std::isfinite(ip) ? json({{"current", ip}, {"force", law.force(g, ip, ph)}}) : json(nullptr));
    }
    std::string file_model = model;
    std::replace(file_model.begin(), file_model.end(), '+', '_');
    const std::string path = data_dir + "/model_force_" + file_model + ".csv";
    writeColumns(path, header, cols);
    models.push_back({{"model", model}, {"file", path}, {"phi", ph}, {"peaks", peaks}, {"columns", header}});
  }
  double load = 0.0;
  std::string load_what;
  if (sc.sim.plant == "vehicle") {
    load = (sc.vehicle.body_mass + 10.0 * sc.vehicle.module_mass) * sc.sim.gravity / 40.0;
    load_what = "vehicle";
  } else {
    load = sc.single_point.mass * sc.sim.gravity / 2.0;
    load_what = "single point";
  }
  job["force"] = {{"models", models},
                  {"gaps_mm", [&] {
                     json g = json::array();
                     for (double x : gaps) g.push_back(x * 1e3);
                     return g;
                   }()},
                  {"target_gap_mm", sc.sim.target_gap * 1e3},
                  {"fit_current_max", sc.force.fit_current_max},
                  {"fit_gap_min_mm", sc.force.fit_gap_min * 1e3},
                  {"fit_gap_max_mm", sc.force.fit_gap_max * 1e3},
                  {"current_max", sc.controller.current_max},
                  {"static_load", load},
                  {"static_load_of", load_what},
                  {"phi_speed", sc.track.speed}};

  // Eddy factor of the leading coil against speed, for the scenario's tau and two others.
  {
    std::vector<double> speed;
    for (int i = 0; i <= 300; ++i) speed.push_back(0.5 * i);
    const std::vector<double> taus = {0.5 * sc.eddy.time_constant, sc.eddy.time_constant,
                                      2.0 * sc.eddy.time_constant};
    std::vector<std::vector<double>> cols = {speed};
    std::vector<std::string> header = {"speed"};
    for (double tau : taus) {
      std::vector<double> phis;
      for (double s : speed) phis.push_back(magnet::eddyFactorLead(s, tau, sc.eddy.coil_length));
      cols.push_back(phis);
      header.push_back("phi_tau_" + fmt("%g", tau * 1e3) + "ms");
    }
    const std::string path = data_dir + "/model_eddy_factor.csv";
    writeColumns(path, header, cols);
    json marks = json::array();
    for (double s : {25.0, 40.0})
      marks.push_back({{"speed", s}, {"phi", magnet::eddyFactorLead(s, sc.eddy.time_constant, sc.eddy.coil_length)}});
    job["eddy"] = {{"file", path},
                   {"columns", header},
                   {"tau_ms", sc.eddy.time_constant * 1e3},
                   {"coil_length", sc.eddy.coil_length},
                   {"marks", marks}};
  }

  // A random profile and its PSD estimate against the target PSD (paper Fig. 5).
  {
    const auto& ir = sc.track.irregularity;
    track::RandomProfileSpec spec;
    spec.A_v = ir.psd_av, spec.Omega_c = ir.psd_omega_c, spec.Omega_r = ir.psd_omega_r;
    spec.lambda_min = ir.wavelength_min, spec.lambda_max = ir.wavelength_max;
    spec.bands = static_cast<int>(ir.bands), spec.seed = static_cast<std::uint64_t>(ir.seed);
    spec.grid = ir.grid, spec.peak = ir.amplitude;
    // 2^k samples (a fast FFT) covering at least 10 longest wavelengths.
    std::size_t n = 1;
    while (static_cast<double>(n) * spec.grid < 10.0 * spec.lambda_max) n *= 2;
    const double length = static_cast<double>(n - 1) * spec.grid;
    const auto prof = track::synthesizeRandomProfile(spec, 0.0, length);
    track::RandomProfileSpec raw = spec;
    raw.peak = 0.0;
    const auto unscaled = track::synthesizeRandomProfile(raw, 0.0, length);
    double max_raw = 0.0;
    for (double z : unscaled.z) max_raw = std::max(max_raw, std::abs(z));
    const double scale = spec.peak > 0.0 && max_raw > 0.0 ? spec.peak / max_raw : 1.0;
    n = std::min(n, prof.z.size());
    // Profile (every 5th node: 5 cm, enough for 1-m wavelengths).
    std::vector<double> s_out, z_out;
    for (std::size_t i = 0; i < n; i += 5) s_out.push_back(prof.s0 + static_cast<double>(i) * prof.ds), z_out.push_back(prof.z[i]);
    const std::string ppath = data_dir + "/model_random_profile.csv";
    writeColumns(ppath, {"s", "z"}, {s_out, z_out});
    // PSD estimate: Hann window, one FFT (metrics::amplitudeSpectrum), one-sided in Omega:
    // S(Omega_i) = A_i^2 N / (2 fs mean(w^2)) / (2 pi), fs = 1/ds [1/m], Omega_i = 2 pi f_i.
    std::vector<double> zw(n);
    double w2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double w = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n)));
      zw[i] = prof.z[i] * w;
      w2 += w * w;
    }
    w2 /= static_cast<double>(n);
    const double fs = 1.0 / prof.ds;
    const auto sp = metrics::amplitudeSpectrum(zw, fs);
    std::vector<double> omega, s_est, s_target, s_scaled;
    for (std::size_t i = 0; i < sp.freq.size(); ++i) {
      const double om = 2.0 * std::numbers::pi * sp.freq[i];
      if (om > 4.0 * 2.0 * std::numbers::pi / spec.lambda_min) break;
      omega.push_back(om);
      s_est.push_back(sp.amplitude[i] * sp.amplitude[i] * static_cast<double>(n) / (2.0 * fs * w2) /
                      (2.0 * std::numbers::pi));
      const double target = track::germanLowPsd(om, spec.A_v, spec.Omega_c, spec.Omega_r);
      s_target.push_back(target);
      s_scaled.push_back(target * scale * scale);
    }
    // Band averages over 1/12-octave bands for a readable curve.
    std::vector<double> om_avg, s_avg;
    const double ratio = std::pow(2.0, 1.0 / 12.0);
    std::size_t i = 0;
    while (i < omega.size()) {
      const double hi = omega[i] * ratio;
      double so = 0.0, ss = 0.0;
      std::size_t k = 0;
      for (; i < omega.size() && omega[i] < hi; ++i, ++k) so += omega[i], ss += s_est[i];
      om_avg.push_back(so / static_cast<double>(k)), s_avg.push_back(ss / static_cast<double>(k));
    }
    const std::string spath = data_dir + "/model_random_psd.csv";
    writeColumns(spath, {"omega", "psd_estimate", "psd_target", "psd_target_scaled"},
                 {omega, s_est, s_target, s_scaled});
    const std::string apath = data_dir + "/model_random_psd_bands.csv";
    writeColumns(apath, {"omega", "psd_estimate"}, {om_avg, s_avg});
    job["random"] = {{"profile", ppath},
                     {"psd", spath},
                     {"psd_bands", apath},
                     {"length", length},
                     {"peak_mm", spec.peak * 1e3},
                     {"scale", scale},
                     {"seed", spec.seed},
                     {"bands", spec.bands},
                     {"omega_min", 2.0 * std::numbers::pi / spec.lambda_max},
                     {"omega_max", 2.0 * std::numbers::pi / spec.lambda_min},
                     {"A_v", spec.A_v},
                     {"Omega_c", spec.Omega_c},
                     {"Omega_r", spec.Omega_r},
                     {"speed", sc.track.speed}};
  }
  // The levitation chain (issue 17, docs/model.md 9-11), from the scenario's Part II keys (the
  // actuator and sensors taken as "coil" and "real" whatever the scenario's types).
  {
    Scenario coil = sc;
    coil.actuator.type = "coil";
    const auto circuit = actuator::circuitOf(coil);
    const auto pi = actuator::designLoop(coil, 2);
    Scenario p_loop = coil;
    p_loop.actuator.current_loop = "p";
    if (!(p_loop.actuator.loop_kp > 0.0)) p_loop.actuator.loop_kp = 100.0;
    const auto p = actuator::designLoop(p_loop, 2);
    std::vector<double> gap_mm, l_coil, l_unit;
    for (int i = 0; i <= 230; ++i) {
      const double g = 0.002 + 1e-4 * i;
      gap_mm.push_back(g * 1e3), l_coil.push_back(circuit.coilInductance(g)), l_unit.push_back(2.0 * circuit.coilInductance(g));
    }
    const std::string lpath = data_dir + "/model_coil_inductance.csv";
    writeColumns(lpath, {"gap_mm", "L_coil", "L_unit"}, {gap_mm, l_coil, l_unit});
    // A 1-A current-command step at the target gap, magnet held: I+ = a I + b U exactly over a
    // period, the loop as simulated (deviations from a settled point: the chopper's limit is
    // not reached by 1 A).
    auto step = [&](const actuator::LoopDesign& d) {
      const double a = std::exp(-circuit.resistance * d.period / d.inductance), b = (1.0 - a) / circuit.resistance;
      std::vector<double> out;
      double i = 0.0, z = 0.0;
      for (int n = 0; n <= 80; ++n) {
        out.push_back(i);
        const double e = 1.0 - i;
        const double u = d.kp * e + d.ki * z;
        z += e * d.period;
        i = a * i + b * u;
      }
      return out;
    };
    std::vector<double> t_ms, cont;
    const double wc = 2.0 * std::numbers::pi * coil.actuator.loop_bandwidth;
    for (int n = 0; n <= 80; ++n) {
      t_ms.push_back(n * pi.period * 1e3);
      cont.push_back(1.0 - std::exp(-wc * n * pi.period));
    }
    const std::string spath = data_dir + "/model_current_loop.csv";
    writeColumns(spath, {"t_ms", "pi", "p", "continuous"}, {t_ms, step(pi), step(p), cont});
    job["coil"] = {{"inductance", lpath}, {"step", spath}, {"target_gap_mm", sc.sim.target_gap * 1e3},
                   {"L_unit_target", pi.inductance}, {"kp", pi.kp}, {"ki", pi.ki}, {"tau_ms", pi.time_constant * 1e3},
                   {"pole", pi.pole}, {"p_kp", p.kp}, {"p_gain", p.static_gain}, {"p_tau_ms", p.time_constant * 1e3},
                   {"bandwidth", coil.actuator.loop_bandwidth}, {"leakage", circuit.leakage},
                   {"dc_voltage", circuit.dc_voltage}};
  }
  {
    // The rate estimators' frequency responses: the rate the controller sees over the true rate
    // j w G for a gap G e^{j w t} (and its acceleration -w^2 G), through the real gap sensor's
    // filter and delay and the accelerometer's filter (noise aside).
    Scenario real = sc;
    real.sensor.type = "real";
    const auto d = sensor::designSensors(real);
    using C = std::complex<double>;
    std::vector<double> freq, dmag, dph, omag, oph;
    for (int i = 0; i <= 240; ++i) {
      const double f = std::pow(10.0, -1.0 + 4.7 * i / 240.0);  // 0.1 Hz .. 5 kHz (Nyquist at T_s = 0.1 ms)
      const double w = 2.0 * std::numbers::pi * f, ts = d.period;
      const C zi = std::exp(C(0.0, -w * ts));  // z^-1
      auto lp = [&](bool on, double a) { return on ? C(1.0 - a) / (1.0 - a * zi) : C(1.0); };
      const C gm = std::pow(zi, d.gap_delay) * lp(d.gap_filter, d.gap_a);  // measured gap / G
      const C am = lp(d.accel_filter, d.accel_a) * C(-w * w);           // measured accel / G
      const C truth(0.0, w);
      const C diff = (1.0 - zi) / ts * lp(d.rate_filter, d.rate_a) * gm / truth;
      // x = Phi x z^-1 + Gamma u: x = (I - Phi z^-1)^-1 Gamma u, u = (gm, am).
      const C m00 = 1.0 - d.phi[0][0] * zi, m01 = -d.phi[0][1] * zi, m10 = -d.phi[1][0] * zi, m11 = 1.0 - d.phi[1][1] * zi;
      const C u0 = d.gamma[0][0] * gm + d.gamma[0][1] * am, u1 = d.gamma[1][0] * gm + d.gamma[1][1] * am;
      const C obs = (m00 * u1 - m10 * u0) / (m00 * m11 - m01 * m10) / truth;
      freq.push_back(f);
      dmag.push_back(std::abs(diff)), dph.push_back(std::arg(diff) * 180.0 / std::numbers::pi);
      omag.push_back(std::abs(obs)), oph.push_back(std::arg(obs) * 180.0 / std::numbers::pi);
    }
    const std::string rpath = data_dir + "/model_rate_estimators.csv";
    writeColumns(rpath, {"f", "difference_mag", "difference_phase_deg", "observer_mag", "observer_phase_deg"},
                 {freq, dmag, dph, omag, oph});
    job["sensors"] = {{"file", rpath}, {"rate_cutoff", real.sensor.rate_cutoff},
                      {"observer_bandwidth", real.sensor.observer_bandwidth},
                      {"observer_damping", real.sensor.observer_damping}, {"gap_delay", d.gap_delay},
                      {"gap_cutoff", real.sensor.gap_cutoff}, {"accel_cutoff", real.sensor.accel_cutoff},
                      {"period", d.period}};
  }
  {
    // The load time functions' shapes (amplitude 1 from t_0 = 1 s, duration 1 s, period 1 s).
    std::vector<std::vector<double>> cols(5);
    std::vector<load::TimeFunction> fns;
    for (const char* type : {"step", "ramp", "sine", "gust"}) {
      TimeFunctionParams tf;
      tf.type = type, tf.amplitude = 1.0, tf.time = 1.0, tf.duration = 1.0, tf.period = 1.0;
      fns.emplace_back(tf, "load.force");
    }
    for (int i = 0; i <= 400; ++i) {
      const double t = 0.01 * i;
      cols[0].push_back(t);
      for (std::size_t k = 0; k < fns.size(); ++k) cols[k + 1].push_back(fns[k].at(t));
    }
    const std::string fpath = data_dir + "/model_load_functions.csv";
    writeColumns(fpath, {"t", "step", "ramp", "sine", "gust"}, cols);
    job["loads"] = {{"file", fpath}};
  }

  return job;
}

bool isDesignFolder(const std::string& dir) { return fs::is_regular_file(fs::path(dir) / "linear_job.json"); }

json prepareLinearFigures(const std::string& design_dir) {
  const fs::path dir(design_dir);
  json job;
  try {
    job = json::parse(slurp(dir / "linear_job.json"));
  } catch (const std::exception& e) {
    throw PlotInputError(design_dir + ": linear_job.json is not valid JSON: " + e.what());
  }
  auto at = [&](json& v) {
    if (v.is_string()) v = (dir / v.get<std::string>()).string();
  };
  for (const char* k : {"poles_discrete", "poles_continuous", "track_wave"})
    if (job.contains(k)) at(job[k]);
  for (auto& l : job["loops"]) at(l["file"]);
  for (const char* k : {"poles_discrete", "poles_continuous"})
    if (!job.contains(k) || !fs::is_regular_file(job[k].get<std::string>()))
      throw PlotInputError(design_dir + ": " + k + " table missing (not a `maglev design --out` folder?)");
  return job;
}

std::vector<Figure> renderFigures(const Renderer& r, const std::vector<json>& jobs,
                                  const RenderOptions& opt) {
  try {
    fs::create_directories(opt.out_dir);
  } catch (const fs::filesystem_error& e) {
    throw PlotSetupError("cannot create " + opt.out_dir + ": " + e.code().message());
  }
  const std::string manifest = opt.out_dir + "/manifest.json";
  const json spec = {{"out", opt.out_dir}, {"format", opt.format}, {"manifest", manifest},
                     {"jobs", jobs}, {"processes", std::max(1, opt.jobs)}};
  const std::string spec_path = opt.out_dir + "/data/plot_spec.json";
  try {
    fs::create_directories(opt.out_dir + "/data");
    io::writeFileAtomic(spec_path, spec.dump(1) + "\n");
  } catch (const std::exception& e) {
    throw PlotSetupError("cannot write " + spec_path + ": " + e.what());
  }
  std::error_code ec;
  fs::remove(manifest, ec);
  const int st = runChild({r.python, r.script, spec_path}, [&](const std::string& line) {
    // "figure K/N FILE" progress lines; anything else is passed through.
    int k = 0, n = 0;
    char file[1024] = {0};
    if (std::sscanf(line.c_str(), "figure %d/%d %1023s", &k, &n, file) == 3) {
      if (opt.progress) opt.progress(k, n, file);
    } else if (!line.empty()) {
      std::fprintf(stderr, "%s\n", line.c_str());
    }
  }, nullptr);
  if (st != 0)
    throw PlotSetupError(r.script + " (run by " + r.python + ") failed with status " + std::to_string(st) +
                         "; its messages are above; the data it was given is in " + opt.out_dir + "/data");
  json m;
  try {
    m = json::parse(slurp(manifest));
  } catch (const json::exception& e) {
    throw PlotSetupError(manifest + ": not written or not valid JSON: " + e.what());
  }
  std::vector<Figure> out;
  for (const auto& f : m["figures"])
    out.push_back({f.value("file", ""), f.value("set", ""), f.value("kind", ""), f.value("title", ""),
                   f.value("caption", "")});
  return out;
}

bool isSweepDir(const std::string& dir) {
  return fs::is_regular_file(fs::path(dir) / "sweep.json") && fs::is_regular_file(fs::path(dir) / "results.csv");
}

json prepareSweepFigures(const std::string& sweep_dir, const std::string& metric, const std::string& x,
                         const std::string& series) {
  try {
    // results.csv checked against the size and digest its sweep.json records (as summarize).
    const sweep::Table t = sweep::readResultsDir(sweep_dir);
    std::string name = folderName(sweep_dir);
    try {
      name = json::parse(io::readRegularFile((fs::path(sweep_dir) / "sweep.json").string())).value("name", name);
    } catch (const std::exception& e) {
      throw PlotInputError(sweep_dir + "/sweep.json: " + e.what());
    }
    // The varied keys: the columns between index, id, status, error and the first metric.
    std::vector<std::string> axes;
    const auto& metrics = sweep::metricColumns();
    for (std::size_t c = 4; c < t.header.size(); ++c) {
      if (std::find(metrics.begin(), metrics.end(), t.header[c]) != metrics.end()) break;
      axes.push_back(t.header[c]);
    }
    if (axes.empty() && x.empty()) throw PlotInputError(sweep_dir + ": the sweep varies no key: nothing to plot against");
    const std::string xk = x.empty() ? axes.front() : t.header[sweep::resultColumn(t, x, "--x")];
    std::string sk = series;
    if (sk.empty()) {
      for (const auto& a : axes)
        if (a != xk) {
          sk = a;
          break;
        }
    } else if (sk == "-") {
      sk.clear();
    } else {
      sk = t.header[sweep::resultColumn(t, sk, "--series")];
    }
    const std::string mk = t.header[sweep::resultColumn(t, metric, "--metric")];
    const sweep::Pivot p = sweep::pivot(t, sk.empty() ? xk : sk, sk.empty() ? std::string() : xk, mk);
    // Lines: one per series value (the pivot's rows), x along the columns; without a series,
    // the pivot is over x alone (its rows) with one column.
    json lines = json::array();
    bool averaged = false;
    auto add_line = [&](const json& value, const std::vector<std::string>& xs,
                        const std::vector<std::optional<double>>& ys, const std::vector<std::optional<double>>& sd,
                        const std::vector<std::int64_t>& n) {
      json l = {{"value", value}, {"x", json::array()}, {"y", json::array()}, {"std", json::array()}, {"n", json::array()}};
      for (std::size_t i = 0; i < xs.size(); ++i) {
        if (!ys[i]) continue;
        l["x"].push_back(sweep::cellValue(xs[i]));
        l["y"].push_back(*ys[i]);
        l["std"].push_back(*sd[i]);
        l["n"].push_back(n[i]);
        averaged = averaged || n[i] > 1;
      }
      lines.push_back(l);
    };
    if (sk.empty()) {
      std::vector<std::optional<double>> ys, sd;
      std::vector<std::int64_t> n;
      for (std::size_t i = 0; i < p.rows.size(); ++i) ys.push_back(p.mean[i][0]), sd.push_back(p.sd[i][0]), n.push_back(p.n[i][0]);
      add_line(nullptr, p.rows, ys, sd, n);
    } else {
      for (std::size_t i = 0; i < p.rows.size(); ++i) add_line(sweep::cellValue(p.rows[i]), p.cols, p.mean[i], p.sd[i], p.n[i]);
    }
    json job = {{"kind", "sweep"}, {"name", name}, {"metric", mk}, {"x", xk},
                {"series", sk.empty() ? json(nullptr) : json(sk)}, {"lines", lines}, {"averaged", averaged},
                {"description", std::to_string(t.rows.size()) + " runs of the sweep in " + sweep_dir +
                                    (averaged ? "; each point the mean over the runs that share its values" : "")},
                {"heatmap", nullptr}};
    if (!sk.empty()) {
      const json pj = sweep::pivotJson(p);
      job["heatmap"] = {{"row_key", sk}, {"col_key", xk}, {"rows", pj["rows"]}, {"cols", pj["cols"]}, {"cells", pj["mean"]}};
    }
    return job;
  } catch (const sweep::SweepError& e) {
    throw PlotInputError(sweep_dir + ": " + e.what());
  }
}

}  // namespace maglev::report
