#include "maglev/io/series_writer.h"

#include <stdexcept>

#include "maglev/io/csv_writer.h"
#include "maglev/io/h5_writer.h"

namespace maglev::io {

namespace {
template <class W>
class Adapter final : public SeriesWriter {
 public:
  Adapter(const std::string& path, const std::vector<std::string>& columns) : w_(path, columns) {}
  void row(const double* values, std::size_t n) override { w_.row(values, n); }
  void commit() override { w_.commit(); }
  const std::string& path() const override { return w_.path(); }

 private:
  W w_;
};
}  // namespace

std::string seriesFileName(const std::string& format) {
  if (format == "csv") return "timeseries.csv";
  if (format == "hdf5") return "timeseries.h5";
  throw std::invalid_argument("unknown time-series format '" + format + "' (valid: csv, hdf5)");
}

std::unique_ptr<SeriesWriter> openSeriesWriter(const std::string& format, const std::string& dir,
                                               const std::vector<std::string>& columns) {
  const std::string path = dir + "/" + seriesFileName(format);
  if (format == "hdf5") return std::make_unique<Adapter<H5Writer>>(path, columns);
  return std::make_unique<Adapter<CsvWriter>>(path, columns);
}

}  // namespace maglev::io
