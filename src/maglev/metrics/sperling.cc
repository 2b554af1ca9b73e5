#include "maglev/metrics/sperling.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdio>
#include <limits>
#include <cstdint>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#include <unsupported/Eigen/FFT>
#pragma GCC diagnostic pop

namespace maglev::metrics {
namespace {

void checkInput(std::span<const double> x, double fs, const char* who) {
  if (!(fs > 0.0) || !std::isfinite(fs)) {
    throw std::invalid_argument(std::string(who) + ": sample rate fs must be finite and > 0, got " +
                                std::to_string(fs));
  }
  if (x.size() < 2) {
    throw std::invalid_argument(std::string(who) + ": need at least 2 samples, got " +
                                std::to_string(x.size()));
  }
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) {
      throw std::invalid_argument(std::string(who) + ": sample " + std::to_string(i) +
                                  " is not finite (" + std::to_string(x[i]) + ")");
    }
  }
}

void checkBand(double f_min, double f_max) {
  if (!(f_min >= 0.0) || !(f_max > f_min) || !std::isfinite(f_max)) {
    throw std::invalid_argument("sperlingIndex: band must satisfy 0 <= f_min < f_max < inf, got [" +
                                std::to_string(f_min) + ", " + std::to_string(f_max) + "]");
  }
}

/// kissfft's cost per sample of a complex FFT of length n: the sum of n's prime factors with
/// multiplicity, a factor above 5 (a generic butterfly, O(p) per sample) counted twice, as
/// measured against the radix-2/3/4/5 butterflies (docs/performance.md).
double fftCostPerSample(std::size_t n) {
  double sum = 0.0;
  auto add = [&](std::size_t p) { sum += static_cast<double>(p > 5 ? 2 * p : p); };
  for (std::size_t p = 2; p * p <= n; ++p)
    while (n % p == 0) add(p), n /= p;
  if (n > 1) add(n);
  return sum;
}

/// Smallest m >= n of the form 2^a 3^b 5^c (kissfft's fast radices).
std::size_t smoothLength(std::size_t n) {
  std::size_t best = 1;
  while (best < n) best *= 2;
  for (std::size_t p5 = 1; p5 < best; p5 *= 5)
    for (std::size_t p35 = p5; p35 < best; p35 *= 3) {
      std::size_t m = p35;
      while (m < n) m *= 2;
      best = std::min(best, m);
    }
  return best;
}

/// exp(sign i pi d^2 / n) for an integer lag d, from d^2 mod 2n in integers (accurate for any d).
std::complex<double> chirpOf(std::int64_t d, std::uint64_t two_n, double n, double sign) {
  const auto a = static_cast<std::uint64_t>(d < 0 ? -d : d) % two_n;  // d^2 mod 2n needs d mod 2n
  const auto r = a * a % two_n;  // a < 2n <= 2^32 for any record (checked by dftBand): no overflow
  const double angle = sign * std::numbers::pi * static_cast<double>(r) / n;
  return {std::cos(angle), std::sin(angle)};
}

/// What Bluestein's transform of an n-sample record needs besides the record: the chirp w_j
/// (j < n), the spectrum of the conjugate chirp at the convolution's lags, and the FFT object
/// with its twiddles for length m (forward and inverse). All depend on n only, so the records of
/// a run (its three body signals and the raw one share the window's length) and the runs of a
/// thread with the same window share one plan.
struct ChirpPlan {
  std::size_t n = 0, m = 0;
  std::vector<std::complex<double>> w;       ///< w_j = exp(-i pi j^2 / n), j < n
  std::vector<std::complex<double>> spec_b;  ///< FFT of conj(w) at lags 0..n/2, -(n-1)..-1
  Eigen::FFT<double> fft;                    ///< keeps its plans (twiddles) for length m
};

