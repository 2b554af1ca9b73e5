/// `maglev comfort FILE --column NAME` (SPEC 13; docs/cli.md): ISO 2631 / EN 12299 comfort
/// figures of one acceleration column of a CSV file. `maglev sperling` stays as it was.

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
#include "maglev/io/csv_reader.h"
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
    // Streamed as `maglev sperling` is: only t and the column are kept.
    std::vector<double> t_rows, x_rows;
    std::size_t t_col = 0, x_col = 0;
    io::streamCsv(
        a.file,
        [&](const std::vector<std::string>& names) {
          t_col = io::columnIndex(names, "t");
          x_col = io::columnIndex(names, a.column);
        },
        [&](std::span<const double> row) {
          t_rows.push_back(row[t_col]);
          x_rows.push_back(row[x_col]);
        });
    const std::span<const double> t(t_rows), x(x_rows);
    std::size_t i0 = 0, i1 = t.size();
    while (a.from && i0 < t.size() && t[i0] < *a.from - 1e-12) ++i0;
    while (a.to && i1 > i0 && t[i1 - 1] > *a.to + 1e-12) --i1;
    if (i1 - i0 < 4) {
      std::fprintf(stderr, "maglev comfort: %s: fewer than 4 rows in the chosen window\n", a.file.c_str());
      return kExitBadInput;
    }
    const double fs = io::sampleRateFromTime(t.subspan(i0, i1 - i0));
    const auto rec = x.subspan(i0, i1 - i0);
    nlohmann::json j = metrics::comfortPointJson(rec, fs);
    const double w = metrics::sperlingIndex(rec, fs);
    if (a.json) {
      j["file"] = a.file;
      j["column"] = a.column;
      j["rows"] = i1 - i0;
      j["sample_rate"] = fs;
      j["W"] = w;
      std::cout << j.dump() << "\n";
      return kExitOk;
    }
    std::printf("comfort of column %s of %s: %zu rows at %g Hz, t = %g..%g s\n", a.column.c_str(),
                a.file.c_str(), i1 - i0, fs, t[i0], t[i1 - 1]);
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
    std::printf("  Sperling W = %.4f (%s)\n", w, metrics::sperlingRating(w));
    return kExitOk;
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
