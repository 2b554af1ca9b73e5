#include "maglev/metrics/sperling.h"

#include <cmath>
#include <complex>
#include <cstddef>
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

/// One-sided amplitude spectrum of `buf` (already mean-removed / windowed), each |X_i| scaled by
/// `gain` (2/N, or 2/N/coherent_gain); the Nyquist bin gets half of that.
Spectrum spectrumOf(const std::vector<double>& buf, double fs, double gain) {
  const std::size_t n = buf.size();
  Eigen::FFT<double> fft;
  fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
  std::vector<std::complex<double>> X;
  fft.fwd(X, buf);  // n/2 + 1 bins
  const std::size_t half = n / 2;
  Spectrum sp;
  sp.freq.resize(half);
  sp.amplitude.resize(half);
  const double df = fs / static_cast<double>(n);
  for (std::size_t i = 1; i <= half; ++i) {
    const bool nyquist = (n % 2 == 0) && (i == half);
    sp.freq[i - 1] = static_cast<double>(i) * df;
    sp.amplitude[i - 1] = std::abs(X[i]) * (nyquist ? 0.5 * gain : gain);
  }
  return sp;
}

/// sum over f_min <= f_i <= f_max of A_i^3 / f_i * F(f_i)  (= sum (W_i / 3.57)^10).
double weightedSum(const Spectrum& sp, double f_min, double f_max) {
  double sum = 0.0;
  for (std::size_t i = 0; i < sp.freq.size(); ++i) {
    const double f = sp.freq[i];
    if (f < f_min || f > f_max) continue;
    const double a = sp.amplitude[i];
    sum += a * a * a / f * sperlingWeightVertical(f);
  }
  return sum;
}

double meanOf(std::span<const double> x) {
  double m = 0.0;
  for (double v : x) m += v;
  return m / static_cast<double>(x.size());
}

}  // namespace

double sperlingWeightVertical(double f_hz) {
  if (!(f_hz >= 0.5)) return 0.0;
  if (f_hz < 5.9) return 0.325 * f_hz * f_hz;
  if (f_hz < 20.0) return 400.0 / (f_hz * f_hz);
  return 1.0;
}

Spectrum amplitudeSpectrum(std::span<const double> x, double fs) {
  checkInput(x, fs, "amplitudeSpectrum");
  const double m = meanOf(x);
  std::vector<double> buf(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) buf[i] = x[i] - m;
  return spectrumOf(buf, fs, 2.0 / static_cast<double>(x.size()));
}

double sperlingIndex(std::span<const double> accel, double fs, double f_min, double f_max) {
  return sperlingIndex(accel, fs, SperlingMethod::single_fft, f_min, f_max);
}

double sperlingIndex(std::span<const double> accel, double fs, SperlingMethod method,
                     double f_min, double f_max) {
  checkInput(accel, fs, "sperlingIndex");
  checkBand(f_min, f_max);
  if (method == SperlingMethod::single_fft) {
    return 3.57 * std::pow(weightedSum(amplitudeSpectrum(accel, fs), f_min, f_max), 0.1);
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
    sum_w10 += weightedSum(spectrumOf(buf, fs, gain), f_min, f_max);
    ++count;
  }
  return 3.57 * std::pow(sum_w10 / static_cast<double>(count), 0.1);
}

}  // namespace maglev::metrics
