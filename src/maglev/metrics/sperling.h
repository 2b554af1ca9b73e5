#pragma once
/// Sperling ride index W of a vertical acceleration record (SPEC 7, GB/T 5599).
///
/// Per spectral component: W_i = 3.57 * (A_i^3 / f_i * F(f_i))^(1/10), A_i [m/s^2], f_i [Hz];
/// over the band f_min <= f_i <= f_max: W = (sum W_i^10)^(1/10), computed as
/// 3.57 * (sum A_i^3 / f_i * F(f_i))^(1/10) (the same number, without the 10th powers).
///
/// Two spectral methods:
///  - `single_fft` (default, SPEC 7 [choice]): the whole record, mean removed, one FFT,
///    rectangular window, A_i = 2|X_i|/N. Exact for a sine on a bin; off-bin it reads up to
///    ~6 % low (half-bin worst case, leakage into the neighbouring bins).
///  - `segmented` (GB/T 5599 style): segments of L = round(5 s * fs) samples (at least 2), hop
///    floor(L/2) (50 % overlap), starting at sample 0; segments that would run past the end are
///    dropped (the trailing < L/2 samples are not used); a record shorter than L is analysed as
///    one segment of its own length. Each segment: its own mean removed, periodic Hann window
///    w[n] = (1 - cos(2 pi n / L))/2 (coherent gain exactly 0.5), A_i = 2|X_i|/L / 0.5, W_s from
///    that segment's spectrum as above; W = (sum_s W_s^10 / S)^(1/10) (the power mean over the
///    S segments, so a stationary signal gives the same W whatever its length). On-bin a sine
///    reads ~2 % high (the Hann main lobe puts A/2 in each neighbour: (1 + 2/8)^(1/10) = 1.023).
///
/// The Nyquist bin (i = N/2 for even N) uses A = |X|/N, not 2|X|/N (it has no mirror image);
/// it only matters if f_max >= fs/2.

#include <complex>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <vector>

