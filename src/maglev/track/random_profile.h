#pragma once
/// Random vertical track irregularity (SPEC 6): German low-disturbance PSD, a sample by harmonic
/// superposition, held on a uniform grid with its exact slope and read by cubic Hermite
/// interpolation.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

// The interleaved profile read needs GCC 12's __builtin_shufflevector (other compilers read z
// and dz separately: the same values).
#if defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 12
#define MAGLEV_INTERLEAVED_READ 1
#else
#define MAGLEV_INTERLEAVED_READ 0
#endif

namespace maglev::track {

/// Whether SampledProfile::evalAt can read an interleaved copy (see SampledProfile::zd).
inline constexpr bool kInterleavedRead = MAGLEV_INTERLEAVED_READ != 0;

/// German low-disturbance vertical PSD S(Omega) = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)
/// (Omega^2 + Omega_c^2)) [m^2/(rad/m)], Omega [rad/m], A_v [m^2 rad/m] (SPEC 6).
double germanLowPsd(double Omega, double A_v, double Omega_c, double Omega_r);

/// A profile on the uniform grid s_i = s0 + i ds (i = 0..n-1) with its exact slope at the nodes.
struct SampledProfile {
  double s0 = 0;              ///< first node [m]
  double ds = 0.01;           ///< grid spacing [m]
  double inv_ds = 0.0;        ///< 1/ds when set (synthesizeRandomProfile does); 0: 1/ds per call
  std::vector<double> z;      ///< z(s_i) [m]
  std::vector<double> dz;     ///< dz/ds(s_i) [-]
  /// Optional copy of (z_i, dz_i) interleaved, z_0, dz_0, z_1, dz_1, ..., which evalAt reads
  /// with one load per point instead of four (interleave() makes it; call it again after
  /// changing z or dz: evalAt only checks its size). Empty (or of another size than 2n):
  /// evalAt reads z and dz.
  std::vector<double> zd;
  /// Fills zd from z and dz (twice the profile's memory); leaves it empty where the
  /// interleaved read is not compiled in (kInterleavedRead false).
  void interleave();
  /// Cubic Hermite interpolation of (z, dz) between nodes (C1; position and slope consistent):
  /// returns z(s) and, if dz_ds is not null, its exact derivative; exact node values at
  /// s = s0 + i ds; 0 and slope 0 outside [s0, s0 + (n-1) ds] or with fewer than 2 nodes.
  /// O(1), no allocation.
  double eval(double s, double* dz_ds) const;
  /// eval at s_k = pos + off[k], k < count, into z[k] and dz_ds[k]: the same bits, in a loop
  /// without branches that the compiler vectorises (AVX2 gathers where the CPU has them).
  void evalAt(double pos, const double* off, std::size_t count, double* z_out,
              double* dz_out) const;
};

/// The synthesis was stopped through its `stop` flag (a signal during a run's setup).
struct SynthesisStopped : std::runtime_error {
  SynthesisStopped() : std::runtime_error("stopped while the random track profile was made") {}
};

/// Parameters of a random profile; defaults are SPEC 6's.
struct RandomProfileSpec {
  double A_v = 4.032e-7;      ///< PSD roughness constant [m^2 rad/m]
  double Omega_c = 0.8246;    ///< PSD cut-off wavenumber [rad/m]
  double Omega_r = 0.0206;    ///< PSD low wavenumber [rad/m]
  double lambda_min = 1.0;    ///< shortest wavelength [m]
  double lambda_max = 120.0;  ///< longest wavelength [m]
  int bands = 2000;           ///< number N of equal Omega bands [-]
  std::uint64_t seed = 1;     ///< std::mt19937_64 seed of the phases [-]
  double grid = 0.01;         ///< sampling grid ds [m]
  double peak = 0.003;        ///< scale so max|z| over the samples = peak [m]; <= 0: no scaling
};

/// Harmonic superposition z(s) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k s + phi_k) (SPEC 6):
/// dOmega = (2 pi/lambda_min - 2 pi/lambda_max) / bands, Omega_k = 2 pi/lambda_max + (k + 1/2)
/// dOmega, phi_k = 2 pi (x_k >> 11) 2^-53 with x_k the k-th output of std::mt19937_64(seed);
/// z and dz/ds sampled at s_i = s_begin + i grid, i = 0..n-1, n = max(2, ceil((s_end -
/// s_begin)/grid) + 1) (the last node reaches at least s_end), then both scaled so that
/// max_i |z_i| = peak (peak <= 0: unscaled). Throws std::invalid_argument for a bad spec/range,
/// SynthesisStopped when `stop` (polled between blocks of ProfileSynth::kBlock nodes) is set.
SampledProfile synthesizeRandomProfile(const RandomProfileSpec& spec, double s_begin,
                                       double s_end, const std::atomic<bool>* stop = nullptr);

/// The harmonic superposition of a RandomProfileSpec over the nodes s_j = s_begin + j grid,
/// j = 0..n-1 (n as in synthesizeRandomProfile), unscaled, made block by block: block b holds
/// nodes b kBlock .. min(n, (b + 1) kBlock) - 1. Each block starts from the exact phase state at
/// its first node and advances by the rotation recurrence, so a block's values are the same
/// bits whichever blocks were made before it, and the same as synthesizeRandomProfile's (which
/// is made of these blocks). Making a block costs kBlock x bands complex rotations.
class ProfileSynth {
 public:
  static constexpr std::size_t kBlock = 1000;
  /// Throws std::invalid_argument for a bad spec or range (as synthesizeRandomProfile).
  ProfileSynth(const RandomProfileSpec& spec, double s_begin, double s_end);
  /// The node count n of (spec, s_begin, s_end), without making the bands; same checks.
  static std::size_t nodesFor(const RandomProfileSpec& spec, double s_begin, double s_end);
  std::size_t nodes() const { return n_; }
  std::size_t blocks() const { return (n_ + kBlock - 1) / kBlock; }
  /// Unscaled z and dz/ds of block b's nodes into z[0..count), dz[0..count); returns count.
  /// Uses the object's phase state: one thread per object.
  std::size_t block(std::size_t b, double* z, double* dz);

