#include "maglev/analysis/lti.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

namespace maglev::analysis {

namespace {

int indexOf(const std::vector<std::string>& names, const std::string& name, const char* what) {
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw std::invalid_argument(std::string("no ") + what + " named '" + name + "'");
  return static_cast<int>(it - names.begin());
}

}  // namespace

int Lti::input(const std::string& name) const { return indexOf(inputs, name, "input"); }
int Lti::output(const std::string& name) const { return indexOf(outputs, name, "output"); }
int Lti::state(const std::string& name) const { return indexOf(states, name, "state"); }

void Lti::check() const {
  const auto n = a.rows();
  const bool ok = a.cols() == n && b.rows() == n && c.cols() == n && d.rows() == c.rows() &&
                  d.cols() == b.cols() && static_cast<Eigen::Index>(states.size()) == n &&
                  static_cast<Eigen::Index>(state_groups.size()) == n &&
                  static_cast<Eigen::Index>(inputs.size()) == b.cols() &&
                  static_cast<Eigen::Index>(outputs.size()) == c.rows();
  if (!ok) throw std::logic_error("Lti: matrix sizes and name lists disagree");
}

Lti zeroOrderHold(const Lti& sys, double ts) {
  if (sys.discrete()) throw std::invalid_argument("zeroOrderHold: the block is already discrete");
  if (!(ts > 0.0)) throw std::invalid_argument("zeroOrderHold: the period must be positive");
  const int n = sys.nx(), m = sys.nu();
  Eigen::MatrixXd aug = Eigen::MatrixXd::Zero(n + m, n + m);
  aug.topLeftCorner(n, n) = sys.a * ts;
  aug.topRightCorner(n, m) = sys.b * ts;
  const Eigen::MatrixXd e = aug.exp();
  Lti out = sys;
  out.ts = ts;
  out.a = e.topLeftCorner(n, n);
  out.b = e.topRightCorner(n, m);
  return out;
}

Lti connect(const std::vector<const Lti*>& blocks, const std::vector<Wire>& wires,
            const std::vector<ExternalInput>& inputs, const std::vector<std::string>& outputs,
            std::vector<int>* offsets) {
  if (blocks.empty()) throw std::invalid_argument("connect: no blocks");
  const double ts = blocks.front()->ts;
  int nx = 0, nu = 0, ny = 0;
  std::map<std::string, int> in_index, out_index;
  if (offsets) offsets->clear();
  for (const Lti* b : blocks) {
    b->check();
    if (b->ts != ts) throw std::invalid_argument("connect: blocks with different sample periods");
    if (offsets) offsets->push_back(nx);
    for (int i = 0; i < b->nu(); ++i)
      if (!in_index.emplace(b->inputs[i], nu + i).second)
        throw std::invalid_argument("connect: two block inputs named '" + b->inputs[i] + "'");
    for (int i = 0; i < b->ny(); ++i)
      if (!out_index.emplace(b->outputs[i], ny + i).second)
        throw std::invalid_argument("connect: two block outputs named '" + b->outputs[i] + "'");
    nx += b->nx(), nu += b->nu(), ny += b->ny();
  }
  // The blocks side by side.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(nx, nx), b = Eigen::MatrixXd::Zero(nx, nu);
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(ny, nx), d = Eigen::MatrixXd::Zero(ny, nu);
  Lti out;
  out.ts = ts;
  int ox = 0, ou = 0, oy = 0;
  for (const Lti* blk : blocks) {
    a.block(ox, ox, blk->nx(), blk->nx()) = blk->a;
    b.block(ox, ou, blk->nx(), blk->nu()) = blk->b;
    c.block(oy, ox, blk->ny(), blk->nx()) = blk->c;
    d.block(oy, ou, blk->ny(), blk->nu()) = blk->d;
    out.states.insert(out.states.end(), blk->states.begin(), blk->states.end());
    out.state_groups.insert(out.state_groups.end(), blk->state_groups.begin(), blk->state_groups.end());
    ox += blk->nx(), ou += blk->nu(), oy += blk->ny();
  }
  auto find = [](const std::map<std::string, int>& m, const std::string& name, const char* what) {
    const auto it = m.find(name);
    if (it == m.end()) throw std::invalid_argument(std::string("connect: no block ") + what + " named '" + name + "'");
    return it->second;
  };
  Eigen::MatrixXd k = Eigen::MatrixXd::Zero(nu, ny), e = Eigen::MatrixXd::Zero(nu, static_cast<int>(inputs.size()));
  for (const Wire& w : wires) k(find(in_index, w.to, "input"), find(out_index, w.from, "output")) += 1.0;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    e(find(in_index, inputs[i].target, "input"), static_cast<int>(i)) += 1.0;
    out.inputs.push_back(inputs[i].name);
  }
  // y = C x + D (K y + E v)  =>  y = (I - D K)^-1 (C x + D E v).
  const Eigen::MatrixXd loop = Eigen::MatrixXd::Identity(ny, ny) - d * k;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(loop);
  if (!lu.isInvertible()) throw std::invalid_argument("connect: the interconnection has a singular algebraic loop");
  // (Eigen's solve binds a reference to the data of an empty right-hand side: skip it when there is
  // nothing to solve for, e.g. a block without states or a loop without external inputs.)
  const auto solve = [&lu, ny](const Eigen::MatrixXd& rhs) {
    return rhs.size() == 0 ? Eigen::MatrixXd(ny, rhs.cols()) : Eigen::MatrixXd(lu.solve(rhs));
  };
  const Eigen::MatrixXd yx = solve(c), yv = solve(d * e);
  out.a = a + b * k * yx;
  out.b = b * k * yv + b * e;
  Eigen::MatrixXd sel = Eigen::MatrixXd::Zero(static_cast<int>(outputs.size()), ny);
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    sel(static_cast<int>(i), find(out_index, outputs[i], "output")) = 1.0;
    out.outputs.push_back(outputs[i]);
  }
  out.c = sel * yx;
  out.d = sel * yv;
  out.check();
  return out;
}

