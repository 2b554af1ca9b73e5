#pragma once
/// Seeded Gaussian noise for the sensors (SPEC 10). Every sensor has its own stream: a
/// std::mt19937_64 (its sequence is fixed by the C++ standard) seeded from the scenario's
/// sensor.noise_seed and the sensor's place (kind, unit) by streamSeed(), so a run's noise does
/// not depend on thread counts or evaluation order. Normal deviates come from the 64-bit
/// outputs by the ziggurat method of Marsaglia and Tsang (J. Statistical Software 5(8), 2000:
/// 128 layers, r = 3.442619855899), written out here, never std::normal_distribution (whose
/// output differs between standard libraries).

#include <array>
#include <cstdint>
#include <random>

#include "maglev/simd.h"

namespace maglev::sensor {

/// Which sensor a stream belongs to.
enum class SensorKind : int { gap = 0, accel = 1, current = 2 };

/// The stream seed of sensor `kind` of unit `unit`: splitmix64 of
/// noise_seed XOR (0x9E3779B97F4A7C15 * (1 + 64 kind + unit)) (docs/model.md).
std::uint64_t streamSeed(std::int64_t noise_seed, SensorKind kind, int unit);

/// splitmix64's output function (Steele, Lea, Flood 2014): a bijective mixer of 64 bits.
std::uint64_t splitmix64(std::uint64_t x);

/// The ziggurat's tables (built once, from exp/log/sqrt only).
struct ZigguratTables {
  static constexpr int kLayers = 128;
  static constexpr double kR = 3.442619855899;            ///< start of the tail
  static constexpr double kV = 9.91256303526217e-3;       ///< area of each layer
  static constexpr double kScale = 36028797018963968.0;   ///< 2^55: the signed 56-bit integer's scale
  std::array<double, kLayers> k{};  ///< |j| below k[i]: inside the layer's inner rectangle
  std::array<double, kLayers> w{};  ///< x = j w[i]
  std::array<double, kLayers> f{};  ///< exp(-x_i^2 / 2) at the layer edges
  ZigguratTables();
};
const ZigguratTables& zigguratTables();

/// A stream of standard normal deviates.
class NormalStream {
 public:
  NormalStream() : NormalStream(0) {}
  explicit NormalStream(std::uint64_t seed) : gen_(seed), t_(&zigguratTables()) {}
  /// One N(0, 1) deviate: one 64-bit output (the low 7 bits pick the layer, the top 56 a signed
  /// abscissa) accepted at once about 99 % of the time; otherwise the wedge or tail test.
  double next() {
    const std::uint64_t u = gen_();
    const int i = static_cast<int>(u & 127U);
    const auto j = static_cast<std::int64_t>(u) >> 8;
    const double dj = static_cast<double>(j);
    if ((dj < 0.0 ? -dj : dj) < t_->k[i]) return dj * t_->w[i];
    return slow(i, dj);
  }
  /// A uniform deviate in (0, 1): ((x >> 11) + 0.5) 2^-53.
  double uniform() { return (static_cast<double>(gen_() >> 11) + 0.5) * 0x1.0p-53; }

 private:
  double slow(int i, double dj);
  std::mt19937_64 gen_;
  const ZigguratTables* t_;
};

/// out[k] = s.next() for k < n: a block of one stream's deviates, compiled for the CPU's vector
/// width with the generator's twist and tempering inlined (the same values as n calls of
/// next(); about 3x faster than them in the baseline's code).
void fillNormals(NormalStream& s, double* out, int n);

}  // namespace maglev::sensor
