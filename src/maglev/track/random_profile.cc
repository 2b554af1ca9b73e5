#include "maglev/track/random_profile.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>

#include "maglev/simd.h"

namespace maglev::track {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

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

namespace {

/// The cubic Hermite value z and slope dz at t in [0, 1] between nodes (z0, d0) and (z1, d1) of
/// a grid of step h (inv = 1/h): the one formula both the scalar and the batch reads use.
[[gnu::always_inline]] inline void hermiteAt(double t, double z0, double d0, double z1, double d1,
                                             double h, double inv, double& z, double& dz) {
  const double t2 = t * t, t3 = t2 * t;
  const double m0 = d0 * h, m1 = d1 * h;  // slopes per unit t
  const double h00 = 2.0 * t3 - 3.0 * t2 + 1.0, h10 = t3 - 2.0 * t2 + t;
  const double h01 = -2.0 * t3 + 3.0 * t2, h11 = t3 - t2;
  const double d00 = 6.0 * t2 - 6.0 * t, d10 = 3.0 * t2 - 4.0 * t + 1.0;
  const double d11 = 3.0 * t2 - 2.0 * t;
  dz = (d00 * (z0 - z1) + d10 * m0 + d11 * m1) * inv;  // d01 = -d00
  z = h00 * z0 + h10 * m0 + h01 * z1 + h11 * m1;
}

/// Cubic Hermite interpolation (SampledProfile::eval's contract) on the grid s0 + i ds with n
/// nodes, read through node(i, z_i, dz_i): the one definition both profile kinds use.
template <class Node>
double hermite(double s, double s0, double ds, double inv_ds, std::size_t n, const Node& node,
               double* dz_ds) {
  if (n < 2 || !(s >= s0) || !(s <= s0 + static_cast<double>(n - 1) * ds)) {
    if (dz_ds) *dz_ds = 0.0;
    return 0.0;
  }
  const double inv = inv_ds > 0.0 ? inv_ds : 1.0 / ds;  // multiply, not divide, per call
  const double u = (s - s0) * inv;  // >= 0 here, so a cast to an integer is floor (exactly,
                                     // and without a libm call on the SSE2 baseline)
  // Exactly on a node (as s0 + i ds): the node's own values, bit for bit.
  const auto ir = static_cast<std::size_t>(u + 0.5);
  const auto r = static_cast<double>(ir);
  if (ir <= n - 1) {
    if (s0 + r * ds == s) {
      double zr, dzr;
      node(ir, zr, dzr);
      if (dz_ds) *dz_ds = dzr;
      return zr;
    }
  }
  std::size_t i = static_cast<std::size_t>(u);
  if (i > n - 2) i = n - 2;
  const double t = std::clamp(u - static_cast<double>(i), 0.0, 1.0);
  double z0, z1, d0, d1;
  node(i, z0, d0);
  node(i + 1, z1, d1);
  double z, dz;
  hermiteAt(t, z0, d0, z1, d1, ds, inv, z, dz);
  if (dz_ds) *dz_ds = dz;
  return z;
}

}  // namespace

double SampledProfile::eval(double s, double* dz_ds) const {
  if (!std::isfinite(s)) {  // propagated: not "outside the grid, 0"
    if (dz_ds) *dz_ds = std::numeric_limits<double>::quiet_NaN();
    return std::numeric_limits<double>::quiet_NaN();
  }
  const std::size_t n = dz.size() == z.size() ? z.size() : 0;
  return hermite(
      s, s0, ds, inv_ds, n,
      [this](std::size_t i, double& zi, double& dzi) { zi = z[i], dzi = dz[i]; }, dz_ds);
}

namespace {

/// Where s falls on the grid g0 + i h (nodes 0 .. last, g0 + last h = s_end) for the batch
/// reads: inside the grid; on node ir exactly (`exact`) and whether that node is the cell's
/// lower one; the cell i (at most last - 1) and the position t in it. `odd`: on a node that is
/// neither i nor i + 1, which the batch reads leave to eval. Branch-free, so that the callers'
/// loops vectorise.
struct GridPoint {
  int inside, exact, lower, odd;  // 0 / 1 (int, not bool: bool members kept GCC from vectorising)
  int i;
  double t;
};
[[gnu::always_inline]] inline GridPoint locate(double s, double g0, double h, double inv,
                                               double s_end, int last) {
  GridPoint p;
  p.inside = (s >= g0) & (s <= s_end);  // & not &&: no branch
  const double sc = p.inside != 0 ? s : g0;
  const double u = (sc - g0) * inv;  // >= 0: the int conversion is floor
  const int ir = static_cast<int>(u + 0.5);
  p.exact = (ir <= last) & (g0 + static_cast<double>(ir) * h == sc);
  int i = static_cast<int>(u);
  i = i > last - 1 ? last - 1 : i;
  const double tu = u - static_cast<double>(i);
  p.t = tu < 0.0 ? 0.0 : 1.0 < tu ? 1.0 : tu;  // std::clamp(tu, 0, 1)
  p.i = i;
  p.lower = ir == i;
  p.odd = p.inside & p.exact & !p.lower & (ir != i + 1);
  return p;
}

/// SampledProfile::evalAt's loop: hermite() with its branches turned into selects (every lane
/// computes both the node value and the interpolation at a clamped position and keeps the one
/// eval would return), so that it vectorises (AVX2 gathers). Indices are int (n < 2^31:
/// ProfileSynth's limit), whose conversion from double vectorises. Returns nonzero if some
/// point lies on a node that is not i or i + 1 (only on a grid far from its origin, where u
/// carries more rounding than half a cell): the caller then takes eval's own path.
/// Z, D hold nodes base .. base + held - 1 (the whole profile: base 0, held n); the caller makes
/// sure that they include nodes i and i + 1 of every point inside the profile (the loads of the
/// points outside, whose values are discarded, are clamped into the held range).
MAGLEV_TARGET_CLONES int hermiteBatch(double pos, const double* __restrict off, std::size_t count,
                                      const double* __restrict Z, const double* __restrict D,
                                      int base, int held, int last, double g0, double h,
                                      double inv, double s_end, double* __restrict zo,
                                      double* __restrict dzo) {
  int odd = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const GridPoint p = locate(pos + off[k], g0, h, inv, s_end, last);
    int li = p.i - base;
    li = li < 0 ? 0 : li > held - 2 ? held - 2 : li;
    const double z0 = Z[li], z1 = Z[li + 1];
    const double d0 = D[li], d1 = D[li + 1];
    double zh, dh;
    hermiteAt(p.t, z0, d0, z1, d1, h, inv, zh, dh);
    odd |= static_cast<int>(p.odd);
    const double ze = p.lower ? z0 : z1, de = p.lower ? d0 : d1;
    zo[k] = p.inside ? (p.exact ? ze : zh) : 0.0;
    dzo[k] = p.inside ? (p.exact ? de : dh) : 0.0;
  }
  return odd;
}

#if MAGLEV_INTERLEAVED_READ
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // internal vectors passed by value: no ABI boundary
typedef double V8 __attribute__((vector_size(64)));  // GCC vector extension: 8 lanes
typedef double V4 __attribute__((vector_size(32)));  // one cell: z_i, dz_i, z_i+1, dz_i+1

/// Points per call of hermiteInterleaved (RailProbe pads to whole 8-point groups, at most 64).
constexpr std::size_t kInterleavedMax = 64;

/// hermiteBatch over the whole profile held interleaved, ZD = z_0, dz_0, z_1, dz_1, ..., for
/// count <= 64 points, a multiple of 8. Three loops: the positions, cells and selection flags
/// (vectorised by the compiler, as hermiteBatch); the nodes, eight points at a time, a point's
/// two nodes one 4-double load and eight of them transposed into lanes (where hermiteBatch
/// loads 32 values one by one); the interpolation and the selection (vectorised). The same
/// operations per point as hermiteBatch, so the same bits; returns nonzero in the same case.
MAGLEV_TARGET_CLONES int hermiteInterleaved(double pos, const double* __restrict off,
                                            std::size_t count, const double* __restrict ZD, int n,
                                            double g0, double h, double inv, double s_end,
                                            double* __restrict zo, double* __restrict dzo) {
  alignas(64) double tt[kInterleavedMax], use_node[kInterleavedMax], lower[kInterleavedMax];
  alignas(64) double inside[kInterleavedMax];
  alignas(64) int cell[kInterleavedMax];
  const int last = n - 1;
  int odd = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const GridPoint p = locate(pos + off[k], g0, h, inv, s_end, last);
    tt[k] = p.t;
    const int li = p.i < 0 ? 0 : p.i > n - 2 ? n - 2 : p.i;
    cell[k] = 2 * li;
    odd |= static_cast<int>(p.odd);
    use_node[k] = p.exact ? 1.0 : 0.0;
    lower[k] = p.lower ? 1.0 : 0.0;
    inside[k] = p.inside ? 1.0 : 0.0;
  }
  alignas(64) double z0[kInterleavedMax], d0[kInterleavedMax], z1[kInterleavedMax],
      d1[kInterleavedMax];
  for (std::size_t k = 0; k < count; k += 8) {
    V4 c[8];
    for (std::size_t j = 0; j < 8; ++j) std::memcpy(&c[j], ZD + cell[k + j], sizeof(V4));
    // a0 / b0: z0 then d0 of cells 0-3 / 4-7; a1 / b1: the same of z1, d1.
    const V8 p01 = __builtin_shufflevector(c[0], c[1], 0, 1, 2, 3, 4, 5, 6, 7);
    const V8 p23 = __builtin_shufflevector(c[2], c[3], 0, 1, 2, 3, 4, 5, 6, 7);
    const V8 p45 = __builtin_shufflevector(c[4], c[5], 0, 1, 2, 3, 4, 5, 6, 7);
    const V8 p67 = __builtin_shufflevector(c[6], c[7], 0, 1, 2, 3, 4, 5, 6, 7);
    const V8 a0 = __builtin_shufflevector(p01, p23, 0, 4, 8, 12, 1, 5, 9, 13);
    const V8 a1 = __builtin_shufflevector(p01, p23, 2, 6, 10, 14, 3, 7, 11, 15);
    const V8 b0 = __builtin_shufflevector(p45, p67, 0, 4, 8, 12, 1, 5, 9, 13);
    const V8 b1 = __builtin_shufflevector(p45, p67, 2, 6, 10, 14, 3, 7, 11, 15);
    const V8 vz0 = __builtin_shufflevector(a0, b0, 0, 1, 2, 3, 8, 9, 10, 11);
    const V8 vd0 = __builtin_shufflevector(a0, b0, 4, 5, 6, 7, 12, 13, 14, 15);
    const V8 vz1 = __builtin_shufflevector(a1, b1, 0, 1, 2, 3, 8, 9, 10, 11);
    const V8 vd1 = __builtin_shufflevector(a1, b1, 4, 5, 6, 7, 12, 13, 14, 15);
    std::memcpy(z0 + k, &vz0, sizeof vz0);
    std::memcpy(d0 + k, &vd0, sizeof vd0);
    std::memcpy(z1 + k, &vz1, sizeof vz1);
    std::memcpy(d1 + k, &vd1, sizeof vd1);
  }
  for (std::size_t k = 0; k < count; ++k) {
    double zh, dh;
    hermiteAt(tt[k], z0[k], d0[k], z1[k], d1[k], h, inv, zh, dh);
    const bool low = lower[k] != 0.0;
    const double ze = low ? z0[k] : z1[k], de = low ? d0[k] : d1[k];
    const bool in = inside[k] != 0.0, exact = use_node[k] != 0.0;
    zo[k] = in ? (exact ? ze : zh) : 0.0;
    dzo[k] = in ? (exact ? de : dh) : 0.0;
  }
  return odd;
}
#pragma GCC diagnostic pop
#endif

}  // namespace

