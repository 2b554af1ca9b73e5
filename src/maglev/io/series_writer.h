#pragma once
/// The time-series file of a run in the format `output.format` names: timeseries.csv
/// (io::CsvWriter) or timeseries.h5 (io::H5Writer), behind one interface; both write a
/// PendingFile (io/files.h) that the run commits together with metrics.json. And the reading
/// side: a series file streamed whatever its format, and the check that a series file is the
/// partner its metrics.json records (run.timeseries: file, bytes, digest).

#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "maglev/io/csv_reader.h"
#include "maglev/io/files.h"

namespace maglev::io {

class SeriesWriter {
 public:
  virtual ~SeriesWriter() = default;
  /// One row of `n` values (n = the number of columns). Throws IoError.
  virtual void row(const double* values, std::size_t n) = 0;
  /// Completes the file under its temporary name (its digest is then final). Throws IoError.
  virtual void finish() = 0;
  /// The pending file, for io::commitTogether (after finish()).
  virtual PendingFile& file() = 0;
  /// The final path.
  virtual const std::string& path() const = 0;
};

/// "timeseries.csv" for "csv", "timeseries.h5" for "hdf5".
std::string seriesFileName(const std::string& format);

/// Opens DIR/seriesFileName(format) for these columns (units from io::columnUnit).
std::unique_ptr<SeriesWriter> openSeriesWriter(const std::string& format, const std::string& dir,
                                               const std::vector<std::string>& columns);

/// metrics.json's record of its series partner: {"file": NAME, "bytes": N, "digest": HEX}.
nlohmann::json seriesRecord(const std::string& file_name, const Digest& d);

/// Streams a time-series file by its extension: ".h5" through H5Reader (rows rebuilt from the
/// column datasets a block at a time), anything else as CSV through streamCsv. Memory: one block.
/// Throws InputError (HDF5) or CsvError (CSV), or what a callback throws.
void streamSeries(const std::string& path, const CsvHeaderFn& on_header, const CsvRowFn& on_row);

/// The header of a series file (and, for timeseries.h5, its units; empty for CSV).
std::vector<std::string> seriesHeader(const std::string& path, std::vector<std::string>* units = nullptr);

/// A run folder's pair as its metrics.json describes it.
struct RunPair {
  std::string dir, metrics_path;
  nlohmann::json report;  ///< metrics.json, parsed
  std::string series;     ///< DIR/<the recorded series file> (or the one found, see openRunPair)
  bool recorded = false;  ///< metrics.json records the series' size and digest (and they matched)
};

/// Reads DIR/metrics.json (a regular file, valid JSON) and finds its series partner: the file
/// run.timeseries.file names, checked against the recorded size and digest (a mismatch is
/// InputError "DIR: timeseries.h5 does not belong to metrics.json ..."); for a metrics.json
/// without that record (written before it existed), the file of its scenario's output.format,
/// else timeseries.csv, else timeseries.h5. Throws InputError for a missing folder, file or
/// partner.
RunPair openRunPair(const std::string& dir);

/// For readers given one file (`maglev sperling`, `maglev comfort`): when `path` is the series
/// partner that a metrics.json beside it records by name, checks its size and digest (InputError
/// on a mismatch) and returns true; false when there is no such record (any other CSV).
bool checkSeriesBesideMetrics(const std::string& path);

}  // namespace maglev::io
