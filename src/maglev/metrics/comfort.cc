#include "maglev/metrics/comfort.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace maglev::metrics {

namespace {

using cd = std::complex<double>;
constexpr double kTwoPi = 2.0 * std::numbers::pi;
constexpr double kButterworthQ = 0.70710678118654752440;  // 1/sqrt(2)

/// The eight poles (four conjugate pairs; the member with positive imaginary part first of
/// each) and the residues of H at them, for H written as
///   G s^2 (s + w3) (s^2 + w5 s/Q5 + w5^2) / prod_q (s^2 + w_q s/Q_q + w_q^2),
///   G = K w2^2 w4^2 / w3,  q over (w1, Q1), (w2, Q2), (w4, Q4), (w6, Q6).
struct PoleResidues {
  std::array<cd, 4> pole, residue;  ///< the upper pole of each pair and its residue
};

PoleResidues poleResidues(const WeightingParams& p) {
  const double w1 = kTwoPi * p.f1, w2 = kTwoPi * p.f2, w3 = kTwoPi * p.f3, w4 = kTwoPi * p.f4,
               w5 = kTwoPi * p.f5, w6 = kTwoPi * p.f6;
  const std::array<std::pair<double, double>, 4> quad = {
      {{w1, kButterworthQ}, {w2, kButterworthQ}, {w4, p.q4}, {w6, p.q6}}};
  std::array<cd, 8> all;
  for (int q = 0; q < 4; ++q) {
    const auto [w, Q] = quad[q];
    const double disc = 1.0 - 1.0 / (4.0 * Q * Q);
    if (!(disc > 0.0)) throw std::logic_error("weighting: a section with Q <= 1/2 (real poles)");
    all[2 * q] = cd(-w / (2.0 * Q), w * std::sqrt(disc));
    all[2 * q + 1] = std::conj(all[2 * q]);
  }
  const double g = p.k * w2 * w2 * w4 * w4 / w3;
  PoleResidues out;
  for (int q = 0; q < 4; ++q) {
    const cd s = all[2 * q];
    cd num = g * s * s * (s + w3) * (s * s + w5 / p.q5 * s + w5 * w5);
    cd den = 1.0;
    for (int j = 0; j < 8; ++j)
      if (j != 2 * q) den *= s - all[j];
    out.pole[q] = s;
    out.residue[q] = num / den;
  }
  return out;
}

/// Streaming statistics of a weighted signal: sums, the 1-s running RMS maximum and the 5-s
/// block RMS values.
class StatsAccumulator {
 public:
  StatsAccumulator(double fs, double mtvv_window, double block)
      : fs_(fs),
        window_(std::max<std::int64_t>(1, std::llround(mtvv_window * fs))),
        block_(std::max<std::int64_t>(1, std::llround(block * fs))),
        ring_(static_cast<std::size_t>(window_), 0.0) {}

  void add(double y) {
    const double y2 = y * y;
    sum2_ += y2;
    sum4_ += y2 * y2;
    peak_ = std::max(peak_, std::abs(y));
    // Running sum of the last `window_` squares; recomputed from the ring once per window so
    // that rounding does not accumulate over a long record.
    const std::size_t slot = static_cast<std::size_t>(n_ % window_);
    win_ += y2 - ring_[slot];
    ring_[slot] = y2;
    ++n_;
    if (slot + 1 == ring_.size()) {
      win_ = 0.0;
      for (double v : ring_) win_ += v;
    }
    if (n_ >= window_) max_win_ = std::max(max_win_, win_);
    block_sum_ += y2;
    if (n_ % block_ == 0) {
      blocks_.push_back(std::sqrt(block_sum_ / static_cast<double>(block_)));
      block_sum_ = 0.0;
    }
  }

  WeightedStats stats() const {
    WeightedStats s;
    s.rows = n_;
    if (n_ == 0) return s;
    const double n = static_cast<double>(n_);
    s.a_w = std::sqrt(sum2_ / n);
    s.mtvv = n_ >= window_ ? std::sqrt(std::max(max_win_, 0.0) / static_cast<double>(window_)) : s.a_w;
    s.vdv = std::pow(sum4_ / fs_, 0.25);
    s.peak = peak_;
    s.crest = s.a_w > 0.0 ? peak_ / s.a_w : 0.0;
    return s;
  }

