#include "maglev/guideway/standstill.h"

// GCC 12 sees the chain's plant-state copies (sim/chain.h plantState) through the lambdas of
// this file as possibly uninitialised (they are filled by std::copy): a false positive.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>
#include <unsupported/Eigen/MatrixFunctions>

#include "maglev/guideway/spans.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/single_point.h"
#include "maglev/plant/vehicle.h"
#include "maglev/sim/chain.h"
#include "maglev/sim/run.h"
#include "maglev/track/track.h"

namespace maglev::guideway {

double Pole::frequencyHz() const { return std::abs(s.imag()) / (2.0 * std::numbers::pi); }
double Pole::dampingRatio() const { return std::abs(s) > 0.0 ? -s.real() / std::abs(s) : 0.0; }

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

/// The linearised RobustPI of one unit at its equilibrium current i0 (the integral's s0 = theta
/// z0 and b_hat's b0 where b_hat' = 0, the gap at its target): states (z, b), inputs (gap,
/// rate) deviations, output the current command's deviation. psi's |eps| terms have no
/// derivative at eps = 0: their central-difference value 0 is used (psi frozen at 1 + varphi).
void robustPiLinear(const RobustPiParams& p, double beta1, double ts, double i0, MatrixXd& ac,
                    MatrixXd& bc, MatrixXd& cc, MatrixXd& dc) {
  const double psi = 1.0 + p.varphi, u0 = i0 * i0;
  auto den = [&](double s) { return psi * std::abs(s) + p.zeta; };
  auto bOf = [&](double s) { return psi * psi * s * s / (p.gamma * den(s)); };
  auto uOf = [&](double s) { return (p.kp + bOf(s) * psi * psi / den(s)) * s; };
  double lo = 0.0, hi = u0 / std::max(p.kp, 1e-12);
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (uOf(mid) < u0 ? lo : hi) = mid;
  }
  const double s = 0.5 * (lo + hi), b = bOf(s), d = den(s);
  const double u_s = p.kp + b * psi * psi / d - s * b * psi * psi * psi / (d * d);
  const double u_b = s * psi * psi / d;
  const double g_s = p.sigma * psi * psi * (2.0 * s * d - s * s * psi) / (d * d);
  const double th = p.integral_ratio;
  ac.resize(2, 2), bc.resize(2, 2), cc.resize(1, 2), dc.resize(1, 2);
  // z+ = z + T omega; b+ = b + T (-sigma gamma b + sigma psi^2 s^2 / D); s = omega + theta z.
  ac << 1.0, 0.0, ts * g_s * th, 1.0 - ts * p.sigma * p.gamma;
  bc << ts * beta1, ts, ts * g_s * beta1, ts * g_s;
  // I = sqrt(u): dI = du / (2 I0).
  cc << u_s * th / (2.0 * i0), u_b / (2.0 * i0);
  dc << u_s * beta1 / (2.0 * i0), u_s / (2.0 * i0);
}

