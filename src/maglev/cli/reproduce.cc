/// `maglev reproduce`: the paper's eight Table 4 cases, run in parallel, compared with the
/// paper's numbers, and the paper's claims checked on our numbers (SPEC 8).

#include <algorithm>
#include <chrono>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "maglev/cli/commands.h"
#include "maglev/metrics/table4.h"
#include "maglev/io/config.h"
#include "maglev/io/csv_writer.h"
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
      scs[i] = loadScenario(dir + "/" + cases[i].file + ".toml", a.sets);
      sim::resolveColumns(scs[i]);
    }
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "maglev reproduce: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "maglev reproduce: %s\n", e.what());
    return kExitBadInput;
  }
  fs::create_directories(a.out);
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const unsigned jobs = a.jobs > 0 ? static_cast<unsigned>(a.jobs) : hw;
  std::vector<sim::RunResult> results(cases.size());
  std::vector<std::string> errors(cases.size());
  std::atomic<std::size_t> next{0};
  std::mutex print_mu;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= cases.size()) return;
      try {
        sim::RunOptions opt;
        opt.out_dir = a.out + "/" + cases[i].file;
        opt.stop = stop;
        results[i] = sim::runScenario(scs[i], opt);
        if (!a.quiet) {
          std::lock_guard<std::mutex> lock(print_mu);
          std::fprintf(stderr, "  %-26s %s in %.2f s\n", cases[i].file.c_str(),
                       sim::statusName(results[i].status), results[i].wall_time);
        }
      } catch (const std::exception& e) {
        errors[i] = e.what();
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < std::min<unsigned>(jobs, static_cast<unsigned>(cases.size())); ++k)
    pool.emplace_back(worker);
  for (auto& th : pool) th.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  for (std::size_t i = 0; i < cases.size(); ++i)
    if (!errors[i].empty()) {
      std::fprintf(stderr, "maglev reproduce: %s: %s\n", cases[i].file.c_str(), errors[i].c_str());
      return kExitError;
    }
  bool interrupted = false, diverged = false;
  for (const auto& r : results) {
    interrupted = interrupted || r.status == sim::RunStatus::interrupted;
    diverged = diverged || r.status == sim::RunStatus::diverged;
  }
  if (interrupted) {
    std::fprintf(stderr, "maglev reproduce: interrupted; the case folders hold complete files up to then, no table written\n");
    return kExitInterrupted;
  }
  std::vector<nlohmann::json> reports;
  for (const auto& r : results) reports.push_back(r.report);
  const auto table = buildTable4(reports);
  io::writeFileAtomic(a.out + "/table4.json", table.dump(2) + "\n");
  const std::string md = table4Markdown(table, wall, jobs);
  io::writeFileAtomic(a.out + "/table4.md", md);
  if (!a.quiet) {
    std::cout << md;
    std::printf("\nwrote %s/table4.json, %s/table4.md and one folder per case (%.2f s wall, %u jobs)\n",
                a.out.c_str(), a.out.c_str(), wall, jobs);
  }
  if (diverged) return kExitDiverged;
  for (const auto& c : table["cases"])
    if (c["contacts"].get<long long>() > 0) return kExitRunFailed;
  return kExitOk;
}

}  // namespace maglev::cli
