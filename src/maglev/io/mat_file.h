#pragma once
/// MATLAB .mat files (level 5, readable by MATLAB and Octave's `load`) through Debian's matio:
/// a tree of named values, each a real matrix, a character string, a cell array of strings or a
/// struct of named values. Used by `maglev linearize` (docs/analysis.md).

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "maglev/io/files.h"

namespace maglev::io {

/// One value of a .mat file.
class MatValue {
 public:
  enum class Kind { matrix, text, strings, structure };
  MatValue() : kind_(Kind::structure) {}
  MatValue(Eigen::MatrixXd m) : kind_(Kind::matrix), matrix_(std::move(m)) {}  // NOLINT: implicit
  MatValue(double x) : kind_(Kind::matrix), matrix_(Eigen::MatrixXd::Constant(1, 1, x)) {}  // NOLINT
  MatValue(std::string s) : kind_(Kind::text), text_(std::move(s)) {}  // NOLINT
  MatValue(const char* s) : kind_(Kind::text), text_(s) {}  // NOLINT
  MatValue(std::vector<std::string> s) : kind_(Kind::strings), strings_(std::move(s)) {}  // NOLINT
  /// Adds a field (a struct's member, or a variable of the file when this is the top level).
  MatValue& add(const std::string& name, MatValue v);

  Kind kind() const { return kind_; }
  const Eigen::MatrixXd& matrix() const { return matrix_; }
  const std::string& text() const { return text_; }
  const std::vector<std::string>& strings() const { return strings_; }
  const std::vector<std::pair<std::string, MatValue>>& fields() const { return fields_; }

 private:
  Kind kind_;
  Eigen::MatrixXd matrix_;
  std::string text_;
  std::vector<std::string> strings_;
  std::vector<std::pair<std::string, MatValue>> fields_;
};

/// Writes every field of `top` as a variable of a level-5 .mat file into `file`'s temporary file
/// (io/files.h); the caller commits it (alone or with others). Throws IoError naming the file.
void writeMat(PendingFile& file, const MatValue& top);
/// The same through a PendingFile of its own, committed alone.
void writeMat(const std::string& path, const MatValue& top);

/// Reads a real matrix or a struct's real-matrix field (`name` or `name.field`) back; for tests.
Eigen::MatrixXd readMatMatrix(const std::string& path, const std::string& name);
/// Reads a cell array of strings (`name` or `name.field`) back; for tests.
std::vector<std::string> readMatStrings(const std::string& path, const std::string& name);

}  // namespace maglev::io
