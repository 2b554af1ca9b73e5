#include "maglev/analysis/frequency.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

namespace maglev::analysis {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
using cd = std::complex<double>;
}  // namespace

std::vector<double> logFrequencies(double f0, double f1, int n) {
  std::vector<double> f;
  if (n <= 1) return {f0};
  const double a = std::log(f0), b = std::log(f1);
  for (int i = 0; i < n; ++i) f.push_back(std::exp(a + (b - a) * i / (n - 1)));
  f.front() = f0, f.back() = f1;
  return f;
}

WaveResponse trackWaveResponse(const LinearSystem& ls, const std::vector<double>& freq_hz, bool discrete) {
  const Lti& cl = discrete ? ls.closed_discrete : ls.closed_continuous;
  const ModelLayout& l = ls.model->layout();
  const int nu = ls.model->nu(), n = ls.plant.nx();
  const double v = ls.model->speed();
  FrequencyEvaluator ev(cl);
  WaveResponse out;
  out.freq_hz = freq_hz;
  out.outputs = cl.outputs;
  out.discrete = discrete;
  out.h.resize(static_cast<int>(freq_hz.size()), cl.ny());
  const double ts = ls.ts;
  for (std::size_t i = 0; i < freq_hz.size(); ++i) {
    const double w = kTwoPi * freq_hz[i];
    const cd jw(0.0, w);
    Eigen::VectorXcd b = Eigen::VectorXcd::Zero(cl.nx()), d = Eigen::VectorXcd::Zero(cl.ny());
    Eigen::VectorXcd bp = Eigen::VectorXcd::Zero(n), gz = Eigen::VectorXcd::Zero(n);
    for (int r = 0; r < l.rails; ++r) {
      // A coil ahead of the reference point meets the wave earlier: phase lead w x / v.
      const cd ph = v > 0.0 ? std::exp(jw * (l.rail_offset[r] / v)) : cd(1.0);
      const int zr = l.rail0 + r, rate = l.rail_rate0 + r;
      b += cl.b.col(zr).cast<cd>() * ph + cl.b.col(rate).cast<cd>() * (jw * ph);
      d += cl.d.col(zr).cast<cd>() * ph + cl.d.col(rate).cast<cd>() * (jw * ph);
      if (discrete) {
        bp += ls.plant.b.col(nu + zr).cast<cd>() * ph + ls.plant.b.col(nu + rate).cast<cd>() * (jw * ph);
        gz += ls.plant_discrete.b.col(nu + zr).cast<cd>() * ph +
              ls.plant_discrete.b.col(nu + rate).cast<cd>() * (jw * ph);
      }
    }
    if (discrete) {
      // Over one period the wave is e^(j w t), not held: x(Ts) gains int e^(A(Ts-t)) bp e^(jwt) dt.
      Eigen::MatrixXcd aug = Eigen::MatrixXcd::Zero(n + 1, n + 1);
      aug.topLeftCorner(n, n) = ls.plant.a.cast<cd>() * ts;
      aug.topRightCorner(n, 1) = bp * ts;
      aug(n, n) = jw * ts;
      const Eigen::MatrixXcd e = aug.exp();
      b.head(n) += e.topRightCorner(n, 1) - gz;
    }
    out.h.row(static_cast<int>(i)) = ev.atWith(w, b, d).transpose();
  }
  return out;
}

double decibels(double k) { return 20.0 * std::log10(k); }

