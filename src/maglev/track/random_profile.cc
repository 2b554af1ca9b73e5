#include "maglev/track/random_profile.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

namespace maglev::track {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;
/// Bands per block: the inner loop runs over these lanes with one accumulator each, so the sum
/// order is fixed (deterministic) and the loop vectorises without reassociation.
constexpr std::size_t kLanes = 8;
/// Samples between exact re-anchoring of the rotation recurrence (bounds its round-off growth).
constexpr std::size_t kReanchor = 1000;

/// kLanes bands in structure-of-arrays form: state c = a e^{i theta}, step r = e^{i Omega ds}.
struct alignas(64) BandBlock {
  double cr[kLanes];  ///< Re c
  double ci[kLanes];  ///< Im c
  double rr[kLanes];  ///< Re r
  double ri[kLanes];  ///< Im r
  double w[kLanes];   ///< Omega [rad/m]
};

struct Bands {
  std::vector<double> omega, amplitude, phase;
};

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("random profile: " + what);
}

void checkSpec(const RandomProfileSpec& p) {
  require(std::isfinite(p.A_v) && p.A_v > 0.0, "A_v must be finite and > 0, got " +
                                                   std::to_string(p.A_v));
  require(std::isfinite(p.Omega_c) && p.Omega_c > 0.0,
          "Omega_c must be finite and > 0, got " + std::to_string(p.Omega_c));
  require(std::isfinite(p.Omega_r) && p.Omega_r >= 0.0,
          "Omega_r must be finite and >= 0, got " + std::to_string(p.Omega_r));
  require(std::isfinite(p.lambda_min) && std::isfinite(p.lambda_max) && p.lambda_min > 0.0 &&
              p.lambda_max > p.lambda_min,
          "need 0 < lambda_min < lambda_max, got " + std::to_string(p.lambda_min) + ", " +
              std::to_string(p.lambda_max));
  require(p.bands >= 1, "bands must be >= 1, got " + std::to_string(p.bands));
  require(std::isfinite(p.grid) && p.grid > 0.0,
          "grid must be finite and > 0, got " + std::to_string(p.grid));
  require(std::isfinite(p.peak), "peak must be finite");
}

/// Band centres, amplitudes sqrt(2 S dOmega) and phases (SPEC 6); `dOmega` returned too.
Bands makeBands(const RandomProfileSpec& p, double& dOmega) {
  const double lo = kTwoPi / p.lambda_max, hi = kTwoPi / p.lambda_min;
  const auto n = static_cast<std::size_t>(p.bands);
  dOmega = (hi - lo) / static_cast<double>(n);
  Bands b;
  b.omega.resize(n);
  b.amplitude.resize(n);
  b.phase.resize(n);
  std::mt19937_64 gen(p.seed);
  for (std::size_t k = 0; k < n; ++k) {
    b.omega[k] = lo + (static_cast<double>(k) + 0.5) * dOmega;
    b.amplitude[k] = std::sqrt(2.0 * germanLowPsd(b.omega[k], p.A_v, p.Omega_c, p.Omega_r) *
                               dOmega);
    // Uniform in [0, 1) from the top 53 bits, by hand (portable across standard libraries).
    const double u = static_cast<double>(gen() >> 11) * 0x1.0p-53;
    b.phase[k] = kTwoPi * u;
  }
  return b;
}

}  // namespace

double germanLowPsd(double Omega, double A_v, double Omega_c, double Omega_r) {
  const double w2 = Omega * Omega;
  return A_v * Omega_c * Omega_c / ((w2 + Omega_r * Omega_r) * (w2 + Omega_c * Omega_c));
}

double SampledProfile::eval(double s, double* dz_ds) const {
  const std::size_t n = z.size();
  if (n < 2 || dz.size() != n || !(s >= s0) || !(s <= s0 + static_cast<double>(n - 1) * ds)) {
    if (dz_ds) *dz_ds = 0.0;
    return 0.0;
  }
  const double inv = inv_ds > 0.0 ? inv_ds : 1.0 / ds;  // multiply, not divide, per call
  const double u = (s - s0) * inv;
  // Exactly on a node (as s0 + i ds): the node's own values, bit for bit.
  const double r = std::floor(u + 0.5);
  if (r <= static_cast<double>(n - 1)) {
    const auto ir = static_cast<std::size_t>(r);
    if (s0 + r * ds == s) {
      if (dz_ds) *dz_ds = dz[ir];
      return z[ir];
    }
  }
  std::size_t i = static_cast<std::size_t>(u);
  if (i > n - 2) i = n - 2;
  const double t = std::clamp(u - static_cast<double>(i), 0.0, 1.0);
  const double t2 = t * t, t3 = t2 * t;
  const double z0 = z[i], z1 = z[i + 1];
  const double m0 = dz[i] * ds, m1 = dz[i + 1] * ds;  // slopes per unit t
  const double h00 = 2.0 * t3 - 3.0 * t2 + 1.0, h10 = t3 - 2.0 * t2 + t;
  const double h01 = -2.0 * t3 + 3.0 * t2, h11 = t3 - t2;
  if (dz_ds) {
    const double d00 = 6.0 * t2 - 6.0 * t, d10 = 3.0 * t2 - 4.0 * t + 1.0;
    const double d11 = 3.0 * t2 - 2.0 * t;
    *dz_ds = (d00 * (z0 - z1) + d10 * m0 + d11 * m1) * inv;  // d01 = -d00
  }
  return h00 * z0 + h10 * m0 + h01 * z1 + h11 * m1;
}

