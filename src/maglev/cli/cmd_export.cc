/// `maglev export RUN_DIR --to mat|hdf5|csv` (docs/cli.md, docs/formats.md 2.6-2.7): the run's
/// time series in another format, streamed (memory one block of rows, whatever the run's length).
/// The source is the series file the run's metrics.json records, checked against its size and
/// digest (io::openRunPair); the output is written through a PendingFile of its own (io/files.h)
/// and may not be one of the inputs.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "maglev/cli/commands.h"
#include "maglev/io/csv_reader.h"
#include "maglev/io/csv_writer.h"
#include "maglev/io/files.h"
#include "maglev/io/h5_writer.h"
#include "maglev/io/mat_writer.h"
#include "maglev/io/series_writer.h"

namespace maglev::cli {

namespace {

namespace fs = std::filesystem;

struct ExportArgs {
  std::string dir, to, out;
  bool quiet = false;
};

/// Streams `src` (CSV or HDF5) into `w` (the writers' constructor: path, header, units).
template <class Writer>
std::size_t exportWith(const std::string& src, const std::string& out, std::size_t& columns) {
  std::vector<std::string> units;
  const auto header = io::seriesHeader(src, &units);
  if (header.empty()) throw io::InputError(src, "no columns");
  columns = header.size();
  Writer w(out, header, units);
  std::size_t rows = 0;
  io::streamSeries(
      src, [](const std::vector<std::string>&) {},
      [&](std::span<const double> v) {
        w.row(v.data(), v.size());
        ++rows;
      });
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
    // The run's series as its metrics.json records it, checked against its size and digest.
    const io::RunPair pair = io::openRunPair(a.dir);
    src = pair.series;
    const std::string ext = a.to == "mat" ? ".mat" : a.to == "hdf5" ? ".h5" : ".csv";
    if (fs::path(src).extension() == ext)
      throw io::InputError(src, "is already " + a.to + "; nothing to export");
    out = a.out.empty() ? (fs::path(a.dir) / ("timeseries" + ext)).string() : a.out;
    io::refuseOutputAsInput(src, {out});
    io::refuseOutputAsInput(pair.metrics_path, {out});
  } catch (const io::InputError& e) {
    std::fprintf(stderr, "maglev export: %s\n", e.what());
    return kExitBadInput;
  }
  try {
    io::checkOutputTargets({out});  // a folder named like the output: now, not after the copy
    const auto t0 = std::chrono::steady_clock::now();
    std::size_t columns = 0, rows = 0;
    if (a.to == "mat") rows = exportWith<io::MatWriter>(src, out, columns);
    else if (a.to == "hdf5") rows = exportWith<io::H5Writer>(src, out, columns);
    else rows = exportWith<CsvOut>(src, out, columns);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::error_code ec;
    const auto bytes = fs::file_size(out, ec);
    if (!a.quiet)
      std::printf("wrote %s (%zu columns, %zu rows, %.1f MB) from %s in %.2f s\n", out.c_str(), columns,
                  rows, static_cast<double>(ec ? 0 : bytes) / 1e6, src.c_str(), secs);
    return kExitOk;
  } catch (const io::InputError& e) {
    std::fprintf(stderr, "maglev export: %s\n", e.what());
    return kExitBadInput;
  } catch (const io::CsvError& e) {
    std::fprintf(stderr, "maglev export: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {  // a column name the .mat file reserves
    std::fprintf(stderr, "maglev export: %s: %s\n", src.c_str(), e.what());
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
