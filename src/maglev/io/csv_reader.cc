#include "maglev/io/csv_reader.h"

#include "maglev/io/files.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>
#include <unordered_set>

namespace maglev::io {
namespace {

std::string formatWhere(const std::string& path, std::size_t line) {
  return line == 0 ? path : path + ":" + std::to_string(line);
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t");
  return s.substr(first, last - first + 1);
}

/// Split on ',' into trimmed fields (an empty line gives one empty field).
void splitFields(std::string_view line, std::vector<std::string_view>& out) {
  out.clear();
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      out.push_back(trim(line.substr(start)));
      return;
    }
    out.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

std::string quoted(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string q = "'";
  q.append(s.substr(0, kMax));
  if (s.size() > kMax) q += "...";
  q += "'";
  return q;
}

/// The line-by-line core of every reader (the rules in csv_reader.h): header, comments, blank
/// lines, fields. Lines come without their '\n'; the first line may start with a BOM.
class CsvParser {
 public:
  CsvParser(const std::string& path, const CsvHeaderFn& on_header, const CsvRowFn& on_row)
      : path_(path), on_header_(on_header), on_row_(on_row) {}

  void line(std::string_view line) {
    ++line_no_;
    if (line_no_ == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);  // UTF-8 BOM
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);

    const std::string_view content = trim(line);
    if (!content.empty() && content.front() == '#') return;  // comment line
    if (content.empty()) {
      if (have_header_ && blank_line_ == 0) blank_line_ = line_no_;
      return;  // an error only if a row follows
    }
    if (blank_line_ != 0) {
      throw CsvError(path_, blank_line_, "blank line inside the data (rows follow on line " +
                                             std::to_string(line_no_) + ")");
    }

    splitFields(line, fields_);
    if (!have_header_) {
      std::unordered_set<std::string_view> seen;  // linear in the header's size, however wide
      for (std::size_t j = 0; j < fields_.size(); ++j) {
        if (fields_[j].empty()) {
          throw CsvError(path_, line_no_, "header field " + std::to_string(j + 1) + " is empty");
        }
        if (!seen.insert(fields_[j]).second) {
          throw CsvError(path_, line_no_, "duplicate column name " + quoted(fields_[j]));
        }
      }
      for (const auto f : fields_) header_.emplace_back(f);
      values_.resize(header_.size());
      have_header_ = true;
      on_header_(header_);
      return;
    }

    if (fields_.size() != header_.size()) {
      throw CsvError(path_, line_no_,
                     "row has " + std::to_string(fields_.size()) + " fields, the header has " +
                         std::to_string(header_.size()));
    }
    for (std::size_t j = 0; j < fields_.size(); ++j) {
      std::string_view f = fields_[j];
      // Built only for a message: no allocation per field on the good path.
      const auto where = [&] { return "field " + std::to_string(j + 1) + " (" + header_[j] + ")"; };
      if (f.empty()) throw CsvError(path_, line_no_, where() + " is empty");
      std::string_view num = f;
      if (num.size() > 1 && num.front() == '+' && num[1] != '+' && num[1] != '-') {
        num.remove_prefix(1);
      }
      double value = 0.0;
      const auto [ptr, err] = std::from_chars(num.data(), num.data() + num.size(), value);
      if (err == std::errc::result_out_of_range) {
        throw CsvError(path_, line_no_, where() + " " + quoted(f) + " is out of the double range");
      }
      if (err != std::errc{} || ptr != num.data() + num.size()) {
        throw CsvError(path_, line_no_, where() + " " + quoted(f) + " is not a number");
      }
      if (!std::isfinite(value)) {
        throw CsvError(path_, line_no_, where() + " " + quoted(f) + " is not finite");
      }
      values_[j] = value;
    }
    on_row_(values_);
  }

  /// After the last line; `bytes`: the input's size.
  void finish(std::size_t bytes) const {
    if (bytes == 0) throw CsvError(path_, 1, "empty file (expected a header line)");
    if (!have_header_) {
      throw CsvError(path_, line_no_ == 0 ? 1 : line_no_,
                     "empty file (no header line, only comments or blank lines)");
    }
  }

 private:
  const std::string& path_;
  const CsvHeaderFn& on_header_;
  const CsvRowFn& on_row_;
  bool have_header_ = false;
  std::size_t line_no_ = 0;
  std::size_t blank_line_ = 0;  // first blank line seen after the header (0: none)
  std::vector<std::string_view> fields_;
  std::vector<std::string> header_;
  std::vector<double> values_;
};

/// Cuts text given in pieces into lines for a CsvParser; a line that spans pieces is gathered
/// in `carry_` (the only copy: lines inside a piece are passed as views of it).
class LineSplitter {
 public:
  explicit LineSplitter(CsvParser& parser) : parser_(parser) {}

