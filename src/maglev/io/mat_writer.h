#pragma once
/// The time series as a MATLAB file (`maglev export RUN_DIR --to mat`; docs/formats.md 2.7):
/// MAT version 7.3 (HDF5-based, what MATLAB's `save -v7.3` writes; no 2 GiB limit per
/// variable), written with matio. One double column vector per time-series column, named as
/// the column, appended in blocks of rows and zlib-compressed; cell arrays `maglev_columns` and
/// `maglev_units` (column order and units) and the char array `maglev_version`. In MATLAB:
/// `load('timeseries.mat'); plot(t, gap)`.
///
/// The interface and life cycle of io::CsvWriter (io/files.h): a PendingFile's temporary file
/// of its own, handed to matio by its name; rows streamed (one block of kBlockRows per column
/// buffered); finish() completes it, commit() renames it onto the path. Errors are io::IoError
/// naming the file and, where HDF5 below matio has one, the system's reason.

#include <string>
#include <vector>

#include "maglev/io/files.h"

namespace maglev::io {

class MatWriter {
 public:
  static constexpr std::size_t kBlockRows = 8192;
  MatWriter(std::string path, const std::vector<std::string>& header,
            const std::vector<std::string>& units = {});
  ~MatWriter();
  MatWriter(const MatWriter&) = delete;
  MatWriter& operator=(const MatWriter&) = delete;
  void row(const double* values, std::size_t n);
  /// Writes the buffered rows and the index variables and closes the file.
  void finish();
  /// finish(), then renames onto the final path.
  void commit();
  void abandon();
  const std::string& path() const { return file_.path(); }
  std::size_t rows() const { return rows_; }
  PendingFile& file() { return file_; }

 private:
  void flushBuffer();
  PendingFile file_;
  std::string tmp_;  ///< file_'s temporary name, which matio writes
  void* mat_ = nullptr;  ///< mat_t*
  std::vector<std::string> header_, units_;
  std::vector<double> buf_;  ///< column-major, kBlockRows per column
  std::size_t rows_ = 0, buffered_ = 0;
  bool finished_ = false;
};

}  // namespace maglev::io
