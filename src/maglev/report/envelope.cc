#include "maglev/report/envelope.h"

#include <stdexcept>

namespace maglev::report {

Envelope::Envelope(std::size_t columns, std::size_t max_buckets)
    : columns_(columns), max_buckets_(max_buckets) {
  if (columns < 1) throw std::invalid_argument("Envelope: need at least the time column");
  if (max_buckets < 1) throw std::invalid_argument("Envelope: max_buckets must be >= 1");
  buckets_.reserve(2 * max_buckets * stride());
}

void Envelope::add(std::span<const double> row) {
  if (row.size() != columns_) throw std::invalid_argument("Envelope::add: wrong number of values");
  const std::size_t s = stride();
  const double index = static_cast<double>(rows_);  // exact below 2^53 rows
  const std::size_t n = buckets_.size();
  if (n == 0 || buckets_[n - s] >= static_cast<double>(bucket_rows_)) {
    if (n / s == 2 * max_buckets_) mergePairs();
    buckets_.push_back(1.0);
    buckets_.push_back(row[0]);
    buckets_.push_back(row[0]);
    for (std::size_t j = 1; j < columns_; ++j) {
      buckets_.push_back(row[j]);
      buckets_.push_back(index);
      buckets_.push_back(row[j]);
      buckets_.push_back(index);
    }
  } else {
    double* b = buckets_.data() + (n - s);
    b[0] += 1.0;
    b[2] = row[0];
    for (std::size_t j = 1; j < columns_; ++j) {
      double* c = b + 3 + 4 * (j - 1);
      // Strict comparisons: the first occurrence of an extreme is kept.
      if (row[j] < c[0]) c[0] = row[j], c[1] = index;
      if (row[j] > c[2]) c[2] = row[j], c[3] = index;
    }
  }
  ++rows_;
}

void Envelope::mergePairs() {
  const std::size_t s = stride(), n = buckets_.size() / s;
  for (std::size_t k = 0; k < n / 2; ++k) {
    const double* a = buckets_.data() + 2 * k * s;
    const double* b = a + s;
    double* out = buckets_.data() + k * s;
    // a precedes b in time; out may be a itself (k = 0), so read b's before writing.
    const double count = a[0] + b[0], t_first = a[1], t_last = b[2];
    for (std::size_t j = 0; j + 1 < columns_; ++j) {
      const double* ca = a + 3 + 4 * j;
      const double* cb = b + 3 + 4 * j;
      const bool lo_b = cb[0] < ca[0], hi_b = cb[2] > ca[2];
      const double lo = lo_b ? cb[0] : ca[0], lo_at = lo_b ? cb[1] : ca[1];
      const double hi = hi_b ? cb[2] : ca[2], hi_at = hi_b ? cb[3] : ca[3];
      double* c = out + 3 + 4 * j;
      c[0] = lo, c[1] = lo_at, c[2] = hi, c[3] = hi_at;
    }
    out[0] = count, out[1] = t_first, out[2] = t_last;
  }
  buckets_.resize(n / 2 * s);  // n is even here: 2 max_buckets
  bucket_rows_ *= 2;
}

std::vector<std::vector<double>> Envelope::columns() const {
  const std::size_t s = stride(), n = buckets_.size() / s;
  std::vector<std::vector<double>> out(columns_);
  for (auto& c : out) c.reserve(2 * n);
  for (std::size_t k = 0; k < n; ++k) {
    const double* b = buckets_.data() + k * s;
    const bool one = b[0] == 1.0;
    out[0].push_back(b[1]);
    if (!one) out[0].push_back(b[2]);
    for (std::size_t j = 1; j < columns_; ++j) {
      const double* c = b + 3 + 4 * (j - 1);
      if (one) {
        out[j].push_back(c[0]);
        continue;
      }
      const bool min_first = c[1] <= c[3];
      out[j].push_back(min_first ? c[0] : c[2]);
      out[j].push_back(min_first ? c[2] : c[0]);
    }
  }
  return out;
}

}  // namespace maglev::report