std::unique_ptr<ChirpPlan> makeChirpPlan(std::size_t n, std::size_t m) {
  auto p = std::make_unique<ChirpPlan>();
  p->n = n, p->m = m;
  const std::size_t half = n / 2;
  const auto two_n = 2 * static_cast<std::uint64_t>(n);
  p->w.resize(n);
  // chirpOf's angle from j^2 mod 2n, the residue advanced by (j+1)^2 - j^2 = 2j + 1 instead of
  // a multiplication and a 64-bit division per sample (the same residues, the same values).
  std::uint64_t r = 0;
  const double nd = static_cast<double>(n);
  for (std::size_t j = 0; j < n; ++j) {
    const double angle = -std::numbers::pi * static_cast<double>(r) / nd;
    p->w[j] = {std::cos(angle), std::sin(angle)};
    r += 2 * static_cast<std::uint64_t>(j) + 1;  // < 4n: one subtraction brings it below 2n
    if (r >= two_n) r -= two_n;
  }
  std::vector<std::complex<double>> buf(m);
  // conj(w) at lags 0..n/2 and -(n-1)..-1 (stored at m - lag).
  buf[0] = std::conj(p->w[0]);
  for (std::size_t j = 1; j < n; ++j) {
    const std::complex<double> c = std::conj(p->w[j]);
    if (j <= half) buf[j] = c;
    buf[m - j] = c;
  }
  p->fft.fwd(p->spec_b, buf);
  return p;
}

/// Plans of convolution length m <= kMaxCachedLength (about 20 MB each at that length, with
/// the twiddles) are kept per thread, at most kMaxCachedPlans, the last used first (the FFT
/// object is not shared between threads); longer records build theirs per call.
constexpr std::size_t kMaxCachedLength = std::size_t{1} << 18;
constexpr std::size_t kMaxCachedPlans = 4;

ChirpPlan& cachedChirpPlan(std::size_t n, std::size_t m) {
  thread_local std::vector<std::unique_ptr<ChirpPlan>> plans;  // most recently used first
  for (std::size_t i = 0; i < plans.size(); ++i)
    if (plans[i]->n == n && plans[i]->m == m) {
      std::rotate(plans.begin(), plans.begin() + static_cast<std::ptrdiff_t>(i),
                  plans.begin() + static_cast<std::ptrdiff_t>(i) + 1);
      return *plans.front();
    }
  plans.insert(plans.begin(), makeChirpPlan(n, m));
  if (plans.size() > kMaxCachedPlans) plans.pop_back();
  return *plans.front();
}

/// Bins 0..n/2 of the forward DFT X_k = sum_j x_j exp(-2 pi i j k / n) by Bluestein's chirp-z
/// algorithm (Bluestein 1970; Rabiner, Schafer, Rader 1969): with w_j = exp(-i pi j^2 / n),
/// X_k = w_k sum_j (x_j w_j) conj(w_{k-j}), a convolution done with FFTs of a length m with
/// prime factors 2, 3, 5 only. O(m log m) for any n, where a mixed-radix FFT of a length with a
/// large prime factor p costs O(n p) (a record of 3,600,001 samples, prime, would take hours).
/// Only bins k <= n/2 are wanted, so the circular convolution needs m >= n + n/2 + 1, not
/// 2n - 1 (the lags k - j span [-(n-1), n/2]). The chirp's angle is taken from j^2 mod 2n in
/// integers so that it stays accurate; the chirp and the conjugate chirp's spectrum come from
/// the plan (cachedChirpPlan), so a call costs two FFTs of length m. Memory: the plan (the
/// chirp, one spectrum, the twiddles), and two arrays of m complex numbers.
/// `m` = smoothLength(n + n/2 + 1).
std::vector<std::complex<double>> bluesteinHalf(const std::vector<double>& x, std::size_t m) {
  const std::size_t n = x.size(), half = n / 2;
  std::unique_ptr<ChirpPlan> own;  // a plan too long to keep
  if (m > kMaxCachedLength) own = makeChirpPlan(n, m);
  ChirpPlan& plan = own ? *own : cachedChirpPlan(n, m);
  const std::vector<std::complex<double>>& w = plan.w;
  std::vector<std::complex<double>> buf(m), spec_a;
  for (std::size_t j = 0; j < n; ++j) buf[j] = x[j] * w[j];
  plan.fft.fwd(spec_a, buf);
  for (std::size_t i = 0; i < m; ++i) spec_a[i] *= plan.spec_b[i];
  plan.fft.inv(buf, spec_a);  // Eigen scales the inverse by 1/m
  std::vector<std::complex<double>>().swap(spec_a);
  std::vector<std::complex<double>> X(half + 1);
  for (std::size_t k = 0; k <= half; ++k) X[k] = w[k] * buf[k];
  return X;
}

}  // namespace

