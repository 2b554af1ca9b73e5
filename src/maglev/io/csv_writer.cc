#include "maglev/io/csv_writer.h"

#include <unistd.h>

#include <charconv>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

namespace maglev::io {

namespace {
std::string tempName(const std::string& path) {
  return path + ".tmp." + std::to_string(static_cast<long>(::getpid()));
}
}  // namespace

void appendNumber(std::string& out, double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, res.ptr);
}

void writeFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = tempName(path);
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write " + tmp + ": " + std::strerror(errno));
  const bool ok = std::fwrite(content.data(), 1, content.size(), f) == content.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot write " + path);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw std::runtime_error("cannot rename " + tmp + " to " + path + ": " + ec.message());
  }
}

CsvWriter::CsvWriter(std::string path, const std::vector<std::string>& header)
    : path_(std::move(path)), tmp_(tempName(path_)), columns_(header.size()) {
  file_ = std::fopen(tmp_.c_str(), "wb");
  if (!file_) throw std::runtime_error("cannot write " + tmp_ + ": " + std::strerror(errno));
  buf_.reserve(1 << 16);
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (i) buf_ += ',';
    buf_ += header[i];
  }
  buf_ += '\n';
}

CsvWriter::~CsvWriter() {
  if (!done_) abandon();
}

void CsvWriter::flushBuffer() {
  if (buf_.empty()) return;
  if (std::fwrite(buf_.data(), 1, buf_.size(), file_) != buf_.size())
    throw std::runtime_error("write error on " + tmp_);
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

void CsvWriter::commit() {
  flushBuffer();
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (!closed) throw std::runtime_error("cannot close " + tmp_);
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp_ + ": " + ec.message());
  done_ = true;
}

void CsvWriter::abandon() {
  if (file_) std::fclose(file_);
  file_ = nullptr;
  std::remove(tmp_.c_str());
  done_ = true;
}

}  // namespace maglev::io

namespace maglev::io {
std::string temporaryPath(const std::string& path) { return tempName(path); }
}  // namespace maglev::io
