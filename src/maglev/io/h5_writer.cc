#include "maglev/io/h5_writer.h"

#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "maglev/io/columns.h"
#include "maglev/io/csv_writer.h"

namespace maglev::io {

namespace {

/// HDF5 prints its error stack to stderr by default; we report our own messages instead.
void quietHdf5() {
  static const bool once = [] {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return true;
  }();
  (void)once;
}

[[noreturn]] void fail(const std::string& what, const std::string& file) {
  throw std::runtime_error("HDF5: " + what + " (" + file + ")");
}

/// A variable-length UTF-8 string type (h5py reads it as str).
hid_t stringType() {
  const hid_t t = H5Tcopy(H5T_C_S1);
  H5Tset_size(t, H5T_VARIABLE);
  H5Tset_cset(t, H5T_CSET_UTF8);
  return t;
}

void writeStringAttr(hid_t obj, const char* name, const std::string& value) {
  const hid_t t = stringType();
  const hid_t sp = H5Screate(H5S_SCALAR);
  const hid_t a = H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  const char* p = value.c_str();
  const herr_t st = a < 0 ? -1 : H5Awrite(a, t, &p);
  if (a >= 0) H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
  if (st < 0) throw std::runtime_error(std::string("HDF5: cannot write attribute ") + name);
}

void writeStringsAttr(hid_t obj, const char* name, const std::vector<std::string>& values) {
  const hid_t t = stringType();
  const hsize_t n = values.size();
  const hid_t sp = H5Screate_simple(1, &n, nullptr);
  const hid_t a = H5Acreate2(obj, name, t, sp, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<const char*> ptrs;
  for (const auto& v : values) ptrs.push_back(v.c_str());
  const herr_t st = a < 0 ? -1 : H5Awrite(a, t, ptrs.data());
  if (a >= 0) H5Aclose(a);
  H5Sclose(sp);
  H5Tclose(t);
  if (st < 0) throw std::runtime_error(std::string("HDF5: cannot write attribute ") + name);
}

std::vector<std::string> readStringsAttr(hid_t obj, const char* name) {
  const hid_t a = H5Aopen(obj, name, H5P_DEFAULT);
  if (a < 0) throw std::runtime_error(std::string("no attribute ") + name);
  const hid_t sp = H5Aget_space(a);
  const hssize_t n = H5Sget_simple_extent_npoints(sp);
  const hid_t t = stringType();
  std::vector<char*> ptrs(static_cast<std::size_t>(std::max<hssize_t>(n, 0)), nullptr);
  const herr_t st = H5Aread(a, t, ptrs.data());
  std::vector<std::string> out;
  for (char* p : ptrs) out.emplace_back(p ? p : "");
  if (st >= 0) H5Dvlen_reclaim(t, sp, H5P_DEFAULT, ptrs.data());
  H5Tclose(t);
  H5Sclose(sp);
  H5Aclose(a);
  if (st < 0) throw std::runtime_error(std::string("cannot read attribute ") + name);
  return out;
}

}  // namespace

H5Writer::H5Writer(std::string path, const std::vector<std::string>& header,
                   const std::vector<std::string>& units)
    : path_(std::move(path)), tmp_(temporaryPath(path_)), columns_(header.size()) {
  quietHdf5();
  if (!units.empty() && units.size() != header.size())
    throw std::logic_error("H5Writer: one unit per column");
  // The root group tracks the creation order of its links, so that h5py lists the datasets in
  // the CSV's column order.
  const hid_t fcpl = H5Pcreate(H5P_FILE_CREATE);
  H5Pset_link_creation_order(fcpl, H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED);
  file_ = H5Fcreate(tmp_.c_str(), H5F_ACC_TRUNC, fcpl, H5P_DEFAULT);
  H5Pclose(fcpl);
  if (file_ < 0) fail("cannot create the file", tmp_);
  try {
    std::vector<std::string> unit_list = units;
    if (unit_list.empty())
      for (const auto& c : header) unit_list.push_back(columnUnit(c));
    const hsize_t zero = 0, unlimited = H5S_UNLIMITED, chunk = kChunkRows;
    const hid_t dcpl = H5Pcreate(H5P_DATASET_CREATE);
    H5Pset_chunk(dcpl, 1, &chunk);
    H5Pset_shuffle(dcpl);
    H5Pset_deflate(dcpl, 4);
    H5Pset_obj_track_times(dcpl, 0);  // no timestamps: the same run gives the same bytes
    // A chunk cache of two chunks per dataset, fully written chunks evicted first (w0 = 1):
    // every write is one whole chunk, which leaves for the filters and the file when the next
    // one comes. HDF5's default 1 MiB per dataset would hold 32 chunks uncompressed (227 columns:
    // up to 227 MiB, all compressed at close); no cache at all was 2-3x slower here.
    const hid_t dapl = H5Pcreate(H5P_DATASET_ACCESS);
    H5Pset_chunk_cache(dapl, 101, 2 * kChunkRows * sizeof(double), 1.0);
    const hid_t space = H5Screate_simple(1, &zero, &unlimited);
    for (std::size_t i = 0; i < header.size(); ++i) {
      const hid_t d = H5Dcreate2(file_, header[i].c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, dcpl,
                                 dapl);
      if (d < 0) {
        H5Sclose(space);
        H5Pclose(dcpl);
        H5Pclose(dapl);
        fail("cannot create dataset '" + header[i] + "'", tmp_);
      }
      sets_.push_back(d);
      writeStringAttr(d, "unit", unit_list[i]);
    }
    H5Sclose(space);
    H5Pclose(dcpl);
    H5Pclose(dapl);
    writeStringsAttr(file_, "columns", header);
    writeStringsAttr(file_, "units", unit_list);
    writeStringAttr(file_, "maglev_version", MAGLEV_VERSION);
  } catch (...) {
    abandon();
    throw;
  }
  buf_.assign(columns_ * kChunkRows, 0.0);
}

H5Writer::~H5Writer() {
  if (!done_) abandon();
}

void H5Writer::row(const double* values, std::size_t n) {
  if (n != columns_) throw std::logic_error("H5Writer::row: wrong number of values");
  for (std::size_t c = 0; c < n; ++c) buf_[c * kChunkRows + buffered_] = values[c];
  ++rows_;
  if (++buffered_ == kChunkRows) flushBuffer();
}

void H5Writer::flushBuffer() {
  if (buffered_ == 0) return;
  const hsize_t start = rows_ - buffered_, count = buffered_, total = rows_;
  const hid_t mem = H5Screate_simple(1, &count, nullptr);
  for (std::size_t c = 0; c < columns_; ++c) {
    herr_t st = H5Dset_extent(sets_[c], &total);
    const hid_t fsp = st < 0 ? -1 : H5Dget_space(sets_[c]);
    if (fsp >= 0) {
      st = H5Sselect_hyperslab(fsp, H5S_SELECT_SET, &start, nullptr, &count, nullptr);
      if (st >= 0) st = H5Dwrite(sets_[c], H5T_NATIVE_DOUBLE, mem, fsp, H5P_DEFAULT, &buf_[c * kChunkRows]);
      H5Sclose(fsp);
    }
    if (st < 0 || fsp < 0) {
      H5Sclose(mem);
      fail("write error", tmp_);
    }
  }
  H5Sclose(mem);
  buffered_ = 0;
}

void H5Writer::close() noexcept {
  for (const hid_t d : sets_) H5Dclose(d);
  sets_.clear();
  if (file_ >= 0) H5Fclose(file_);
  file_ = -1;
}

void H5Writer::commit() {
  flushBuffer();
  {
    const hid_t sp = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(file_, "rows", H5T_STD_I64LE, sp, H5P_DEFAULT, H5P_DEFAULT);
    const auto n = static_cast<std::int64_t>(rows_);
    const herr_t st = a < 0 ? -1 : H5Awrite(a, H5T_NATIVE_INT64, &n);
    if (a >= 0) H5Aclose(a);
    H5Sclose(sp);
    if (st < 0) fail("cannot write attribute rows", tmp_);
  }
  for (const hid_t d : sets_) H5Dclose(d);
  sets_.clear();
  const herr_t st = H5Fclose(file_);
  file_ = -1;
  if (st < 0) fail("cannot close the file", tmp_);
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw std::runtime_error("cannot rename " + tmp_ + ": " + ec.message());
  done_ = true;
}

void H5Writer::abandon() {
  close();
  std::remove(tmp_.c_str());
  done_ = true;
}

H5Reader::H5Reader(const std::string& path) : path_(path) {
  quietHdf5();
  file_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (file_ < 0) throw std::runtime_error(path + ": cannot open as HDF5");
  try {
    names_ = readStringsAttr(file_, "columns");
    units_ = readStringsAttr(file_, "units");
    if (units_.size() != names_.size()) throw std::runtime_error("attributes columns and units differ in length");
    for (std::size_t c = 0; c < names_.size(); ++c) {
      const hid_t d = H5Dopen2(file_, names_[c].c_str(), H5P_DEFAULT);
      if (d < 0) throw std::runtime_error("no dataset '" + names_[c] + "'");
      sets_.push_back(d);
      const hid_t sp = H5Dget_space(d);
      const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(sp));
      H5Sclose(sp);
      if (c == 0) rows_ = n;
      if (n != rows_) throw std::runtime_error("dataset '" + names_[c] + "' has another length");
    }
  } catch (const std::exception& e) {
    for (const hid_t d : sets_) H5Dclose(d);
    H5Fclose(file_);
    throw std::runtime_error(path + ": not a maglev time series (" + e.what() + ")");
  }
}

H5Reader::~H5Reader() {
  for (const hid_t d : sets_) H5Dclose(d);
  if (file_ >= 0) H5Fclose(file_);
}

void H5Reader::read(std::size_t c, std::size_t start, std::size_t count, double* out) const {
  if (c >= sets_.size() || start + count > rows_) throw std::out_of_range("H5Reader::read");
  if (count == 0) return;
  const hsize_t s0 = start, n = count;
  const hid_t fsp = H5Dget_space(sets_[c]);
  const hid_t mem = H5Screate_simple(1, &n, nullptr);
  const bool ok = H5Sselect_hyperslab(fsp, H5S_SELECT_SET, &s0, nullptr, &n, nullptr) >= 0 &&
                  H5Dread(sets_[c], H5T_NATIVE_DOUBLE, mem, fsp, H5P_DEFAULT, out) >= 0;
  H5Sclose(mem);
  H5Sclose(fsp);
  if (!ok) throw std::runtime_error(path_ + ": cannot read dataset '" + names_[c] + "'");
}

}  // namespace maglev::io
