#pragma once
/// Levitation force of one electromagnet coil (SPEC 2; paper eqs. 2, 4-6).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "maglev/io/scenario.h"
#include "maglev/simd.h"

namespace maglev::magnet {

/// Which of the paper's three force laws is used.
enum class ForceModel : std::uint8_t { classic, saturation, saturation_eddy };

/// Parses "classic" | "saturation" | "saturation+eddy".
ForceModel parseForceModel(const std::string& name);

/// Result flags of one force evaluation (checked at step boundaries as events).
struct ForceFlags {
  bool deep_saturation = false;  ///< current past the fit's peak I_peak(delta): envelope used
  bool out_of_fit = false;       ///< (delta, I) outside the declared domain of the fit
};

/// Constant, checked-once description of the force law; evaluation is a const function.
class LevitationForce {
 public:
  /// Builds the law from the scenario's force parameters (k = mu0 N^2 A / 4).
  explicit LevitationForce(const ForceParams& p);

  /// Saturation factor xi(delta, I) of eq. (4) (rational fit, Table 1), not clamped.
  double xi(double gap, double current) const {
    double num, den;
    xiParts(p_.data(), gap, current, num, den);
    return num / den;
  }

  /// Numerator and denominator of xi (Table 1's rational fit) with coefficients p[0..10]; the
  /// one place the fit is written (xi, the force laws and the vectorised batch call it).
  static void xiParts(const double* p, double d, double c, double& num, double& den) {
    num = p[0] + p[2] * d + p[4] * c + p[6] * d * d + p[8] * c * c + p[10] * d * c;
    den = 1.0 + p[1] * d + p[3] * c + p[5] * d * d + p[7] * c * c + p[9] * d * c;
  }

  /// eq. (6) from xi's parts, with xi = N/D folded into one division: N phi k I^2 / (D delta^2),
  /// floored at 0 (d floored at the minimum gap, cur limited to the envelope); a NaN (from a NaN
  /// gap, current or phi) stays NaN instead of being floored to a plausible 0 N.
  static double saturatedFrom(double num, double den, double d, double cur, double phi, double k) {
    const double f = num * phi * k * cur * cur / (den * (d * d));
    return f > 0.0 ? f : (f == f ? 0.0 : f);
  }

  /// Force [N] of one coil, eq. (6): lambda k I^2 / delta^2 with lambda = xi * phi
  /// (xi = 1 for `classic`), monotone envelope past the peak of xi I^2, floored at 0.
  /// `phi` is this coil's eddy factor: the plant passes 1 unless the model has eddy currents.
  /// `flags` (optional) reports envelope and fit-domain use.
  double force(double gap, double current, double phi, ForceFlags* flags = nullptr) const {
    const double d = minGap(gap);
    double cur = current;
    if (model_ == ForceModel::classic) {
      if (flags) flags->out_of_fit = false, flags->deep_saturation = false;
      return classicForce(d, cur);
    }
    const double peak = peakCurrent(d);
    const bool deep = cur > peak;
    if (deep) cur = peak;
    if (flags) {
      flags->deep_saturation = deep;
      flags->out_of_fit = gap < gap_min_ || gap > gap_max_ || current < 0.0 || current > current_max_;
    }
    return saturated(d, cur, phi);
  }

  /// Forces [N] of `n` coils that share one gap and one current (coils in series on one magnet,
  /// differing only in phi): out[i] = force(gap, current, phi[i], flags), the same bits, with the
  /// envelope and the rational law's numerator and denominator evaluated once.
  void forcesShared(double gap, double current, const double* phi, double* out, int n,
                    ForceFlags* flags = nullptr) const {
    const double d = minGap(gap);
    if (model_ == ForceModel::classic) {
      if (flags) flags->out_of_fit = false, flags->deep_saturation = false;
      const double f = classicForce(d, current);
      for (int i = 0; i < n; ++i) out[i] = f;
      return;
    }
    const double peak = peakCurrent(d);
    const bool deep = current > peak;
    const double cur = deep ? peak : current;
    if (flags) {
      flags->deep_saturation = deep;
      flags->out_of_fit = gap < gap_min_ || gap > gap_max_ || current < 0.0 || current > current_max_;
    }
    double num, den;
    xiParts(p_.data(), d, cur, num, den);
    for (int i = 0; i < n; ++i) out[i] = saturatedFrom(num, den, d, cur, phi[i], k_);
  }

