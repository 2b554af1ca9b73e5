#include "maglev/io/csv_reader.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <span>
#include <vector>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace maglev::io {
namespace {

/// Writes `content` to a file unique to this test (and process) and returns its path.
std::string writeFile(const std::string& content) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = std::string("csv_reader_") + info->test_suite_name() + "_" +
                           info->name() + "_" + std::to_string(::getpid()) + ".csv";
  const std::string path = (std::filesystem::path(::testing::TempDir()) / name).string();
  std::ofstream out(path, std::ios::binary);
  out << content;
  return path;
}

/// The CsvError message for `content`, or "" if it parsed.
std::string errorOf(const std::string& content, std::size_t* line = nullptr) {
  const std::string path = writeFile(content);
  try {
    readCsv(path);
  } catch (const CsvError& e) {
    if (line) *line = e.line();
    std::filesystem::remove(path);
    return e.what();
  }
  std::filesystem::remove(path);
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(CsvReader, GoodFile) {
  const std::string path = writeFile(
      "# maglev run, scenario straight_sine\n"
      "t,gap_front, a_body\n"
      "0.000,0.0100,1e-3\n"
      "  # a comment between rows\n"
      "0.001, 0.0101 ,-2.5E-2\r\n"
      "0.002,+0.0102,0\n"
      "\n");
  const CsvTable t = readCsv(path);
  ASSERT_EQ(t.header.size(), 3u);
  EXPECT_EQ(t.header[0], "t");
  EXPECT_EQ(t.header[1], "gap_front");
  EXPECT_EQ(t.header[2], "a_body");
  ASSERT_EQ(t.columns.size(), 3u);
  for (const auto& c : t.columns) ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(t.columns[1][0], 0.0100);
  EXPECT_EQ(t.columns[1][1], 0.0101);
  EXPECT_EQ(t.columns[1][2], 0.0102);
  EXPECT_EQ(t.columns[2][0], 1e-3);
  EXPECT_EQ(t.columns[2][1], -2.5e-2);
  const auto a = column(t, "a_body");
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a[1], -2.5e-2);
  EXPECT_NEAR(sampleRateFromTime(column(t, "t")), 1000.0, 1e-6);
  std::filesystem::remove(path);
}

TEST(CsvReader, CrlfNoTrailingNewlineBomAndHeaderOnly) {
  std::string path = writeFile("\xEF\xBB\xBFx,y\r\n1,2\r\n3,4");
  CsvTable t = readCsv(path);
  ASSERT_EQ(t.header.size(), 2u);
  EXPECT_EQ(t.header[0], "x");
  EXPECT_EQ(t.columns[1], (std::vector<double>{2.0, 4.0}));
  std::filesystem::remove(path);
  path = writeFile("x,y\n");
  t = readCsv(path);
  EXPECT_EQ(t.header.size(), 2u);
  EXPECT_TRUE(t.columns[0].empty());
  std::filesystem::remove(path);
}

TEST(CsvReader, MissingFile) {
  const std::string path = ::testing::TempDir() + "/definitely_missing_file.csv";
  try {
    readCsv(path);
    FAIL() << "no throw";
  } catch (const CsvError& e) {
    EXPECT_TRUE(contains(e.what(), path + ": ")) << e.what();
    EXPECT_TRUE(contains(e.what(), "cannot open")) << e.what();
    EXPECT_EQ(e.line(), 0u);
  }
  EXPECT_THROW(readCsv(::testing::TempDir()), CsvError);  // a directory
  // CsvError is a std::runtime_error.
  EXPECT_THROW(readCsv(path), std::runtime_error);
}

TEST(CsvReader, EmptyFile) {
  std::size_t line = 99;
  std::string msg = errorOf("", &line);
  EXPECT_TRUE(contains(msg, ":1: empty file")) << msg;
  EXPECT_EQ(line, 1u);
  msg = errorOf("# only a comment\n\n", &line);
  EXPECT_TRUE(contains(msg, "empty file")) << msg;
}

TEST(CsvReader, WrongFieldCount) {
  std::size_t line = 0;
  const std::string msg = errorOf("a,b,c\n1,2,3\n4,5\n", &line);
  EXPECT_EQ(line, 3u);
  EXPECT_TRUE(contains(msg, ".csv:3: row has 2 fields, the header has 3")) << msg;
  EXPECT_TRUE(contains(errorOf("a,b\n1,2,3\n"), ":2: row has 3 fields")) << errorOf("a,b\n1,2,3\n");
  EXPECT_TRUE(contains(errorOf("a,b\n1,2,\n"), ":2: row has 3 fields"));
}

