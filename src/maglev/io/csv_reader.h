#pragma once
/// Strict reader for the numeric CSV files the simulator writes (time series, one column per
/// signal), used by `maglev sperling`, `maglev plot` and the tests.
///
/// Format: the first line that is not a comment is the header (comma-separated names, surrounding
/// spaces trimmed, non-empty, unique); every following line is a row of exactly as many fields,
/// each a finite decimal number parsed with std::from_chars (spaces around a field allowed, one
/// leading '+' allowed). Accepted: CRLF line ends, a UTF-8 byte-order mark, lines whose first
/// non-blank character is '#' (comments, anywhere), and blank lines at the end of the file.
/// Rejected with a CsvError "FILE:LINE: what": a missing or unreadable file, a file with no
/// header, a blank line followed by more rows, a wrong field count, an empty, non-numeric,
/// out-of-range or non-finite field. A header with no rows is a valid, empty table.

#include <cstddef>
#include <functional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace maglev::io {

/// Parse error "FILE:LINE: message" (LINE is 1-based; "FILE: message" when no line applies).
class CsvError : public std::runtime_error {
 public:
  CsvError(const std::string& path, std::size_t line, const std::string& message);
  const std::string& path() const { return path_; }
  /// 1-based line of the error, 0 for file-level errors (cannot open).
  std::size_t line() const { return line_; }

 private:
  std::string path_;
  std::size_t line_;
};

/// A numeric table read from CSV: header names and one column of values per name.
struct CsvTable {
  std::vector<std::string> header;            ///< column names, in file order
  std::vector<std::vector<double>> columns;   ///< columns[j][row], same order as header
};

/// Read a CSV file strictly (see the file comment); throws CsvError. Holds the table, not the
/// file's text (it reads through streamCsv).
CsvTable readCsv(const std::string& path);

/// Called once with the header's names, before any row.
using CsvHeaderFn = std::function<void(const std::vector<std::string>&)>;
/// Called once per data row with its values in header order (valid during the call only).
using CsvRowFn = std::function<void(std::span<const double>)>;

/// Block size of streamCsv: 1 MiB.
inline constexpr std::size_t kCsvBlockBytes = std::size_t{1} << 20;

/// Reads a CSV file strictly, exactly as readCsv (the same rules, errors and messages), without
/// holding it: the file is read `block_bytes` at a time and each row handed to `on_row` as it is
/// parsed, so memory is one block, the longest line that crosses a block (a file without line
/// ends is held whole) and what the callbacks keep. Throws CsvError (or what a
/// callback throws); the rows before an error have been handed on.
void streamCsv(const std::string& path, const CsvHeaderFn& on_header, const CsvRowFn& on_row,
               std::size_t block_bytes = kCsvBlockBytes);

/// streamCsv on text in memory, cut into pieces of `piece_bytes` (a piece may end inside a line,
/// as a file block does): the same rows and errors whatever the piece size. (parseCsv is this,
/// filling a table.)
void streamCsvText(std::string_view text, const std::string& name, std::size_t piece_bytes,
                   const CsvHeaderFn& on_header, const CsvRowFn& on_row);

/// Parse CSV text strictly, exactly as readCsv parses a file's bytes; `name` stands for the file
/// in messages ("NAME:LINE: what"). Throws CsvError. `piece_bytes` > 0 feeds the text through
/// streamCsvText in pieces of that size (the tests and the fuzz target: the same table or error
/// for every size); 0, the default, as one piece.
CsvTable parseCsv(std::string_view text, const std::string& name, std::size_t piece_bytes = 0);

/// The column named `name`; throws std::invalid_argument listing the available columns.
std::span<const double> column(const CsvTable& table, std::string_view name);

/// The index of `name` in a header; throws std::invalid_argument as column() does.
std::size_t columnIndex(const std::vector<std::string>& header, std::string_view name);

/// Sample rate 1/dt [Hz] of a time column, dt = (t_last - t_0)/(n - 1); throws
/// std::invalid_argument naming the data row (1-based, first row after the header = 1) where t is
/// not finite, not strictly increasing, or a step differs from dt by more than 1e-6 dt; also for
/// fewer than 2 samples.
double sampleRateFromTime(std::span<const double> t);

}  // namespace maglev::io