 private:
  static constexpr std::size_t kLanes = 8;
  /// kLanes bands in structure-of-arrays form: state c = a e^{i theta}, step r = e^{i Omega ds}.
  struct alignas(64) Lanes {
    double cr[kLanes], ci[kLanes], rr[kLanes], ri[kLanes], w[kLanes];
  };
  std::vector<double> omega_, amplitude_, phase_;
  std::vector<Lanes> lanes_;
  double s_begin_, grid_;
  std::size_t n_;
};

/// The factor synthesizeRandomProfile scales a profile by: peak / max_j |z_j| over the unscaled
/// nodes (1 when peak <= 0 or every node is 0). One pass over all blocks, none kept; split over
/// up to `threads` threads (the maximum does not depend on the split).
/// Throws SynthesisStopped when `stop` (polled between blocks) is set.
double profileScale(const RandomProfileSpec& spec, double s_begin, double s_end,
                    unsigned threads = 1, const std::atomic<bool>* stop = nullptr);

/// The profile synthesizeRandomProfile(spec, s_begin, s_end) would return, read through the
/// same interpolation (eval and evalAt give the same bits), but made block by block as it is
/// read and held in a window of consecutive blocks (at least kWindowBlocks: 8,000 nodes, 128 KB;
/// evalAt widens it to the span of the points it is asked for) whatever the track's length: for
/// long runs, whose whole profile (16 bytes per grid cell) would grow with the run. A read
/// outside the window moves it to start at the lowest block asked for, keeping the blocks it
/// still covers, so reads that move along the track, as a vehicle's coils do, make each block
/// once; reads in random order are correct but slow (a block made per miss). `scale` is
/// profileScale's. Reads fill the window: one thread per object (copies are independent).
class StreamedProfile {
 public:
  static constexpr std::size_t kWindowBlocks = 8;
  StreamedProfile(const RandomProfileSpec& spec, double s_begin, double s_end, double scale);
  /// As SampledProfile::eval, bit for bit.
  double eval(double s, double* dz_ds) const;
  /// As SampledProfile::evalAt, bit for bit.
  void evalAt(double pos, const double* off, std::size_t count, double* z_out,
              double* dz_out) const;
  std::size_t size() const { return synth_.nodes(); }
  /// Blocks made so far.
  std::size_t blocksMade() const { return made_; }

 private:
  /// Makes the window hold blocks b_lo..b_hi (b_hi - b_lo < window_).
  void cover(std::size_t b_lo, std::size_t b_hi) const;
  void fetch(std::size_t j, double& z, double& dz) const;
  mutable ProfileSynth synth_;
  double s0_, ds_, inv_ds_, scale_;
  mutable std::size_t window_ = kWindowBlocks;  // blocks the window holds
  mutable std::size_t wb_ = 0;    // first block of the window
  mutable std::size_t valid_ = 0;  // blocks held from wb_ (window_ after the first cover)
  mutable bool have_ = false;     // whether the window holds anything yet
  mutable std::vector<double> z_, dz_;  // window_ x kBlock nodes from block wb_
  mutable std::size_t made_ = 0;
};

/// Unscaled RMS of the superposition, sqrt(sum_k S(Omega_k) dOmega) [m] (SPEC 6).
double naturalRms(const RandomProfileSpec& spec);

}  // namespace maglev::track
