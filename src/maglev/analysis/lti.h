#pragma once
/// Linear time-invariant blocks with named states, inputs and outputs, and the operations the
/// analysis composes them with: zero-order-hold discretisation, interconnection by signal names,
/// poles and frequency responses (docs/analysis.md).
///   continuous (ts = 0): x' = A x + B u,        y = C x + D u
///   discrete (ts > 0):   x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k]

#include <complex>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace maglev::analysis {

/// One linear block (or an interconnection of blocks). Names are unique within each list.
struct Lti {
  Eigen::MatrixXd a, b, c, d;
  double ts = 0.0;                       ///< sample period [s]; 0 = continuous time
  std::vector<std::string> states;       ///< one name per state ("module_z_1L", ...)
  std::vector<std::string> state_groups;  ///< the coordinate each state belongs to ("module 1L bounce")
  std::vector<std::string> inputs, outputs;

  int nx() const { return static_cast<int>(a.rows()); }
  int nu() const { return static_cast<int>(b.cols()); }
  int ny() const { return static_cast<int>(c.rows()); }
  bool discrete() const { return ts > 0.0; }
  /// Index of a named input / output / state; throws std::invalid_argument naming it.
  int input(const std::string& name) const;
  int output(const std::string& name) const;
  int state(const std::string& name) const;
  /// Throws std::logic_error when the sizes of the matrices and name lists disagree.
  void check() const;
};

/// Exact zero-order-hold discretisation at period `ts`: A_d = e^(A ts), B_d = int_0^ts e^(A s) ds B
/// (the top blocks of the exponential of [[A, B], [0, 0]] ts; Eigen's MatrixFunctions), C and D
/// unchanged. Requires a continuous block.
Lti zeroOrderHold(const Lti& sys, double ts);

/// An external input of an interconnection: the new input `name` is added to the block input
/// `target` (which may also be fed by a wire: then both add).
struct ExternalInput {
  std::string name, target;
};

/// A wire from a block output to a block input (inputs sum when several wires feed one).
struct Wire {
  std::string from, to;
};

/// The interconnection of `blocks` (all continuous or all with the same ts): block inputs
/// u = K y + E v, with y every block output, v the external inputs; the algebraic loop through
/// the blocks' D is solved ((I - D K) must be invertible: else std::invalid_argument). States
/// are the blocks' in order (block k's first state at `offsets[k]` when given). Outputs are the
/// named block outputs. Block inputs fed by neither a wire nor an external input are zero.
Lti connect(const std::vector<const Lti*>& blocks, const std::vector<Wire>& wires,
            const std::vector<ExternalInput>& inputs, const std::vector<std::string>& outputs,
            std::vector<int>* offsets = nullptr);

/// The block restricted to some inputs and outputs (by name, in the order given).
Lti select(const Lti& sys, const std::vector<std::string>& inputs,
           const std::vector<std::string>& outputs);

/// Eigenvalues of A (poles of the block).
Eigen::VectorXcd poles(const Lti& sys);

/// True when every pole is strictly inside the stability region (Re < 0, or |z| < 1).
bool stable(const Lti& sys);

/// Frequency responses of a block at many angular frequencies [rad/s], evaluated through one
/// Hessenberg reduction of A (each frequency then costs O(n^2)): H(s) = C (sI - A)^-1 B + D with
/// s = j omega, or z = e^(j omega ts) for a discrete block.
class FrequencyEvaluator {
 public:
  explicit FrequencyEvaluator(const Lti& sys);
  /// H at one angular frequency: ny x nu.
  Eigen::MatrixXcd at(double omega) const;
  /// H with a given complex input vector b (n) and feedthrough d (ny) instead of B and D:
  /// C (sI - A)^-1 b + d.
  Eigen::VectorXcd atWith(double omega, const Eigen::VectorXcd& b, const Eigen::VectorXcd& d) const;
  /// The resolvent (sI - A)^-1 b at s = j omega (or z = e^(j omega ts)).
  Eigen::VectorXcd resolvent(double omega, const Eigen::VectorXcd& b) const;
  /// The complex frequency variable s = j omega or z = e^(j omega ts).
  std::complex<double> variable(double omega) const;

 private:
  Eigen::MatrixXd h_, q_;  // A = Q H Q^T, H upper Hessenberg
  Eigen::MatrixXcd cq_, qtb_;
  Eigen::MatrixXcd d_;
  double ts_;
};

/// Solves (s I - H) y = r for an upper Hessenberg H by Gaussian elimination with partial pivoting
/// between adjacent rows (O(n^2)); exposed for tests.
Eigen::VectorXcd solveShiftedHessenberg(const Eigen::MatrixXd& h, std::complex<double> s,
                                        Eigen::VectorXcd r);

}  // namespace maglev::analysis