  /// Forces [N] of `n` coils at once: out[i] = force(gap[i], current[i], phi[i]), the same
  /// values bit for bit, written as branch-free loops (the envelope's table lookup is the only
  /// indexed load) so the compiler can vectorise them; on x86-64 with GCC the rational law is
  /// compiled for AVX-512 and AVX2 too and chosen at run time (no FMA contraction, so the same
  /// bits). With `deep` and `out_of_fit` (both or neither), also the flags of force().
  void forces(const double* gap, const double* current, const double* phi, double* out, int n,
               bool* deep = nullptr, bool* out_of_fit = nullptr) const;

  /// Current I_peak(delta) [A] maximising xi(delta, I) I^2 (the saturation envelope), or
  /// +inf for `classic`; NaN for a NaN gap.
  double peakCurrent(double gap) const {
    if (model_ == ForceModel::classic) return gap == gap ? kInf : gap;
    // Values, not references (std::clamp / std::min), so that the batch loop has no branches.
    double x = (gap - table_gap0_) * table_inv_dgap_;
    x = x > 0.0 ? x : 0.0;
    x = x < kLastNode ? x : kLastNode;
    int i = static_cast<int>(x);
    i = i < kPeakTableSize - 2 ? i : kPeakTableSize - 2;
    const double f = x - i;
    const double a = peak_table_[i], b = peak_table_[i + 1];
    const double v = a + f * (b - a);
    // No peak below the search limit at either node: no envelope (inf, never NaN from inf - inf).
    // A NaN gap gives NaN (a select, not a branch), not the table's first node.
    return gap != gap ? gap : (a == kInf || b == kInf) ? kInf : v;
  }

  /// Current [A] at which `force(gap, I, phi)` equals `load` [N] (bisection; the envelope
  /// makes force monotone in I). Throws std::domain_error when the load cannot be carried.
  double equilibriumCurrent(double gap, double load, double phi = 1.0) const;

  /// True when the tabulated I_peak(delta) never falls as the gap grows (the batch's fast path).
  bool peakRisesWithGap() const { return peak_monotone_; }

  /// k = mu0 N^2 A / 4 [N m^2 / A^2].
  double k() const { return k_; }
  ForceModel model() const { return model_; }
  /// True when eddy attenuation applies (model saturation+eddy).
  bool usesEddy() const { return model_ == ForceModel::saturation_eddy; }

 private:
  /// d(xi I^2)/dI divided by I times D^2: its sign tells whether xi I^2 still rises at I.
  double riseIndicator(double gap, double current) const;
  /// Fills peak_table_: per gap node, a coarse scan of xi I^2 for its global maximum, refined
  /// by bisection on its derivative.
  void buildPeakTable();

  static constexpr double kMinGap = 1.0e-4;  // guard against division by zero [m]
  static constexpr double kInf = std::numeric_limits<double>::infinity();
  /// max(gap, kMinGap) as a value (NaN stays NaN, as with std::max(gap, kMinGap)).
  static double minGap(double gap) { return gap < kMinGap ? kMinGap : gap; }

  /// eq. (2), the classic law k I^2 / delta^2 (d already floored at kMinGap).
  double classicForce(double d, double cur) const { return k_ * cur * cur / (d * d); }

  /// saturatedFrom() for one coil.
  double saturated(double d, double cur, double phi) const {
    double num, den;
    xiParts(p_.data(), d, cur, num, den);
    return saturatedFrom(num, den, d, cur, phi, k_);
  }
  ForceModel model_;
  double k_;
  std::array<double, 11> p_;
  double gap_min_, gap_max_, current_max_;
  // I_peak(delta) table on a uniform gap grid (precomputed once), linear interpolation.
  static constexpr int kPeakTableSize = 2001;
  static constexpr double kLastNode = kPeakTableSize - 1;
  double table_gap0_ = 0.0, table_dgap_ = 0.0, table_inv_dgap_ = 0.0;
  std::array<double, kPeakTableSize> peak_table_{};
  bool peak_monotone_ = false;  // table non-decreasing in the gap (inf counts as largest)
};

/// Eddy-current factor of the leading coil, SPEC 2:
/// phi_lead(v) = 1 - (v tau / L) (1 - exp(-L / (v tau))), phi_lead(0) = 1.
double eddyFactorLead(double speed, double tau, double coil_length);

}  // namespace maglev::magnet