std::vector<std::complex<double>> dftBand(std::span<const double> x, double mean,
                                          std::size_t k0, std::size_t count) {
  using C = std::complex<double>;
  const std::size_t n = x.size();
  if (n < 2) throw std::invalid_argument("dftBand: need at least 2 samples");
  if (n > (std::size_t{1} << 31)) throw std::invalid_argument("dftBand: more than 2^31 samples");
  if (count == 0) return {};
  if (k0 + count - 1 > n / 2) {
    throw std::invalid_argument("dftBand: bins " + std::to_string(k0) + ".." +
                                std::to_string(k0 + count - 1) + " past N/2 = " +
                                std::to_string(n / 2));
  }
  const auto two_n = 2 * static_cast<std::uint64_t>(n);
  const double nd = static_cast<double>(n);
  // Block length L: at least the band (so M ~ 2 L), at least 2^15 (fewer, larger FFTs).
  const std::size_t len = std::min(n, std::max<std::size_t>(count, 32768));
  const std::size_t m = smoothLength(count + len - 1);
  Eigen::FFT<double> fft;
  std::vector<C> in(m), fa, fh, acc(m, C(0.0, 0.0));
  for (std::size_t b0 = 0; b0 < n; b0 += len) {
    const std::size_t l = std::min(len, n - b0);
    // a_r = (x - mean) w_j at j = b0 + r, zero-padded to m.
    std::fill(in.begin(), in.end(), C(0.0, 0.0));
    for (std::size_t r = 0; r < l; ++r) {
      const auto j = static_cast<std::int64_t>(b0 + r);
      in[r] = (x[b0 + r] - mean) * chirpOf(j, two_n, nd, -1.0);
    }
    fft.fwd(fa, in);
    // f_t = conj(w) at lag k0 - b0 - (len - 1) + t, t = 0 .. count + len - 2; output
    // kappa + len - 1 of the block's linear convolution is sum_r a_r conj(w_{k0+kappa-b0-r}).
    std::fill(in.begin(), in.end(), C(0.0, 0.0));
    const auto d0 = static_cast<std::int64_t>(k0) - static_cast<std::int64_t>(b0) -
                    static_cast<std::int64_t>(len - 1);
    for (std::size_t t = 0; t + 1 < count + len; ++t)
      in[t] = chirpOf(d0 + static_cast<std::int64_t>(t), two_n, nd, +1.0);
    fft.fwd(fh, in);
    for (std::size_t i = 0; i < m; ++i) acc[i] += fa[i] * fh[i];
  }
  std::vector<C>().swap(fa);
  std::vector<C>().swap(fh);
  // Inverse by the forward transform of the conjugate (one plan): conv = conj(FFT(conj(acc)))/m.
  for (C& v : acc) v = std::conj(v);
  fft.fwd(in, acc);
  std::vector<C> X(count);
  const double inv_m = 1.0 / static_cast<double>(m);
  for (std::size_t q = 0; q < count; ++q) {
    const C c = std::conj(in[q + len - 1]) * inv_m;
    X[q] = chirpOf(static_cast<std::int64_t>(k0 + q), two_n, nd, -1.0) * c;
  }
  return X;
}