void SampledProfile::interleave() {
  zd.clear();
  if (!kInterleavedRead || z.size() != dz.size()) return;
  zd.resize(2 * z.size());
  for (std::size_t i = 0; i < z.size(); ++i) zd[2 * i] = z[i], zd[2 * i + 1] = dz[i];
}

void SampledProfile::evalAt(double pos, const double* off, std::size_t count, double* z_out,
                            double* dz_out) const {
  const std::size_t n = dz.size() == z.size() ? z.size() : 0;
  if (n < 2) {
    for (std::size_t k = 0; k < count; ++k) z_out[k] = dz_out[k] = 0.0;
    return;
  }
  if (n > static_cast<std::size_t>(std::numeric_limits<int>::max())) {  // hand-made, huge
    for (std::size_t k = 0; k < count; ++k) z_out[k] = eval(pos + off[k], &dz_out[k]);
    return;
  }
  const double inv = inv_ds > 0.0 ? inv_ds : 1.0 / ds;
  const double s_end = s0 + static_cast<double>(n - 1) * ds;
#if MAGLEV_INTERLEAVED_READ
  // (2n - 2 must fit the int cell offsets: always for profiles ProfileSynth makes.)
  if (zd.size() == 2 * n && count % 8 == 0 && count <= kInterleavedMax &&
      n <= static_cast<std::size_t>(std::numeric_limits<int>::max() / 2)) {
    if (hermiteInterleaved(pos, off, count, zd.data(), static_cast<int>(n), s0, ds, inv, s_end,
                           z_out, dz_out)) {
      for (std::size_t k = 0; k < count; ++k) z_out[k] = eval(pos + off[k], &dz_out[k]);
    }
    return;
  }
#endif
  if (hermiteBatch(pos, off, count, z.data(), dz.data(), 0, static_cast<int>(n),
                   static_cast<int>(n - 1), s0, ds, inv, s_end, z_out, dz_out)) {
    for (std::size_t k = 0; k < count; ++k) z_out[k] = eval(pos + off[k], &dz_out[k]);
  }
}

