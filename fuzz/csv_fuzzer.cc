// libFuzzer target: bytes -> the strict CSV reader (io/csv_reader.h), as `maglev sperling` reads a
// file (docs/reliability.md).
//
// Properties checked on every input:
//  1. parseCsv either returns a table or throws CsvError, never anything else, and never crashes,
//     hangs, leaks or hits undefined behaviour (AddressSanitizer + UndefinedBehaviorSanitizer);
//  2. a CsvError's what() starts with the name given, and its line is within the input;
//  3. an accepted table has distinct non-empty names, one column per name, all columns of one
//     length, and only finite values;
//  4. on an accepted table with a `t` column, sampleRateFromTime returns a finite positive rate or
//     throws std::invalid_argument;
//  5. the streaming reader, fed the same bytes in pieces of 1-16 bytes (as a file is read in
//     blocks, lines cut anywhere), gives the same table, or the same error message.

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <set>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "maglev/io/csv_reader.h"

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "csv_fuzzer: property violated: %s\n%s\n", what, detail.c_str());
  std::abort();
}

/// The streaming reader's result on `text` cut into pieces of `piece` bytes: the table, or the
/// error message in `error`.
maglev::io::CsvTable streamed(std::string_view text, std::size_t piece, std::string& error) {
  try {
    return maglev::io::parseCsv(text, "fuzz.csv", piece);
  } catch (const maglev::io::CsvError& e) {
    error = e.what();
  }
  return {};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const std::size_t piece = size == 0 ? 1 : 1 + data[size - 1] % 16;
  std::string stream_error;
  const maglev::io::CsvTable stream_table = streamed(text, piece, stream_error);
  maglev::io::CsvTable table;
  try {
    table = maglev::io::parseCsv(text, "fuzz.csv");
  } catch (const maglev::io::CsvError& e) {
    const std::string what = e.what();
    if (what.rfind("fuzz.csv", 0) != 0) fail("CsvError does not start with the name", what);
    const auto lines = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
    if (e.line() > lines) fail("CsvError names a line past the end", what);
    if (stream_error != what) fail("the streamed read's error differs", what + " vs " + stream_error);
    return 0;
  }
  if (!stream_error.empty()) fail("the streamed read failed on an accepted text", stream_error);
  if (stream_table.header != table.header) fail("the streamed read's header differs", "");
  if (stream_table.columns != table.columns) fail("the streamed read's columns differ", "");
  for (std::size_t j = 0; j < table.columns.size(); ++j)
    for (std::size_t i = 0; i < table.columns[j].size(); ++i)
      if (std::bit_cast<std::uint64_t>(stream_table.columns[j][i]) !=
          std::bit_cast<std::uint64_t>(table.columns[j][i]))
        fail("the streamed read's values differ", "");

  if (table.columns.size() != table.header.size()) fail("columns != header", "");
  std::set<std::string> names;
  for (const auto& h : table.header) {
    if (h.empty() || !names.insert(h).second) fail("empty or duplicate name accepted", h);
  }
  for (const auto& c : table.columns) {
    if (c.size() != table.columns.front().size()) fail("ragged columns", "");
    for (const double v : c)
      if (!std::isfinite(v)) fail("non-finite value accepted", "");
  }
  if (names.count("t")) {
    try {
      const double fs = maglev::io::sampleRateFromTime(maglev::io::column(table, "t"));
      if (!(std::isfinite(fs) && fs > 0.0)) fail("sample rate not finite and positive", "");
    } catch (const std::invalid_argument&) {
    }
  }
  return 0;
}
