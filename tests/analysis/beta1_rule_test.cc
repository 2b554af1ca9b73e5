// RobustPI's beta1 design rule (analysis/beta1_rule.h, docs/model.md): the scan, the rule's
// argmax, the mirror split of the vehicle's eigenproblem, and the rule's results on the shipped
// scenarios (which the shipped RobustPI outputs depend on).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maglev/analysis/beta1_rule.h"
#include "maglev/io/config.h"
#include "maglev/io/scenario.h"
#include "maglev/plant/vehicle.h"

namespace maglev::analysis {
namespace {

TEST(Beta1Rule, Beta1MaximisesTheClosedLoopDamping) {
  const Scenario sc =
      loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/single_point_robustpi_sine.toml");
  const double beta1 = designBeta1(sc);
  ASSERT_GT(beta1, 10.0);
  ASSERT_LT(beta1, 600.0);
  const auto at = scanBeta1(sc, beta1, beta1, 1);
  ASSERT_EQ(at.size(), 1u);
  EXPECT_LT(at[0].max_real, 0.0) << "the designed loop must be stable";
  EXPECT_GT(at[0].min_damping, 0.0);
  const auto scan = scanBeta1(sc);  // the default grid, 10..600 in steps of 5
  ASSERT_EQ(scan.size(), 119u);
  double best = -1e9;
  for (const auto& d : scan) best = std::max(best, d.min_damping);
  EXPECT_GE(at[0].min_damping, best);
  // ... and no better beta1 within +-5 1/s at 0.5 1/s resolution (refined to 1 1/s).
  for (const auto& d : scanBeta1(sc, beta1 - 5.0, beta1 + 5.0, 21))
    EXPECT_LE(d.min_damping, at[0].min_damping + 2e-3) << d.beta1;
  // Necessary condition of SPEC 5: kp beta1 dF/du beats the negative stiffness, so too small a
  // beta1 is unstable.
  const auto low = scanBeta1(sc, 1.0, 1.0, 1);
  EXPECT_GT(low[0].max_real, 0.0);
}


// The vehicle's mirror: an involution that swaps left and right modules and units and turns
// the body's roll over.
TEST(Beta1Rule, VehicleMirrorIsAnInvolution) {
  using plant::Vehicle;
  for (int i = 0; i < Vehicle::kStates; ++i) {
    double s1 = 0.0, s2 = 0.0;
    const int j = Vehicle::mirrorState(i, s1);
    ASSERT_GE(j, 0);
    ASSERT_LT(j, Vehicle::kStates);
    EXPECT_EQ(Vehicle::mirrorState(j, s2), i) << i;
    EXPECT_EQ(s1 * s2, 1.0) << i;
    EXPECT_EQ(j % Vehicle::kDof == i % Vehicle::kDof, (i % Vehicle::kDof) < 3) << i;
  }
  double s = 0.0;
  EXPECT_EQ(Vehicle::mirrorState(Vehicle::kBodyRoll, s), Vehicle::kBodyRoll);
  EXPECT_EQ(s, -1.0);
  EXPECT_EQ(Vehicle::mirrorState(Vehicle::moduleZ(Vehicle::module(2, 0)), s),
            Vehicle::moduleZ(Vehicle::module(2, 1)));
  EXPECT_EQ(s, 1.0);
  EXPECT_EQ(Vehicle::mirrorState(Vehicle::kDof + Vehicle::modulePitch(Vehicle::module(4, 1)), s),
            Vehicle::kDof + Vehicle::modulePitch(Vehicle::module(4, 0)));
  for (int u = 0; u < Vehicle::kUnits; ++u) {
    const int v = Vehicle::mirrorUnit(u);
    EXPECT_EQ(Vehicle::mirrorUnit(v), u);
    // The same unit (front / rear) of the same bogie, other side.
    EXPECT_EQ(Vehicle::unitFirstCoil(v) / 4 / 2, Vehicle::unitFirstCoil(u) / 4 / 2) << u;
    EXPECT_NE(Vehicle::unitFirstCoil(v) / 4 % 2, Vehicle::unitFirstCoil(u) / 4 % 2) << u;
    EXPECT_EQ(v % 2, u % 2) << u;
  }
}

// The design of the paper's vehicle splits its eigenproblem into the mirror-symmetric and
// antisymmetric halves; the poles and the mode selection are those of the whole matrix.
TEST(Beta1Rule, MirrorSplitGivesTheWholeMatrixPoles) {
  const Scenario sc = loadScenario(std::string(MAGLEV_SOURCE_DIR) + "/scenarios/paper/straight_sine_robustpi.toml");
  ASSERT_TRUE(mirrorSymmetric(sc));
  const auto split = scanBeta1(sc, 10.0, 600.0, 119, EigenSplit::automatic);
  const auto full = scanBeta1(sc, 10.0, 600.0, 119, EigenSplit::full);
  ASSERT_EQ(split.size(), full.size());
  std::size_t best_split = 0, best_full = 0;
  double worst = 0.0;
  for (std::size_t k = 0; k < full.size(); ++k) {
    EXPECT_NEAR(split[k].min_damping, full[k].min_damping, 1e-9) << full[k].beta1;
    EXPECT_NEAR(split[k].max_real, full[k].max_real, 1e-9 * std::max(1.0, std::abs(full[k].max_real)))
        << full[k].beta1;
    worst = std::max(worst, std::abs(split[k].min_damping - full[k].min_damping));
    if (split[k].min_damping > split[best_split].min_damping) best_split = k;
    if (full[k].min_damping > full[best_full].min_damping) best_full = k;
  }
  EXPECT_EQ(best_split, best_full);
  EXPECT_LT(worst, 1e-9);  // 3.3e-13 when written
  // The shipped cases' design, before and after the split. It sits near a knife edge of the
  // rule (between 135 and 136 1/s one levitation mode's share crosses the 0.5 selection
  // threshold), so a change of the linear algebra's round-off could move it.
  EXPECT_EQ(designBeta1(sc), 139.0);
}

// The symmetry check the split relies on: 0 for a matrix that commutes with a signed
// permutation, and the relative size of a perturbation that breaks it.
TEST(Beta1Rule, MirrorAsymmetryDetectsABrokenSymmetry) {
  // Coordinates 0 <-> 1 swap, 2 is its own image with sign -1, 3 its own with +1.
  const std::vector<int> p = {1, 0, 2, 3};
  const std::vector<double> s = {1.0, 1.0, -1.0, 1.0};
  Eigen::MatrixXd x(4, 4);
  // Symmetric by construction: x(r, c) = s_r s_c x(p r, p c).
  x << 1.0, 2.0, 3.0, 4.0,
       2.0, 1.0, -3.0, 4.0,
       5.0, -5.0, 6.0, 0.0,
       7.0, 7.0, 0.0, 8.0;
  EXPECT_EQ(detail::mirrorAsymmetry(x, p, s, p, s), 0.0);
  Eigen::MatrixXd y = x;
  y(0, 3) += 1e-6;  // left and right no longer alike
  EXPECT_NEAR(detail::mirrorAsymmetry(y, p, s, p, s), 1e-6 / 8.0, 1e-12);
  Eigen::MatrixXd z = x;
  z(2, 0) = -z(2, 0);  // the antisymmetric coordinate's sign broken
  EXPECT_GT(detail::mirrorAsymmetry(z, p, s, p, s), 1.0);
}

}  // namespace
}  // namespace maglev::analysis
