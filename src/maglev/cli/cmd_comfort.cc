/// `maglev comfort FILE --column NAME` (SPEC 13; docs/cli.md): ISO 2631 / EN 12299 comfort
/// figures of one acceleration column of a CSV file (or a timeseries.h5), read as `maglev
/// sperling` reads its file (cli::readColumnWindow).

#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "maglev/cli/commands.h"
#include "maglev/cli/process.h"
#include "maglev/metrics/comfort.h"
#include "maglev/metrics/run_metrics.h"
#include "maglev/metrics/sperling.h"

namespace maglev::cli {

namespace {

struct ComfortArgs {
  std::string file, column;
  std::optional<double> from, to;
  bool json = false;
};

std::string num(const nlohmann::json& v, const char* f) {
  if (!v.is_number()) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, f, v.get<double>());
  return b;
}

int doComfort(const ComfortArgs& a) {
  try {
    // Read as `maglev sperling` reads its file (the same window, checks and pair check).
    const ColumnWindow cw = readColumnWindow(a.file, a.column, a.from, a.to);
    const std::span<const double> rec(cw.x);
    const double fs = cw.fs;
    const std::size_t rows = cw.t.size();
    nlohmann::json j = metrics::comfortPointJson(rec, fs);
    // Sperling's W beside them; null with the reason when no bin lies in its band (issue 16),
    // which leaves the comfort figures valid.
    std::optional<double> w;
    std::string w_why;
    try {
      w = metrics::sperlingIndex(rec, fs);
    } catch (const metrics::SperlingUndefined& e) {
      w_why = e.what();
    }
    if (a.json) {
      j["file"] = a.file;
      j["column"] = a.column;
      j["rows"] = rows;
      j["sample_rate"] = fs;
      j["W"] = w ? nlohmann::json(*w) : nlohmann::json(nullptr);
      if (!w) j["W_not_computed"] = w_why;
      std::cout << j.dump() << "\n";
      return kExitOk;
    }
    std::printf("comfort of column %s of %s: %zu rows at %g Hz, t = %g..%g s\n", a.column.c_str(),
                a.file.c_str(), rows, fs, cw.t.front(), cw.t.back());
    std::printf("  %-22s %12s %12s\n", "", "Wk (ISO 2631-1)", "Wb (EN 12299)");
    std::printf("  %-22s %15s %13s\n", "a_w [m/s^2]", num(j["a_wk"], "%.4f").c_str(), num(j["a_wb"], "%.4f").c_str());
    std::printf("  %-22s %15s %13s\n", "MTVV (1 s) [m/s^2]", num(j["mtvv_wk"], "%.4f").c_str(),
                num(j["mtvv_wb"], "%.4f").c_str());
    std::printf("  %-22s %15s %13s\n", "VDV [m/s^1.75]", num(j["vdv_wk"], "%.4f").c_str(), num(j["vdv_wb"], "%.4f").c_str());
    std::printf("  %-22s %15s %13s\n", "crest factor", num(j["crest_wk"], "%.2f").c_str(), num(j["crest_wb"], "%.2f").c_str());
    if (j["n_z"].is_number())
      std::printf("  N_z = 6 a_Wb,95 = %.3f (%s; %lld whole 5-s block%s): the vertical part of EN 12299's N_MV only\n",
                  j["n_z"].get<double>(), j["n_z_rating"].get<std::string>().c_str(),
                  j["n_z_blocks"].get<long long>(), j["n_z_blocks"].get<long long>() == 1 ? "" : "s");
    else
      std::printf("  N_z: n/a (no whole 5-s block)\n");
    if (w)
      std::printf("  Sperling W = %.4f (%s)\n", *w, metrics::sperlingRating(*w));
    else
      std::printf("  Sperling W: n/a (%s)\n", w_why.c_str());
    return kExitOk;
  } catch (const Stopped&) {
    std::fprintf(stderr, "maglev comfort: interrupted%s while reading %s; nothing computed\n",
                 stoppedBy().c_str(), a.file.c_str());
    return kExitInterrupted;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev comfort: %s\n", e.what());
    return kExitBadInput;
  }
}

}  // namespace

void addComfortCommand(CLI::App& app, CommandRegistry& reg) {
  auto ca = std::make_shared<ComfortArgs>();
  auto* c = app.add_subcommand(
      "comfort", "ISO 2631 / EN 12299 ride comfort (Wk, Wb: a_w, MTVV, VDV, crest, N_z) of one CSV column");
  c->add_option("file", ca->file, "CSV file with a header row and a t column")->required();
  c->add_option("--column", ca->column, "Column of acceleration [m/s^2]")->required();
  c->add_option("--from", ca->from, "Use rows with t >= FROM [s]");
  c->add_option("--to", ca->to, "Use rows with t <= TO [s]");
  c->add_flag("--json", ca->json, "Print a JSON object instead of text");
  reg.add(c, [ca] { return doComfort(*ca); });
}

}  // namespace maglev::cli
