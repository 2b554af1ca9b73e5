// The min/max envelope that `maglev plot` draws long runs from (report/envelope.h), against the
// buckets computed by brute force from the whole series.

#include "maglev/report/envelope.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace maglev::report {
namespace {

/// A reproducible series: t = 0.001 i, and two columns with repeated values (ties) and spikes.
std::vector<std::vector<double>> series(std::size_t n) {
  std::vector<std::vector<double>> rows(n);
  std::uint64_t s = 12345 + n;
  for (std::size_t i = 0; i < n; ++i) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    const double u = static_cast<double>(s >> 11) / 9007199254740992.0;
    const double a = std::floor(u * 8.0) - 4.0;                 // few values: many ties
    const double b = (i % 97 == 0) ? 50.0 * (u - 0.5) : u;      // rare spikes of either sign
    rows[i] = {0.001 * static_cast<double>(i), a, b};
  }
  return rows;
}

TEST(Envelope, ShortSeriesComeBackRowForRow) {
  const auto rows = series(300);
  Envelope e(3, 200);  // 300 rows fit in 2 x 200 buckets of one row
  for (const auto& r : rows) e.add(r);
  EXPECT_EQ(e.bucketRows(), 1u);
  const auto out = e.columns();
  ASSERT_EQ(out.size(), 3u);
  for (std::size_t j = 0; j < 3; ++j) {
    ASSERT_EQ(out[j].size(), rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(out[j][i], rows[i][j]);
  }
}

TEST(Envelope, EachBucketHoldsItsRowsExtremesInTheirOrder) {
  for (const std::size_t max_buckets : {1u, 2u, 3u, 16u, 100u}) {
    for (const std::size_t n : {1u, 2u, 5u, 31u, 32u, 33u, 1000u, 4097u, 20000u}) {
      SCOPED_TRACE(testing::Message() << "max_buckets " << max_buckets << ", rows " << n);
      const auto rows = series(n);
      Envelope e(3, max_buckets);
      for (const auto& r : rows) e.add(r);
      ASSERT_EQ(e.rows(), n);
      const std::size_t b = e.bucketRows(), buckets = (n + b - 1) / b;
      ASSERT_EQ(e.buckets(), buckets);
      EXPECT_LE(buckets, 2 * max_buckets);
      if (b > 1) {
        EXPECT_GT(buckets, max_buckets) << "merged one time too many";
      }
      const auto out = e.columns();
      std::size_t k = 0;  // output row
      for (std::size_t q = 0; q < buckets; ++q) {
        const std::size_t first = q * b, last = std::min(n, first + b) - 1;
        if (first == last) {
          for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(out[j][k], rows[first][j]);
          ++k;
          continue;
        }
        EXPECT_EQ(out[0][k], rows[first][0]);
        EXPECT_EQ(out[0][k + 1], rows[last][0]);
        for (std::size_t j = 1; j < 3; ++j) {
          std::size_t lo = first, hi = first;  // first occurrences of the extremes
          for (std::size_t i = first; i <= last; ++i) {
            if (rows[i][j] < rows[lo][j]) lo = i;
            if (rows[i][j] > rows[hi][j]) hi = i;
          }
          const bool min_first = lo <= hi;
          EXPECT_EQ(out[j][k], rows[min_first ? lo : hi][j]) << "bucket " << q << " column " << j;
          EXPECT_EQ(out[j][k + 1], rows[min_first ? hi : lo][j]) << "bucket " << q << " column " << j;
        }
        k += 2;
      }
      EXPECT_EQ(out[0].size(), k);
    }
  }
}

TEST(Envelope, BadArgumentsThrow) {
  EXPECT_THROW(Envelope(0, 10), std::invalid_argument);
  EXPECT_THROW(Envelope(2, 0), std::invalid_argument);
  Envelope e(2, 10);
  EXPECT_THROW(e.add(std::vector<double>{1.0}), std::invalid_argument);
  EXPECT_THROW(e.add(std::vector<double>{1.0, 2.0, 3.0}), std::invalid_argument);
  EXPECT_EQ(e.rows(), 0u);
  EXPECT_TRUE(e.columns()[0].empty());
}

}  // namespace
}  // namespace maglev::report