std::vector<std::complex<double>> realDftHalf(const std::vector<double>& x) {
  const std::size_t n = x.size();
  const std::size_t m = n > 1 ? smoothLength(n + n / 2 + 1) : 1;
  // Which is cheaper: kissfft's real transform (a complex FFT of n/2 for even n) or Bluestein's
  // two FFTs of length m from a kept plan (the plan's first use costs about ten times more).
  const std::size_t half_len = n % 2 == 0 ? n / 2 : n;
  const double direct = static_cast<double>(half_len) * fftCostPerSample(half_len);
  const double chirp = static_cast<double>(m) * fftCostPerSample(m) + 4.0 * static_cast<double>(n);
  if (n > 2 && direct > chirp) return bluesteinHalf(x, m);
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  std::vector<std::complex<double>> X;
  fft.fwd(X, x);  // n/2 + 1 bins
  return X;
}

namespace {

/// A_i of bin i of an n-sample record: |X_i| * gain, half that at the Nyquist bin (even n).
double binAmplitude(std::complex<double> X, std::size_t i, std::size_t n, double gain) {
  const bool nyquist = (n % 2 == 0) && (i == n / 2);
  return std::abs(X) * (nyquist ? 0.5 * gain : gain);
}

/// One-sided amplitude spectrum of `buf` (already mean-removed / windowed), each |X_i| scaled by
/// `gain` (2/N, or 2/N/coherent_gain); the Nyquist bin gets half of that.
Spectrum spectrumOf(const std::vector<double>& buf, double fs, double gain) {
  const std::size_t n = buf.size();
  const std::vector<std::complex<double>> X = realDftHalf(buf);
  const std::size_t half = n / 2;
  Spectrum sp;
  sp.freq.resize(half);
  sp.amplitude.resize(half);
  const double df = fs / static_cast<double>(n);
  for (std::size_t i = 1; i <= half; ++i) {
    sp.freq[i - 1] = static_cast<double>(i) * df;
    sp.amplitude[i - 1] = binAmplitude(X[i], i, n, gain);
  }
  return sp;
}

/// Why W cannot be computed: no bin of an n-sample record at fs lies in [f_min, f_max].
[[noreturn]] void throwNoBin(std::size_t n, double fs, double f_min, double f_max) {
  char b[320];
  const double df = fs / static_cast<double>(n);
  std::snprintf(b, sizeof b,
                "no spectral bin lies in the band %g-%g Hz: %zu samples at %g Hz (%g s) have bins at "
                "multiples of %g Hz up to %g Hz%s",
                f_min, f_max, n, fs, static_cast<double>(n) / fs, df, df * static_cast<double>(n / 2),
                df > f_max ? "; a longer record is needed" : "");
  throw SperlingUndefined(b);
}

/// sum over f_min <= f_i <= f_max of A_i^3 / f_i * F(f_i)  (= sum (W_i / 3.57)^10); the bins
/// summed are counted in `bins`.
double weightedSum(const Spectrum& sp, double f_min, double f_max, std::size_t& bins) {
  double sum = 0.0;
  bins = 0;
  for (std::size_t i = 0; i < sp.freq.size(); ++i) {
    const double f = sp.freq[i];
    if (f < f_min || f > f_max) continue;
    const double a = sp.amplitude[i];
    sum += a * a * a / f * sperlingWeightVertical(f);
    ++bins;
  }
  return sum;
}

/// 0 if the largest magnitude of x lies in [2^-300, 2^300] (or x is all zeros), else the e for
/// which ldexp(x, e) has its largest magnitude in [0.5, 1) (the scaling described in
/// sperling.h, above SperlingUndefined).
int rangeExponent(std::span<const double> x) {
  double peak = 0.0;
  for (double v : x) peak = std::max(peak, std::abs(v));
  if (peak == 0.0 || (peak >= 0x1p-300 && peak <= 0x1p300)) return 0;
  return -std::ilogb(peak) - 1;
}

/// ldexp(x_i, e) for every sample (exact where the result is a normal number).
std::vector<double> scaledCopy(std::span<const double> x, int e) {
  std::vector<double> y(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) y[i] = std::ldexp(x[i], e);
  return y;
}

/// A spectrum of a record scaled by 2^e, scaled back; throws if an amplitude overflows.
Spectrum unscaled(Spectrum sp, int e, const char* who) {
  for (double& a : sp.amplitude) {
    a = std::ldexp(a, -e);
    if (!std::isfinite(a))
      throw std::invalid_argument(std::string(who) + ": the amplitudes exceed the largest double "
                                  "(the samples are too large to give a finite spectrum)");
  }
  return sp;
}

double meanOf(std::span<const double> x) {
  double m = 0.0;
  for (double v : x) m += v;
  return m / static_cast<double>(x.size());
}

}  // namespace

