/// `maglev export RUN_DIR --to mat|hdf5|csv` (docs/cli.md, docs/formats.md 2.6-2.7): the run's
/// time series in another format, streamed (memory one block of rows, whatever the run's length).

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "maglev/cli/commands.h"
#include "maglev/io/csv_reader.h"
#include "maglev/io/csv_writer.h"
#include "maglev/io/h5_writer.h"
#include "maglev/io/mat_writer.h"

namespace maglev::cli {

namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  std::string dir, to, out;
  bool quiet = false;
};

/// Bad input (exit 2), as opposed to an I/O error while writing (exit 1).
struct ExportInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The run's time-series file: the format its metrics.json names, else whichever exists.
std::string sourceOf(const std::string& dir) {
  const fs::path d(dir);
  if (!fs::is_directory(d)) throw ExportInputError(dir + ": no such run folder");
  std::string format;
  if (std::ifstream in(d / "metrics.json"); in) {
    try {
      const auto j = nlohmann::json::parse(in);
      format = j.at("scenario").at("output").value("format", "csv");
    } catch (const std::exception&) {
      format.clear();  // an older or foreign metrics.json: fall back to what exists
    }
  }
  const fs::path csv = d / "timeseries.csv", h5 = d / "timeseries.h5";
  if (format == "hdf5" && fs::exists(h5)) return h5.string();
  if (format == "csv" && fs::exists(csv)) return csv.string();
  if (fs::exists(csv)) return csv.string();
  if (fs::exists(h5)) return h5.string();
  throw ExportInputError(dir + ": no timeseries.csv or timeseries.h5 (not a run folder)");
}

template <class Writer>
std::size_t copyRows(const std::string& src, Writer& w, std::size_t& columns) {
  if (fs::path(src).extension() == ".h5") {
    std::unique_ptr<io::H5Reader> r;
    try {
      r = std::make_unique<io::H5Reader>(src);
    } catch (const std::exception& e) {
      throw ExportInputError(e.what());
    }
    columns = r->columns().size();
    constexpr std::size_t kBlock = 8192;
    std::vector<double> block(columns * kBlock), row(columns);
    for (std::size_t start = 0; start < r->rows(); start += kBlock) {
      const std::size_t n = std::min(kBlock, r->rows() - start);
      for (std::size_t c = 0; c < columns; ++c) r->read(c, start, n, &block[c * kBlock]);
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t c = 0; c < columns; ++c) row[c] = block[c * kBlock + i];
        w.row(row.data(), columns);
      }
    }
    return r->rows();
  }
  std::size_t rows = 0;
  try {
    io::streamCsv(
        src, [&](const std::vector<std::string>& h) { columns = h.size(); },
        [&](std::span<const double> v) {
          w.row(v.data(), v.size());
          ++rows;
        });
  } catch (const io::CsvError& e) {
    throw ExportInputError(e.what());
  }
  return rows;
}

std::vector<std::string> headerOf(const std::string& src, std::vector<std::string>& units) {
  if (fs::path(src).extension() == ".h5") {
    try {
      const io::H5Reader r(src);
      units = r.units();
      return r.columns();
    } catch (const std::exception& e) {
      throw ExportInputError(e.what());
    }
  }
  std::vector<std::string> header;
  struct Stop {};
  try {
    io::streamCsv(
        src, [&](const std::vector<std::string>& h) {
          header = h;
          throw Stop{};
        },
        [](std::span<const double>) {});
  } catch (const Stop&) {
  } catch (const io::CsvError& e) {
    throw ExportInputError(e.what());
  }
  return header;  // units from io::columnUnit
}

template <class Writer>
std::size_t exportWith(const std::string& src, const std::string& out, std::size_t& columns) {
  std::vector<std::string> units;
  const auto header = headerOf(src, units);
  if (header.empty()) throw ExportInputError(src + ": no columns");
  Writer w(out, header, units);
  const std::size_t rows = copyRows(src, w, columns);
  w.commit();
  return rows;
}

/// CsvWriter has no units argument: a thin wrapper with the writers' constructor.
struct CsvOut {
  io::CsvWriter w;
  CsvOut(const std::string& path, const std::vector<std::string>& header, const std::vector<std::string>&)
      : w(path, header) {}
  void row(const double* v, std::size_t n) { w.row(v, n); }
  void commit() { w.commit(); }
};

int doExport(const ExportArgs& a) {
  std::string src, out;
  try {
    src = sourceOf(a.dir);
    const std::string ext = a.to == "mat" ? ".mat" : a.to == "hdf5" ? ".h5" : ".csv";
    if (fs::path(src).extension() == ext)
      throw ExportInputError(src + " is already " + a.to + "; nothing to export");
    out = a.out.empty() ? (fs::path(a.dir) / ("timeseries" + ext)).string() : a.out;
  } catch (const ExportInputError& e) {
    std::fprintf(stderr, "maglev export: %s\n", e.what());
    return kExitBadInput;
  }
  try {
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t columns = 0, rows = 0;
    if (a.to == "mat") rows = exportWith<io::MatWriter>(src, out, columns);
    else if (a.to == "hdf5") rows = exportWith<io::H5Writer>(src, out, columns);
    else rows = exportWith<CsvOut>(src, out, columns);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!a.quiet)
      std::printf("wrote %s (%zu columns, %zu rows, %.1f MB) from %s in %.2f s\n", out.c_str(), columns,
                  rows, static_cast<double>(fs::file_size(out)) / 1e6, src.c_str(), secs);
    return kExitOk;
  } catch (const ExportInputError& e) {
    std::fprintf(stderr, "maglev export: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "maglev export: error: %s\n", e.what());
    return kExitError;
  }
}

}  // namespace

void addExportCommand(CLI::App& app, CommandRegistry& reg) {
  auto ea = std::make_shared<ExportArgs>();
  auto* c = app.add_subcommand("export", "Write a run's time series as MATLAB .mat (7.3), HDF5 or CSV");
  c->add_option("run_dir", ea->dir, "Run folder (timeseries.csv or timeseries.h5, metrics.json)")->required();
  c->add_option("--to", ea->to, "mat | hdf5 | csv")->required()->check(CLI::IsMember({"mat", "hdf5", "csv"}));
  c->add_option("--out", ea->out, "Output file (default: RUN_DIR/timeseries.mat, .h5 or .csv)");
  c->add_flag("--quiet", ea->quiet, "Print nothing but errors");
  reg.add(c, [ea] { return doExport(*ea); });
}

}  // namespace maglev::cli
