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
  // The reference point at span position u: the coils at a_i = u + offset_i, those on the span
  // (0 < a_i < L) each adding load_i midspanInfluenceModal(a_i), its sines by angle addition
  // from sin, cos(n pi u / L) and the coils' constant sin, cos(n pi offset_i / L). A scan of
  // 2000 steps over the span (the exact midspan included; a symmetric load peaks there).
  const int nm = m.modes;
  const double k = std::numbers::pi / m.length;
  std::vector<double> so(static_cast<std::size_t>(n * nm)), co(so.size());
  std::array<double, kMaxModes> coef{};
  for (int j = 0; j < nm; j += 2) {
    const double mid = (j / 2) % 2 == 0 ? 1.0 : -1.0;  // sin(n pi / 2), n = j + 1 odd
    coef[j] = m.loadFactor() * mid / (m.omega[j] * m.omega[j]);
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < nm; j += 2) {
      so[static_cast<std::size_t>(i * nm + j)] = std::sin((j + 1) * k * offsets[i]);
      co[static_cast<std::size_t>(i * nm + j)] = std::cos((j + 1) * k * offsets[i]);
    }
  auto modal = [&](double u) {
    std::array<double, kMaxModes> su{}, cu{};
    for (int j = 0; j < nm; j += 2) su[j] = std::sin((j + 1) * k * u), cu[j] = std::cos((j + 1) * k * u);
    double w = 0.0;
    for (int i = 0; i < n; ++i) {
      const double a = u + offsets[i];
      if (a <= 0.0 || a >= m.length) continue;
      double wi = 0.0;
      for (int j = 0; j < nm; j += 2)
        wi += coef[j] * (su[j] * co[static_cast<std::size_t>(i * nm + j)] + cu[j] * so[static_cast<std::size_t>(i * nm + j)]);
      w += loads[i] * wi;
    }
    return w;
  };
  constexpr int kSteps = 2000;
  double best = modal(0.5 * m.length), best_u = 0.5 * m.length;
  for (int s = 0; s <= kSteps; ++s) {
    const double u = m.length * static_cast<double>(s) / kSteps;
    const double w = modal(u);
    if (w > best) best = w, best_u = u;
  }
  if (beam) {
    double wb = 0.0;
    for (int i = 0; i < n; ++i) wb += loads[i] * midspanInfluence(m.length, m.bending_stiffness, best_u + offsets[i]);
    *beam = wb;
  }
  return best;
}

// ---- the component ----------------------------------------------------------------------

