#pragma once
/// The time-series file of a run in the format `output.format` names: timeseries.csv
/// (io::CsvWriter) or timeseries.h5 (io::H5Writer), behind one interface (rows streamed,
/// temporary name, rename on commit).

#include <memory>
#include <string>
#include <vector>

namespace maglev::io {

class SeriesWriter {
 public:
  virtual ~SeriesWriter() = default;
  /// One row of `n` values (n = the number of columns).
  virtual void row(const double* values, std::size_t n) = 0;
  /// Completes the file and renames it onto its final path.
  virtual void commit() = 0;
  /// The final path.
  virtual const std::string& path() const = 0;
};

/// "timeseries.csv" for "csv", "timeseries.h5" for "hdf5".
std::string seriesFileName(const std::string& format);

/// Opens DIR/seriesFileName(format) for these columns (units from io::columnUnit).
std::unique_ptr<SeriesWriter> openSeriesWriter(const std::string& format, const std::string& dir,
                                               const std::vector<std::string>& columns);

}  // namespace maglev::io