Lti select(const Lti& sys, const std::vector<std::string>& inputs,
           const std::vector<std::string>& outputs) {
  Lti out = sys;
  out.b.resize(sys.nx(), static_cast<int>(inputs.size()));
  out.c.resize(static_cast<int>(outputs.size()), sys.nx());
  out.d.resize(static_cast<int>(outputs.size()), static_cast<int>(inputs.size()));
  out.inputs = inputs;
  out.outputs = outputs;
  for (std::size_t j = 0; j < inputs.size(); ++j) out.b.col(static_cast<int>(j)) = sys.b.col(sys.input(inputs[j]));
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const int r = sys.output(outputs[i]);
    out.c.row(static_cast<int>(i)) = sys.c.row(r);
    for (std::size_t j = 0; j < inputs.size(); ++j)
      out.d(static_cast<int>(i), static_cast<int>(j)) = sys.d(r, sys.input(inputs[j]));
  }
  return out;
}

Eigen::VectorXcd poles(const Lti& sys) {
  if (sys.nx() == 0) return Eigen::VectorXcd();
  Eigen::EigenSolver<Eigen::MatrixXd> es(sys.a, false);
  return es.eigenvalues();
}

bool stable(const Lti& sys) {
  const Eigen::VectorXcd p = poles(sys);
  for (int i = 0; i < p.size(); ++i)
    if (sys.discrete() ? !(std::abs(p(i)) < 1.0) : !(p(i).real() < 0.0)) return false;
  return true;
}

Eigen::VectorXcd solveShiftedHessenberg(const Eigen::MatrixXd& h, std::complex<double> s,
                                        Eigen::VectorXcd r) {
  const int n = static_cast<int>(h.rows());
  Eigen::MatrixXcd m = -h.cast<std::complex<double>>();
  m.diagonal().array() += s;
  for (int k = 0; k + 1 < n; ++k) {
    // Only row k+1 has an entry below the diagonal in column k.
    if (std::abs(m(k + 1, k)) > std::abs(m(k, k))) {
      m.row(k).segment(k, n - k).swap(m.row(k + 1).segment(k, n - k));
      std::swap(r(k), r(k + 1));
    }
    if (m(k, k) == std::complex<double>(0.0)) continue;
    const std::complex<double> f = m(k + 1, k) / m(k, k);
    m.row(k + 1).segment(k, n - k) -= f * m.row(k).segment(k, n - k);
    r(k + 1) -= f * r(k);
  }
  for (int k = n - 1; k >= 0; --k) {
    std::complex<double> v = r(k);
    for (int j = k + 1; j < n; ++j) v -= m(k, j) * r(j);
    r(k) = v / m(k, k);
  }
  return r;
}

FrequencyEvaluator::FrequencyEvaluator(const Lti& sys) : ts_(sys.ts) {
  sys.check();
  if (sys.nx() > 0) {
    Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(sys.a);
    h_ = hd.matrixH();
    q_ = hd.matrixQ();
  }
  cq_ = (sys.c * q_).cast<std::complex<double>>();
  qtb_ = (q_.transpose() * sys.b).cast<std::complex<double>>();
  d_ = sys.d.cast<std::complex<double>>();
}

std::complex<double> FrequencyEvaluator::variable(double omega) const {
  const std::complex<double> jw(0.0, omega);
  return ts_ > 0.0 ? std::exp(jw * ts_) : jw;
}

Eigen::MatrixXcd FrequencyEvaluator::at(double omega) const {
  const std::complex<double> s = variable(omega);
  Eigen::MatrixXcd out = d_;
  if (h_.rows() == 0) return out;
  for (int j = 0; j < qtb_.cols(); ++j) out.col(j) += cq_ * solveShiftedHessenberg(h_, s, qtb_.col(j));
  return out;
}

Eigen::VectorXcd FrequencyEvaluator::resolvent(double omega, const Eigen::VectorXcd& b) const {
  if (h_.rows() == 0) return Eigen::VectorXcd();
  const Eigen::MatrixXcd qc = q_.cast<std::complex<double>>();
  return qc * solveShiftedHessenberg(h_, variable(omega), qc.adjoint() * b);
}

Eigen::VectorXcd FrequencyEvaluator::atWith(double omega, const Eigen::VectorXcd& b,
                                           const Eigen::VectorXcd& d) const {
  if (h_.rows() == 0) return d;
  const Eigen::MatrixXcd qc = q_.cast<std::complex<double>>();
  return cq_ * solveShiftedHessenberg(h_, variable(omega), qc.adjoint() * b) + d;
}

}  // namespace maglev::analysis