TEST(CsvReader, NonNumericField) {
  std::size_t line = 0;
  std::string msg = errorOf("t,x\n0,1\n# c\n0.5,abc\n", &line);
  EXPECT_EQ(line, 4u);
  EXPECT_TRUE(contains(msg, ":4: field 2 (x) 'abc' is not a number")) << msg;
  EXPECT_TRUE(contains(errorOf("t,x\n0,1.5x\n"), "'1.5x' is not a number"));
  EXPECT_TRUE(contains(errorOf("t,x\n0,1 2\n"), "is not a number"));
  EXPECT_TRUE(contains(errorOf("t,x\n0,\n"), ":2: field 2 (x) is empty"));
  EXPECT_TRUE(contains(errorOf("t,x\n0,\"1\"\n"), "is not a number"));
  EXPECT_TRUE(contains(errorOf("t,x\n0,++1\n"), "is not a number"));
  EXPECT_TRUE(contains(errorOf("t,x\n0,1e999\n"), "out of the double range"));
}

TEST(CsvReader, NonFiniteField) {
  for (const char* bad : {"nan", "NaN", "inf", "-inf", "infinity"}) {
    const std::string msg = errorOf(std::string("t,x\n0,1\n1,") + bad + "\n");
    EXPECT_TRUE(contains(msg, ":3: field 2 (x)")) << msg;
    EXPECT_TRUE(contains(msg, "is not finite")) << msg;
  }
}

TEST(CsvReader, BadHeaderAndBlankLineInsideData) {
  EXPECT_TRUE(contains(errorOf("t,,x\n1,2,3\n"), ":1: header field 2 is empty"));
  EXPECT_TRUE(contains(errorOf("t,x,t\n1,2,3\n"), ":1: duplicate column name 't'"));
  std::size_t line = 0;
  const std::string msg = errorOf("t,x\n0,1\n\n1,2\n", &line);
  EXPECT_EQ(line, 3u);
  EXPECT_TRUE(contains(msg, ":3: blank line inside the data")) << msg;
}

TEST(CsvReader, MissingColumnListsAvailable) {
  CsvTable t;
  t.header = {"t", "gap"};
  t.columns = {{0.0}, {0.01}};
  try {
    column(t, "accel");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_TRUE(contains(e.what(), "'accel'")) << e.what();
    EXPECT_TRUE(contains(e.what(), "available: t, gap")) << e.what();
  }
  EXPECT_EQ(column(t, "gap")[0], 0.01);
}

TEST(SampleRate, UniformTime) {
  std::vector<double> t(2001);
  for (std::size_t i = 0; i < t.size(); ++i) t[i] = 2.0 + static_cast<double>(i) * 1e-3;
  EXPECT_NEAR(sampleRateFromTime(t), 1000.0, 1e-9);
  // Printed with 6 decimals, as a CSV writer would.
  for (auto& v : t) v = std::round(v * 1e6) / 1e6;
  EXPECT_NEAR(sampleRateFromTime(t), 1000.0, 1e-9);
}