SampledProfile synthesizeRandomProfile(const RandomProfileSpec& spec, double s_begin,
                                       double s_end) {
  checkSpec(spec);
  require(std::isfinite(s_begin) && std::isfinite(s_end) && s_end >= s_begin,
          "need finite s_begin <= s_end, got " + std::to_string(s_begin) + ", " +
              std::to_string(s_end));
  const double cells = std::ceil((s_end - s_begin) / spec.grid);
  require(cells < 2.0e9, "too many grid points (" + std::to_string(cells) + ")");
  const std::size_t n = std::max<std::size_t>(2, static_cast<std::size_t>(cells) + 1);

  double dOmega = 0.0;
  const Bands bands = makeBands(spec, dOmega);
  const std::size_t nb = bands.omega.size();
  const std::size_t nblocks = (nb + kLanes - 1) / kLanes;
  std::vector<BandBlock> blk(nblocks);
  for (std::size_t b = 0; b < nblocks; ++b) {
    for (std::size_t l = 0; l < kLanes; ++l) {
      const std::size_t k = b * kLanes + l;
      BandBlock& B = blk[b];
      B.cr[l] = B.ci[l] = B.ri[l] = B.w[l] = 0.0;  // padding lanes: a = 0, r = 1
      B.rr[l] = 1.0;
      if (k < nb) {
        B.w[l] = bands.omega[k];
        B.rr[l] = std::cos(bands.omega[k] * spec.grid);
        B.ri[l] = std::sin(bands.omega[k] * spec.grid);
      }
    }
  }

  SampledProfile out;
  out.s0 = s_begin;
  out.ds = spec.grid;
  out.inv_ds = 1.0 / spec.grid;
  out.z.resize(n);
  out.dz.resize(n);
  for (std::size_t j = 0; j < n; ++j) {
    if (j % kReanchor == 0) {
      // Exact state a_k e^{i (Omega_k s_j + phi_k)} at s_j = s_begin + j ds.
      const double s = s_begin + static_cast<double>(j) * spec.grid;
      for (std::size_t k = 0; k < nb; ++k) {
        const double th = bands.omega[k] * s + bands.phase[k];
        blk[k / kLanes].cr[k % kLanes] = bands.amplitude[k] * std::cos(th);
        blk[k / kLanes].ci[k % kLanes] = bands.amplitude[k] * std::sin(th);
      }
    }
    double acc_z[kLanes] = {}, acc_d[kLanes] = {};
    for (BandBlock& B : blk) {
      for (std::size_t l = 0; l < kLanes; ++l) {
        const double cr = B.cr[l], ci = B.ci[l];
        acc_z[l] += cr;
        acc_d[l] += B.w[l] * ci;
        B.cr[l] = cr * B.rr[l] - ci * B.ri[l];
        B.ci[l] = cr * B.ri[l] + ci * B.rr[l];
      }
    }
    double sz = 0.0, sd = 0.0;
    for (std::size_t l = 0; l < kLanes; ++l) {
      sz += acc_z[l];
      sd += acc_d[l];
    }
    out.z[j] = sz;   // sum a cos(theta)
    out.dz[j] = -sd;  // d/ds: -sum a Omega sin(theta)
  }

  if (spec.peak > 0.0) {
    double zmax = 0.0;
    for (double v : out.z) zmax = std::max(zmax, std::abs(v));
    if (zmax > 0.0) {
      const double scale = spec.peak / zmax;
      for (double& v : out.z) v *= scale;
      for (double& v : out.dz) v *= scale;
    }
  }
  return out;
}

double naturalRms(const RandomProfileSpec& spec) {
  checkSpec(spec);
  double dOmega = 0.0;
  const Bands bands = makeBands(spec, dOmega);
  double var = 0.0;
  for (double w : bands.omega) var += germanLowPsd(w, spec.A_v, spec.Omega_c, spec.Omega_r) * dOmega;
  return std::sqrt(var);
}

}  // namespace maglev::track
