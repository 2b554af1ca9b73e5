#include "maglev/cli/commands.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>
#include <filesystem>
#include <iostream>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/cli/process.h"
#include "maglev/control/design.h"
#include "maglev/io/config.h"
#include "maglev/io/csv_reader.h"
#include "maglev/io/files.h"
#include "maglev/io/series_writer.h"
#include "maglev/metrics/run_metrics.h"
#include "maglev/metrics/sperling.h"
#include "maglev/report/progress.h"
#include "maglev/sim/run.h"

namespace maglev::cli {

namespace {

/// A stop signal while a command reads its input.

int statusExit(const sim::RunResult& r) {
  if (r.status == sim::RunStatus::diverged) return kExitDiverged;
  if (r.status == sim::RunStatus::interrupted) return kExitInterrupted;
  if (r.report["metrics"]["contacts"].get<long long>() > 0) return kExitRunFailed;
  return kExitOk;
}

std::string fmt(double v, int prec = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

/// A metric of the report: "n/a" when it is null (metrics.json writes no NaN or Inf, see
/// metrics.not_finite), instead of an exception that would turn a finished run into status 1.
std::string fmt(const nlohmann::json& v, int prec) {
  return v.is_number() ? fmt(v.get<double>(), prec) : std::string("n/a");
}

void printSummary(const Scenario& sc, const sim::RunResult& r, const std::string& out) {
  const auto& m = r.report["metrics"];
  const double steps = r.report["run"]["steps"].get<double>();
  std::printf("%s: %s, %s, %.3g s simulated (%.0f steps) in %.3f s wall (%.0fx real time)\n",
              sc.name.c_str(), sc.sim.plant.c_str(), sc.controller.type.c_str(),
              r.report["run"]["t_end"].get<double>(), steps, r.wall_time,
              r.report["run"]["t_end"].get<double>() / std::max(r.wall_time, 1e-9));
  std::printf("  status %s%s\n", sim::statusName(r.status),
              r.report["failure"].get<bool>() ? " (FAILED: see events)" : "");
  std::printf("  window t >= %s s: max|e| front %s mm, rear %s mm; e_RMS front %s mm, rear %s mm\n",
              fmt(sc.sim.metrics_from, 2).c_str(), fmt(m["max_e_front_mm"], 4).c_str(),
              fmt(m["max_e_rear_mm"], 4).c_str(),
              fmt(m["e_rms_front_mm"], 4).c_str(),
              fmt(m["e_rms_rear_mm"], 4).c_str());
  std::printf("  a_m,RMS %s m/s^2; W(%s) %s %s\n", fmt(m["a_m_rms"], 4).c_str(),
              m["W_signal"].get<std::string>().c_str(),
              m["W"].is_null() ? "n/a" : fmt(m["W"], 3).c_str(),
              m["W_rating"].is_null() ? "" : ("(" + m["W_rating"].get<std::string>() + ")").c_str());
  const auto& fu = m["units"][m["front_unit"].get<std::string>()];
  std::printf("  current (%s): peak %s A, RMS %s A, at a limit %s s; contacts in window %lld (total %lld)\n",
              m["front_unit"].get<std::string>().c_str(), fmt(fu["peak_current"], 2).c_str(),
              fmt(fu["rms_current"], 2).c_str(),
              fmt(fu["time_at_limit"], 4).c_str(), m["contacts"].get<long long>(),
              m["contacts_total"].get<long long>());
  std::string ev;
  for (auto it = r.report["events"]["counts"].begin(); it != r.report["events"]["counts"].end(); ++it)
    if (it->get<long long>() > 0) ev += " " + it.key() + " " + std::to_string(it->get<long long>());
  std::printf("  event episodes:%s\n", ev.empty() ? " none" : ev.c_str());
  if (!out.empty())
    std::printf("  wrote %s/%s (%zu columns), %s/metrics.json\n", out.c_str(),
                io::seriesFileName(sc.output.format).c_str(), r.columns.size(), out.c_str());
}

}  // namespace

int cmdRun(const RunArgs& a, const std::atomic<bool>* stop) {
  Scenario sc;
  std::string out = a.out;
  try {
    sc = loadScenario(a.scenario, a.sets);
    sim::resolveColumns(sc);
    if (out.empty()) out = "out/" + std::filesystem::path(a.scenario).stem().string();
    const std::vector<std::string> outputs = {out + "/timeseries.csv", out + "/timeseries.h5",
                                               out + "/metrics.json"};
    io::refuseOutputAsInput(a.scenario, outputs);
    for (const std::string& f : inputFiles(sc)) io::refuseOutputAsInput(f, outputs);  // load tables
  } catch (const io::InputError& e) {
    std::fprintf(stderr, "maglev run: %s\n", e.what());
    return kExitBadInput;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "maglev run: %s\n", e.what());
    return kExitBadInput;
  } catch (const sim::ColumnError& e) {
    std::fprintf(stderr, "maglev run: %s\n", keyError(a.scenario, a.sets, "output.columns", e.detail).what());
    return kExitBadInput;
  }
  try {
    sim::RunOptions opt;
    opt.out_dir = out;
    opt.stop = stop;
    // Progress on a terminal for runs long enough to wait for (quiet in CI and pipes).
    std::atomic<double> sim_time{0.0};
    std::atomic<bool> finished{false};
    opt.progress = &sim_time;
    std::thread progress_thread;
    if (!a.quiet && sc.sim.duration / sc.sim.dt > 2.0e5) {
      progress_thread = std::thread([&] {
        report::StatusLine line(true);
        while (!finished.load()) {
          std::this_thread::sleep_for(std::chrono::milliseconds(250));
          char b[96];
          std::snprintf(b, sizeof b, "  %s: t = %.2f of %.2f s (%.0f %%)", sc.name.c_str(), sim_time.load(),
                        sc.sim.duration, 100.0 * sim_time.load() / sc.sim.duration);
          line.show(b);
        }
      });
    }
    const auto r = [&] {
      struct Join {
        std::atomic<bool>& done;
        std::thread& th;
        ~Join() {
          done.store(true);
          if (th.joinable()) th.join();
        }
      } join{finished, progress_thread};
      return sim::runScenario(sc, opt);
    }();
    if (!a.quiet) printSummary(sc, r, out);
    if (r.status == sim::RunStatus::interrupted)
      std::fprintf(stderr, "maglev run: interrupted at t = %g s%s; complete files written up to then\n",
                   r.report["run"]["t_end"].get<double>(), stoppedBy().c_str());
    if (r.status == sim::RunStatus::diverged)
      std::fprintf(stderr, "maglev run: the run diverged at t = %g s (non-finite state); results up to then written\n",
                   r.report["run"]["t_end"].get<double>());
    return statusExit(r);
  } catch (const sim::SetupInterrupted& e) {
    std::fprintf(stderr, "maglev run: %s%s\n", e.what(), stoppedBy().c_str());
    return kExitInterrupted;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "maglev run: %s: %s\n", a.scenario.c_str(), e.what());
    return kExitBadInput;
  } catch (const io::IoError& e) {
    std::fprintf(stderr, "maglev run: error: %s\n", e.what());
    return kExitError;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev run: error: %s\n", e.what());
    return kExitError;
  }
}

