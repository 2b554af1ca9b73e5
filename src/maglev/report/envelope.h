#pragma once
/// Min/max decimation of a long time series for drawing (`maglev plot`, docs/figures.md).
///
/// Rows (t, y_1 .. y_m) are added one by one, in time order, into buckets of consecutive rows;
/// when the buckets reach twice `max_buckets`, neighbours are merged pairwise, so there are
/// always between max_buckets and 2 max_buckets of them (fewer only while fewer rows have come)
/// and memory does not grow with the series. Each bucket is drawn as two rows, at its first and
/// its last row's time, carrying each column's minimum and maximum over the bucket in the order
/// they occurred (one row for a bucket of one row, which is that row). A line through these
/// rows covers, at every bucket, exactly the vertical range the full series covers there; a value
/// is displaced in time by less than one bucket (at most 1/max_buckets of the record).

#include <cstddef>
#include <span>
#include <vector>

namespace maglev::report {

class Envelope {
 public:
  /// `columns` values per row, the first of them the time; max_buckets >= 1.
  Envelope(std::size_t columns, std::size_t max_buckets);

  /// One row of `columns` values; the time is not checked for order.
  void add(std::span<const double> row);

  std::size_t rows() const { return rows_; }
  std::size_t buckets() const { return buckets_.size() / stride(); }
  /// Rows per bucket now (a power of two).
  std::size_t bucketRows() const { return bucket_rows_; }

  /// The rows to draw, as columns (out[j][k], j = 0 the time).
  std::vector<std::vector<double>> columns() const;

 private:
  // Per bucket: count, t_first, t_last, then per value column: min, min's row, max, max's row.
  std::size_t stride() const { return 3 + 4 * (columns_ - 1); }
  void mergePairs();

  std::size_t columns_, max_buckets_;
  std::size_t rows_ = 0, bucket_rows_ = 1;
  std::vector<double> buckets_;
};

}  // namespace maglev::report
