/// `maglev reproduce`: the paper's eight Table 4 cases, run in parallel, compared with the
/// paper's numbers, and the paper's claims checked on our numbers (SPEC 8).

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "maglev/cli/commands.h"
#include "maglev/cli/process.h"
#include "maglev/metrics/table4.h"
#include "maglev/io/config.h"
#include "maglev/io/files.h"
#include "maglev/report/figures.h"
#include "maglev/report/progress.h"
#include "maglev/report/report.h"
#include "maglev/sim/run.h"

namespace maglev::cli {

namespace fs = std::filesystem;
using metrics::buildTable4;
using metrics::paperCases;
using metrics::table4Markdown;

std::string findPaperScenarios(const std::string& given) {
  if (!given.empty()) return given;
  for (const fs::path& p : {fs::path("scenarios/paper"), fs::path(MAGLEV_SOURCE_DIR) / "scenarios/paper"})
    if (fs::exists(p / "straight_sine_pidsat.toml")) return p.string();
  return "scenarios/paper";
}

int reproduceChecked(const ReproduceArgs& a, const std::atomic<bool>* stop);

namespace {

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// DIR/figures/ (one overlay set per case, PIDSAT beside RobustPI, and the model figures) and
/// DIR/report.html (`jobs` bounds the drawing processes; `threads` ran the cases). Returns
/// kExitOk, kExitError (figures could not be drawn: the page is still written, with a note) or
/// kExitInterrupted (no page).
int figuresAndReport(const ReproduceArgs& a, const std::vector<Scenario>& scs, const nlohmann::json& table,
                     double wall, unsigned jobs, unsigned threads, report::StatusLine& status,
                     const std::atomic<bool>* stop) {
  const auto& cases = paperCases();
  const std::string fig_dir = a.out + "/figures";
  const auto t0 = std::chrono::steady_clock::now();
  report::ReportInput in;
  in.table4 = table;
  for (const auto& c : cases) in.case_files.push_back(c.file);
  in.scenarios = scs;
  in.overrides = a.sets;
  in.figures_dir = fig_dir;
  in.wall_seconds = wall;
  in.jobs = threads;
  int rc = kExitOk;
  try {
    const report::Renderer renderer = report::findRenderer();
    std::vector<nlohmann::json> plot_jobs;
    std::size_t model_case = 0;
    for (std::size_t i = 0; i < cases.size(); ++i) {
      if (cases[i].file == "straight_random_robustpi") model_case = i;
      if (cases[i].controller != "PIDSAT") continue;
      std::vector<std::string> dirs = {a.out + "/" + cases[i].file};
      for (std::size_t j = 0; j < cases.size(); ++j)
        if (j != i && cases[j].case_name == cases[i].case_name) dirs.push_back(a.out + "/" + cases[j].file);
      plot_jobs.push_back(report::prepareRunSet(dirs, cases[i].case_name, fig_dir + "/data"));
    }
    plot_jobs.push_back(report::prepareModelFigures(scs[model_case], fig_dir + "/data"));
    report::RenderOptions opt;
    opt.out_dir = fig_dir;
    opt.jobs = static_cast<int>(jobs);  // --jobs also bounds the drawing processes
    opt.progress = [&](int k, int n, const std::string& file) {
      status.show("  figures " + std::to_string(k) + "/" + std::to_string(n) + ": " + file);
    };
    status.show("  figures: preparing the data");
    in.figures = report::renderFigures(renderer, plot_jobs, opt);
    status.clear();
    if (!a.quiet)
      status.print("  " + std::to_string(in.figures.size()) + " figures in " + fig_dir + " (" +
                   std::to_string(static_cast<int>(std::lround(secondsSince(t0)))) + " s)");
  } catch (const std::exception& e) {
    status.clear();
    if (stop && stop->load()) {
      std::fprintf(stderr, "maglev reproduce: interrupted while drawing the figures; no report.html written\n");
      return kExitInterrupted;
    }
    std::fprintf(stderr, "maglev reproduce: %s\nmaglev reproduce: report.html is written without figures "
                         "(--no-figures skips both)\n", e.what());
    in.figures.clear();
    in.figures_note = std::string("No figures: ") + e.what();
    rc = kExitError;
  }
  io::writeFileAtomic(a.out + "/report.html", report::reportHtml(in));
  return rc;
}

}  // namespace

int cmdReproduce(const ReproduceArgs& a, const std::atomic<bool>* stop) {
  try {
    return reproduceChecked(a, stop);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev reproduce: error: %s\n", e.what());
    return kExitError;
  }
}

int reproduceChecked(const ReproduceArgs& a, const std::atomic<bool>* stop) {
  const std::string dir = findPaperScenarios(a.scenarios);
  const auto& cases = paperCases();
  std::vector<Scenario> scs(cases.size());
  try {
    for (std::size_t i = 0; i < cases.size(); ++i) {
      const std::string file = dir + "/" + cases[i].file + ".toml";
      scs[i] = loadScenario(file, a.sets);
      try {
        sim::resolveColumns(scs[i]);
      } catch (const sim::ColumnError& e) {
        throw keyError(file, a.sets, "output.columns", e.detail);
      }
    }
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "maglev reproduce: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "maglev reproduce: %s\n", e.what());
    return kExitBadInput;
  }
  io::createFolder(a.out);
  {
    // An output that cannot be written (a directory named table4.json) fails now, not at the end.
    std::vector<std::string> targets = {a.out + "/table4.json", a.out + "/table4.md", a.out + "/report.html"};
    for (const auto& c : cases)
      for (const char* f : {"/timeseries.csv", "/metrics.json"}) targets.push_back(a.out + "/" + c.file + f);
    io::checkOutputTargets(targets);
  }
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned jobs = a.jobs > 0 ? static_cast<unsigned>(a.jobs) : hw;
  std::vector<sim::RunResult> results(cases.size());
  std::vector<std::string> errors(cases.size());
  std::vector<char> stopped_in_setup(cases.size(), 0);
  std::atomic<std::size_t> next{0};
  // Progress on a terminal: a status line with the cases done and those running.
  report::StatusLine status(!a.quiet);
  std::vector<std::atomic<int>> state(cases.size());  // 0 waiting, 1 running, 2 done
  std::vector<std::chrono::steady_clock::time_point> started(cases.size());
  std::mutex state_mu;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= cases.size()) return;
      {
        std::lock_guard<std::mutex> lock(state_mu);
        started[i] = std::chrono::steady_clock::now();
        state[i] = 1;
      }
      try {
        sim::RunOptions opt;
        opt.out_dir = a.out + "/" + cases[i].file;
        opt.stop = stop;
        results[i] = sim::runScenario(scs[i], opt);
        if (!a.quiet) {
          char line[160];
          std::snprintf(line, sizeof line, "  %-26s %s in %.2f s", cases[i].file.c_str(),
                        sim::statusName(results[i].status), results[i].wall_time);
          status.print(line);
        }
      } catch (const sim::SetupInterrupted&) {
        stopped_in_setup[i] = 1;  // stopped before its first step: no files, as interrupted
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
      state[i] = 2;
    }
  };
  const auto threads = std::min<unsigned>(jobs, static_cast<unsigned>(cases.size()));  // that run
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < threads; ++k) pool.emplace_back(worker);
  std::mutex done_mu;
  std::condition_variable done_cv;
  bool all_done = false;
  std::thread monitor;
  if (status.enabled())
    monitor = std::thread([&] {
      std::unique_lock<std::mutex> lock(done_mu);
      while (!done_cv.wait_for(lock, std::chrono::milliseconds(250), [&] { return all_done; })) {
        std::size_t done = 0;
        std::string running;
        {
          std::lock_guard<std::mutex> sl(state_mu);
          for (std::size_t i = 0; i < cases.size(); ++i) {
            done += state[i] == 2;
            if (state[i] == 1) {
              char b[80];
              std::snprintf(b, sizeof b, " %s %.0fs", cases[i].file.c_str(), secondsSince(started[i]));
              running += b;
            }
          }
        }
        char head[64];
        std::snprintf(head, sizeof head, "  [%zu/%zu done, %.0f s] running:", done, cases.size(), secondsSince(t0));
        status.show(head + running);
      }
    });
  for (auto& th : pool) th.join();
  if (monitor.joinable()) {
    {
      std::lock_guard<std::mutex> lock(done_mu);
      all_done = true;
    }
    done_cv.notify_all();
    monitor.join();
  }
  status.clear();
  const double wall = secondsSince(t0);

  for (std::size_t i = 0; i < cases.size(); ++i)
    if (!errors[i].empty()) {
      std::fprintf(stderr, "maglev reproduce: %s: %s\n", cases[i].file.c_str(), errors[i].c_str());
      return kExitError;
    }
  bool interrupted = std::find(stopped_in_setup.begin(), stopped_in_setup.end(), 1) != stopped_in_setup.end();
  bool diverged = false;
  for (const auto& r : results) {
    interrupted = interrupted || r.status == sim::RunStatus::interrupted;
    diverged = diverged || r.status == sim::RunStatus::diverged;
  }
  if (interrupted) {
    std::fprintf(stderr, "maglev reproduce: interrupted; the case folders hold complete files up to then, no table written%s\n",
                 stoppedBy().c_str());
    return kExitInterrupted;
  }
  std::vector<nlohmann::json> reports;
  for (const auto& r : results) reports.push_back(r.report);
  const auto table = buildTable4(reports);
  const std::string md = table4Markdown(table, wall, threads);
  {
    // The two tables are one result: written together, table4.json last (io/files.h).
    io::PendingFile md_file(a.out + "/table4.md"), json_file(a.out + "/table4.json");
    md_file.write(md);
    json_file.write(table.dump(2) + "\n");
    io::commitTogether({&md_file, &json_file});
  }
  const int fig_rc = a.no_figures ? kExitOk : figuresAndReport(a, scs, table, wall, jobs, threads, status, stop);
  if (!a.quiet) {
    std::cout << md;
    const std::string more = a.no_figures ? ""
                             : fig_rc == kExitOk ? ", " + a.out + "/report.html, " + a.out + "/figures/"
                                                 : ", " + a.out + "/report.html (without figures)";
    std::printf("\nwrote %s/table4.json, %s/table4.md%s and one folder per case (%.2f s wall, %u jobs)\n",
                a.out.c_str(), a.out.c_str(), more.c_str(), wall, threads);
  }
  if (fig_rc != kExitOk) return fig_rc;  // 1 (figures failed) and 4 come before 3 and 5
  if (diverged) return kExitDiverged;
  for (const auto& c : table["cases"])
    if (c["contacts"].get<long long>() > 0) return kExitRunFailed;
  return kExitOk;
}

}  // namespace maglev::cli