ColumnWindow readColumnWindow(const std::string& file, const std::string& column, std::optional<double> from,
                              std::optional<double> to) {
  io::checkSeriesBesideMetrics(file);  // a run's series must be the one its metrics.json records
  // Streamed: only the two columns are kept (16 bytes per row, whatever the file's width).
  ColumnWindow w;
  std::size_t t_col = 0, x_col = 0;
  io::streamSeries(
      file,
      [&](const std::vector<std::string>& names) {
        t_col = io::columnIndex(names, "t");  // throws, listing the columns, when there is none
        x_col = io::columnIndex(names, column);
      },
      [&](std::span<const double> row) {
        if (stopFlag()->load(std::memory_order_relaxed)) throw Stopped();
        const double t = row[t_col];
        if ((from && t < *from - 1e-12) || (to && t > *to + 1e-12)) return;
        w.t.push_back(t);
        w.x.push_back(row[x_col]);
      });
  if (w.t.size() < 4) throw io::InputError(file, "fewer than 4 rows in the chosen window");
  w.fs = io::sampleRateFromTime(w.t);
  return w;
}

int cmdSperling(const SperlingArgs& a) {
  try {
    const ColumnWindow cw = readColumnWindow(a.file, a.column, a.from, a.to);
    const double fs = cw.fs;
    const std::size_t rows = cw.t.size();
    const auto method = a.method == "segmented" ? metrics::SperlingMethod::segmented
                                                : metrics::SperlingMethod::single_fft;
    double w = 0.0;
    try {
      w = metrics::sperlingIndex(cw.x, fs, method);
    } catch (const metrics::SperlingUndefined& e) {
      // Not a number, and not 0 ("excellent"): null with the reason, status 2.
      if (a.json)
        std::cout << nlohmann::json{{"file", a.file}, {"column", a.column}, {"W", nullptr},
                                    {"rating", nullptr}, {"W_not_computed", e.what()},
                                    {"rows", rows}, {"sample_rate", fs}, {"method", a.method}}
                         .dump()
                  << "\n";
      std::fprintf(stderr, "maglev sperling: %s: W cannot be computed: %s\n", a.file.c_str(), e.what());
      return kExitBadInput;
    }
    if (a.json) {
      std::cout << nlohmann::json{{"file", a.file}, {"column", a.column}, {"W", w},
                                  {"rating", metrics::sperlingRating(w)}, {"rows", rows},
                                  {"sample_rate", fs}, {"method", a.method}}
                       .dump()
                << "\n";
    } else {
      std::printf("W = %.4f (%s) for column %s of %s: %zu rows at %g Hz, t = %g..%g s, %s\n", w,
                  metrics::sperlingRating(w), a.column.c_str(), a.file.c_str(), rows, fs,
                  cw.t.front(), cw.t.back(), a.method.c_str());
    }
    return kExitOk;
  } catch (const Stopped&) {
    std::fprintf(stderr, "maglev sperling: interrupted%s while reading %s; nothing computed\n",
                 stoppedBy().c_str(), a.file.c_str());
    return kExitInterrupted;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev sperling: %s\n", e.what());
    return kExitBadInput;
  }
}

