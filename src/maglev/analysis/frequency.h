#pragma once
/// Frequency responses and stability margins (docs/analysis.md):
/// - the closed loop's response to a track irregularity wave travelling past every coil (coil at
///   offset x_c sees z_r(t + x_c / v): the front coils first), exactly at the sample instants in
///   discrete time (the wave is not held between samples: its effect over one period is
///   int_0^Ts e^(A (Ts - t)) b e^(j omega t) dt, from the exponential of an augmented matrix);
/// - the loop transfer of one unit with the others closed, and its gain, phase and delay
///   margins and peak sensitivity M_s.

#include <complex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "maglev/analysis/linear_system.h"
#include "maglev/analysis/lti.h"

namespace maglev::analysis {

/// `n` frequencies [Hz] spaced logarithmically from f0 to f1 (both included).
std::vector<double> logFrequencies(double f0, double f1, int n);

/// Responses of every closed-loop output to a unit-amplitude track wave (rail positions in
/// phase with the wave's delays, rail rates j omega times them): h(i, k) is output k at
/// frequency freq_hz[i] per metre of irregularity.
struct WaveResponse {
  std::vector<double> freq_hz;
  std::vector<std::string> outputs;
  Eigen::MatrixXcd h;
  bool discrete = false;
};
WaveResponse trackWaveResponse(const LinearSystem& ls, const std::vector<double>& freq_hz, bool discrete);

/// Margins of a SISO loop transfer L (negative feedback: the closed loop is 1 / (1 + L)).
struct Margins {
  bool closed_loop_stable = false;  ///< of 1 / (1 + L), from its poles
  /// Gain factors k that make 1 + k L marginally stable: the nearest above 1 (gain margin, inf
  /// when none) and below 1 (gain reduction margin, 0 when none), with their frequencies.
  double gain_up = INFINITY, gain_up_hz = NAN;
  double gain_down = 0.0, gain_down_hz = NAN;
  /// Smallest angular distance of L from -1 at a gain crossover (|L| = 1) [deg], inf when none.
  double phase_deg = INFINITY, phase_hz = NAN;
  /// Smallest added delay that brings a gain crossover onto -1 [s] (inf when none).
  double delay_s = INFINITY, delay_hz = NAN;
  /// Peak sensitivity max |1 / (1 + L)| and its frequency.
  double ms = NAN, ms_hz = NAN;
  std::vector<double> gain_crossovers_hz, phase_crossovers_hz;
};

/// Margins of `loop` (one input, one output), searched from f_min [Hz] up to Nyquist (discrete)
/// or f_max (continuous) on a logarithmic grid of `per_decade` points, each crossing refined by
/// bisection, plus omega = 0 and (discrete) Nyquist.
Margins margins(const Lti& loop, double f_min = 1e-4, double f_max = 1e4, int per_decade = 60);

/// Gain margin in dB (20 log10 k).
double decibels(double k);

}  // namespace maglev::analysis