namespace maglev::metrics {

/// W cannot be computed for a record: no spectral bin lies inside the band (a record too short
/// for f_min, or too coarse a bin spacing for the band); what() says why, with the record's
/// length, sample rate and bin spacing. Callers report W as not computable (metrics.json: null
/// with the reason in metrics.not_computed), never as 0.
struct SperlingUndefined : std::domain_error {
  using std::domain_error::domain_error;
};

/// Records of finite but extreme values are analysed exactly scaled: a record whose largest
/// magnitude lies outside [2^-300, 2^300] is multiplied by a power of two (exact) before the
/// transform and W is scaled back by that power to the 3/10 (W of c x is c^0.3 W of x), so that
/// no sum of cubes overflows (1e200 samples give W of about 1e61, "fail", not inf) and no tiny
/// record underflows to W = 0. Records inside the range take the plain path (the same bits as
/// before). The amplitude spectrum is scaled back the same way and throws std::invalid_argument
/// if an amplitude does not fit in a double.

/// Bins k = 0..N/2 of the forward DFT X_k = sum_j x_j exp(-2 pi i j k / N) of a real record
/// (N = x.size() >= 1): Eigen's mixed-radix FFT (kissfft) when N's prime factors are small,
/// Bluestein's chirp-z transform on FFTs of 2-3-5-smooth length when a large prime factor would make the
/// mixed-radix FFT slow (its cost grows as N times that factor). O(N log N) for every N.
std::vector<std::complex<double>> realDftHalf(const std::vector<double>& x);

/// Bins k = k0 .. k0 + count - 1 (each <= N/2) of the forward DFT of the real record x - mean
/// (N = x.size() >= 2): X_k = sum_j (x_j - mean) exp(-2 pi i j k / N). Bluestein's chirp-z form
/// X_k = w_k sum_j (x_j - mean) w_j conj(w_{k-j}), w_d = exp(-i pi d^2 / N), with the
/// convolution done block by block (overlap-save: blocks of L >= count samples, FFTs of a
/// 2-3-5-smooth length M >= count + L - 1, products summed in the frequency domain): O(N log M)
/// operations and O(M) memory (about 5 M complex numbers) whatever N, against realDftHalf's
/// O(N) memory. For a band of the spectrum of a long record, such as the Sperling band.
/// Throws std::invalid_argument for N < 2 or bins past N/2.
std::vector<std::complex<double>> dftBand(std::span<const double> x, double mean,
                                          std::size_t k0, std::size_t count);

/// GB/T 5599 vertical frequency weighting F(f): 0.325 f^2 on [0.5, 5.9), 400/f^2 on [5.9, 20),
/// 1 on [20, inf), 0 below 0.5 Hz (SPEC 7).
double sperlingWeightVertical(double f_hz);

/// One-sided amplitude spectrum: frequency [Hz] and amplitude (units of the signal) per bin.
struct Spectrum {
  std::vector<double> freq;       ///< f_i = i fs / N [Hz], i = 1..N/2
  std::vector<double> amplitude;  ///< A_i = 2|X_i|/N (|X_i|/N at the Nyquist bin)
};

/// Amplitude spectrum of x sampled at fs [Hz]: mean removed, one FFT over the whole record,
/// rectangular window, A_i = 2|X_i|/N for bins i = 1..N/2 (SPEC 7). Throws std::invalid_argument
/// for fs <= 0, fewer than 2 samples, a non-finite sample, or amplitudes past the largest double.
Spectrum amplitudeSpectrum(std::span<const double> x, double fs);

/// Spectral method of the Sperling index (see the file comment).
enum class SperlingMethod {
  single_fft,  ///< one rectangular-window FFT over the whole record (SPEC 7 default)
  segmented,   ///< 5-s periodic-Hann segments, 50 % overlap, power mean of the segment W's
};

/// Records longer than this (2^20 samples: 17.5 min at 1 kHz) get the single-FFT method's
/// band of bins from dftBand (memory O(band), not O(N)); shorter ones from realDftHalf. The two
/// agree to rounding (tested to 1e-12).
inline constexpr std::size_t kSperlingBandAbove = std::size_t{1} << 20;

/// The bins of amplitudeSpectrum(x, fs) with f_i <= f_max (i = 1.., at most N/2): for records of
/// at most `band_above` samples amplitudeSpectrum's own values (the same bits), for longer ones
/// the same bins from dftBand (agreeing to rounding), in O(bins) memory instead of O(N): the
/// spectrum `maglev plot` draws for an hour's record. Throws std::invalid_argument as
/// amplitudeSpectrum, and for f_max not > 0.
Spectrum amplitudeSpectrumUpTo(std::span<const double> x, double fs, double f_max,
                               std::size_t band_above = kSperlingBandAbove);

/// Sperling index W = (sum W_i^10)^(1/10), W_i = 3.57 (A_i^3/f_i F(f_i))^(1/10), over bins with
/// f_min <= f_i <= f_max, single-FFT method (SPEC 7, GB/T 5599). accel [m/s^2], fs [Hz].
/// Records of more than `band_above` samples take dftBand (see kSperlingBandAbove).
/// Throws std::invalid_argument for fs <= 0, fewer than 2 samples, a non-finite sample, or a
/// band that is not 0 <= f_min < f_max; SperlingUndefined when no bin lies in the band.
double sperlingIndex(std::span<const double> accel, double fs, double f_min = 0.5,
                     double f_max = 40.0, std::size_t band_above = kSperlingBandAbove);

/// Sperling index with the chosen spectral method (SPEC 7, GB/T 5599); same checks as above
/// (segmented: SperlingUndefined when a segment has no bin in the band).
double sperlingIndex(std::span<const double> accel, double fs, SperlingMethod method,
                     double f_min = 0.5, double f_max = 40.0);

}  // namespace maglev::metrics