TEST(SampleRate, BadTimeThrowsWithRow) {
  auto messageOf = [](const std::vector<double>& t) {
    try {
      sampleRateFromTime(t);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_TRUE(contains(messageOf({0.0}), "at least 2"));
  EXPECT_TRUE(contains(messageOf({}), "at least 2"));
  EXPECT_TRUE(contains(messageOf({0.0, 0.001, 0.001, 0.003}), "data row 3")) << "repeated";
  EXPECT_TRUE(contains(messageOf({0.0, 0.001, 0.0005, 0.003}), "data row 3")) << "decreasing";
  std::vector<double> jitter(101);
  for (std::size_t i = 0; i < jitter.size(); ++i) jitter[i] = static_cast<double>(i) * 1e-3;
  jitter[50] += 1e-8;  // 1e-5 relative: t[50] is data row 51
  const std::string gap = messageOf(jitter);
  EXPECT_TRUE(contains(gap, "data row 51")) << gap;
  EXPECT_TRUE(contains(gap, "not uniform")) << gap;
  EXPECT_TRUE(contains(messageOf({0.0, std::nan(""), 0.002}), "data row 2"));
  // Within 1e-6 relative is accepted.
  EXPECT_NO_THROW(sampleRateFromTime(std::vector<double>{0.0, 0.0010000001, 0.002}));
}

/// What a reader made of `text`: the table as text (names and values' bits), or the error.
struct Outcome {
  std::string table, error;
  std::size_t line = 0;
  bool operator==(const Outcome&) const = default;
};

std::string describe(const CsvTable& t) {
  std::string s;
  for (const auto& h : t.header) s += h + ";";
  for (const auto& c : t.columns) {
    s += "|";
    for (const double v : c) s += std::to_string(std::bit_cast<std::uint64_t>(v)) + ",";
  }
  return s;
}

Outcome whole(const std::string& text) {
  Outcome o;
  try {
    o.table = describe(parseCsv(text, "x.csv"));
  } catch (const CsvError& e) {
    o.error = e.what();
    o.line = e.line();
  }
  return o;
}

Outcome pieces(const std::string& text, std::size_t piece) {
  Outcome o;
  try {
    o.table = describe(parseCsv(text, "x.csv", piece));
  } catch (const CsvError& e) {
    o.error = e.what();
    o.line = e.line();
  }
  return o;
}

// Inputs that exercise every rule: BOM, CRLF, comments, blank lines (at the end and inside),
// a last line without its newline, bad fields, wrong counts, duplicate and empty names.
const std::vector<std::string> kCases = {
    "",
    "\xEF\xBB\xBF",
    "\xEF\xBB\xBF\n",
    "\xEF\xBB\xBFt,a\n0,1\n",
    "\xEF\xBB\xBF# c\nt,a\n0,1",
    "t,a\r\n0,1\r\n1,2\r\n",
    "# only a comment\n\n",
    "t, a \n 0 , +1 \n  # comment\n1,2e-3\n\n\n",
    "t,a\n0,1\n\n1,2\n",
    "t,a\n0,1\n1\n",
    "t,a\n0,1\n1,2,3",
    "t,t\n0,1\n",
    "t,,a\n",
    "t,a\n0,x\n",
    "t,a\n0,1e999\n",
    "t,a\n0,nan\n",
    "t,a\n0,\n",
    "t,a\n0,++1\n",
    "t,a",
    "t,a\n",
    "\n\n\nt\n1\n2\n3\n4\n5\n6\n7\n8\n9\n10\n11\n12",
    "t,a\n0,1\n\r\n",
    "t,a\n0,1\n \t \n2,3\n",
};

TEST(CsvStream, AnyPieceSizeGivesTheWholeTextsResult) {
  for (const auto& text : kCases) {
    const Outcome w = whole(text);
    for (std::size_t piece = 1; piece <= text.size() + 1; ++piece)
      EXPECT_EQ(pieces(text, piece), w) << "piece " << piece << " of '" << text << "'";
  }
}

TEST(CsvStream, FileInSmallBlocksEqualsReadCsv) {
  std::string text = "# header comment\nt,gap,current\n";
  for (int i = 0; i < 500; ++i)
    text += std::to_string(i * 1e-3) + "," + std::to_string(0.01 + 1e-6 * i) + "," +
            std::to_string(20.0 - 0.01 * i) + (i % 7 == 0 ? "\r\n" : "\n");
  const std::string path = writeFile(text);
  const std::string expected = describe(readCsv(path));
  EXPECT_EQ(expected, whole(text).table);
  for (const std::size_t block : {std::size_t{1}, std::size_t{2}, std::size_t{3}, std::size_t{17},
                                  std::size_t{4096}, kCsvBlockBytes}) {
    CsvTable t;
    std::size_t headers = 0;
    streamCsv(
        path,
        [&](const std::vector<std::string>& names) {
          ++headers;
          t.header = names;
          t.columns.resize(names.size());
        },
        [&](std::span<const double> v) {
          ASSERT_EQ(v.size(), 3u);
          for (std::size_t j = 0; j < v.size(); ++j) t.columns[j].push_back(v[j]);
        },
        block);
    EXPECT_EQ(headers, 1u);
    EXPECT_EQ(describe(t), expected) << "block " << block;
  }
  std::filesystem::remove(path);
}

TEST(CsvStream, RowsBeforeAnErrorAreHandedOnAndCallbackErrorsPropagate) {
  const std::string path = writeFile("t,a\n0,1\n1,2\n2,x\n3,4\n");
  std::vector<double> seen;
  try {
    streamCsv(path, [](const auto&) {}, [&](std::span<const double> v) { seen.push_back(v[1]); }, 5);
    ADD_FAILURE() << "no error";
  } catch (const CsvError& e) {
    EXPECT_EQ(e.line(), 4u);
    EXPECT_TRUE(contains(e.what(), path + ":4: field 2 (a) 'x' is not a number")) << e.what();
  }
  EXPECT_EQ(seen, (std::vector<double>{1.0, 2.0}));
  EXPECT_THROW(streamCsv(path, [](const auto&) {},
                         [](std::span<const double>) { throw std::runtime_error("stop"); }),
               std::runtime_error);
  std::filesystem::remove(path);
  EXPECT_THROW(streamCsv(path, [](const auto&) {}, [](std::span<const double>) {}), CsvError);
}

}  // namespace
}  // namespace maglev::io

// Found by the CSV fuzzer: a time step so small that 1/dt overflows must be rejected.
TEST(CsvSampleRate, DenormalStepIsRejected) {
  const std::vector<double> t = {0.0, 1.5e-323};
  EXPECT_THROW(maglev::io::sampleRateFromTime(t), std::invalid_argument);
}