std::size_t ProfileSynth::nodesFor(const RandomProfileSpec& spec, double s_begin, double s_end) {
  checkSpec(spec);
  require(std::isfinite(s_begin) && std::isfinite(s_end) && s_end >= s_begin,
          "need finite s_begin <= s_end, got " + std::to_string(s_begin) + ", " +
              std::to_string(s_end));
  const double cells = std::ceil((s_end - s_begin) / spec.grid);
  require(cells < 2.0e9, "too many grid points (" + std::to_string(cells) + ")");
  return std::max<std::size_t>(2, static_cast<std::size_t>(cells) + 1);
}

ProfileSynth::ProfileSynth(const RandomProfileSpec& spec, double s_begin, double s_end)
    : s_begin_(s_begin), grid_(spec.grid), n_(nodesFor(spec, s_begin, s_end)) {
  double dOmega = 0.0;
  Bands bands = makeBands(spec, dOmega);
  omega_ = std::move(bands.omega);
  amplitude_ = std::move(bands.amplitude);
  phase_ = std::move(bands.phase);
  const std::size_t nb = omega_.size();
  lanes_.resize((nb + kLanes - 1) / kLanes);
  for (std::size_t b = 0; b < lanes_.size(); ++b) {
    Lanes& B = lanes_[b];
    for (std::size_t l = 0; l < kLanes; ++l) {
      const std::size_t k = b * kLanes + l;
      B.cr[l] = B.ci[l] = B.ri[l] = B.w[l] = 0.0;  // padding lanes: a = 0, r = 1
      B.rr[l] = 1.0;
      if (k < nb) {
        B.w[l] = omega_[k];
        B.rr[l] = std::cos(omega_[k] * grid_);
        B.ri[l] = std::sin(omega_[k] * grid_);
      }
    }
  }
}

