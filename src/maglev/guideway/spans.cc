#include "maglev/guideway/spans.h"

#include <cstring>
#include <stdexcept>

#include "maglev/simd.h"

namespace maglev::guideway {

SpanModel spanModelOf(const GuidewayParams& p) {
  SpanModel m;
  m.length = p.span_length;
  m.mass_per_length = p.mass_per_length;
  m.bending_stiffness = p.bending_stiffness;
  m.damping_ratio = p.damping_ratio;
  if (p.modes < 1 || p.modes > kMaxModes)
    throw std::invalid_argument("guideway.modes must be 1.." + std::to_string(kMaxModes));
  m.modes = static_cast<int>(p.modes);
  m.first_pier = p.first_pier;
  m.count = p.span_count;
  m.inv_length = 1.0 / p.span_length;
  const double c = std::sqrt(p.bending_stiffness / p.mass_per_length);
  for (int n = 1; n <= kMaxModes; ++n) {
    const double k = static_cast<double>(n) * std::numbers::pi / p.span_length;
    m.omega[n - 1] = k * k * c;
  }
  return m;
}

double midspanInfluence(double length, double ei, double a) {
  if (a <= 0.0 || a >= length) return 0.0;
  const double b = a <= 0.5 * length ? a : length - a;
  return b * (3.0 * length * length - 4.0 * b * b) / (48.0 * ei);
}

double midspanInfluenceModal(const SpanModel& m, double a) {
  if (a <= 0.0 || a >= m.length) return 0.0;
  double w = 0.0;
  for (int n = 1; n <= m.modes; n += 2) {
    const double mid = ((n - 1) / 2) % 2 == 0 ? 1.0 : -1.0;  // sin(n pi / 2)
    const double om = m.omega[n - 1];
    w += m.loadFactor() * std::sin(static_cast<double>(n) * std::numbers::pi * a / m.length) * mid / (om * om);
  }
  return w;
}

double staticMidspan(const SpanModel& m, const double* offsets, const double* loads, int n,
                     double* beam) {
  // The reference point at span position u: the coils at u + offset_i. A scan of 2000 steps
  // over the span (the exact midspan included; a symmetric load peaks there).
  auto at = [&](double u, bool exact) {
    double w = 0.0;
    for (int i = 0; i < n; ++i) {
      const double a = u + offsets[i];
      w += loads[i] * (exact ? midspanInfluence(m.length, m.bending_stiffness, a)
                             : midspanInfluenceModal(m, a));
    }
    return w;
  };
  constexpr int kSteps = 2000;
  double best = at(0.5 * m.length, false), best_u = 0.5 * m.length;
  for (int k = 0; k <= kSteps; ++k) {
    const double u = m.length * static_cast<double>(k) / kSteps;
    const double w = at(u, false);
    if (w > best) best = w, best_u = u;
  }
  if (beam) *beam = at(best_u, true);
  return best;
}

// ---- the component ----------------------------------------------------------------------

Spans::Spans(const Scenario& sc)
    : model_(spanModelOf(sc.guideway)),
      speed_(sc.track.speed),
      x0_(sc.track.start_position),
      t0_(sc.track.start_time) {
  // The free spans every millisecond (at least every step): the exact transition of a damped
  // oscillator over h = stride dt, per mode.
  for (int n = 0; n < kMaxModes; ++n) {
    damping2_[n] = 2.0 * model_.damping_ratio * model_.omega[n];
    stiffness2_[n] = model_.omega[n] * model_.omega[n];
  }
  free_stride_ = std::max(1, static_cast<int>(std::lround(1.0e-3 / sc.sim.dt)));
  std::array<double, kMaxModes> a00, a01, a10, a11;
  transitionOver(free_stride_ * sc.sim.dt, a00.data(), a01.data(), a10.data(), a11.data());
  for (int n = 0; n < kMaxModes; ++n) transition_[n] = {a00[n], a01[n], a10[n], a11[n]};
  step_dt_ = sc.sim.dt;
  transitionOver(step_dt_, step_a00_.data(), step_a01_.data(), step_a10_.data(), step_a11_.data());
  const double kl = std::numbers::pi / model_.length;
  for (int n = 0; n < kMaxModes; ++n) {
    inv_stiffness2_[n] = 1.0 / stiffness2_[n];
    const double c = speed_ * kl * static_cast<double>(n + 1);
    convective2_[n] = c * c;
  }
}

void Spans::transitionOver(double h, double* a00, double* a01, double* a10, double* a11) const {
  // The damped oscillator q'' + 2 zeta omega q' + omega^2 q = 0 over h (zeta < 1: the checks
  // keep guideway.damping_ratio below 1).
  const double zeta = model_.damping_ratio;
  for (int n = 0; n < kMaxModes; ++n) {
    const double om = model_.omega[n], wd = om * std::sqrt(std::max(0.0, 1.0 - zeta * zeta));
    const double e = std::exp(-zeta * om * h);
    const double c = std::cos(wd * h), sn = wd * h > 1e-9 ? std::sin(wd * h) / wd : h;
    a00[n] = e * (c + zeta * om * sn);
    a01[n] = e * sn;
    a10[n] = -e * om * om * sn;
    a11[n] = e * (c - zeta * om * sn);
  }
}

void Spans::setCoils(const double* offsets, const double* loads, int n) {
  // Distinct longitudinal positions, front first (the left and right coils share one).
  std::array<double, kMaxCoils> uniq{};
  int m = 0;
  for (int c = 0; c < n; ++c)
    if (std::find(uniq.begin(), uniq.begin() + m, offsets[c]) == uniq.begin() + m) uniq[m++] = offsets[c];
  std::sort(uniq.begin(), uniq.begin() + m, [](double a, double b) { return a > b; });
  if (m > kMaxPositions)
    throw std::invalid_argument("guideway: the plant's coils sit at " + std::to_string(m) +
                                " distinct track positions; at most " +
                                std::to_string(kMaxPositions) + " are supported");
  positions_ = m;
  coils_ = n;
  const double k = std::numbers::pi / model_.length;
  for (int p = 0; p < m; ++p) {
    offset_[p] = uniq[p];
    for (int j = 0; j < kMaxModes; ++j) {
      sin_nb_[j][p] = std::sin(static_cast<double>(j + 1) * k * offset_[p]);
      cos_nb_[j][p] = std::cos(static_cast<double>(j + 1) * k * offset_[p]);
    }
  }
  for (int c = 0; c < n; ++c)
    position_of_coil_[c] = static_cast<int>(std::find(uniq.begin(), uniq.begin() + m, offsets[c]) - uniq.begin());
  std::array<int, kMaxPositions> count{};
  for (int c = 0; c < n; ++c) {
    const int p = position_of_coil_[c];
    if (count[p] < 2) coils_at_[p][count[p]] = c;
    ++count[p];
  }
  pairs_ = std::all_of(count.begin(), count.begin() + m, [](int c2) { return c2 == 2; });
  static_midspan_ = staticMidspan(model_, offsets, loads, n, &static_midspan_beam_);
}

// The helpers below pass 64-byte vectors by value inside this file only (GCC warns that the
// ABI of such calls depends on AVX-512; no call crosses a translation unit).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace {

/// Eight doubles, one per mode (kMaxModes): lane-wise arithmetic, the same in every clone.
typedef double Modes __attribute__((vector_size(8 * sizeof(double))));
static_assert(kMaxModes == 8);

inline Modes loadModes(const double* p) {
  Modes v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void storeModes(double* p, Modes v) { std::memcpy(p, &v, sizeof v); }
/// The lanes' sum in a fixed order.
inline double sumModes(Modes v) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

}  // namespace

namespace {

/// Eight coil positions (kMaxPositions = 3 blocks of them), lane-wise as Modes.
typedef double Block __attribute__((vector_size(8 * sizeof(double))));
constexpr int kBlocks = kMaxPositions / 8;
static_assert(kMaxPositions % 8 == 0);
inline Block loadBlock(const double* p) {
  Block v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
typedef long long Lanes __attribute__((vector_size(8 * sizeof(long long))));

/// phi_p[p][n] = phi[n][p] for the 8 positions of block i (p < np only): an 8 x 8 transposition
/// in three rounds of two-vector shuffles (exact: values are only moved).
inline void transposeBlock(const SpanSample& s, int i, int np, SpanSample& out) {
  Block r[8];
  for (int n = 0; n < 8; ++n) r[n] = loadBlock(s.phi[n].data() + 8 * i);
  const Lanes even = {0, 8, 2, 10, 4, 12, 6, 14}, odd = {1, 9, 3, 11, 5, 13, 7, 15};
  Block t[8];
  for (int k = 0; k < 4; ++k) {
    t[2 * k] = __builtin_shuffle(r[2 * k], r[2 * k + 1], even);
    t[2 * k + 1] = __builtin_shuffle(r[2 * k], r[2 * k + 1], odd);
  }
  const Lanes lo2 = {0, 1, 8, 9, 4, 5, 12, 13}, hi2 = {2, 3, 10, 11, 6, 7, 14, 15};
  Block u[8];
  for (int h = 0; h < 2; ++h) {  // rows 0-3, then 4-7
    const int b = 4 * h;
    u[b + 0] = __builtin_shuffle(t[b + 0], t[b + 2], lo2);  // positions 0 and 4
    u[b + 1] = __builtin_shuffle(t[b + 1], t[b + 3], lo2);  // 1 and 5
    u[b + 2] = __builtin_shuffle(t[b + 0], t[b + 2], hi2);  // 2 and 6
    u[b + 3] = __builtin_shuffle(t[b + 1], t[b + 3], hi2);  // 3 and 7
  }
  const Lanes lo4 = {0, 1, 2, 3, 8, 9, 10, 11}, hi4 = {4, 5, 6, 7, 12, 13, 14, 15};
  Block c[8];
  for (int k = 0; k < 4; ++k) {
    c[k] = __builtin_shuffle(u[k], u[4 + k], lo4);
    c[4 + k] = __builtin_shuffle(u[k], u[4 + k], hi4);
  }
  for (int k = 0; k < 8 && 8 * i + k < np; ++k)
    std::memcpy(out.phi_p[static_cast<std::size_t>(8 * i + k)].data(), &c[k], sizeof c[k]);
}

}  // namespace

MAGLEV_TARGET_CLONES void Spans::fill(double t, SpanSample& s) const {
  s.t = t;
  const int np = positions_, nm = model_.modes;
  constexpr int npad = kMaxPositions;
  const double x = position(t);
  // On span k, sin(n pi xi / L) = (-1)^(n k) sin(n (a + b_p)), a = pi (x - first_pier) / L
  // (the reference point), b_p = pi offset_p / L: by angle addition from sin(n a), cos(n a)
  // (one sincos per time, then a rotation per mode) and the constant sin(n b_p), cos(n b_p).
  const double kl = std::numbers::pi / model_.length;
  const double a = kl * (x - model_.first_pier), sa = std::sin(a), ca = std::cos(a);
  alignas(64) double odd[kMaxPositions] = {}, even[kMaxPositions] = {};
  std::array<std::int64_t, kMaxPositions> span{};
  // Positions are ordered front first: when the front and the rear are on one span, so is
  // every position between them (the usual case).
  const std::int64_t k_front = model_.spanAt(x + offset_[0]);
  if (k_front >= 0 && model_.spanAt(x + offset_[np - 1]) == k_front)
    std::fill(span.begin(), span.begin() + np, k_front);
  else
    for (int p = 0; p < np; ++p) span[p] = model_.spanAt(x + offset_[p]);
  for (int p = 0; p < np; ++p) {
    const bool on = span[p] >= 0;
    odd[p] = !on ? 0.0 : ((span[p] & 1) != 0 ? -1.0 : 1.0);  // (-1)^k for odd n
    even[p] = on ? 1.0 : 0.0;
    s.base[p] = on ? index(slotOf(span[p]), 0) : 0;
  }
  double sn = sa, cn = ca;
  for (int n = 0; n < nm; ++n) {
    const double dk = speed_ * kl * static_cast<double>(n + 1);
    const double* sb = sin_nb_[n].data();
    const double* cb = cos_nb_[n].data();
    const double* sg = n % 2 == 0 ? odd : even;  // mode n+1: odd when n is even
    double* ph = s.phi[n].data();
    double* vd = s.vdphi[n].data();
    for (int p = 0; p < npad; ++p) {
      ph[p] = sg[p] * (sn * cb[p] + cn * sb[p]);
      vd[p] = sg[p] * (dk * (cn * cb[p] - sn * sb[p]));
    }
    const double sp = sn * ca + cn * sa;
    cn = cn * ca - sn * sa;
    sn = sp;
  }
  // By position for the loads (modes beyond N stay zero).
  // (Every row of phi is read: the rows of modes beyond N are zero, never written.)
  for (int i = 0; i * 8 < np; ++i) transposeBlock(s, i, np, s);
  s.segments = 0;
  for (int p = 0; p < np;) {
    if (span[p] < 0) {
      ++p;
      continue;
    }
    int q = p + 1;
    while (q < np && span[q] == span[p]) ++q;
    s.seg_begin[s.segments] = p;
    s.seg_end[s.segments] = q;
    s.seg_slot[s.segments] = slotOf(span[p]);
    auto& mask = s.seg_mask[static_cast<std::size_t>(s.segments)];
    for (int r = 0; r < npad; ++r) mask[r] = (r >= p && r < q) ? 1.0 : 0.0;
    ++s.segments;
    p = q;
  }
}

namespace {


/// The body of Spans::deflectionAt: each position's modal coordinates (its span's: the runs'
/// masks times the span's value, exact: 1 * the value plus zeros), then the sums over the modes,
/// vectorised over the positions, the nine accumulators held in registers (kBlocks blocks of w,
/// dw/dt and, only when asked for, w_t).
template <bool kLocal>
[[gnu::always_inline]] inline void deflectionSums(const SpanSample& s, const double* q,
                                                  const double* qd, int nm, Block* w, Block* wd,
                                                  Block* wt) {
  Block aw[kBlocks] = {}, awd[kBlocks] = {}, awt[kBlocks] = {};
  for (int n = 0; n < nm; ++n) {
    Block qn[kBlocks] = {}, qdn[kBlocks] = {};
    for (int k = 0; k < s.segments; ++k) {
      const int b = Spans::index(s.seg_slot[k], n);
      const double v = q[b], vd = qd[b];
      const double* mk = s.seg_mask[static_cast<std::size_t>(k)].data();
      for (int i = 0; i < kBlocks; ++i) {
        const Block m = loadBlock(mk + 8 * i);
        qn[i] += m * v;
        qdn[i] += m * vd;
      }
    }
    const double* ph = s.phi[n].data();
    const double* vdp = s.vdphi[n].data();
    for (int i = 0; i < kBlocks; ++i) {
      const Block pb = loadBlock(ph + 8 * i), vb = loadBlock(vdp + 8 * i);
      const Block local = pb * qdn[i];
      aw[i] += pb * qn[i];
      awd[i] += local + vb * qn[i];
      if constexpr (kLocal) awt[i] += local;
    }
  }
  for (int i = 0; i < kBlocks; ++i) {
    w[i] = aw[i];
    wd[i] = awd[i];
    if constexpr (kLocal) wt[i] = awt[i];
  }
}

}  // namespace

MAGLEV_TARGET_CLONES void Spans::deflectionAt(double t, const double* g, double* w_out,
                                              double* wd_out, double* wt_out) const {
  const SpanSample& s = sample(t);
  Block w[kBlocks], wd[kBlocks], wt[kBlocks];
  if (wt_out)
    deflectionSums<true>(s, g, g + kModal, model_.modes, w, wd, wt);
  else
    deflectionSums<false>(s, g, g + kModal, model_.modes, w, wd, wt);
  alignas(64) double wa[kMaxPositions], wda[kMaxPositions];
  std::memcpy(wa, w, sizeof wa);
  std::memcpy(wda, wd, sizeof wda);
  const int np = positions_;
  for (int p = 0; p < np; ++p) w_out[p] = wa[p], wd_out[p] = wda[p];
  if (wt_out) {
    alignas(64) double wta[kMaxPositions];
    std::memcpy(wta, wt, sizeof wta);
    for (int p = 0; p < np; ++p) wt_out[p] = wta[p];
  }
}

MAGLEV_TARGET_CLONES void Spans::derivativeFromLoads(double t, const double* g, const double* load,
                                                     double* dg) const {
  const SpanSample& s = sample(t);
  // Generalised forces sum_i P_i sin(n pi xi_i / L) of each loaded slot [N], one lane per
  // mode; two partial sums (even and odd positions) per lane, added at the end.
  alignas(64) double gen[kModal] = {};
  for (int k = 0; k < s.segments; ++k) {
    Modes a0 = {}, a1 = {};
    const int e = s.seg_end[k];
    int p = s.seg_begin[k];
    for (; p + 1 < e; p += 2) {
      a0 += load[p] * loadModes(s.phi_p[p].data());
      a1 += load[p + 1] * loadModes(s.phi_p[p + 1].data());
    }
    if (p < e) a0 += load[p] * loadModes(s.phi_p[p].data());
    storeModes(gen + index(s.seg_slot[k], 0), a0 + a1);
  }
  // The modal equations of every mode of every slot (modes beyond N stay at rest: no load).
  const double lf = model_.loadFactor();
  const Modes c2 = loadModes(damping2_.data()), k2 = loadModes(stiffness2_.data());
  Modes power = {}, diss = {};
  for (int j = 0; j < kLoaded; ++j) {
    const int b = index(j, 0);
    const Modes qj = loadModes(g + b), vj = loadModes(g + kModal + b), fj = loadModes(gen + b);
    const Modes c = c2 * vj;
    storeModes(dg + b, vj);
    storeModes(dg + kModal + b, lf * fj - c - k2 * qj);
    power += vj * fj;
    diss += c * vj;
  }
  dg[kWork] = sumModes(power);
  dg[kDissipated] = model_.modalMass() * sumModes(diss);
}

// ---- the chain loop's step ------------------------------------------------------------------

MAGLEV_TARGET_CLONES void Spans::beginStep(double t, const double* g, Data& d) const {
  SpanStep& st = d.step;
  st.t = t;
  st.stage = 0;
  const SpanSample& s = sample(t);
  st.sample = &s;
  Block w[kBlocks], wd[kBlocks];
  deflectionSums<false>(s, g, g + kModal, model_.modes, w, wd, nullptr);
  alignas(64) double wa[kMaxPositions], wda[kMaxPositions];
  std::memcpy(wa, w, sizeof wa);
  std::memcpy(wda, wd, sizeof wda);
  for (int c = 0; c < coils_; ++c) {
    const int p = position_of_coil_[c];
    st.w0[c] = wa[p], st.wd0[c] = wda[p];
  }
}

MAGLEV_TARGET_CLONES void Spans::firstStageFromLoads(double t, const double* g, const double* load,
                                                     double* dg, Data& d) const {
  SpanStep& st = d.step;
  derivativeFromLoads(t, g, load, dg);
  // w'' = sum_n phi_n (q_n'' - (v n pi / L)^2 q_n) + 2 v phi_n' q_n': deflectionSums' rate sum
  // (phi a + v phi' b) with a = q'' - (v n pi / L)^2 q and b = 2 q'.
  alignas(64) double a[kModal], b[kModal];
  const Modes cv = loadModes(convective2_.data());
  for (int j = 0; j < kLoaded; ++j) {
    const int i = index(j, 0);
    storeModes(a + i, loadModes(dg + kModal + i) - cv * loadModes(g + i));
    storeModes(b + i, 2.0 * loadModes(g + kModal + i));
  }
  Block unused[kBlocks], wdd[kBlocks];
  deflectionSums<false>(*st.sample, b, a, model_.modes, unused, wdd, nullptr);
  alignas(64) double wa[kMaxPositions];
  std::memcpy(wa, wdd, sizeof wa);
  for (int c = 0; c < coils_; ++c) st.wdd0[c] = wa[position_of_coil_[c]];
  st.stage = 0;
}

MAGLEV_TARGET_CLONES void Spans::endStep(double dt, double* g, Data& d) const {
  const SpanStep& st = d.step;
  const SpanSample& s = *st.sample;
  // The mean modal load of each loaded slot over the step [N]: sum over the slot's positions of
  // phi_n(t) mean_p + v phi_n'(t) moment_p.
  alignas(64) double gen[kModal] = {};
  const int nm = model_.modes;
  // Each position's load from its coils'.
  alignas(64) double mean[kMaxPositions] = {}, moment[kMaxPositions] = {};
  if (pairs_) {
    for (int p = 0; p < positions_; ++p) {
      const int a = coils_at_[p][0], b = coils_at_[p][1];
      mean[p] = st.load_mean[a] + st.load_mean[b];
      moment[p] = st.load_moment[a] + st.load_moment[b];
    }
  } else {
    for (int c = 0; c < coils_; ++c) {
      mean[position_of_coil_[c]] += st.load_mean[c];
      moment[position_of_coil_[c]] += st.load_moment[c];
    }
  }
  for (int k = 0; k < s.segments; ++k) {
    const double* mk = s.seg_mask[static_cast<std::size_t>(k)].data();
    Block lm[kBlocks], lt[kBlocks];
    for (int i = 0; i < kBlocks; ++i) {
      const Block m = loadBlock(mk + 8 * i);
      lm[i] = m * loadBlock(mean + 8 * i);
      lt[i] = m * loadBlock(moment + 8 * i);
    }
    double* gk = gen + index(s.seg_slot[k], 0);
    for (int n = 0; n < nm; ++n) {
      Block acc = {};
      for (int i = 0; i < kBlocks; ++i)
        acc += loadBlock(s.phi[n].data() + 8 * i) * lm[i] + loadBlock(s.vdphi[n].data() + 8 * i) * lt[i];
      gk[n] = sumModes(acc);
    }
  }
  // The exact transition under the constant load: about the static deflection f / omega^2.
  Modes a00, a01, a10, a11;
  if (dt == step_dt_) {
    a00 = loadModes(step_a00_.data()), a01 = loadModes(step_a01_.data());
    a10 = loadModes(step_a10_.data()), a11 = loadModes(step_a11_.data());
  } else {
    alignas(64) double t00[kMaxModes], t01[kMaxModes], t10[kMaxModes], t11[kMaxModes];
    transitionOver(dt, t00, t01, t10, t11);
    a00 = loadModes(t00), a01 = loadModes(t01), a10 = loadModes(t10), a11 = loadModes(t11);
  }
  const double lf = model_.loadFactor();
  const Modes ik2 = loadModes(inv_stiffness2_.data()), c2 = loadModes(damping2_.data());
  Modes work = {}, diss = {};
  for (int j = 0; j < kLoaded; ++j) {
    const int b = index(j, 0);
    const Modes q = loadModes(g + b), v = loadModes(g + kModal + b), f = loadModes(gen + b);
    const Modes qs = (lf * f) * ik2, y = q - qs;
    const Modes q1 = (a00 * y + a01 * v) + qs, v1 = a10 * y + a11 * v;
    storeModes(g + b, q1);
    storeModes(g + kModal + b, v1);
    work += f * (q1 - q);
    diss += c2 * (v * v + v1 * v1);
  }
  g[kWork] += sumModes(work);
  g[kDissipated] += 0.5 * dt * model_.modalMass() * sumModes(diss);
}

double Spans::midspan(const double* v) const {
  double w = 0.0;
  for (int n = 0; n < model_.modes; n += 2) w += ((n / 2) % 2 == 0 ? 1.0 : -1.0) * v[n];
  return w;
}

double Spans::energyOf(const double* q, const double* qd) const {
  double e = 0.0;
  for (int n = 0; n < model_.modes; ++n) {
    const double om = model_.omega[n];
    e += qd[n] * qd[n] + om * om * q[n] * q[n];
  }
  return 0.5 * model_.modalMass() * e;
}

double Spans::boundOf(const double* q, const double* qd) const {
  // A bound of the future |w(L/2)| in free vibration: the sum of the odd modes' amplitudes
  // sqrt(q^2 + (q'/omega)^2) (exact without damping, which only lowers it).
  double bound = 0.0;
  for (int n = 0; n < model_.modes; n += 2) {
    const double r = qd[n] / model_.omega[n];
    bound += std::sqrt(q[n] * q[n] + r * r);
  }
  return bound;
}

double Spans::modalEnergy(const double* g) const {
  double e = 0.0;
  for (int j = 0; j < kLoaded; ++j) e += energyOf(g + index(j, 0), g + kModal + index(j, 0));
  return e;
}

void Spans::drop(FreeSpan& f, Data& d) const {
  f.record.residual = boundOf(f.q.data(), f.qd.data());
  if (f.record.in_window) d.done.push_back(f.record);
}

void Spans::release(int j, double t, double* g, Data& d) const {
  SpanRecord& r = d.live[j];
  double* q = g + index(j, 0);
  double* qd = g + kModal + index(j, 0);
  if (r.index >= 0) {
    d.released_energy += energyOf(q, qd);
    if (d.n_free == kFree) {  // no place: the oldest free span goes
      drop(d.free[0], d);
      std::rotate(d.free.begin(), d.free.begin() + 1, d.free.end());
      --d.n_free;
    }
    FreeSpan& f = d.free[d.n_free++];
    f.record = r;
    std::copy(q, q + kMaxModes, f.q.begin());
    std::copy(qd, qd + kMaxModes, f.qd.begin());
    f.t = t;
    f.midspan = midspan(q);
    f.age = -1;  // record() at this same time counts it to 0
  }
  r = SpanRecord{};
  std::fill(q, q + kMaxModes, 0.0);
  std::fill(qd, qd + kMaxModes, 0.0);
}

void Spans::enter(double t, double t_next, double* g, Data& d) const {
  // The coils' front and rear (positions are ordered front first) at both ends of the step.
  const double front = position(t_next) + offset_[0];
  const std::int64_t hi_front = model_.spanAt(front);
  if (hi_front >= 0 && hi_front <= d.entered_hi) return;  // the usual case: nothing new
  std::int64_t lo = std::numeric_limits<std::int64_t>::max(), hi = -1;
  for (const double tt : {t, t_next})
    for (const int p : {0, positions_ - 1}) {
      const std::int64_t k = model_.spanAt(position(tt) + offset_[p]);
      if (k < 0) continue;
      lo = std::min(lo, k);
      hi = std::max(hi, k);
    }
  if (hi < 0) {
    // Only an interior position may be on the row (a row shorter than the vehicle).
    for (int p = 0; p < positions_; ++p) {
      const std::int64_t k = model_.spanAt(position(t) + offset_[p]);
      if (k >= 0) lo = std::min(lo, k), hi = std::max(hi, k);
    }
  }
  if (hi < 0 || hi <= d.entered_hi) return;
  if (d.entered_hi == std::numeric_limits<std::int64_t>::min()) d.entered_hi = lo - 1;
  for (std::int64_t k = std::max(lo, d.entered_hi + 1); k <= hi; ++k) {
    const int j = slotOf(k);
    release(j, t, g, d);
    d.live[j].index = k;
  }
  d.entered_hi = hi;
}

void Spans::record(double t, const double* g, const double* dg, bool in_window, Data& d) const {
  for (int j = 0; j < kLoaded; ++j) {
    SpanRecord& r = d.live[j];
    const double w = r.index >= 0 ? midspan(g + index(j, 0)) : 0.0;
    d.slot_span[j] = r.index;
    d.slot_midspan[j] = w;
    if (r.index < 0 || !in_window) continue;
    r.in_window = true;
    if (std::abs(w) > r.max_midspan) r.max_midspan = std::abs(w), r.time_of_max = t;
    const double a = std::abs(midspan(dg + kModal + index(j, 0)));
    if (a > r.peak_accel) r.peak_accel = a;
  }
  // The free spans, every free_stride_ steps of their own.
  int kept = 0;
  for (int i = 0; i < d.n_free; ++i) {
    FreeSpan& f = d.free[i];
    if (++f.age >= free_stride_) {
      f.age = 0;
      for (int n = 0; n < model_.modes; ++n) {
        const auto& a = transition_[n];
        const double q = f.q[n], qd = f.qd[n];
        f.q[n] = a[0] * q + a[1] * qd;
        f.qd[n] = a[2] * q + a[3] * qd;
      }
      f.t = t;
      f.midspan = midspan(f.q.data());
      const double w = std::abs(f.midspan);
      if (in_window) {
        f.record.in_window = true;
        if (w > f.record.max_midspan) f.record.max_midspan = w, f.record.time_of_max = t;
      }
      // Dropped once it can no longer reach 1 % of its largest deflection.
      if (boundOf(f.q.data(), f.qd.data()) < 0.01 * f.record.max_midspan) {
        drop(f, d);
        continue;
      }
    }
    if (kept != i) d.free[kept] = f;
    ++kept;
  }
  d.n_free = kept;
  for (int i = 0; i < kFree; ++i) {
    d.slot_span[kLoaded + i] = i < d.n_free ? d.free[i].record.index : -1;
    d.slot_midspan[kLoaded + i] = i < d.n_free ? d.free[i].midspan : 0.0;
  }
  d.centre_span = model_.spanAt(position(t));
  const int j = d.centre_span >= 0 ? slotOf(d.centre_span) : 0;
  if (d.centre_span >= 0 && d.live[j].index == d.centre_span) {
    d.centre_midspan = d.slot_midspan[j];
    d.centre_accel = midspan(dg + kModal + index(j, 0));
  } else {
    d.centre_span = -1;
    d.centre_midspan = d.centre_accel = 0.0;
  }
}

void Spans::finish(const double* g, Data& d) const {
  std::copy(g, g + kStates, d.final_state.begin());
  for (int j = 0; j < kLoaded; ++j) {
    SpanRecord& r = d.live[j];
    if (r.index < 0) continue;
    r.live_at_end = true;
    r.residual = boundOf(g + index(j, 0), g + kModal + index(j, 0));
    if (r.in_window) d.done.push_back(r);
    r = SpanRecord{};
  }
  for (int i = 0; i < d.n_free; ++i) {
    d.free[i].record.live_at_end = true;
    drop(d.free[i], d);
  }
  d.n_free = 0;
  std::sort(d.done.begin(), d.done.end(),
            [](const SpanRecord& a, const SpanRecord& b) { return a.index < b.index; });
}

}  // namespace maglev::guideway