  ComfortIndex index() const {
    ComfortIndex c;
    c.blocks = static_cast<std::int64_t>(blocks_.size());
    if (blocks_.empty()) return c;
    c.a_wb_95 = quantile(blocks_, 0.95);
    c.n_z = 6.0 * *c.a_wb_95;
    return c;
  }

 private:
  double fs_;
  std::int64_t window_, block_;
  std::vector<double> ring_;
  std::vector<double> blocks_;
  double sum2_ = 0.0, sum4_ = 0.0, peak_ = 0.0, win_ = 0.0, max_win_ = 0.0, block_sum_ = 0.0;
  std::int64_t n_ = 0;
};

void checkRecord(std::span<const double> x, double fs) {
  if (!(fs > 0.0) || !std::isfinite(fs)) throw std::invalid_argument("comfort: sample rate must be > 0");
  if (x.size() < 2) throw std::invalid_argument("comfort: need at least 2 samples");
  for (double v : x)
    if (!std::isfinite(v)) throw std::invalid_argument("comfort: non-finite sample");
}

}  // namespace

const char* weightingName(Weighting w) { return w == Weighting::Wk ? "Wk" : "Wb"; }

Weighting weightingOf(const std::string& name) {
  std::string n;
  for (char c : name) n += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (n == "wk") return Weighting::Wk;
  if (n == "wb") return Weighting::Wb;
  throw std::invalid_argument("unknown weighting '" + name + "' (valid: Wk, Wb)");
}

WeightingParams weightingParams(Weighting w) {
  WeightingParams p;
  if (w == Weighting::Wk) {
    p.f3 = 12.5, p.f4 = 12.5, p.q4 = 0.63, p.f5 = 2.37, p.q5 = 0.91, p.f6 = 3.35, p.q6 = 0.91, p.k = 1.0;
  } else {
    p.f3 = 16.0, p.f4 = 16.0, p.q4 = 0.55, p.f5 = 2.5, p.q5 = 0.9, p.f6 = 4.0, p.q6 = 0.95, p.k = 1.024;
  }
  return p;
}

std::complex<double> weightingResponse(Weighting w, double f_hz) {
  const WeightingParams p = weightingParams(w);
  const cd s(0.0, kTwoPi * f_hz);
  auto quad = [&](double f, double q) {  // 1 + s/(q w) + (s/w)^2
    const double wq = kTwoPi * f;
    return 1.0 + s / (q * wq) + (s / wq) * (s / wq);
  };
  const cd hh = (s / (kTwoPi * p.f1)) * (s / (kTwoPi * p.f1)) / quad(p.f1, kButterworthQ);
  const cd hl = 1.0 / quad(p.f2, kButterworthQ);
  const cd ht = p.k * (1.0 + s / (kTwoPi * p.f3)) / quad(p.f4, p.q4);
  const cd hs = quad(p.f5, p.q5) / quad(p.f6, p.q6) * (p.f5 / p.f6) * (p.f5 / p.f6);
  return hh * hl * ht * hs;
}

std::complex<double> weightingResponseSampled(Weighting w, double f_hz, double fs) {
  const PoleResidues pr = poleResidues(weightingParams(w));
  const double t = 1.0 / fs;
  const cd e = std::polar(1.0, -kTwoPi * f_hz / fs);  // z^-1 on the unit circle
  cd h = 0.0;
  for (int q = 0; q < 4; ++q) {
    const cd a = std::exp(pr.pole[q] * t);
    h += pr.residue[q] / (1.0 - a * e) + std::conj(pr.residue[q]) / (1.0 - std::conj(a) * e);
  }
  return t * h;
}

