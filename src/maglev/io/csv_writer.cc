#include "maglev/io/csv_writer.h"

#include <charconv>
#include <stdexcept>

namespace maglev::io {

void appendNumber(std::string& out, double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

CsvWriter::CsvWriter(std::string path, const std::vector<std::string>& header)
    : file_(std::move(path)), columns_(header.size()) {
  buf_.reserve(1 << 16);
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (i) buf_ += ',';
    buf_ += header[i];
  }
  buf_ += '\n';
}

void CsvWriter::flushBuffer() {
  if (buf_.empty()) return;
  file_.write(buf_);
  buf_.clear();
}

void CsvWriter::row(const double* values, std::size_t n) {
  if (n != columns_) throw std::logic_error("CsvWriter::row: wrong number of values");
  for (std::size_t i = 0; i < n; ++i) {
    if (i) buf_ += ',';
    appendNumber(buf_, values[i]);
  }
  buf_ += '\n';
  ++rows_;
  if (buf_.size() > (1 << 16) - 4096) flushBuffer();
}

void CsvWriter::finish() {
  flushBuffer();
  file_.finish();
}

void CsvWriter::commit() {
  finish();
  file_.commit();
}

}  // namespace maglev::io