Margins margins(const Lti& loop, double f_min, double f_max, int per_decade) {
  if (loop.nu() != 1 || loop.ny() != 1) throw std::invalid_argument("margins: the loop must have one input and one output");
  Margins m;
  // The closed loop 1 / (1 + L): u = -y: A - B (1 + D)^-1 C.
  {
    Lti cl = loop;
    const double g = 1.0 + loop.d(0, 0);
    if (g == 0.0) throw std::invalid_argument("margins: 1 + D = 0, the loop is not well posed");
    cl.a = loop.a - loop.b * loop.c / g;
    m.closed_loop_stable = stable(cl);
  }
  FrequencyEvaluator ev(loop);
  auto L = [&](double f) { return ev.at(kTwoPi * f)(0, 0); };
  const double top = loop.discrete() ? 0.5 / loop.ts : f_max;
  const int n = std::max(2, static_cast<int>(std::ceil(std::log10(top / f_min) * per_decade)) + 1);
  std::vector<double> f = logFrequencies(f_min, top, n);
  if (loop.discrete()) f.back() = top * (1.0 - 1e-12);
  std::vector<cd> h(f.size());
  for (std::size_t i = 0; i < f.size(); ++i) h[i] = L(f[i]);
  std::vector<double> crit_gain, crit_hz;
  auto critical = [&](cd v, double hz) {
    if (std::isfinite(v.real()) && v.real() < 0.0) crit_gain.push_back(-1.0 / v.real()), crit_hz.push_back(hz);
  };
  // omega = 0 (z = 1) and Nyquist (z = -1), where L is real, when finite.
  {
    const cd l0 = ev.at(0.0)(0, 0);
    if (std::isfinite(std::abs(l0))) critical(l0, 0.0);
    if (loop.discrete()) critical(ev.at(std::numbers::pi / loop.ts)(0, 0), top);
  }
  auto bisect = [&](double a, double b, auto&& sign) {
    // Geometric bisection on [a, b] where sign(a) != sign(b).
    const bool sa = sign(a);
    for (int it = 0; it < 60; ++it) {
      const double mid = std::sqrt(a * b);
      (sign(mid) == sa ? a : b) = mid;
    }
    return std::sqrt(a * b);
  };
  for (std::size_t i = 0; i + 1 < f.size(); ++i) {
    const cd a = h[i], b = h[i + 1];
    if (!std::isfinite(std::abs(a)) || !std::isfinite(std::abs(b))) continue;
    if ((std::abs(a) >= 1.0) != (std::abs(b) >= 1.0)) {
      const double fc = bisect(f[i], f[i + 1], [&](double x) { return std::abs(L(x)) >= 1.0; });
      const cd lc = L(fc);
      m.gain_crossovers_hz.push_back(fc);
      const double phi = std::arg(lc);  // (-pi, pi]
      const double pm = (std::numbers::pi - std::abs(phi)) * 180.0 / std::numbers::pi;
      if (pm < m.phase_deg) m.phase_deg = pm, m.phase_hz = fc;
      // A delay tau rotates L clockwise by w tau: it reaches -1 after (phi + pi) mod 2 pi.
      double turn = std::fmod(phi + std::numbers::pi, 2.0 * std::numbers::pi);
      if (turn <= 0.0) turn += 2.0 * std::numbers::pi;
      const double tau = turn / (kTwoPi * fc);
      if (tau < m.delay_s) m.delay_s = tau, m.delay_hz = fc;
    }
    if ((a.imag() >= 0.0) != (b.imag() >= 0.0)) {
      const double fp = bisect(f[i], f[i + 1], [&](double x) { return L(x).imag() >= 0.0; });
      const cd lp = L(fp);
      if (lp.real() < 0.0) {
        m.phase_crossovers_hz.push_back(fp);
        critical(lp, fp);
      }
    }
  }
  for (std::size_t k = 0; k < crit_gain.size(); ++k) {
    const double g = crit_gain[k];
    if (g > 1.0 && g < m.gain_up) m.gain_up = g, m.gain_up_hz = crit_hz[k];
    if (g < 1.0 && g > m.gain_down) m.gain_down = g, m.gain_down_hz = crit_hz[k];
  }
  // Peak sensitivity: the grid's largest |S|, refined by golden section between its neighbours.
  auto sens = [&](double x) { return 1.0 / std::abs(1.0 + L(x)); };
  std::size_t best = 0;
  double best_s = -1.0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double s = 1.0 / std::abs(1.0 + h[i]);
    if (std::isfinite(s) && s > best_s) best_s = s, best = i;
  }
  double lo = std::log(f[best > 0 ? best - 1 : 0]), hi = std::log(f[std::min(best + 1, f.size() - 1)]);
  const double gr = (std::sqrt(5.0) - 1.0) / 2.0;
  for (int it = 0; it < 60; ++it) {
    const double x1 = hi - gr * (hi - lo), x2 = lo + gr * (hi - lo);
    if (sens(std::exp(x1)) > sens(std::exp(x2))) {
      hi = x2;
    } else {
      lo = x1;
    }
  }
  const double fm = std::exp(0.5 * (lo + hi));
  m.ms = std::max(best_s, sens(fm));
  m.ms_hz = sens(fm) >= best_s ? fm : f[best];
  return m;
}

}  // namespace maglev::analysis