  void piece(std::string_view text) {
    bytes_ += text.size();
    while (!text.empty()) {
      const auto nl = text.find('\n');
      if (nl == std::string_view::npos) {
        carry_.append(text);
        return;
      }
      if (carry_.empty()) {
        parser_.line(text.substr(0, nl));
      } else {
        carry_.append(text.substr(0, nl));
        parser_.line(carry_);
        carry_.clear();
      }
      text.remove_prefix(nl + 1);
    }
  }

  void end() {
    if (!carry_.empty()) parser_.line(carry_);  // a last line without '\n'
    parser_.finish(bytes_);
  }

 private:
  CsvParser& parser_;
  std::string carry_;
  std::size_t bytes_ = 0;
};

/// A CsvTable filled row by row.
struct TableBuilder {
  CsvTable table;
  CsvHeaderFn header() {
    return [this](const std::vector<std::string>& names) {
      table.header = names;
      table.columns.resize(names.size());
    };
  }
  CsvRowFn row() {
    return [this](std::span<const double> v) {
      for (std::size_t j = 0; j < v.size(); ++j) table.columns[j].push_back(v[j]);
    };
  }
};

}  // namespace

CsvError::CsvError(const std::string& path, std::size_t line, const std::string& message)
    : std::runtime_error(formatWhere(path, line) + ": " + message), path_(path), line_(line) {}

void streamCsv(const std::string& path, const CsvHeaderFn& on_header, const CsvRowFn& on_row,
               std::size_t block_bytes) {
  // A regular file only (io/files.h): a directory or device is refused, a FIFO never blocks.
  CsvParser parser(path, on_header, on_row);
  LineSplitter lines(parser);
  try {
    readRegularFileBlocks(path, [&](std::string_view block) { lines.piece(block); }, block_bytes);
  } catch (const InputError& e) {
    throw CsvError(path, 0, e.reason);
  }
  lines.end();
}

void streamCsvText(std::string_view text, const std::string& name, std::size_t piece_bytes,
                   const CsvHeaderFn& on_header, const CsvRowFn& on_row) {
  CsvParser parser(name, on_header, on_row);
  LineSplitter lines(parser);
  const std::size_t step = std::max<std::size_t>(piece_bytes, 1);
  for (std::size_t at = 0; at < text.size(); at += step) lines.piece(text.substr(at, step));
  lines.end();
}

CsvTable readCsv(const std::string& path) {
  TableBuilder b;
  streamCsv(path, b.header(), b.row());
  return std::move(b.table);
}

CsvTable parseCsv(std::string_view text, const std::string& path, std::size_t piece_bytes) {
  TableBuilder b;
  const std::size_t piece = piece_bytes > 0 ? piece_bytes : std::max<std::size_t>(text.size(), 1);
  streamCsvText(text, path, piece, b.header(), b.row());
  return std::move(b.table);
}

std::span<const double> column(const CsvTable& table, std::string_view name) {
  return table.columns[columnIndex(table.header, name)];
}

std::size_t columnIndex(const std::vector<std::string>& header, std::string_view name) {
  for (std::size_t j = 0; j < header.size(); ++j) {
    if (header[j] == name) return j;
  }
  std::string available;
  for (const auto& h : header) {
    if (!available.empty()) available += ", ";
    available += h;
  }
  throw std::invalid_argument("no column '" + std::string(name) + "' (available: " +
                              (available.empty() ? std::string("none") : available) + ")");
}

double sampleRateFromTime(std::span<const double> t) {
  if (t.size() < 2) {
    throw std::invalid_argument("time column: need at least 2 rows to get a sample rate, got " +
                                std::to_string(t.size()));
  }
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i])) {
      throw std::invalid_argument("time column: data row " + std::to_string(i + 1) +
                                  ": t is not finite");
    }
  }
  const double dt = (t.back() - t.front()) / static_cast<double>(t.size() - 1);
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double step = t[i] - t[i - 1];
    if (!(step > 0.0)) {
      std::ostringstream msg;
      msg.precision(17);
      msg << "time column: data row " << i + 1 << ": t = " << t[i]
          << " is not greater than the previous row's t = " << t[i - 1];
      throw std::invalid_argument(msg.str());
    }
    if (std::abs(step - dt) > 1e-6 * dt) {
      std::ostringstream msg;
      msg.precision(17);
      msg << "time column: data row " << i + 1 << ": step " << step
          << " differs from the mean step " << dt << " by more than 1e-6 relative (not uniform)";
      throw std::invalid_argument(msg.str());
    }
  }
  // A step so small that 1/dt overflows (found by the CSV fuzzer: t = 0, 1.5e-323).
  const double rate = 1.0 / dt;
  if (!std::isfinite(rate) || rate <= 0.0) {
    std::ostringstream msg;
    msg.precision(17);
    msg << "time column: the time step " << dt << " s gives no finite sample rate";
    throw std::invalid_argument(msg.str());
  }
  return rate;
}

}  // namespace maglev::io