int cmdKeys(const KeysArgs& a) {
  if (a.toml) {
    std::cout << scenarioToToml(Scenario{});
  } else if (a.markdown) {
    std::cout << keysMarkdown();
  } else {
    for (const auto& k : allKeys()) std::cout << k << "\n";
    for (const auto& k : faultKeys()) std::cout << k << "\n";
  }
  return kExitOk;
}

int printDesign(const Scenario& sc);

int cmdDesign(const DesignArgs& a) {
  Scenario sc;
  try {
    sc = loadScenario(a.scenario, a.sets);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "maglev design: %s\n", e.what());
    return kExitBadInput;
  }
  try {
    return printDesign(sc);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev design: %s: %s\n", a.scenario.c_str(), e.what());
    return kExitBadInput;
  }
}

int printDesign(const Scenario& sc) {
  const auto scan = control::scanBeta1(sc, 20.0, 400.0, 39);
  std::printf("RobustPI design rule for %s (%s, kp = %g, integral_ratio = %g, v = %g m/s)\n",
              sc.name.c_str(), sc.sim.plant.c_str(), sc.controller.robustpi.kp,
              sc.controller.robustpi.integral_ratio, sc.track.speed);
  std::printf("  %8s  %12s  %12s\n", "beta1", "min damping", "max Re(p)");
  for (const auto& d : scan) std::printf("  %8.1f  %12.4f  %12.3f\n", d.beta1, d.min_damping, d.max_real);
  std::printf("design rule (argmax of min damping): beta1 = %g 1/s\n", control::designBeta1(sc));
  return kExitOk;
}

}  // namespace maglev::cli