template <class Plant, class G>
StandstillLinear analyse(const Scenario& sc) {
  using C = sim::Chain<Plant, G>;
  using L = typename C::Layout;
  using State = typename C::State;
  constexpr int kUnits = Plant::kUnits, kPlant = Plant::kStates, kPos = Plant::kStates / 2;
  if (sc.track.speed != 0.0) throw std::invalid_argument("the standstill analysis needs track.speed = 0");
  if (sc.actuator.type == "voltage") throw std::invalid_argument("actuator.type = voltage has no built-in controller");
  const double x0 = sc.track.start_position, reach = Plant::reach(sc) + 1.0;
  magnet::LevitationForce force(sc.force);
  track::Track trk(sc.track, x0 - reach, x0 + reach);
  Plant plant(sc, force, trk);
  C chain(sc, plant);
  const bool coil = chain.currentIsState();
  const double ts = sc.sim.control_period, target = sc.sim.target_gap;
  const bool robust = sc.controller.type == "robustpi";
  const auto& ld = chain.loopDesign();
  const double r_u = chain.circuit().resistance;

  // The live girder coordinates: every mode of the spans the coils are on (`first`: the
  // positions in gq of their first modes).
  std::vector<int> gq, first;
  if constexpr (G::kStates > 0) {
    const auto& gw = chain.guideway();
    std::vector<int> slots;
    for (int p = 0; p < gw.positions(); ++p) {
      const auto k = gw.model().spanAt(gw.position(0.0) + gw.positionOffset(p));
      if (k >= 0 && std::find(slots.begin(), slots.end(), Spans::slotOf(k)) == slots.end())
        slots.push_back(Spans::slotOf(k));
    }
    for (int j : slots)
      for (int n = 0; n < gw.model().modes; ++n) {
        if (n == 0) first.push_back(static_cast<int>(gq.size()));
        gq.push_back(L::kGuidewayAt + Spans::index(j, n));
      }
  }
  const int nq = static_cast<int>(gq.size());
  auto rateOf = [&](int i) { return i + Spans::kModal; };

  typename Plant::Sample smp;
  plant.trackSample(0.0, smp);
  typename Plant::Workspace ws;
  typename C::Held held{};
  State dx{};
  std::array<control::Measurement, kUnits> meas;

  // ---- the equilibrium: positions, girder coordinates and unit currents, rates zero ----
  const double ff = !sc.controller.pidsat.feedforward ? 0.0
                    : sc.controller.pidsat.feedforward_current > 0.0 ? sc.controller.pidsat.feedforward_current
                                                                     : plant.feedforwardCurrent();
  const double loop_gain = coil && !ld.integral ? ld.kp / (ld.kp + r_u) : 1.0;
  const int nz = kPos + nq + kUnits;
  VectorXd z = VectorXd::Zero(nz);
  for (int u = 0; u < kUnits; ++u) z[kPos + nq + u] = plant.feedforwardCurrent();
  auto stateOf = [&](const VectorXd& v, State& x) {
    x = chain.initialState();
    for (int i = 0; i < kPlant; ++i) x[L::kPlantAt + i] = i < kPos ? v[i] : 0.0;
    for (int k = 0; k < nq; ++k) x[gq[k]] = v[kPos + k], x[rateOf(gq[k])] = 0.0;
    for (int u = 0; u < kUnits; ++u) {
      const double i = v[kPos + nq + u];
      if (coil) {
        x[L::kActuatorAt + u] = i;
        held.voltage[u] = r_u * i;  // at rest: no motion EMF
      } else {
        held.current[u] = i;
      }
    }
  };
  auto residual = [&](const VectorXd& v) {
    State x;
    stateOf(v, x);
    chain.derivative(0.0, x, held, smp, ws, dx, false);
    plant.senseFrom(0.0, ws, meas);
    VectorXd r(nz);
    for (int i = 0; i < kPos; ++i) r[i] = dx[L::kPlantAt + kPos + i];
    for (int k = 0; k < nq; ++k) r[kPos + k] = dx[rateOf(gq[k])];
    for (int u = 0; u < kUnits; ++u) {
      const double e = meas[u].gap - target;
      r[kPos + nq + u] = robust ? 1e4 * e
                                : v[kPos + nq + u] - loop_gain * (ff + sc.controller.pidsat.kp * e);
    }
    return r;
  };
  StandstillLinear out;
  for (int it = 0; it < 40; ++it) {
    const VectorXd r = residual(z);
    MatrixXd j(nz, nz);
    for (int c = 0; c < nz; ++c) {
      const double h = c < kPos + nq ? 1e-8 : 1e-6;
      VectorXd zp = z, zm = z;
      zp[c] += h, zm[c] -= h;
      j.col(c) = (residual(zp) - residual(zm)) / (2.0 * h);
    }
    const VectorXd dz = j.colPivHouseholderQr().solve(-r);
    z += dz;
    out.newton_iterations = it + 1;
    if (dz.template lpNorm<Eigen::Infinity>() < 1e-14) break;
  }
  out.residual = residual(z).template lpNorm<Eigen::Infinity>();
  State xe;
  stateOf(z, xe);
  // A levitated equilibrium: converged, every gap clear of skids and rail, every command inside
  // [0, I_max] (a weak P current loop delivers K_p / (K_p + R) of its command, and PIDSAT's
  // proportional droop may then need more than the amplifier has).
  chain.derivative(0.0, xe, held, smp, ws, dx, false);
  bool levitated = out.residual < 1e-6 && std::all_of(z.data() + kPos + nq, z.data() + nz, [](double i) { return i > 0.0; });
  for (int c = 0; c < Plant::kCoils; ++c)
    levitated = levitated && ws.gap[c] > sc.contact.rail_gap && ws.gap[c] < sc.contact.skid_gap;
  for (int u = 0; u < kUnits; ++u) levitated = levitated && z[kPos + nq + u] / loop_gain < sc.controller.current_max;
  if (!levitated)
    throw NoEquilibrium("no levitated equilibrium (Newton residual " + std::to_string(out.residual) +
                        "; gaps or current commands out of range)");
  const auto he = held;
  std::array<double, kUnits> i0{};
  for (int u = 0; u < kUnits; ++u) i0[u] = z[kPos + nq + u];
  out.current_centre = i0[kUnits > 1 ? 8 : 0];
  if constexpr (G::kStates > 0) {
    const auto& gw = chain.guideway();
    const auto k = gw.model().spanAt(gw.position(0.0));
    if (k >= 0) out.midspan = gw.midspan(xe.data() + L::kGuidewayAt + Spans::index(Spans::slotOf(k), 0));
  }

  // ---- the continuous part: x = [plant | unit currents (coil) | live girder q, q'] ----
  std::vector<int> sel;
  for (int i = 0; i < kPlant; ++i) sel.push_back(L::kPlantAt + i);
  if (coil)
    for (int u = 0; u < kUnits; ++u) sel.push_back(L::kActuatorAt + u);
  for (int k = 0; k < nq; ++k) sel.push_back(gq[k]);
  for (int k = 0; k < nq; ++k) sel.push_back(rateOf(gq[k]));
  const int n = static_cast<int>(sel.size()), m = kUnits;
  auto step = [&](int idx) {
    if (idx < kPlant) return idx < kPos ? 1e-7 : 1e-6;
    if (coil && idx < kPlant + kUnits) return 1e-5;
    return idx < n - nq ? 1e-7 : 1e-6;
  };
  auto f = [&](const State& x, const typename C::Held& h, VectorXd& out_dx, VectorXd* y) {
    typename C::Held hh = h;
    chain.derivative(0.0, x, hh, smp, ws, dx, false);
    out_dx.resize(n);
    for (int i = 0; i < n; ++i) out_dx[i] = dx[sel[i]];
    if (y) {
      plant.senseFrom(0.0, ws, meas);
      y->resize(2 * kUnits);
      for (int u = 0; u < kUnits; ++u) (*y)[2 * u] = meas[u].gap, (*y)[2 * u + 1] = meas[u].gap_rate;
    }
  };
  MatrixXd a(n, n), b(n, m), cy(2 * kUnits, n);
  VectorXd fp, fm, yp, ym;
  for (int c = 0; c < n; ++c) {
    const double h = step(c);
    State xp = xe, xm = xe;
    xp[sel[c]] += h, xm[sel[c]] -= h;
    f(xp, he, fp, &yp);
    f(xm, he, fm, &ym);
    a.col(c) = (fp - fm) / (2.0 * h);
    cy.col(c) = (yp - ym) / (2.0 * h);
  }
  for (int u = 0; u < m; ++u) {
    typename C::Held hp = he, hm = he;
    const double h = coil ? 1e-3 : 1e-5;
    (coil ? hp.voltage : hp.current)[u] += h;
    (coil ? hm.voltage : hm.current)[u] -= h;
    f(xe, hp, fp, nullptr);
    f(xe, hm, fm, nullptr);
    b.col(u) = (fp - fm) / (2.0 * h);
  }
  // Zero-order hold over T_s: exp([[A, B], [0, 0]] T_s).
  MatrixXd big = MatrixXd::Zero(n + m, n + m);
  big.topLeftCorner(n, n) = a * ts;
  big.topRightCorner(n, m) = b * ts;
  const MatrixXd e = big.exp();
  const MatrixXd phi = e.topLeftCorner(n, n), gam = e.topRightCorner(n, m);

  // ---- the discrete controllers (one per unit) and current loops ----
  const int nc = robust ? 2 : 1, nl = coil && ld.integral ? 1 : 0;
  MatrixXd dx_i = MatrixXd::Zero(m, n), c_xi = MatrixXd::Zero(m, m * nc);
  MatrixXd a_xi = MatrixXd::Zero(m * nc, m * nc), b_xi = MatrixXd::Zero(m * nc, n);
  const double beta1 = robust ? sim::resolvedBeta1(sc) : 0.0;
  for (int u = 0; u < m; ++u) {
    MatrixXd ac, bc, cc, dc;
    if (robust) {
      robustPiLinear(sc.controller.robustpi, beta1, ts, i0[u] / loop_gain, ac, bc, cc, dc);
    } else {
      const auto& pid = sc.controller.pidsat;
      ac = MatrixXd::Ones(1, 1);
      bc.resize(1, 2), cc.resize(1, 1), dc.resize(1, 2);
      bc << ts, 0.0;
      cc << pid.ki;
      dc << pid.kp, pid.kd;
    }
    const MatrixXd cu = cy.middleRows(2 * u, 2);
    dx_i.row(u) = dc * cu;
    c_xi.block(u, u * nc, 1, nc) = cc;
    a_xi.block(u * nc, u * nc, nc, nc) = ac;
    b_xi.middleRows(u * nc, nc) = bc * cu;
  }
  MatrixXd sx = MatrixXd::Zero(m, n);  // the measured currents (coil: states kPlant..)
  if (coil)
    for (int u = 0; u < m; ++u) sx(u, kPlant + u) = 1.0;
  const int nt = n + m * nc + m * nl;
  MatrixXd cl = MatrixXd::Zero(nt, nt);
  if (!coil) {
    cl.topLeftCorner(n, n) = phi + gam * dx_i;
    cl.block(0, n, n, m * nc) = gam * c_xi;
  } else {
    cl.topLeftCorner(n, n) = phi + gam * (ld.kp * (dx_i - sx));
    cl.block(0, n, n, m * nc) = gam * (ld.kp * c_xi);
    if (nl) cl.block(0, n + m * nc, n, m) = gam * ld.ki;
  }
  cl.block(n, 0, m * nc, n) = b_xi;
  cl.block(n, n, m * nc, m * nc) = a_xi;
  if (nl) {
    cl.block(n + m * nc, 0, m, n) = ts * (dx_i - sx);
    cl.block(n + m * nc, n, m, m * nc) = ts * c_xi;
    cl.block(n + m * nc, n + m * nc, m, m) = MatrixXd::Identity(m, m);
  }
  out.states = nt;

  Eigen::EigenSolver<MatrixXd> es(cl);
  const auto ev = es.eigenvalues();
  const auto vec = es.eigenvectors();
  for (int k = 0; k < nt; ++k) {
    Pole p;
    p.z = ev[k];
    p.s = std::log(p.z) / ts;
    // The first bending mode's participation: its largest coordinate against the largest of
    // every girder coordinate and plant displacement (a higher mode the loads do not reach,
    // such as mode 2 under a load at midspan, is a pure girder pole of share 0 here).
    double g = 0.0, other = 0.0;
    for (int i : first) g = std::max(g, std::abs(vec(n - 2 * nq + i, k)));
    for (int i = 0; i < nq; ++i) other = std::max(other, std::abs(vec(n - 2 * nq + i, k)));
    for (int i = 0; i < kPos; ++i) other = std::max(other, std::abs(vec(i, k)) * plant.coordinateScale(i));
    p.girder_share = g > 0.0 ? g / std::max(g, other) : 0.0;
    out.poles.push_back(p);
  }
  std::sort(out.poles.begin(), out.poles.end(), [](const Pole& x, const Pole& y) { return x.s.real() > y.s.real(); });
  bool have_g = false, have_w = false;
  out.fastest = out.poles.front();
  for (const auto& p : out.poles)
    if (std::abs(p.z) > std::abs(out.fastest.z)) out.fastest = p;
  for (const auto& p : out.poles) {
    if (p.z.imag() <= 1e-12) continue;
    if (!have_w) out.worst = p, have_w = true;
    if (!have_g || p.girder_share > out.girder.girder_share + 1e-9) out.girder = p, have_g = true;
  }
  return out;
}

}  // namespace