MAGLEV_TARGET_CLONES std::size_t ProfileSynth::block(std::size_t b, double* z, double* dz) {
  const std::size_t j0 = b * kBlock;
  if (j0 >= n_) return 0;
  const std::size_t count = std::min(kBlock, n_ - j0);
  // Exact state a_k e^{i (Omega_k s_j0 + phi_k)} at s_j0 = s_begin + j0 ds (bounds the
  // recurrence's round-off growth to one block).
  const double s = s_begin_ + static_cast<double>(j0) * grid_;
  for (std::size_t k = 0; k < omega_.size(); ++k) {
    const double th = omega_[k] * s + phase_[k];
    lanes_[k / kLanes].cr[k % kLanes] = amplitude_[k] * std::cos(th);
    lanes_[k / kLanes].ci[k % kLanes] = amplitude_[k] * std::sin(th);
  }
  // One accumulator per lane and node: each node's sum runs over the bands in the same fixed
  // order (deterministic, and the loop vectorises without reassociation). kNodes nodes per pass
  // over the bands: the rotation of a lane is kNodes steps in registers, so the band state is
  // read and written once per kNodes nodes (the same operations, in the same order per node).
  constexpr std::size_t kNodes = 2;
  for (std::size_t j = 0; j < count; j += kNodes) {
    const std::size_t m = std::min(kNodes, count - j);
    double acc_z[kNodes][kLanes] = {}, acc_d[kNodes][kLanes] = {};
    // The full pass and the tail are written out: with the pass as one template lambda GCC did
    // not keep the accumulators in registers (synthesis 23 -> 59 ms).
    if (m == kNodes) {
      for (Lanes& B : lanes_) {
        for (std::size_t l = 0; l < kLanes; ++l) {
          double cr = B.cr[l], ci = B.ci[l];
          const double rr = B.rr[l], ri = B.ri[l], w = B.w[l];
          for (std::size_t q = 0; q < kNodes; ++q) {
            acc_z[q][l] += cr;
            acc_d[q][l] += w * ci;
            const double nr = cr * rr - ci * ri;
            ci = cr * ri + ci * rr;
            cr = nr;
          }
          B.cr[l] = cr, B.ci[l] = ci;
        }
      }
    } else {
      for (Lanes& B : lanes_) {
        for (std::size_t l = 0; l < kLanes; ++l) {
          double cr = B.cr[l], ci = B.ci[l];
          for (std::size_t q = 0; q < m; ++q) {
            acc_z[q][l] += cr;
            acc_d[q][l] += B.w[l] * ci;
            const double nr = cr * B.rr[l] - ci * B.ri[l];
            ci = cr * B.ri[l] + ci * B.rr[l];
            cr = nr;
          }
          B.cr[l] = cr, B.ci[l] = ci;
        }
      }
    }
    for (std::size_t q = 0; q < m; ++q) {
      double sz = 0.0, sd = 0.0;
      for (std::size_t l = 0; l < kLanes; ++l) {
        sz += acc_z[q][l];
        sd += acc_d[q][l];
      }
      z[j + q] = sz;   // sum a cos(theta)
      dz[j + q] = -sd;  // d/ds: -sum a Omega sin(theta)
    }
  }
  return count;
}

