#pragma once
/// The time series as HDF5 (`output.format = "hdf5"`, `maglev export --to hdf5`;
/// docs/formats.md 2.6): one 1-D float64 dataset per column at the file's root, named as the
/// CSV column, chunked (4096 rows), byte-shuffled and deflate-compressed, with its unit as the
/// string attribute `unit`; root attributes `columns` and `units` (the column order and units),
/// `rows`, `maglev_version`. Streamed: rows are buffered one chunk per column (32 KiB a column)
/// and appended, so memory does not grow with the run. No object timestamps, so the same run
/// gives the same bytes.
///
/// H5Writer has io::CsvWriter's interface and life cycle: it writes to the same temporary name
/// (io::temporaryPath) and renames onto the final path in commit(); abandon() or the destructor
/// removes the temporary file.

#include <cstdint>
#include <string>
#include <vector>

namespace maglev::io {

class H5Writer {
 public:
  static constexpr std::size_t kChunkRows = 4096;
  /// Creates the temporary file with one empty dataset per column; `units` is empty (every
  /// unit from io::columnUnit) or one per column.
  H5Writer(std::string path, const std::vector<std::string>& header,
           const std::vector<std::string>& units = {});
  ~H5Writer();
  H5Writer(const H5Writer&) = delete;
  H5Writer& operator=(const H5Writer&) = delete;
  /// One row of `n` values (n must equal the header's size).
  void row(const double* values, std::size_t n);
  /// Writes the buffered rows, closes and renames onto the final path.
  void commit();
  /// Removes the temporary file (also done by the destructor unless committed).
  void abandon();
  const std::string& path() const { return path_; }
  std::size_t rows() const { return rows_; }

 private:
  void flushBuffer();
  void close() noexcept;
  std::string path_, tmp_;
  std::int64_t file_ = -1;
  std::vector<std::int64_t> sets_;
  std::vector<double> buf_;  ///< column-major, kChunkRows per column
  std::size_t columns_ = 0, rows_ = 0, buffered_ = 0;
  bool done_ = false;
};

/// Reads a timeseries.h5 (as H5Writer writes it) in blocks of rows: memory O(block).
class H5Reader {
 public:
  /// Opens `path`; throws std::runtime_error naming it when it is not such a file.
  explicit H5Reader(const std::string& path);
  ~H5Reader();
  H5Reader(const H5Reader&) = delete;
  H5Reader& operator=(const H5Reader&) = delete;
  const std::vector<std::string>& columns() const { return names_; }  ///< file order
  const std::vector<std::string>& units() const { return units_; }
  std::size_t rows() const { return rows_; }
  /// Rows [start, start + count) of column `c` into out[0..count).
  void read(std::size_t c, std::size_t start, std::size_t count, double* out) const;

 private:
  std::string path_;
  std::int64_t file_ = -1;
  std::vector<std::int64_t> sets_;
  std::vector<std::string> names_, units_;
  std::size_t rows_ = 0;
};

}  // namespace maglev::io
