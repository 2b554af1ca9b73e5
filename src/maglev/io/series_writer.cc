#include "maglev/io/series_writer.h"

#include <filesystem>
#include <stdexcept>

#include "maglev/io/csv_writer.h"
#include "maglev/io/h5_writer.h"

namespace maglev::io {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
template <class W>
class Adapter final : public SeriesWriter {
 public:
  Adapter(const std::string& path, const std::vector<std::string>& columns) : w_(path, columns) {}
  void row(const double* values, std::size_t n) override { w_.row(values, n); }
  void finish() override { w_.finish(); }
  PendingFile& file() override { return w_.file(); }
  const std::string& path() const override { return w_.path(); }

 private:
  W w_;
};

/// The record's mismatch, as plot and summarize word theirs.
[[noreturn]] void mismatch(const std::string& dir, const std::string& name) {
  throw InputError(dir, name + " does not belong to metrics.json (its size or digest differs from what "
                               "metrics.json records: two runs wrote the folder); run it again");
}

/// Checks `series` against the record `rec` ({"file", "bytes", "digest"}).
void checkRecord(const std::string& dir, const std::string& series, const json& rec) {
  const Digest d = fileDigest(series);  // InputError for a missing or irregular file
  if (!rec.is_object() || rec.value("digest", "") != d.hex() || rec.value("bytes", std::uint64_t{0}) != d.bytes())
    mismatch(dir, fs::path(series).filename().string());
}

/// run.timeseries of a report, or nullptr.
const json* recordOf(const json& report) {
  if (!report.is_object() || !report.contains("run") || !report["run"].is_object()) return nullptr;
  const json& run = report["run"];
  return run.contains("timeseries") ? &run["timeseries"] : nullptr;
}
}  // namespace

std::string seriesFileName(const std::string& format) {
  if (format == "csv") return "timeseries.csv";
  if (format == "hdf5") return "timeseries.h5";
  throw std::invalid_argument("unknown time-series format '" + format + "' (valid: csv, hdf5)");
}

std::unique_ptr<SeriesWriter> openSeriesWriter(const std::string& format, const std::string& dir,
                                               const std::vector<std::string>& columns) {
  const std::string path = dir + "/" + seriesFileName(format);
  if (format == "hdf5") return std::make_unique<Adapter<H5Writer>>(path, columns);
  return std::make_unique<Adapter<CsvWriter>>(path, columns);
}

json seriesRecord(const std::string& file_name, const Digest& d) {
  return {{"file", file_name}, {"bytes", d.bytes()}, {"digest", d.hex()}};
}

void streamSeries(const std::string& path, const CsvHeaderFn& on_header, const CsvRowFn& on_row) {
  if (fs::path(path).extension() != ".h5") {
    streamCsv(path, on_header, on_row);
    return;
  }
  const H5Reader r(path);
  const std::size_t columns = r.columns().size();
  on_header(r.columns());
  constexpr std::size_t kBlock = 8192;
  std::vector<double> block(columns * kBlock), row(columns);
  for (std::size_t start = 0; start < r.rows(); start += kBlock) {
    const std::size_t n = std::min(kBlock, r.rows() - start);
    for (std::size_t c = 0; c < columns; ++c) r.read(c, start, n, &block[c * kBlock]);
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t c = 0; c < columns; ++c) row[c] = block[c * kBlock + i];
      on_row(row);
    }
  }
}

std::vector<std::string> seriesHeader(const std::string& path, std::vector<std::string>* units) {
  if (fs::path(path).extension() == ".h5") {
    const H5Reader r(path);
    if (units) *units = r.units();
    return r.columns();
  }
  std::vector<std::string> header;
  struct Stop {};
  try {
    streamCsv(
        path,
        [&](const std::vector<std::string>& h) {
          header = h;
          throw Stop{};
        },
        [](std::span<const double>) {});
  } catch (const Stop&) {
  }
  if (units) units->clear();
  return header;
}

RunPair openRunPair(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir, "no such run folder");
  RunPair p;
  p.dir = dir;
  p.metrics_path = (fs::path(dir) / "metrics.json").string();
  if (!fs::exists(p.metrics_path, ec)) throw InputError(dir, "no metrics.json (not a `maglev run` output folder?)");
  const std::string text = readRegularFile(p.metrics_path);
  try {
    p.report = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(p.metrics_path, std::string("not valid JSON: ") + e.what());
  }
  if (!p.report.is_object() || !p.report.contains("scenario") || !p.report.contains("metrics"))
    throw InputError(p.metrics_path, "no \"scenario\" or \"metrics\" object (not a maglev metrics.json?)");
  if (const json* rec = recordOf(p.report)) {
    const std::string name = rec->is_object() ? rec->value("file", "timeseries.csv") : "timeseries.csv";
    if (name != "timeseries.csv" && name != "timeseries.h5")
      throw InputError(p.metrics_path, "run.timeseries.file is '" + name + "' (expected timeseries.csv or timeseries.h5)");
    p.series = (fs::path(dir) / name).string();
    if (!fs::exists(p.series, ec))
      throw InputError(dir, "no " + name + ", which metrics.json records as its time series (not a complete run folder)");
    checkRecord(dir, p.series, *rec);
    p.recorded = true;
    return p;
  }
  // No record (a metrics.json from before it was written): the format's file, else either.
  std::string format;
  try {
    format = p.report.at("scenario").at("output").value("format", "csv");
  } catch (const json::exception&) {
    format = "csv";
  }
  for (const std::string& name : {format == "hdf5" ? std::string("timeseries.h5") : std::string("timeseries.csv"),
                                  std::string("timeseries.csv"), std::string("timeseries.h5")})
    if (fs::exists(fs::path(dir) / name, ec)) {
      p.series = (fs::path(dir) / name).string();
      return p;
    }
  throw InputError(dir, "no timeseries.csv or timeseries.h5 (not a `maglev run` output folder?)");
}

bool checkSeriesBesideMetrics(const std::string& path) {
  const fs::path series(path);
  const fs::path metrics = series.parent_path().empty() ? fs::path("metrics.json") : series.parent_path() / "metrics.json";
  std::error_code ec;
  if (!fs::is_regular_file(metrics, ec)) return false;
  json report;
  try {
    report = json::parse(readRegularFile(metrics.string()));
  } catch (const std::exception&) {
    return false;  // not a maglev metrics.json: the file is an ordinary table
  }
  const json* rec = recordOf(report);
  if (!rec || !rec->is_object() || rec->value("file", "") != series.filename().string()) return false;
  checkRecord(series.parent_path().empty() ? std::string(".") : series.parent_path().string(), path, *rec);
  return true;
}

}  // namespace maglev::io
