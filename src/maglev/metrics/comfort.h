#pragma once
/// Ride comfort beyond Sperling (SPEC 13): the frequency weightings Wk (ISO 2631-1) and Wb
/// (ISO 2631-4, EN 12299) of ISO 8041-1 as analog transfer functions, their discrete-time
/// realisation, and the comfort figures of a vertical acceleration record: weighted RMS a_w,
/// MTVV (the largest 1-s running RMS), VDV, crest factor, and the vertical part of EN 12299's
/// mean comfort index, N_z = 6 a_Wb,95.
///
/// The weighting H(s) = H_h H_l H_t H_s (w = 2 pi f, s = j w on the frequency axis):
///   band limits  H_h = s^2 / (s^2 + w1 s / Q1 + w1^2), H_l = w2^2 / (s^2 + w2 s / Q2 + w2^2),
///                Butterworth (Q1 = Q2 = 1/sqrt 2), f1 = 0.4 Hz, f2 = 100 Hz;
///   transition   H_t = K (1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2);
///   upward step  H_s = (1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2) (w5/w6)^2.
/// Wk: f3 = f4 = 12.5 Hz, Q4 = 0.63, f5 = 2.37 Hz, Q5 = 0.91, f6 = 3.35 Hz, Q6 = 0.91, K = 1.
/// Wb: f3 = f4 = 16 Hz, Q4 = 0.55, f5 = 2.5 Hz, Q5 = 0.9, f6 = 4.0 Hz, Q6 = 0.95, K = 1.024.
///
/// Discrete time: impulse invariance. H has eight simple poles and five zeros (relative degree
/// 3, so h(0) = 0); its impulse response h(t) = sum_i r_i exp(p_i t) is sampled at the row
/// period T and the filter is y[n] = T sum_{m >= 0} h(mT) x[n - m], the rectangle rule of the
/// convolution integral, realised exactly as four parallel complex one-pole recursions (one per
/// conjugate pole pair): z[n] = exp(pT) z[n-1] + x[n], y[n] = T sum 2 Re(r z[n]). Its
/// frequency response is the analog one plus its aliases, sum_k H(j 2 pi (f + k fs)) (Poisson
/// summation; weightingResponseSampled), with no frequency warping: at 1 kHz rows the
/// magnitude differs from |H| by less than 0.012 % from 0.5 to 31.5 Hz and by +0.050 % (Wk),
/// +0.054 % (Wb) at 80 Hz (tests/metrics/comfort_test.cc checks and prints them). Chosen over the bilinear transform, which even with prewarping shifts the
/// response near Nyquist (80 Hz at 1 kHz maps to 81.8 Hz: about 3 % off there), and over
/// weighting the FFT of the window, which wraps the 0.4 Hz high-pass's seconds-long response
/// round the record's ends and needs the whole spectrum in memory. The filter is causal and
/// streams (four complex states), as a vibration meter's does, so MTVV and VDV see the
/// weighted signal in time order. Start: the record is taken as periodic (repeated end to
/// start, the same extension as the Sperling index's single FFT), and the filter starts in the
/// periodic steady state, found exactly in one extra pass (each recursion's state after the
/// record from rest, z_N, gives the periodic one, z_N / (1 - exp(pNT))). So the weighted signal
/// is that of weighting the record's DFT bin by bin with the filter's response, with no start-up
/// transient of the 0.4 Hz high-pass; a sine with whole periods in the record gives exactly
/// A/sqrt 2 |H_d(f)|, other records the leakage of the jump from the last sample to the first.

#include <complex>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace maglev::metrics {

enum class Weighting { Wk, Wb };

/// "Wk" | "Wb".
const char* weightingName(Weighting w);
/// Weighting of a name ("Wk", "Wb", case-insensitive "wk", "wb"); throws std::invalid_argument.
Weighting weightingOf(const std::string& name);

/// The SPEC 13 constants of one weighting.
struct WeightingParams {
  double f1 = 0.4, f2 = 100.0;  ///< band-limiting corners [Hz] (Butterworth, Q = 1/sqrt 2)
  double f3, f4, q4, f5, q5, f6, q6, k;
};
WeightingParams weightingParams(Weighting w);

/// The analog transfer function H(j 2 pi f) (complex, dimensionless), f in Hz (f >= 0).
std::complex<double> weightingResponse(Weighting w, double f_hz);

/// The frequency response of the discrete filter at sample rate fs [Hz], f in [0, fs/2]:
/// exactly its transfer function T sum_i r_i / (1 - exp(p_i T) exp(-j 2 pi f / fs)), which
/// equals sum_k H(j 2 pi (f + k fs)) (the analog response and its aliases).
std::complex<double> weightingResponseSampled(Weighting w, double f_hz, double fs);