Spans::Spans(const Scenario& sc)
    : model_(spanModelOf(sc.guideway)),
      speed_(sc.track.speed),
      x0_(sc.track.start_position),
      t0_(sc.track.start_time) {
  for (int n = 0; n < kMaxModes; ++n) {
    damping2_[n] = 2.0 * model_.damping_ratio * model_.omega[n];
    stiffness2_[n] = model_.omega[n] * model_.omega[n];
  }
  const int ms_steps = std::max(1, static_cast<int>(std::lround(1.0e-3 / sc.sim.dt)));
  step_dt_ = sc.sim.dt;
  // The girder step: 1 ms, shorter when the highest mode would turn by more than 1 rad in it
  // (the stages' cubic Taylor predictor then errs by (omega h)^4 / 24 < 4 % of that mode's free
  // vibration within a girder step; the default girder's 5th mode, 140.5 Hz: 0.88 rad, 2.5 %).
  {
    const double om_n = model_.omega[static_cast<std::size_t>(model_.modes - 1)];
    const int by_mode = static_cast<int>(std::floor(1.0 / (om_n * sc.sim.dt)));
    girder_stride_ = std::clamp(by_mode, 1, ms_steps);
  }
  transitionOver(girder_stride_ * sc.sim.dt, step_a00_.data(), step_a01_.data(), step_a10_.data(), step_a11_.data());
  sub_transition_.resize(static_cast<std::size_t>(girder_stride_) + 1);
  for (int k = 0; k <= girder_stride_; ++k) {
    auto& e = sub_transition_[static_cast<std::size_t>(k)];
    transitionOver(k * sc.sim.dt, e[0].data(), e[1].data(), e[2].data(), e[3].data());
  }
  sub_midspan_.resize(sub_transition_.size());
  for (std::size_t k = 0; k < sub_transition_.size(); ++k) {
    const auto& e = sub_transition_[k];
    auto& m = sub_midspan_[k];
    for (int n = 0; n < kMaxModes; ++n) {
      const double c2 = damping2_[n], k2 = stiffness2_[n];
      for (int j = 0; j < kLoaded; ++j) {
        m[n][j] = e[0][n];
        m[n][kLoaded + j] = -(c2 * e[2][n] + k2 * e[0][n]);
        m[kMaxModes + n][j] = e[1][n];
        m[kMaxModes + n][kLoaded + j] = -(c2 * e[3][n] + k2 * e[1][n]);
      }
    }
  }
  const double kl = std::numbers::pi / model_.length;
  for (int n = 0; n < kMaxModes; ++n) {
    inv_stiffness2_[n] = 1.0 / stiffness2_[n];
    const double c = speed_ * kl * static_cast<double>(n + 1);
    convective2_[n] = c * c;
    mid_weight_[n] = n >= model_.modes || n % 2 == 1 ? 0.0 : ((n / 2) % 2 == 0 ? 1.0 : -1.0);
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

MAGLEV_TARGET_CLONES void Spans::derivativeWith(const SpanSample& s, const double* g, const double* load,
                                                double* dg) const {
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

MAGLEV_TARGET_CLONES void Spans::startGirderStep(double t, const double* g, Data& d) const {
  SpanStep& st = d.step;
  st.t = t;
  fill(t, st.sample);
  const SpanSample& s = st.sample;
  {
    std::array<int, kLoaded> b{}, e{};
    for (int k = 0; k < s.segments; ++k) b[s.seg_slot[k]] = s.seg_begin[k], e[s.seg_slot[k]] = s.seg_end[k];
    // A slot no coil is on any more has no load, so no load rate; one whose coils changed keeps
    // its slope (the bulk of its load moves on; a coil reaching or leaving a pier adds or
    // removes a ramp that starts at zero).
    for (int j = 0; j < kLoaded; ++j) {
      if (e[j] == b[j] && st.range_end[j] != st.range_begin[j])
        std::fill(st.slope.begin() + index(j, 0), st.slope.begin() + index(j, 0) + kMaxModes, 0.0);
      st.range_begin[j] = b[j], st.range_end[j] = e[j];
    }
  }
  // The next pier any coil position reaches (moving forward; never at standstill).
  st.t_cross = std::numeric_limits<double>::infinity();
  if (speed_ > 0.0) {
    const double x = position(t);
    double gap = std::numeric_limits<double>::infinity();
    for (int p = 0; p < positions_; ++p) {
      const double sp = x + offset_[p];
      const double u = (sp - model_.first_pier) * model_.inv_length;
      double next;
      if (u < 0.0) {
        next = model_.first_pier;  // before the row: its first pier
      } else {
        const auto k = static_cast<std::int64_t>(u);
        if (model_.count > 0 && k >= model_.count) continue;  // past the row's end
        next = model_.spanStart(k + 1);
      }
      gap = std::min(gap, next - sp);
    }
    st.t_cross = t + gap / speed_;
  }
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

MAGLEV_TARGET_CLONES void Spans::predict(double t, const double* g, Data& d, double* out) const {
  SpanStep& st = d.step;
  const double tau = t - st.t;
  const auto& e = sub_transition_[static_cast<std::size_t>(std::min(st.sub, girder_stride_))];
  const Modes a00 = loadModes(e[0].data()), a01 = loadModes(e[1].data());
  const Modes a10 = loadModes(e[2].data()), a11 = loadModes(e[3].data());
  const Modes c2 = loadModes(damping2_.data()), k2 = loadModes(stiffness2_.data());
  const Modes ik2 = loadModes(inv_stiffness2_.data());
  for (int j = 0; j < kLoaded; ++j) {
    const int b = index(j, 0);
    const Modes q0 = loadModes(g + b), v0 = loadModes(g + kModal + b);
    const Modes f0 = loadModes(st.force0.data() + b), f1 = loadModes(st.slope.data() + b);
    const Modes rate_p = f1 * ik2, qp0 = f0 * ik2 - c2 * (rate_p * ik2);
    const Modes y = q0 - qp0, yd = v0 - rate_p;
    const Modes q = (a00 * y + a01 * yd) + (qp0 + tau * rate_p), v = (a10 * y + a11 * yd) + rate_p;
    const Modes acc = (f0 + tau * f1) - c2 * v - k2 * q;
    // the slice [q | q'] and its rate [q' | q'']
    storeModes(out + b, q);
    storeModes(out + kModal + b, v);
    storeModes(out + kStates + b, v);
    storeModes(out + kStates + kModal + b, acc);
  }
  out[kWork] = g[kWork], out[kDissipated] = g[kDissipated];
  out[kStates + kWork] = out[kStates + kDissipated] = 0.0;
}

MAGLEV_TARGET_CLONES void Spans::startMidspans(const double* g, Data& d) const {
  SpanStep& st = d.step;
  const Modes c2 = loadModes(damping2_.data()), ik2 = loadModes(inv_stiffness2_.data());
  const Modes mid = loadModes(mid_weight_.data());
  for (int j = 0; j < kLoaded; ++j) {
    const int b = index(j, 0);
    Modes y = {}, yd = {}, qp0 = {}, rate_p = {};
    if (d.live[j].index >= 0) {  // an empty slot predicts 0 (record reads no value of it)
      const Modes q0 = loadModes(g + b), v0 = loadModes(g + kModal + b);
      const Modes f0 = loadModes(st.force0.data() + b), f1 = loadModes(st.slope.data() + b);
      rate_p = f1 * ik2;
      qp0 = f0 * ik2 - c2 * (rate_p * ik2);
      y = mid * (q0 - qp0);
      yd = mid * (v0 - rate_p);
    }
    for (int n = 0; n < kMaxModes; ++n) {
      st.mid_y[n][j] = st.mid_y[n][kLoaded + j] = y[n];
      st.mid_yd[n][j] = st.mid_yd[n][kLoaded + j] = yd[n];
    }
    st.mid_p[j] = sumModes(mid * qp0);
    st.mid_pr[j] = sumModes(mid * rate_p);
  }
  const int rows = std::min(girder_stride_, SpanStep::kMidTable);
  for (int k = 1; k < rows; ++k) midspansAfter(k, st, st.mid_table[static_cast<std::size_t>(k)].data());
}

MAGLEV_TARGET_CLONES void Spans::midspansAfter(int k, const SpanStep& st, double* row) const {
  // The particular solution's midspan value (linear in tau, no acceleration) plus the
  // homogeneous part's, the 4 slots at once (lanes 0-3 the value, 4-7 the acceleration).
  const auto& e = sub_midspan_[static_cast<std::size_t>(std::min(k, girder_stride_))];
  Modes sum = {};
  for (int n = 0; n < model_.modes; ++n)
    sum += loadModes(e[n].data()) * loadModes(st.mid_y[n].data()) +
           loadModes(e[kMaxModes + n].data()) * loadModes(st.mid_yd[n].data());
  const double tau = static_cast<double>(k) * step_dt_;
  for (int j = 0; j < kLoaded; ++j) {
    row[j] = sum[j] + (st.mid_p[j] + tau * st.mid_pr[j]);
    row[kLoaded + j] = sum[kLoaded + j];
  }
}

const double* Spans::current(const double* g, Data& d) const {
  SpanStep& st = d.step;
  if (st.sub == 0) return g;
  if (!st.now_valid) {
    predict(st.t_now, g, d, st.now.data());
    st.now_valid = true;
  }
  return st.now.data();
}

MAGLEV_TARGET_CLONES void Spans::firstStageFrom(double t, const double* g, const double* load, double* dg,
                                                Data& d) const {
  (void)t;  // the girder step's start when sub == 0 (st.t); the loop step's start otherwise
  SpanStep& st = d.step;
  for (int c = 0; c < coils_; ++c) st.stage_load[0][c] = load[c];
  if (st.sub > 0) return;
  // The girder step's start: the modal derivative from each position's load.
  alignas(64) double pos[kMaxPositions];
  toPositions(load, 1.0, pos);
  derivativeWith(st.sample, g, pos, dg);
  // w'' = sum_n phi_n (q_n'' - (v n pi / L)^2 q_n) + 2 v phi_n' q_n': deflectionSums' rate sum
  // (phi a + v phi' b) with a = q'' - (v n pi / L)^2 q and b = 2 q'.
  alignas(64) double a[kModal], b[kModal];
  const Modes cv = loadModes(convective2_.data());
  const Modes c2 = loadModes(damping2_.data()), k2 = loadModes(stiffness2_.data());
  for (int j = 0; j < kLoaded; ++j) {
    const int i = index(j, 0);
    const Modes q = loadModes(g + i), v = loadModes(g + kModal + i), acc = loadModes(dg + kModal + i);
    storeModes(a + i, acc - cv * q);
    storeModes(b + i, 2.0 * v);
    storeModes(st.force0.data() + i, acc + c2 * v + k2 * q);
  }
  Block unused[kBlocks], wdd[kBlocks], wddd[kBlocks];
  deflectionSums<false>(st.sample, b, a, model_.modes, unused, wdd, nullptr);
  // w''' = sum_n phi_n (q_n''' - 3 (v k_n)^2 q_n') + v phi_n' (3 q_n'' - (v k_n)^2 q_n), with
  // q''' = -2 zeta omega q'' - omega^2 q' (the load's own rate left out).
  for (int j = 0; j < kLoaded; ++j) {
    const int i = index(j, 0);
    const Modes q = loadModes(g + i), v = loadModes(g + kModal + i), acc = loadModes(dg + kModal + i);
    const Modes jerk = loadModes(st.slope.data() + i) - c2 * acc - k2 * v;
    storeModes(a + i, jerk - 3.0 * (cv * v));
    storeModes(b + i, 3.0 * acc - cv * q);
  }
  deflectionSums<false>(st.sample, b, a, model_.modes, unused, wddd, nullptr);
  alignas(64) double wa[kMaxPositions], wb[kMaxPositions];
  std::memcpy(wa, wdd, sizeof wa);
  std::memcpy(wb, wddd, sizeof wb);
  for (int c = 0; c < coils_; ++c) {
    st.wdd0[c] = wa[position_of_coil_[c]];
    st.wddd0[c] = wb[position_of_coil_[c]];
    st.impulse[c] = st.moment[c] = st.moment2[c] = st.moment3[c] = 0.0;
  }
  startMidspans(g, d);
}

MAGLEV_TARGET_CLONES void Spans::endGirderStep(double t, double dt, bool last, double* g, Data& d) const {
  SpanStep& st = d.step;
  if (dt != step_dt_) throw std::logic_error("guideway::Spans::endStep: dt is not sim.dt");
  if (st.sub < girder_stride_ && !last && t + 2.5 * dt < st.t_cross) return;
  const SpanSample& s = st.sample;
  const int sub = st.sub;
  st.sub = 0;
  const double h = static_cast<double>(sub) * dt, inv_h = 1.0 / h;
  // The modal load G(t0 + tau) of each loaded slot over the girder step as a straight line
  // G0 + G1 tau, from its mean (1/h) int G and first moment (1/h) int tau G [N, N s], those
  // from each position's load moments and the mode shapes at t0 to second order in tau,
  // phi(t0 + tau) = phi + tau v phi' - tau^2 (v k_n)^2 phi / 2 (k_n = n pi / L):
  // int phi(t0 + tau) P = phi (int P - (v k)^2 / 2 int tau^2 P) + v phi' int tau P,
  // int tau phi P = phi (int tau P - (v k)^2 / 2 int tau^3 P) + v phi' int tau^2 P.
  alignas(64) double gm[kModal] = {}, g1[kModal] = {};
  const int nm = model_.modes;
  alignas(64) double m0[kMaxPositions], m1[kMaxPositions], m2[kMaxPositions], m3[kMaxPositions];
  if (pairs_) {  // toPositions of the four moments in one pass (the same sums)
    std::fill(m0 + positions_, m0 + kMaxPositions, 0.0);
    std::fill(m1 + positions_, m1 + kMaxPositions, 0.0);
    std::fill(m2 + positions_, m2 + kMaxPositions, 0.0);
    std::fill(m3 + positions_, m3 + kMaxPositions, 0.0);
    for (int p = 0; p < positions_; ++p) {
      const int a = coils_at_[p][0], b = coils_at_[p][1];
      m0[p] = (st.impulse[a] + st.impulse[b]) * inv_h;
      m1[p] = (st.moment[a] + st.moment[b]) * inv_h;
      m2[p] = (st.moment2[a] + st.moment2[b]) * inv_h;
      m3[p] = (st.moment3[a] + st.moment3[b]) * inv_h;
    }
  } else {
    toPositions(st.impulse.data(), inv_h, m0);
    toPositions(st.moment.data(), inv_h, m1);
    toPositions(st.moment2.data(), inv_h, m2);
    toPositions(st.moment3.data(), inv_h, m3);
  }
  for (int k = 0; k < s.segments; ++k) {
    const double* mk = s.seg_mask[static_cast<std::size_t>(k)].data();
    Block l0[kBlocks], l1[kBlocks], l2[kBlocks], l3[kBlocks];
    for (int i = 0; i < kBlocks; ++i) {
      const Block m = loadBlock(mk + 8 * i);
      l0[i] = m * loadBlock(m0 + 8 * i);
      l1[i] = m * loadBlock(m1 + 8 * i);
      l2[i] = m * loadBlock(m2 + 8 * i);
      l3[i] = m * loadBlock(m3 + 8 * i);
    }
    const int base = index(s.seg_slot[k], 0);
    for (int n = 0; n < nm; ++n) {
      Block mean = {}, first = {};
      const double half_cv = 0.5 * convective2_[n];
      for (int i = 0; i < kBlocks; ++i) {
        const Block ph = loadBlock(s.phi[n].data() + 8 * i), vd = loadBlock(s.vdphi[n].data() + 8 * i);
        mean += ph * (l0[i] - half_cv * l2[i]) + vd * l1[i];
        first += ph * (l1[i] - half_cv * l3[i]) + vd * l2[i];
      }
      // mean = G0 + G1 h / 2, first = G0 h / 2 + G1 h^2 / 3.
      const double gmean = sumModes(mean), gfirst = sumModes(first);
      gm[base + n] = gmean;
      g1[base + n] = 12.0 * (gfirst - 0.5 * h * gmean) * inv_h * inv_h;
    }
  }
  // The exact solution under f = f0 + f1 tau (f = G / modal mass): the particular solution
  // q_p = (f0 + f1 tau) / omega^2 - 2 zeta f1 / omega^3 (q_p' = f1 / omega^2), the rest by the
  // transition. Work int G q' dtau = G0 dq + G1 (h q(h) - int q), with int q of the homogeneous
  // part -(dy' + 2 zeta omega dy) / omega^2 and of q_p in closed form.
  Modes a00, a01, a10, a11;
  if (sub == girder_stride_) {
    a00 = loadModes(step_a00_.data()), a01 = loadModes(step_a01_.data());
    a10 = loadModes(step_a10_.data()), a11 = loadModes(step_a11_.data());
  } else {  // a girder step cut short (a coil reaching a pier, the run's end): sub < stride
    const auto& e = sub_transition_[static_cast<std::size_t>(sub)];
    a00 = loadModes(e[0].data()), a01 = loadModes(e[1].data());
    a10 = loadModes(e[2].data()), a11 = loadModes(e[3].data());
  }
  const double lf = model_.loadFactor();
  const Modes ik2 = loadModes(inv_stiffness2_.data()), k2 = loadModes(stiffness2_.data());
  const Modes c2 = loadModes(damping2_.data());
  Modes work = {}, energy = {};
  for (int j = 0; j < kLoaded; ++j) {
    const int b = index(j, 0);
    const Modes q = loadModes(g + b), v = loadModes(g + kModal + b);
    const Modes G1 = loadModes(g1 + b), G0 = loadModes(gm + b) - (0.5 * h) * G1;
    const Modes f0 = lf * G0, f1 = lf * G1;
    const Modes rate_p = f1 * ik2;                     // q_p'
    const Modes qp0 = f0 * ik2 - c2 * (rate_p * ik2);  // q_p(0) = f0 / w^2 - 2 zeta w f1 / w^4
    const Modes qph = qp0 + h * rate_p;                // q_p(h)
    const Modes y = q - qp0, yd = v - rate_p;
    const Modes y1 = a00 * y + a01 * yd, yd1 = a10 * y + a11 * yd;
    const Modes q1 = y1 + qph, v1 = yd1 + rate_p;
    storeModes(g + b, q1);
    storeModes(g + kModal + b, v1);
    // The next girder step's assumed load rate: this step's fitted slope. (Extrapolating it
    // with the change since the previous step's halved the error of a smooth moving force's
    // records but doubled the gap-rate jumps of the levitated vehicle, whose loads are not
    // smooth on the scale of 1 ms.)
    storeModes(st.slope.data() + b, f1);
    const Modes int_q = -((yd1 - yd) + c2 * (y1 - y)) * ik2 + h * (qp0 + (0.5 * h) * rate_p);
    work += G0 * (q1 - q) + G1 * (h * q1 - int_q);
    energy += (v1 * v1 + k2 * (q1 * q1)) - (v * v + k2 * (q * q));
  }
  const double w = sumModes(work);
  g[kWork] += w;
  // What the work put in and the modal energy did not keep went into the damping (exact for
  // the girder step's straight-line load); 0 without damping.
  if (model_.damping_ratio > 0.0) g[kDissipated] += w - 0.5 * model_.modalMass() * sumModes(energy);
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
  }
  r = SpanRecord{};
  std::fill(q, q + kMaxModes, 0.0);
  std::fill(qd, qd + kMaxModes, 0.0);
  std::fill(d.step.slope.begin() + index(j, 0), d.step.slope.begin() + index(j, 0) + kMaxModes, 0.0);
}

std::int64_t Spans::enteringHi(double t, double t_next, std::int64_t& lo) const {
  // The coils' front and rear (positions are ordered front first) at both ends of the step.
  lo = std::numeric_limits<std::int64_t>::max();
  std::int64_t hi = -1;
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
  return hi;
}

bool Spans::entryDue(double t, double t_next, const Data& d) const {
  const std::int64_t hi_front = model_.spanAt(position(t_next) + offset_[0]);
  if (hi_front >= 0 && hi_front <= d.entered_hi) return false;  // the usual case: nothing new
  std::int64_t lo = 0;
  const std::int64_t hi = enteringHi(t, t_next, lo);
  return hi >= 0 && hi > d.entered_hi;
}

void Spans::enter(double t, double t_next, double* g, Data& d) const {
  if (!entryDue(t, t_next, d)) return;
  std::int64_t lo = 0;
  const std::int64_t hi = enteringHi(t, t_next, lo);
  if (hi < 0 || hi <= d.entered_hi) return;
  if (d.step.sub != 0) throw std::logic_error("guideway::Spans::enter inside a girder step");
  if (d.entered_hi == std::numeric_limits<std::int64_t>::min()) d.entered_hi = lo - 1;
  for (std::int64_t k = std::max(lo, d.entered_hi + 1); k <= hi; ++k) {
    const int j = slotOf(k);
    release(j, t, g, d);
    d.live[j].index = k;
  }
  d.entered_hi = hi;
}

MAGLEV_TARGET_CLONES std::array<double, kLoaded> Spans::midspans(const double* v) const {
  const Modes m = loadModes(mid_weight_.data());
  std::array<double, kLoaded> out;
  for (int j = 0; j < kLoaded; ++j) out[j] = sumModes(m * loadModes(v + index(j, 0)));
  return out;
}

void Spans::record(double t, const double* g, const double* dg, bool in_window, Data& d) const {
  // Inside a girder step the predicted midspan values of startMidspans' table.
  const bool inside = d.step.sub > 0;
  std::array<double, kLoaded> wm, am;
  if (inside) {
    const SpanStep& st = d.step;
    const double* row = st.sub < SpanStep::kMidTable ? st.mid_table[static_cast<std::size_t>(st.sub)].data()
                                                     : st.mid_now.data();
    for (int j = 0; j < kLoaded; ++j) wm[j] = row[j], am[j] = row[kLoaded + j];
  } else {
    wm = midspans(g);
    am = midspans(dg + kModal);
  }
  for (int j = 0; j < kLoaded; ++j) {
    SpanRecord& r = d.live[j];
    const double w = r.index >= 0 ? wm[j] : 0.0;
    d.slot_span[j] = r.index;
    d.slot_midspan[j] = w;
    if (r.index < 0 || !in_window) continue;
    r.in_window = true;
    if (std::abs(w) > r.max_midspan) r.max_midspan = std::abs(w), r.time_of_max = t;
    const double a = std::abs(am[j]);
    if (a > r.peak_accel) r.peak_accel = a;
  }
  // The free spans at every girder step's start (1 ms apart, or less): their exact transition
  // over the steps since the last one (a span released now has none).
  if (!inside) {
    const Modes mid = loadModes(mid_weight_.data());
    int kept = 0;
    for (int i = 0; i < d.n_free; ++i) {
      FreeSpan& f = d.free[i];
      int k = static_cast<int>(std::lround((t - f.t) / step_dt_));
      if (k > 0) {
        Modes q = loadModes(f.q.data()), qd = loadModes(f.qd.data());
        while (k > 0) {  // one girder step at most, unless a caller skipped record at a start
          const int kk = std::min(k, girder_stride_);
          const auto& e = sub_transition_[static_cast<std::size_t>(kk)];
          const Modes q1 = loadModes(e[0].data()) * q + loadModes(e[1].data()) * qd;
          qd = loadModes(e[2].data()) * q + loadModes(e[3].data()) * qd;
          q = q1;
          k -= kk;
        }
        storeModes(f.q.data(), q);
        storeModes(f.qd.data(), qd);
        f.t = t;
        f.midspan = sumModes(mid * q);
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
  }
  d.centre_span = model_.spanAt(position(t));
  const int j = d.centre_span >= 0 ? slotOf(d.centre_span) : 0;
  if (d.centre_span >= 0 && d.live[j].index == d.centre_span) {
    d.centre_midspan = d.slot_midspan[j];
    d.centre_accel = am[j];
  } else {
    d.centre_span = -1;
    d.centre_midspan = d.centre_accel = 0.0;
  }
}

void Spans::finish(const double* g_step, Data& d) const {
  const double* g = current(g_step, d);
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