WeightingFilter::WeightingFilter(Weighting w, double fs) {
  if (!(fs > 0.0) || !std::isfinite(fs)) throw std::invalid_argument("weighting filter: sample rate must be > 0");
  const PoleResidues pr = poleResidues(weightingParams(w));
  const double t = 1.0 / fs;
  for (int q = 0; q < kPairs; ++q) {
    p_[q] = pr.pole[q] * t;
    a_[q] = std::exp(p_[q]);
    c_[q] = 2.0 * t * pr.residue[q];
  }
}

void WeightingFilter::reset() {
  for (auto& z : z_) z = 0.0;
}

void WeightingFilter::periodic(std::span<const double> x) {
  reset();
  for (double v : x) (void)step(v);
  const double n = static_cast<double>(x.size());
  for (int q = 0; q < kPairs; ++q) z_[q] /= 1.0 - std::exp(p_[q] * n);
}

std::vector<double> weightedSignal(std::span<const double> x, double fs, Weighting w) {
  WeightingFilter f(w, fs);
  f.periodic(x);
  std::vector<double> y;
  y.reserve(x.size());
  for (double v : x) y.push_back(f.step(v));
  return y;
}

WeightedStats weightedStats(std::span<const double> y, double fs, double mtvv_window) {
  StatsAccumulator acc(fs, mtvv_window, kComfortBlock);
  for (double v : y) acc.add(v);
  return acc.stats();
}

double quantile(std::vector<double> v, double p) {
  if (v.empty()) throw std::invalid_argument("quantile of an empty set");
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(p, 0.0, 1.0) * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

ComfortIndex comfortIndexVertical(std::span<const double> yb, double fs, double block) {
  StatsAccumulator acc(fs, kMtvvWindow, block);
  for (double v : yb) acc.add(v);
  return acc.index();
}

Comfort comfortOf(std::span<const double> accel, double fs) {
  checkRecord(accel, fs);
  WeightingFilter fk(Weighting::Wk, fs), fb(Weighting::Wb, fs);
  fk.periodic(accel);
  fb.periodic(accel);
  StatsAccumulator ak(fs, kMtvvWindow, kComfortBlock), ab(fs, kMtvvWindow, kComfortBlock);
  for (double v : accel) {
    ak.add(fk.step(v));
    ab.add(fb.step(v));
  }
  return {ak.stats(), ab.stats(), ab.index()};
}

const char* comfortRating(double n) {
  if (n < 1.0) return "very comfortable";
  if (n < 2.0) return "comfortable";
  if (n < 4.0) return "medium";
  if (n < 5.0) return "uncomfortable";
  return "very uncomfortable";
}

nlohmann::json comfortPointJson(std::span<const double> x, double fs) {
  using nlohmann::json;
  const bool ok = x.size() >= 4;
  const Comfort c = ok ? comfortOf(x, fs) : Comfort{};
  auto v = [&](double d) { return ok ? json(d) : json(nullptr); };
  json j = {{"a_wk", v(c.wk.a_w)},       {"a_wb", v(c.wb.a_w)},       {"mtvv_wk", v(c.wk.mtvv)},
            {"mtvv_wb", v(c.wb.mtvv)},   {"vdv_wk", v(c.wk.vdv)},     {"vdv_wb", v(c.wb.vdv)},
            {"crest_wk", v(c.wk.crest)}, {"crest_wb", v(c.wb.crest)}, {"n_z_blocks", c.index.blocks}};
  j["a_wb_95"] = c.index.a_wb_95 ? json(*c.index.a_wb_95) : json(nullptr);
  j["n_z"] = c.index.n_z ? json(*c.index.n_z) : json(nullptr);
  j["n_z_rating"] = c.index.n_z ? json(comfortRating(*c.index.n_z)) : json(nullptr);
  return j;
}

nlohmann::json comfortJson(std::span<const double> center, std::span<const double> front_end,
                           std::span<const double> rear_end, double fs, bool ends) {
  nlohmann::json j = {{"center", comfortPointJson(center, fs)}};
  if (ends) {
    j["front_end"] = comfortPointJson(front_end, fs);
    j["rear_end"] = comfortPointJson(rear_end, fs);
  }
  return j;
}

}  // namespace maglev::metrics
