#include "maglev/io/mat_file.h"

#include <matio.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <stdexcept>

namespace maglev::io {

MatValue& MatValue::add(const std::string& name, MatValue v) {
  kind_ = Kind::structure;
  fields_.emplace_back(name, std::move(v));
  return fields_.back().second;
}

namespace {

/// A matio variable owned until it is handed to a container (or written and freed).
struct VarDeleter {
  void operator()(matvar_t* v) const { Mat_VarFree(v); }
};
using Var = std::unique_ptr<matvar_t, VarDeleter>;

Var make(const std::string& name, const MatValue& v) {
  switch (v.kind()) {
    case MatValue::Kind::matrix: {
      const Eigen::MatrixXd& m = v.matrix();  // column-major, as MATLAB
      size_t dims[2] = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
      return Var(Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                               const_cast<double*>(m.data()), 0));
    }
    case MatValue::Kind::text: {
      size_t dims[2] = {1, v.text().size()};
      return Var(Mat_VarCreate(name.c_str(), MAT_C_CHAR, MAT_T_UTF8, 2, dims,
                               const_cast<char*>(v.text().data()), 0));
    }
    case MatValue::Kind::strings: {
      size_t dims[2] = {v.strings().size(), 1};
      Var cell(Mat_VarCreate(name.c_str(), MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0));
      for (std::size_t i = 0; i < v.strings().size(); ++i) {
        Var s = make("", MatValue(v.strings()[i]));
        Mat_VarSetCell(cell.get(), static_cast<int>(i), s.release());
      }
      return cell;
    }
    case MatValue::Kind::structure: {
      std::vector<const char*> names;
      for (const auto& f : v.fields()) names.push_back(f.first.c_str());
      size_t dims[2] = {1, 1};
      Var st(Mat_VarCreateStruct(name.c_str(), 2, dims, names.data(), static_cast<unsigned>(names.size())));
      for (const auto& f : v.fields()) Mat_VarSetStructFieldByName(st.get(), f.first.c_str(), 0, make(f.first, f.second).release());
      return st;
    }
  }
  return nullptr;
}

/// The variable `name` or `name.field` of an open file (freed by the caller's holder).
struct Opened {
  mat_t* file = nullptr;
  matvar_t* top = nullptr;
  matvar_t* var = nullptr;
  ~Opened() {
    if (top) Mat_VarFree(top);
    if (file) Mat_Close(file);
  }
};

void openVar(Opened& o, const std::string& path, const std::string& name) {
  o.file = Mat_Open(path.c_str(), MAT_ACC_RDONLY);
  if (!o.file) throw std::runtime_error(path + ": cannot open the .mat file");
  const auto dot = name.find('.');
  o.top = Mat_VarRead(o.file, name.substr(0, dot).c_str());
  if (!o.top) throw std::runtime_error(path + ": no variable '" + name.substr(0, dot) + "'");
  o.var = dot == std::string::npos ? o.top : Mat_VarGetStructFieldByName(o.top, name.substr(dot + 1).c_str(), 0);
  if (!o.var) throw std::runtime_error(path + ": no field '" + name + "'");
}

std::string charData(const matvar_t* v) {
  return std::string(static_cast<const char*>(v->data), v->nbytes);
}

}  // namespace

void writeMat(PendingFile& file, const MatValue& top) {
  // matio writes by name: it reopens (and truncates) the PendingFile's own temporary file, which
  // is then renamed into place by the caller's commit, like every other output.
  file.finish();
  const std::string& tmp = file.tempPath();
  mat_t* f = Mat_CreateVer(tmp.c_str(), "maglev linearize (MATLAB 5.0 MAT-file)", MAT_FT_MAT5);
  if (!f) throw IoError(ioMessage(file.path(), "cannot create the .mat file", errno));
  bool ok = true;
  for (const auto& [name, value] : top.fields()) {
    Var v = make(name, value);
    ok = ok && v && Mat_VarWrite(f, v.get(), MAT_COMPRESSION_NONE) == 0;
  }
  const int err = errno;
  ok = Mat_Close(f) == 0 && ok;
  if (!ok) throw IoError(ioMessage(file.path(), "cannot write the .mat file", err));
}

void writeMat(const std::string& path, const MatValue& top) {
  PendingFile file(path);
  writeMat(file, top);
  file.commit();
}

Eigen::MatrixXd readMatMatrix(const std::string& path, const std::string& name) {
  Opened o;
  openVar(o, path, name);
  if (o.var->class_type != MAT_C_DOUBLE || o.var->rank != 2 || o.var->isComplex)
    throw std::runtime_error(path + ": '" + name + "' is not a real matrix");
  Eigen::MatrixXd m(static_cast<Eigen::Index>(o.var->dims[0]), static_cast<Eigen::Index>(o.var->dims[1]));
  if (m.size() > 0) std::copy_n(static_cast<const double*>(o.var->data), m.size(), m.data());
  return m;
}

std::vector<std::string> readMatStrings(const std::string& path, const std::string& name) {
  Opened o;
  openVar(o, path, name);
  if (o.var->class_type != MAT_C_CELL) throw std::runtime_error(path + ": '" + name + "' is not a cell array");
  std::vector<std::string> out;
  const std::size_t n = o.var->dims[0] * o.var->dims[1];
  for (std::size_t i = 0; i < n; ++i) {
    const matvar_t* c = Mat_VarGetCell(o.var, static_cast<int>(i));
    out.push_back(c && c->data ? charData(c) : std::string());
  }
  return out;
}

}  // namespace maglev::io
