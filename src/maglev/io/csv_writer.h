#pragma once
/// Streaming CSV writer and atomic file writes: output goes to a temporary name in the target's
/// folder and is renamed over the target only when complete, so a reader never sees half a file.

#include <cstdio>
#include <string>
#include <vector>

namespace maglev::io {

/// Writes `content` to `path` through a temporary file and rename (throws on failure).
void writeFileAtomic(const std::string& path, const std::string& content);

/// Appends the shortest decimal text that reads back to exactly `v` (round-trip exact).
void appendNumber(std::string& out, double v);

class CsvWriter {
 public:
  /// Opens `path`.tmp.<pid> and writes the header row.
  CsvWriter(std::string path, const std::vector<std::string>& header);
  ~CsvWriter();
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;
  /// One row of `n` values (n must equal the header's size).
  void row(const double* values, std::size_t n);
  /// Flushes, closes and renames onto the final path.
  void commit();
  /// Removes the temporary file (also done by the destructor unless committed).
  void abandon();
  const std::string& path() const { return path_; }
  std::size_t rows() const { return rows_; }

 private:
  void flushBuffer();
  std::string path_, tmp_;
  std::FILE* file_ = nullptr;
  std::string buf_;
  std::size_t columns_ = 0, rows_ = 0;
  bool done_ = false;
};

}  // namespace maglev::io

namespace maglev::io {
/// The temporary name that CsvWriter and writeFileAtomic write `path` to before the rename;
/// the other writers of result files (H5Writer) use it too.
std::string temporaryPath(const std::string& path);
}  // namespace maglev::io