/// peak / max|z| (SPEC 6), 1 when unscaled (peak <= 0) or every node is 0.
double scaleFor(double peak, double zmax) { return peak > 0.0 && zmax > 0.0 ? peak / zmax : 1.0; }

/// z and dz of `count` nodes times `scale` (x * 1 is x: the unscaled case is exact).
void applyScale(double scale, double* z, double* dz, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) z[i] *= scale;
  for (std::size_t i = 0; i < count; ++i) dz[i] *= scale;
}

SampledProfile synthesizeRandomProfile(const RandomProfileSpec& spec, double s_begin,
                                       double s_end, const std::atomic<bool>* stop) {
  ProfileSynth synth(spec, s_begin, s_end);
  const std::size_t n = synth.nodes();
  SampledProfile out;
  out.s0 = s_begin;
  out.ds = spec.grid;
  out.inv_ds = 1.0 / spec.grid;
  out.z.resize(n);
  out.dz.resize(n);
  for (std::size_t b = 0; b < synth.blocks(); ++b) {
    if (stop && stop->load(std::memory_order_relaxed)) throw SynthesisStopped();
    synth.block(b, out.z.data() + b * ProfileSynth::kBlock, out.dz.data() + b * ProfileSynth::kBlock);
  }

  double zmax = 0.0;
  for (double v : out.z) zmax = std::max(zmax, std::abs(v));
  applyScale(scaleFor(spec.peak, zmax), out.z.data(), out.dz.data(), n);
  return out;
}

double profileScale(const RandomProfileSpec& spec, double s_begin, double s_end,
                    unsigned threads, const std::atomic<bool>* stop) {
  ProfileSynth synth(spec, s_begin, s_end);
  if (!(spec.peak > 0.0)) return 1.0;
  const std::size_t nblk = synth.blocks();
  const auto nt = static_cast<std::size_t>(std::clamp<unsigned>(threads, 1u, 64u));
  std::vector<double> zmax(nt, 0.0);
  // Blocks b = t, t + nt, ... on thread t; the maximum is exact whatever the order.
  auto work = [&](std::size_t t, ProfileSynth& sy) {
    std::vector<double> z(ProfileSynth::kBlock), dz(ProfileSynth::kBlock);
    double mx = 0.0;  // a local, not zmax[t]: no stores into a line other threads write
    for (std::size_t b = t; b < nblk; b += nt) {
      if (stop && stop->load(std::memory_order_relaxed)) return;  // checked after the join
      const std::size_t c = sy.block(b, z.data(), dz.data());
      for (std::size_t j = 0; j < c; ++j) mx = std::max(mx, std::abs(z[j]));
    }
    zmax[t] = mx;
  };
  if (nt == 1 || nblk < 2 * nt) {
    for (std::size_t t = 0; t < nt; ++t) work(t, synth);
  } else {
    std::vector<ProfileSynth> copies(nt - 1, synth);
    {
      std::vector<std::jthread> pool;  // joined when the block ends, also if emplace throws
      for (std::size_t t = 1; t < nt; ++t) pool.emplace_back(work, t, std::ref(copies[t - 1]));
      work(0, synth);
    }
  }
  if (stop && stop->load()) throw SynthesisStopped();
  return scaleFor(spec.peak, *std::max_element(zmax.begin(), zmax.end()));
}

