#pragma once
/// Streaming CSV writer: rows go to a PendingFile (io/files.h: a temporary name of its own in the
/// target's folder, renamed over the target only when complete), so a reader never sees half a
/// file. (writeFileAtomic is in io/files.h.)

#include <string>
#include <vector>

#include "maglev/io/files.h"

namespace maglev::io {

/// Appends the shortest decimal text that reads back to exactly `v` (round-trip exact).
void appendNumber(std::string& out, double v);

class CsvWriter {
 public:
  /// Creates the temporary file of `path` (PendingFile) and writes the header row.
  CsvWriter(std::string path, const std::vector<std::string>& header);
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  /// One row of `n` values (n must equal the header's size). Throws IoError.
  void row(const double* values, std::size_t n);
  /// Writes what is buffered and closes the temporary file; the file is then committed alone
  /// (commit) or with others (io::commitTogether on file()). Throws IoError.
  void finish();
  /// finish(), then renames onto the final path.
  void commit();
  /// Removes the temporary file (also done by the destructor unless committed).
  void abandon() { file_.discard(); }
  const std::string& path() const { return file_.path(); }
  std::size_t rows() const { return rows_; }
  PendingFile& file() { return file_; }

 private:
  void flushBuffer();
  PendingFile file_;
  std::string buf_;
  std::size_t columns_ = 0, rows_ = 0;
};

}  // namespace maglev::io