double sperlingWeightVertical(double f_hz) {
  if (!std::isfinite(f_hz)) return std::numeric_limits<double>::quiet_NaN();  // not "below the band"
  if (!(f_hz >= 0.5)) return 0.0;
  if (f_hz < 5.9) return 0.325 * f_hz * f_hz;
  if (f_hz < 20.0) return 400.0 / (f_hz * f_hz);
  return 1.0;
}

Spectrum amplitudeSpectrum(std::span<const double> x, double fs) {
  checkInput(x, fs, "amplitudeSpectrum");
  if (const int e = rangeExponent(x); e != 0)
    return unscaled(amplitudeSpectrum(scaledCopy(x, e), fs), e, "amplitudeSpectrum");
  const double m = meanOf(x);
  std::vector<double> buf(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) buf[i] = x[i] - m;
  return spectrumOf(buf, fs, 2.0 / static_cast<double>(x.size()));
}

namespace {

/// The last bin i in lo..N/2 with i df <= f_max (i df is monotone in i); lo - 1 if none (lo >= 1).
std::size_t lastBinAtMost(double f_max, double df, std::size_t half, std::size_t lo) {
  std::size_t hi = static_cast<std::size_t>(
      std::min<double>(static_cast<double>(half), std::floor(f_max / df) + 1.0));
  while (hi >= lo && static_cast<double>(hi) * df > f_max) --hi;
  return hi;
}

/// Bins lo..hi (1 <= lo <= hi <= N/2) of amplitudeSpectrum(x, fs) from dftBand, each as
/// spectrumOf would give it.
Spectrum bandSpectrum(std::span<const double> x, double df, std::size_t lo, std::size_t hi) {
  const std::size_t n = x.size();
  const std::vector<std::complex<double>> X = dftBand(x, meanOf(x), lo, hi - lo + 1);
  const double gain = 2.0 / static_cast<double>(n);
  Spectrum sp;
  sp.freq.resize(hi - lo + 1);
  sp.amplitude.resize(hi - lo + 1);
  for (std::size_t i = lo; i <= hi; ++i) {
    sp.freq[i - lo] = static_cast<double>(i) * df;
    sp.amplitude[i - lo] = binAmplitude(X[i - lo], i, n, gain);
  }
  return sp;
}

}  // namespace

Spectrum amplitudeSpectrumUpTo(std::span<const double> x, double fs, double f_max,
                               std::size_t band_above) {
  checkInput(x, fs, "amplitudeSpectrumUpTo");
  if (!(f_max > 0.0)) {
    throw std::invalid_argument("amplitudeSpectrumUpTo: f_max must be > 0 Hz, got " +
                                std::to_string(f_max));
  }
  if (const int e = rangeExponent(x); e != 0)
    return unscaled(amplitudeSpectrumUpTo(scaledCopy(x, e), fs, f_max, band_above), e,
                    "amplitudeSpectrumUpTo");
  const std::size_t n = x.size();
  const double df = fs / static_cast<double>(n);
  const std::size_t hi = lastBinAtMost(f_max, df, n / 2, 1);
  if (n <= band_above) {
    Spectrum sp = amplitudeSpectrum(x, fs);
    sp.freq.resize(hi);
    sp.amplitude.resize(hi);
    return sp;
  }
  return hi == 0 ? Spectrum{} : bandSpectrum(x, df, 1, hi);
}