StreamedProfile::StreamedProfile(const RandomProfileSpec& spec, double s_begin, double s_end,
                                 double scale)
    : synth_(spec, s_begin, s_end),
      s0_(s_begin),
      ds_(spec.grid),
      inv_ds_(1.0 / spec.grid),
      scale_(scale),
      z_(kWindowBlocks * ProfileSynth::kBlock),
      dz_(kWindowBlocks * ProfileSynth::kBlock) {
  require(std::isfinite(scale) && scale > 0.0, "scale must be finite and > 0");
}

void StreamedProfile::cover(std::size_t b_lo, std::size_t b_hi) const {
  const std::size_t K = window_;
  constexpr std::size_t B = ProfileSynth::kBlock;
  if (have_ && b_lo >= wb_ && b_hi < wb_ + valid_) return;
  const std::size_t nw = b_lo;  // the new window starts at the lowest block asked for
  std::size_t keep_lo = 0, keep_hi = 0;  // blocks of the old window that stay: [keep_lo, keep_hi)
  if (have_) {
    keep_lo = std::max(nw, wb_), keep_hi = std::min(nw + K, wb_ + valid_);
    if (keep_lo < keep_hi) {  // move them to their new place (memmove: the ranges may overlap)
      const std::size_t from = (keep_lo - wb_) * B, to = (keep_lo - nw) * B;
      const std::size_t len = (keep_hi - keep_lo) * B;
      std::memmove(z_.data() + to, z_.data() + from, len * sizeof(double));
      std::memmove(dz_.data() + to, dz_.data() + from, len * sizeof(double));
    } else {
      keep_lo = keep_hi = 0;
    }
  }
  for (std::size_t b = nw; b < nw + K && b < synth_.blocks(); ++b) {
    if (b >= keep_lo && b < keep_hi) continue;
    double* zs = z_.data() + (b - nw) * B;
    double* ds = dz_.data() + (b - nw) * B;
    applyScale(scale_, zs, ds, synth_.block(b, zs, ds));  // as synthesizeRandomProfile does
    ++made_;
  }
  wb_ = nw;
  valid_ = K;
  have_ = true;
}

void StreamedProfile::fetch(std::size_t j, double& z, double& dz) const {
  const std::size_t b = j / ProfileSynth::kBlock;
  cover(b, b);
  const std::size_t i = j - wb_ * ProfileSynth::kBlock;
  z = z_[i], dz = dz_[i];
}

double StreamedProfile::eval(double s, double* dz_ds) const {
  return hermite(
      s, s0_, ds_, inv_ds_, synth_.nodes(),
      [this](std::size_t j, double& zj, double& dzj) { fetch(j, zj, dzj); }, dz_ds);
}

void StreamedProfile::evalAt(double pos, const double* off, std::size_t count, double* z_out,
                             double* dz_out) const {
  const std::size_t n = synth_.nodes();
  const int last = static_cast<int>(n - 1);
  const double s_end = s0_ + static_cast<double>(n - 1) * ds_;
  // The nodes the points inside the profile need (hermiteBatch's i and i + 1), as blocks.
  int lo = last, hi = -1;
  for (std::size_t k = 0; k < count; ++k) {
    const double s = pos + off[k];
    if (!(s >= s0_ && s <= s_end)) continue;
    int i = static_cast<int>((s - s0_) * inv_ds_);
    i = std::min(i, last - 1);
    lo = std::min(lo, i), hi = std::max(hi, i + 1);
  }
  constexpr std::size_t B = ProfileSynth::kBlock;
  if (hi >= 0) {
    const std::size_t b_lo = static_cast<std::size_t>(lo) / B, b_hi = static_cast<std::size_t>(hi) / B;
    if (b_hi - b_lo >= window_) {  // points spread wider than the window: widen it, keeping
      window_ = b_hi - b_lo + 2;   // the blocks it holds (they stay at their places)
      z_.resize(window_ * B);
      dz_.resize(window_ * B);
    }
    cover(b_lo, b_hi);
  } else if (!have_) {
    cover(0, 0);  // nothing inside: any held range serves the discarded loads
  }
  const std::size_t base = wb_ * B;
  const std::size_t held = std::min(window_ * B, n - base);
  if (held < 2 || hermiteBatch(pos, off, count, z_.data(), dz_.data(), static_cast<int>(base),
                               static_cast<int>(held), last, s0_, ds_, inv_ds_, s_end, z_out,
                               dz_out)) {
    for (std::size_t k = 0; k < count; ++k) z_out[k] = eval(pos + off[k], &dz_out[k]);
  }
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
