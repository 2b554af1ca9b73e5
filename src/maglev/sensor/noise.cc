#include "maglev/sensor/noise.h"

#include <cmath>

namespace maglev::sensor {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

std::uint64_t streamSeed(std::int64_t noise_seed, SensorKind kind, int unit) {
  const auto place = static_cast<std::uint64_t>(1 + 64 * static_cast<int>(kind) + unit);
  return splitmix64(static_cast<std::uint64_t>(noise_seed) ^ (0x9E3779B97F4A7C15ULL * place));
}

ZigguratTables::ZigguratTables() {
  // Layers i = 1 .. 127 lie above the base strip 0, x_i their right edges: x_127 = r, and each
  // layer's area x_{i+1} (f(x_i) - f(x_{i+1})) is v, which gives x_i from x_{i+1}. The base
  // strip [0, v / f(r)] x [0, f(r)] holds the tail beyond r as its outer part (area v too).
  auto pdf = [](double x) { return std::exp(-0.5 * x * x); };
  double x_next = kR;                 // x_{i+1}
  const double q = kV / pdf(kR);      // the base strip's width
  k[0] = kR / q * kScale;
  k[1] = 0.0;
  w[0] = q / kScale;
  w[kLayers - 1] = kR / kScale;
  f[0] = 1.0;
  f[kLayers - 1] = pdf(kR);
  for (int i = kLayers - 2; i >= 1; --i) {
    const double x = std::sqrt(-2.0 * std::log(kV / x_next + pdf(x_next)));
    k[i + 1] = x / x_next * kScale;
    x_next = x;
    f[i] = pdf(x);
    w[i] = x / kScale;
  }
}

const ZigguratTables& zigguratTables() {
  static const ZigguratTables tables;
  return tables;
}

double NormalStream::slow(int i, double dj) {
  for (;;) {
    const double x = dj * t_->w[i];
    if (i == 0) {
      // The tail beyond r (Marsaglia 1964): x = -ln(U1) / r, accepted when -2 ln(U2) > x^2.
      double xt, y;
      do {
        xt = -std::log(uniform()) / ZigguratTables::kR;
        y = -std::log(uniform());
      } while (y + y < xt * xt);
      return dj > 0.0 ? ZigguratTables::kR + xt : -ZigguratTables::kR - xt;
    }
    // The wedge between the layer's inner rectangle and the curve.
    if (t_->f[i] + uniform() * (t_->f[i - 1] - t_->f[i]) < std::exp(-0.5 * x * x)) return x;
    const std::uint64_t u = gen_();
    i = static_cast<int>(u & 127U);
    dj = static_cast<double>(static_cast<std::int64_t>(u) >> 8);
    if ((dj < 0.0 ? -dj : dj) < t_->k[i]) return dj * t_->w[i];
  }
}

#if defined(__GNUC__) && !defined(__clang__)
#define MAGLEV_FLATTEN __attribute__((flatten))
#else
#define MAGLEV_FLATTEN
#endif

MAGLEV_TARGET_CLONES MAGLEV_FLATTEN void fillNormals(NormalStream& s, double* out, int n) {
  for (int k = 0; k < n; ++k) out[k] = s.next();
}

}  // namespace maglev::sensor
