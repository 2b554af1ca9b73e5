#include "maglev/io/csv_reader.h"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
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

}  // namespace

CsvError::CsvError(const std::string& path, std::size_t line, const std::string& message)
    : std::runtime_error(formatWhere(path, line) + ": " + message), path_(path), line_(line) {}

CsvTable readCsv(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw CsvError(path, 0, "is a directory, not a CSV file");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CsvError(path, 0, "cannot open file for reading (missing or unreadable)");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw CsvError(path, 0, "read error");
  return parseCsv(text, path);
}

CsvTable parseCsv(std::string_view text, const std::string& path) {
  if (text.empty()) throw CsvError(path, 1, "empty file (expected a header line)");

  std::string_view rest(text);
  if (rest.substr(0, 3) == "\xEF\xBB\xBF") rest.remove_prefix(3);  // UTF-8 BOM

  CsvTable table;
  bool have_header = false;
  std::size_t line_no = 0;
  std::size_t blank_line = 0;  // first blank line seen after the header (0: none)
  std::vector<std::string_view> fields;
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    rest.remove_prefix(nl == std::string_view::npos ? rest.size() : nl + 1);
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);

    const std::string_view content = trim(line);
    if (!content.empty() && content.front() == '#') continue;  // comment line
    if (content.empty()) {
      if (have_header && blank_line == 0) blank_line = line_no;
      continue;  // an error only if a row follows
    }
    if (blank_line != 0) {
      throw CsvError(path, blank_line, "blank line inside the data (rows follow on line " +
                                           std::to_string(line_no) + ")");
    }

    splitFields(line, fields);
    if (!have_header) {
      std::unordered_set<std::string_view> seen;  // linear in the header's size, however wide
      for (std::size_t j = 0; j < fields.size(); ++j) {
        if (fields[j].empty()) {
          throw CsvError(path, line_no, "header field " + std::to_string(j + 1) + " is empty");
        }
        if (!seen.insert(fields[j]).second) {
          throw CsvError(path, line_no, "duplicate column name " + quoted(fields[j]));
        }
        table.header.emplace_back(fields[j]);
      }
      table.columns.resize(table.header.size());
      have_header = true;
      continue;
    }

    if (fields.size() != table.header.size()) {
      throw CsvError(path, line_no,
                     "row has " + std::to_string(fields.size()) + " fields, the header has " +
                         std::to_string(table.header.size()));
    }
    for (std::size_t j = 0; j < fields.size(); ++j) {
      std::string_view f = fields[j];
      // Built only for a message: no allocation per field on the good path.
      const auto where = [&] {
        return "field " + std::to_string(j + 1) + " (" + table.header[j] + ")";
      };
      if (f.empty()) throw CsvError(path, line_no, where() + " is empty");
      std::string_view num = f;
      if (num.size() > 1 && num.front() == '+' && num[1] != '+' && num[1] != '-') {
        num.remove_prefix(1);
      }
      double value = 0.0;
      const auto [ptr, err] = std::from_chars(num.data(), num.data() + num.size(), value);
      if (err == std::errc::result_out_of_range) {
        throw CsvError(path, line_no, where() + " " + quoted(f) + " is out of the double range");
      }
      if (err != std::errc{} || ptr != num.data() + num.size()) {
        throw CsvError(path, line_no, where() + " " + quoted(f) + " is not a number");
      }
      if (!std::isfinite(value)) {
        throw CsvError(path, line_no, where() + " " + quoted(f) + " is not finite");
      }
      table.columns[j].push_back(value);
    }
  }
  if (!have_header) {
    throw CsvError(path, line_no == 0 ? 1 : line_no,
                   "empty file (no header line, only comments or blank lines)");
  }
  return table;
}

std::span<const double> column(const CsvTable& table, std::string_view name) {
  for (std::size_t j = 0; j < table.header.size(); ++j) {
    if (table.header[j] == name) return table.columns[j];
  }
  std::string available;
  for (const auto& h : table.header) {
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