/// The streaming weighting filter at sample rate fs [Hz] (see the file comment).
class WeightingFilter {
 public:
  WeightingFilter(Weighting w, double fs);
  /// Next output for input x [units of x].
  double step(double x) {
    double y = 0.0;
    for (int i = 0; i < kPairs; ++i) {
      z_[i] = a_[i] * z_[i] + x;
      y += c_[i].real() * z_[i].real() - c_[i].imag() * z_[i].imag();
    }
    return y;
  }
  /// Sets the states to the periodic steady state of the record x repeated (the states just
  /// before x[0] when x has been the input forever, period x.size()); then step() x[0], x[1]...
  void periodic(std::span<const double> x);
  /// States back to rest (as before any input).
  void reset();

 private:
  static constexpr int kPairs = 4;
  std::complex<double> p_[kPairs];  ///< p T, one pole of each conjugate pair
  std::complex<double> a_[kPairs];  ///< exp(p T)
  std::complex<double> c_[kPairs];  ///< 2 T r: the pair's output weight
  std::complex<double> z_[kPairs]{};
};

/// The weighted signal of x sampled at fs, the filter in the periodic steady state (periodic()).
std::vector<double> weightedSignal(std::span<const double> x, double fs, Weighting w);

/// Comfort figures of one weighting (ISO 2631-1 6.3, 6.4, 6.3.1).
struct WeightedStats {
  double a_w = 0.0;     ///< weighted RMS [m/s^2] over the record
  double mtvv = 0.0;    ///< maximum transient vibration value [m/s^2]: the largest RMS over
                        ///< `mtvv_window` s (sliding by one sample); the record's a_w if shorter
  double vdv = 0.0;     ///< vibration dose value (sum y^4 / fs)^(1/4) [m/s^1.75]
  double peak = 0.0;    ///< max |y| [m/s^2]
  double crest = 0.0;   ///< peak / a_w (0 when a_w is 0)
  std::int64_t rows = 0;
};

/// The running RMS window of MTVV [s] (ISO 2631-1 6.3.1: tau = 1 s).
inline constexpr double kMtvvWindow = 1.0;
/// The block of EN 12299's comfort index [s] (5-s RMS values).
inline constexpr double kComfortBlock = 5.0;

/// Statistics of the already weighted signal y (sampled at fs).
WeightedStats weightedStats(std::span<const double> y, double fs, double mtvv_window = kMtvvWindow);

/// p-th quantile (0..1) of v by linear interpolation between order statistics (position
/// p (n-1)), as `maglev summarize`'s percentiles; v must not be empty.
double quantile(std::vector<double> v, double p);

/// The vertical part of EN 12299's mean comfort index: N_z = 6 a_Wb,95, the 95th percentile of
/// the RMS values of the Wb-weighted signal yb over consecutive non-overlapping blocks of
/// `block` s (the trailing part shorter than a block is not used). Empty when the record holds
/// no whole block.
struct ComfortIndex {
  std::optional<double> n_z;       ///< 6 a_Wb,95 [-]
  std::optional<double> a_wb_95;   ///< [m/s^2]
  std::int64_t blocks = 0;         ///< number of 5-s blocks
};
ComfortIndex comfortIndexVertical(std::span<const double> yb, double fs, double block = kComfortBlock);

/// Everything for one acceleration record: both weightings and N_z.
struct Comfort {
  WeightedStats wk, wb;
  ComfortIndex index;
};
/// Throws std::invalid_argument for fs <= 0, fewer than 2 samples or a non-finite sample.
Comfort comfortOf(std::span<const double> accel, double fs);

/// EN 12299's verbal scale of N_MV (< 1 very comfortable, 1-2 comfortable, 2-4 medium,
/// 4-5 uncomfortable, >= 5 very uncomfortable), applied to N_z.
const char* comfortRating(double n);

/// The comfort figures of one record as metrics.json's comfort.center holds them (below).
nlohmann::json comfortPointJson(std::span<const double> x, double fs);

/// metrics.json's `comfort` object (docs/formats.md 3.6) of the window's rows of the body
/// acceleration at its centre and, when given (the vehicle), its ends, sampled at fs:
/// {"center": {...}, "front_end": {...}, "rear_end": {...}}, each with a_wk, a_wb, mtvv_wk,
/// mtvv_wb, vdv_wk, vdv_wb, crest_wk, crest_wb, a_wb_95, n_z, n_z_blocks, n_z_rating. A record
/// of fewer than 4 rows (as for W) gives nulls, as does N_z without a whole 5-s block.
nlohmann::json comfortJson(std::span<const double> center, std::span<const double> front_end,
                           std::span<const double> rear_end, double fs, bool ends);

}  // namespace maglev::metrics