double sperlingIndex(std::span<const double> accel, double fs, double f_min, double f_max,
                     std::size_t band_above) {
  if (accel.size() <= band_above) {
    return sperlingIndex(accel, fs, SperlingMethod::single_fft, f_min, f_max);
  }
  checkInput(accel, fs, "sperlingIndex");
  checkBand(f_min, f_max);
  if (const int e = rangeExponent(accel); e != 0)
    return sperlingIndex(scaledCopy(accel, e), fs, f_min, f_max, band_above) * std::exp2(-0.3 * e);
  // The bins amplitudeSpectrum + weightedSum would use: i = 1..N/2 with f_min <= i df <= f_max
  // (i df is monotone in i, so they are a contiguous range), each from dftBand.
  const std::size_t n = accel.size(), half = n / 2;
  const double df = fs / static_cast<double>(n);
  auto freq = [&](std::size_t i) { return static_cast<double>(i) * df; };
  const double below = std::floor(f_min / df) - 1.0;  // a bin at or just below the band
  std::size_t lo = below < 1.0 ? 1 : below > static_cast<double>(half) ? half + 1
                                                                       : static_cast<std::size_t>(below);
  while (lo <= half && freq(lo) < f_min) ++lo;
  const std::size_t hi = lastBinAtMost(f_max, df, half, lo);
  if (lo > half || hi < lo) throwNoBin(n, fs, f_min, f_max);
  std::size_t bins = 0;
  return 3.57 * std::pow(weightedSum(bandSpectrum(accel, df, lo, hi), f_min, f_max, bins), 0.1);
}

double sperlingIndex(std::span<const double> accel, double fs, SperlingMethod method,
                     double f_min, double f_max) {
  checkInput(accel, fs, "sperlingIndex");
  checkBand(f_min, f_max);
  if (const int e = rangeExponent(accel); e != 0)
    return sperlingIndex(scaledCopy(accel, e), fs, method, f_min, f_max) * std::exp2(-0.3 * e);
  std::size_t bins = 0;
  if (method == SperlingMethod::single_fft) {
    // Long records through the band path, as in every caller (metrics.json, `maglev sperling`,
    // Python), so that they all give the same bits.
    if (accel.size() > kSperlingBandAbove) return sperlingIndex(accel, fs, f_min, f_max);
    const double sum = weightedSum(amplitudeSpectrum(accel, fs), f_min, f_max, bins);
    if (bins == 0) throwNoBin(accel.size(), fs, f_min, f_max);
    return 3.57 * std::pow(sum, 0.1);
  }

  // Segmented (GB/T 5599 style): 5-s periodic-Hann segments, 50 % overlap, power mean.
  const std::size_t n = accel.size();
  std::size_t len = static_cast<std::size_t>(std::llround(5.0 * fs));
  if (len < 2) len = 2;
  if (len > n) len = n;
  const std::size_t hop = len / 2 > 0 ? len / 2 : 1;
  std::vector<double> window(len);
  for (std::size_t k = 0; k < len; ++k) {
    window[k] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(k) /
                                      static_cast<double>(len)));
  }
  const double gain = 2.0 / static_cast<double>(len) / 0.5;  // Hann coherent gain 0.5
  std::vector<double> buf(len);
  double sum_w10 = 0.0;  // sum over segments of (W_s / 3.57)^10
  std::size_t count = 0;
  for (std::size_t start = 0; start + len <= n; start += hop) {
    const auto seg = accel.subspan(start, len);
    const double m = meanOf(seg);
    for (std::size_t k = 0; k < len; ++k) buf[k] = (seg[k] - m) * window[k];
    sum_w10 += weightedSum(spectrumOf(buf, fs, gain), f_min, f_max, bins);
    if (bins == 0) throwNoBin(len, fs, f_min, f_max);
    ++count;
  }
  return 3.57 * std::pow(sum_w10 / static_cast<double>(count), 0.1);
}

}  // namespace maglev::metrics
