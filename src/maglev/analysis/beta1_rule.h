#pragma once
/// Design rule for RobustPI's filter gain beta1 (SPEC 5 leaves it open; docs/model.md):
/// linearise the closed loop of the scenario's plant (flat track, target gap, static current:
/// the nominal point, not the operating point of analysis/operating_point.h, so that the rule
/// and the shipped RobustPI runs stay as they were) with the constant-gain part of the law,
/// u = kp (omega + theta int omega), I = sqrt(u), continuous time, and pick the beta1 on a grid
/// that maximises the smallest damping ratio of its levitation poles.

#include <vector>

#include <Eigen/Core>

#include "maglev/io/scenario.h"

namespace maglev::analysis {

/// One point of the design scan.
struct DesignPoint {
  double beta1;         ///< [1/s]
  double min_damping;   ///< smallest -Re(p)/|p| over the closed-loop poles [-]
  double max_real;      ///< largest Re(p) [1/s] (> 0: unstable)
};

/// How the closed loop's eigenproblem is solved: `automatic` splits it into the mirror-symmetric
/// and antisymmetric halves when the linearised vehicle is left-right symmetric (about a quarter
/// of the work; the same poles to round-off), `full` always solves the whole matrix.
enum class EigenSplit { automatic, full };

/// Scans beta1 over [lo, hi] in `steps` points and returns the closed-loop figures.
std::vector<DesignPoint> scanBeta1(const Scenario& sc, double lo = 10.0, double hi = 600.0,
                                   int steps = 119, EigenSplit split = EigenSplit::automatic);

/// True when the scenario's linearised plant is left-right mirror symmetric (the vehicle with
/// the same parameters on both sides), so that `automatic` splits the eigenproblem.
bool mirrorSymmetric(const Scenario& sc);

/// The design rule's beta1 for this scenario: argmax of min_damping over the default scan,
/// refined to 1 1/s.
double designBeta1(const Scenario& sc);
/// The same without the per-process cache.
double designBeta1Uncached(const Scenario& sc);

/// The filter gain a RobustPI run uses: controller.robustpi.beta1 when positive, else the rule's.
double resolvedBeta1(const Scenario& sc);

namespace detail {
/// Largest |X(r, c) - s_r s_c X(P r, P c)| relative to X's largest entry, with (pr, sr) and
/// (pc, sc) the mirror images and signs of X's rows and columns: 0 for a mirror-symmetric X.
double mirrorAsymmetry(const Eigen::MatrixXd& x, const std::vector<int>& pr,
                       const std::vector<double>& sr, const std::vector<int>& pc,
                       const std::vector<double>& sc);
}  // namespace detail

}  // namespace maglev::analysis