StandstillLinear linearStandstill(const Scenario& sc) {
  const bool spans = usesSpans(sc);
  if (sc.sim.plant == "vehicle")
    return spans ? analyse<plant::Vehicle, Spans>(sc) : analyse<plant::Vehicle, sim::RigidGuideway>(sc);
  return spans ? analyse<plant::SinglePoint, Spans>(sc) : analyse<plant::SinglePoint, sim::RigidGuideway>(sc);
}

std::vector<SignalPole> signalPoles(const std::vector<double>& y, double dt, int max_order) {
  const int nsamp = static_cast<int>(y.size());
  if (nsamp < 16) return {};
  const int l = nsamp / 2;
  MatrixXd h(nsamp - l, l + 1);
  for (int i = 0; i < nsamp - l; ++i)
    for (int j = 0; j <= l; ++j) h(i, j) = y[i + j];
  Eigen::BDCSVD<MatrixXd> svd(h, Eigen::ComputeThinV);
  const VectorXd sv = svd.singularValues();
  int order = 0;
  while (order < std::min<int>(max_order, static_cast<int>(sv.size())) && sv[order] > 1e-9 * sv[0]) ++order;
  if (order == 0) return {};
  const MatrixXd v = svd.matrixV().leftCols(order);
  const MatrixXd v1 = v.topRows(l), v2 = v.bottomRows(l);
  const MatrixXd zm = v1.completeOrthogonalDecomposition().solve(v2);
  Eigen::EigenSolver<MatrixXd> es(zm);
  const Eigen::VectorXcd zs = es.eigenvalues();
  // Amplitudes: least squares y_k = sum_i c_i z_i^k.
  Eigen::MatrixXcd vander(nsamp, order);
  for (int k = 0; k < order; ++k) {
    std::complex<double> p = 1.0;
    for (int i = 0; i < nsamp; ++i) vander(i, k) = p, p *= zs[k];
  }
  const Eigen::VectorXcd yc = Eigen::Map<const VectorXd>(y.data(), nsamp).cast<std::complex<double>>();
  const Eigen::VectorXcd c = vander.colPivHouseholderQr().solve(yc);
  std::vector<SignalPole> out;
  for (int k = 0; k < order; ++k) {
    if (zs[k].imag() <= 1e-12) continue;
    const std::complex<double> s = std::log(zs[k]) / dt;
    out.push_back({s.real(), s.imag() / (2.0 * std::numbers::pi), 2.0 * std::abs(c[k])});
  }
  std::sort(out.begin(), out.end(), [](const SignalPole& a, const SignalPole& b) { return a.amplitude > b.amplitude; });
  return out;
}

}  // namespace maglev::guideway
