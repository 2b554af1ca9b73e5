#include "maglev/plant/vehicle.h"

#include <cmath>

namespace maglev::plant {

Vehicle::Vehicle(const Scenario& sc, const magnet::LevitationForce& force, const track::Track& trk)
    : force_(force),
      track_(trk),
      contact_(sc.contact),
      g_(sc.sim.gravity),
      gap0_(sc.sim.target_gap),
      initial_gap_(sc.sim.initial_gap),
      m_c_(sc.vehicle.body_mass),
      i_cx_(sc.vehicle.body_inertia_roll),
      i_cy_(sc.vehicle.body_inertia_pitch),
      m_m_(sc.vehicle.module_mass),
      i_my_(sc.vehicle.module_inertia_pitch),
      k_z_(sc.vehicle.spring_stiffness),
      c_z_(sc.vehicle.spring_damping),
      b_y_(sc.vehicle.spring_lateral),
      preload_(sc.vehicle.body_mass * sc.sim.gravity / kSprings),
      level_(sc.vehicle.leveling == "ideal"),
      independent_rails_(sc.track.irregularity.rails == "independent"),
      inv_m_c_(1.0 / m_c_),
      inv_i_cx_(1.0 / i_cx_),
      inv_i_cy_(1.0 / i_cy_),
      inv_m_m_(1.0 / m_m_),
      inv_i_my_(1.0 / i_my_) {
  for (int j = 0; j < kBogies; ++j) bogie_x_[j] = (2 - j) * sc.vehicle.bogie_spacing;
  spring_x_ = {sc.vehicle.spring_offset, -sc.vehicle.spring_offset};
  for (int k = 0; k < kCoilsPerModule; ++k) coil_x_[k] = (1.5 - k) * sc.vehicle.coil_pitch;

  lead_phi_ = force.usesEddy() && sc.eddy.coils != "none" ? magnet::eddyFactorLead(sc.track.speed, sc.eddy.time_constant,
                                                        sc.eddy.coil_length)
                               : 1.0;
  // Only coil 1 of the two front modules meets unmagnetised rail (SPEC 2), unless configured.
  for (int m = 0; m < kModules; ++m)
    for (int k = 0; k < kCoilsPerModule; ++k) {
      const bool leading = m / 2 == 0 && k == 0;
      double p = 1.0;
      if (sc.eddy.coils == "all") p = lead_phi_;
      if (sc.eddy.coils == "leading" && leading) p = lead_phi_;
      phi_[kCoilsPerModule * m + k] = p;
    }
  std::array<double, kBogies * kCoilsPerModule> offsets{};
  for (int j = 0; j < kBogies; ++j)
    for (int k = 0; k < kCoilsPerModule; ++k) offsets[kCoilsPerModule * j + k] = bogie_x_[j] + coil_x_[k];
  for (int side = 0; side < (independent_rails_ ? 2 : 1); ++side) probes_.emplace_back(trk, offsets, side);
  for (int j = 0; j < kBogies; ++j)
    for (int i = 0; i < kSpringsPerModule; ++i) {
      level_x_[kSpringsPerModule * j + i] = bogie_x_[j] + spring_x_[i];
      level_sxx_ += level_x_[kSpringsPerModule * j + i] * level_x_[kSpringsPerModule * j + i];
    }
}

double Vehicle::reach(const Scenario& sc) {
  // Outermost coil, spring or body-end measuring point, plus a margin.
  const double coil = 2.0 * sc.vehicle.bogie_spacing + 1.5 * sc.vehicle.coil_pitch;
  const double spring = 2.0 * sc.vehicle.bogie_spacing + sc.vehicle.spring_offset;
  return std::max(coil, spring) + 0.5;
}

double Vehicle::staticLoadPerCoil() const { return (m_c_ + kModules * m_m_) * g_ / kCoils; }

double Vehicle::feedforwardCurrent() const {
  return force_.equilibriumCurrent(gap0_, staticLoadPerCoil(), 1.0);
}

Vehicle::State Vehicle::initialState() const {
  State x{};
  const double drop = initial_gap_ - gap0_;
  x[kBodyZ] = drop;
  for (int m = 0; m < kModules; ++m) x[moduleZ(m)] = drop;
  return x;
}

MAGLEV_TARGET_CLONES void Vehicle::levelingCorrection(double t, std::array<double, kSprings>& d,
                                 std::array<double, kSprings>& rate) const {
  if (!level_ || !track_.curve().enabled()) {
    d.fill(0.0);
    rate.fill(0.0);
    return;
  }
  // Deviation of the curve from its least-squares line through the spring positions; the
  // positions are symmetric about the body centre, so the fit is mean + slope * x.
  constexpr int n = kBogies * kSpringsPerModule;
  const double pos = track_.position(t), v = track_.speed();
  std::array<double, n> g{}, gr{};
  double mean = 0.0, mean_r = 0.0, sxg = 0.0, sxg_r = 0.0;
  for (int i = 0; i < n; ++i) {
    double z, dz, d2;
    track_.geometry(pos + level_x_[i], z, dz, d2);
    g[i] = z, gr[i] = dz * v;
    mean += z, mean_r += gr[i];
    sxg += level_x_[i] * z, sxg_r += level_x_[i] * gr[i];
  }
  mean /= n, mean_r /= n;
  const double slope = sxg / level_sxx_, slope_r = sxg_r / level_sxx_;
  for (int m = 0; m < kModules; ++m)
    for (int i = 0; i < kSpringsPerModule; ++i) {
      const int p = kSpringsPerModule * (m / 2) + i;  // position index (same both sides)
      const double dev = g[p] - mean - slope * level_x_[p];
      const double dev_r = gr[p] - mean_r - slope_r * level_x_[p];
      d[kSpringsPerModule * m + i] = dev;
      rate[kSpringsPerModule * m + i] = dev_r;
    }
}

void Vehicle::springDeflections(double t, const State& x, std::array<double, kSprings>& defl,
                                std::array<double, kSprings>& rate) const {
  levelingCorrection(t, defl, rate);
  addSpringGeometry(x.data(), defl, rate);
}

MAGLEV_TARGET_CLONES void Vehicle::addSpringGeometry(const double* x, std::array<double, kSprings>& defl,
                                std::array<double, kSprings>& rate) const {
  // The state read into locals first: the stores into defl/rate could otherwise alias it, and
  // every term would be reloaded.
  const double zc = x[kBodyZ], roll = x[kBodyRoll], pitch = x[kBodyPitch];
  const double zc_r = x[kDof + kBodyZ], roll_r = x[kDof + kBodyRoll], pitch_r = x[kDof + kBodyPitch];
  double d[kSprings], r[kSprings];
  for (int m = 0; m < kModules; ++m) {
    const int j = m / 2, side = m % 2;
    const double y = lateral(side);
    const double zm = x[moduleZ(m)], pm = x[modulePitch(m)];
    const double zm_r = x[kDof + moduleZ(m)], pm_r = x[kDof + modulePitch(m)];
    for (int i = 0; i < kSpringsPerModule; ++i) {
      const double xb = bogie_x_[j] + spring_x_[i];
      // eq. (22)/(23): body point minus module point.
      const double body = zc - xb * pitch + y * roll;
      const double body_r = zc_r - xb * pitch_r + y * roll_r;
      const double mod = zm - spring_x_[i] * pm;
      const double mod_r = zm_r - spring_x_[i] * pm_r;
      d[kSpringsPerModule * m + i] = body - mod;
      r[kSpringsPerModule * m + i] = body_r - mod_r;
    }
  }
  for (int i = 0; i < kSprings; ++i) defl[i] += d[i], rate[i] += r[i];
}

MAGLEV_TARGET_CLONES void Vehicle::trackSample(double t, Sample& smp) const {
  smp.t = t;
  const double pos = track_.position(t), v = track_.speed();
  constexpr int kPositions = kBogies * kCoilsPerModule;
  double zr[2][kPositions], dzr[2][kPositions];
  for (std::size_t side = 0; side < probes_.size(); ++side) probes_[side].eval(pos, zr[side], dzr[side]);
  const int right = independent_rails_ ? 1 : 0;  // else the same rail under both sides
  for (int j = 0; j < kBogies; ++j)
    for (int k = 0; k < kCoilsPerModule; ++k) {
      const int p = kCoilsPerModule * j + k;
      for (int side = 0; side < 2; ++side) {
        const int r = side == 0 ? 0 : right;
        const int c = kCoilsPerModule * module(j, side) + k;
        smp.rail[c] = zr[r][p];
        smp.rail_rate[c] = dzr[r][p] * v;
      }
    }
  levelingCorrection(t, smp.level, smp.level_rate);
}

MAGLEV_TARGET_CLONES void Vehicle::kinematicsAt(const double* x, const Sample& smp, Workspace& ws) const {
  // Locals first (the workspace's stores could otherwise alias the state and the sample).
  const double cx[kCoilsPerModule] = {coil_x_[0], coil_x_[1], coil_x_[2], coil_x_[3]};
  const double gap0 = gap0_;
  for (int m = 0; m < kModules; ++m) {
    const double zm = x[moduleZ(m)], pm = x[modulePitch(m)];
    const double zm_r = x[kDof + moduleZ(m)], pm_r = x[kDof + modulePitch(m)];
    double g[kCoilsPerModule], gr[kCoilsPerModule];
    for (int k = 0; k < kCoilsPerModule; ++k) {
      const int c = kCoilsPerModule * m + k;
      g[k] = gap0 + zm - cx[k] * pm - smp.rail[c];
      gr[k] = zm_r - cx[k] * pm_r - smp.rail_rate[c];
    }
    for (int k = 0; k < kCoilsPerModule; ++k) {
      const int c = kCoilsPerModule * m + k;
      ws.gap[c] = g[k], ws.gap_rate[c] = gr[k], ws.rail[c] = smp.rail[c];
    }
  }
  ws.level = smp.level;
  ws.level_rate = smp.level_rate;
}

void Vehicle::kinematics(double t, const State& x, Workspace& ws) const {
  Sample smp;
  trackSample(t, smp);
  kinematics(x, smp, ws);
}

MAGLEV_TARGET_CLONES void Vehicle::dynamicsAt(double /*t*/, const double* x, const Currents& current, Workspace& ws, double* dx,
                       bool flags) const {
  const double* qd = x + kDof;
  double* acc = dx + kDof;
  for (int i = 0; i < kDof; ++i) dx[i] = qd[i];

  std::array<double, kSprings> defl = ws.level, rate = ws.level_rate;
  addSpringGeometry(x, defl, rate);

  // The spring forces and their moments first (independent per spring: vectorised), then the
  // sums in the order of the equations (the same bits as one loop).
  double fz[kSprings], fy[kSprings], fx[kSprings], fs[kSprings];
  for (int s = 0; s < kSprings; ++s) {
    const int m = s / kSpringsPerModule, i = s % kSpringsPerModule;
    const double fsp = preload_ + k_z_ * defl[s] + c_z_ * rate[s];  // compression positive
    fz[s] = fsp;
    fy[s] = lateral(m % 2) * fsp;
    fx[s] = (bogie_x_[m / 2] + spring_x_[i]) * fsp;
    fs[s] = spring_x_[i] * fsp;
  }
  double body_f = m_c_ * g_, body_roll = 0.0, body_pitch = 0.0;
  std::array<double, kModules> mod_f, mod_m;
  for (int m = 0; m < kModules; ++m) {
    mod_f[m] = m_m_ * g_;
    mod_m[m] = 0.0;
    for (int i = 0; i < kSpringsPerModule; ++i) {
      const int s = kSpringsPerModule * m + i;
      body_f -= fz[s];      // eq. (21)
      body_roll -= fy[s];   // eq. (24)
      body_pitch += fx[s];  // eq. (25)
      mod_f[m] += fz[s];    // eq. (26)
      mod_m[m] -= fs[s];    // eq. (27)
    }
  }
  std::array<double, kCoils> coil_current;
  for (int c = 0; c < kCoils; ++c) coil_current[c] = current[c / kCoilsPerUnit];
  if (flags) {
    force_.forces(ws.gap.data(), coil_current.data(), phi_.data(), ws.force.data(), kCoils,
                  ws.deep_saturation.data(), ws.out_of_fit.data());
  } else {
    force_.forces(ws.gap.data(), coil_current.data(), phi_.data(), ws.force.data(), kCoils);
  }
  // Contacts (a local copy of the parameters, which the stores below cannot alias); which
  // contact only at step boundaries.
  // With no coil in contact (most of a run) every contact force is +0.0: stored, not computed.
  const ContactParams contact = contact_;
  if (anyContact(contact, ws.gap.data(), kCoils)) {
    for (int c = 0; c < kCoils; ++c) ws.contact_force[c] = contactForce(contact, ws.gap[c], ws.gap_rate[c]);
    if (flags) {
      for (int c = 0; c < kCoils; ++c) ws.contact[c] = contactKind(contact, ws.gap[c]);
    }
  } else {
    ws.contact_force.fill(0.0);
    if (flags) ws.contact.fill(Contact::none);
  }
  for (int m = 0; m < kModules; ++m)
    for (int k = 0; k < kCoilsPerModule; ++k) {
      const int c = kCoilsPerModule * m + k;
      const double f = ws.force[c], fc = ws.contact_force[c];
      mod_f[m] += fc - f;
      mod_m[m] += coil_x_[k] * (f - fc);
    }
  acc[kBodyZ] = body_f * inv_m_c_;
  acc[kBodyRoll] = body_roll * inv_i_cx_;
  acc[kBodyPitch] = body_pitch * inv_i_cy_;
  for (int m = 0; m < kModules; ++m) {
    acc[moduleZ(m)] = mod_f[m] * inv_m_m_;
    acc[modulePitch(m)] = mod_m[m] * inv_i_my_;
  }
}

void Vehicle::derivative(double t, const State& x, const Currents& current, State& dx,
                         Workspace* ws) const {
  Workspace local;
  Workspace& w = ws ? *ws : local;
  kinematics(t, x, w);
  dynamics(t, x, current, w, dx, ws != nullptr);
}

void Vehicle::senseFrom(double t, const Workspace& ws,
                        std::array<control::Measurement, kUnits>& meas) const {
  for (int u = 0; u < kUnits; ++u) {
    const int c0 = unitFirstCoil(u);
    meas[u].t = t;
    meas[u].gap = (ws.gap[c0] + ws.gap[c0 + 1]) / kCoilsPerUnit;
    meas[u].gap_rate = (ws.gap_rate[c0] + ws.gap_rate[c0 + 1]) / kCoilsPerUnit;
  }
}

void Vehicle::sense(double t, const State& x, std::array<control::Measurement, kUnits>& meas) const {
  Workspace ws;
  kinematics(t, x, ws);
  senseFrom(t, ws, meas);
}

std::string Vehicle::moduleName(int m) {
  return std::to_string(m / 2 + 1) + (m % 2 == 0 ? "L" : "R");
}

std::string Vehicle::unitSuffix(int u) {
  return "_" + moduleName(u / 2) + (u % 2 == 0 ? "_front" : "_rear");
}

std::vector<std::string> Vehicle::unitNames() const {
  std::vector<std::string> n;
  for (int u = 0; u < kUnits; ++u) n.push_back(unitSuffix(u).substr(1));
  return n;
}

std::vector<std::string> Vehicle::coilNames() const {
  std::vector<std::string> n;
  for (int c = 0; c < kCoils; ++c)
    n.push_back(moduleName(c / kCoilsPerModule) + "_c" + std::to_string(c % kCoilsPerModule + 1));
  return n;
}

void Vehicle::metricSignals(double t, const State&, const State& dx, MetricSignals& ms) const {
  const double* acc = dx.data() + kDof;
  const double pos = track_.position(t), v = track_.speed();
  auto geo = [&](double s) {
    double z, dz, d2;
    track_.geometry(s, z, dz, d2);
    return v * v * d2;
  };
  const int m0 = module(0, 0);
  const double xu = 0.5 * (coil_x_[0] + coil_x_[1]);  // front unit's point, +0.7 m
  ms.magnet_accel = acc[moduleZ(m0)] - xu * acc[modulePitch(m0)];
  ms.magnet_accel_geo = geo(pos + bogie_x_[0] + xu);
  const double xe = bogie_x_[0] + spring_x_[0];  // body ends above the outer springs, 7.1 m
  const double pts[3] = {0.0, xe, -xe};
  for (int i = 0; i < 3; ++i) {
    ms.body_accel[i] = acc[kBodyZ] - pts[i] * acc[kBodyPitch];
    ms.body_accel_geo[i] = geo(pos + pts[i]);
  }
}

std::vector<std::string> Vehicle::signalNames() {
  std::vector<std::string> n = {"body_z", "body_roll", "body_pitch", "body_accel_center",
                                "body_accel_front", "body_accel_rear"};
  for (const char* what : {"gap", "gap_rate", "current", "z_r"})
    for (int u = 0; u < kUnits; ++u) n.push_back(what + unitSuffix(u));
  for (int m = 0; m < kModules; ++m) {
    n.push_back("module_z_" + moduleName(m));
    n.push_back("module_pitch_" + moduleName(m));
    n.push_back("module_accel_" + moduleName(m) + "_front");
    n.push_back("module_accel_" + moduleName(m) + "_rear");
  }
  for (int m = 0; m < kModules; ++m)
    for (const char* sp : {"_front", "_rear"}) n.push_back("spring_" + moduleName(m) + sp);
  for (const char* what : {"gap_", "force_"})
    for (int c = 0; c < kCoils; ++c)
      n.push_back(what + moduleName(c / kCoilsPerModule) + "_c" +
                  std::to_string(c % kCoilsPerModule + 1));
  return n;
}

std::vector<std::string> Vehicle::defaultColumns() {
  return {"body_z", "body_pitch", "body_accel_center", "body_accel_front", "body_accel_rear",
          "gap_1L_front", "gap_1L_rear", "current_1L_front", "current_1L_rear",
          "z_r_1L_front", "z_r_1L_rear", "module_accel_1L_front"};
}

void Vehicle::signals(double /*t*/, const State& x, const State& dx, const Currents& current,
                      const Workspace& ws, double* out) const {
  const double* q = x.data();
  const double* acc = dx.data() + kDof;
  int k = 0;
  const double xe = bogie_x_[0] + spring_x_[0];
  out[k++] = q[kBodyZ];
  out[k++] = q[kBodyRoll];
  out[k++] = q[kBodyPitch];
  out[k++] = acc[kBodyZ];
  out[k++] = acc[kBodyZ] - xe * acc[kBodyPitch];
  out[k++] = acc[kBodyZ] + xe * acc[kBodyPitch];
  for (int u = 0; u < kUnits; ++u) out[k++] = 0.5 * (ws.gap[2 * u] + ws.gap[2 * u + 1]);
  for (int u = 0; u < kUnits; ++u) out[k++] = 0.5 * (ws.gap_rate[2 * u] + ws.gap_rate[2 * u + 1]);
  for (int u = 0; u < kUnits; ++u) out[k++] = current[u];
  for (int u = 0; u < kUnits; ++u) out[k++] = 0.5 * (ws.rail[2 * u] + ws.rail[2 * u + 1]);
  const double xu = 0.5 * (coil_x_[0] + coil_x_[1]);
  for (int m = 0; m < kModules; ++m) {
    out[k++] = q[moduleZ(m)];
    out[k++] = q[modulePitch(m)];
    out[k++] = acc[moduleZ(m)] - xu * acc[modulePitch(m)];
    out[k++] = acc[moduleZ(m)] + xu * acc[modulePitch(m)];
  }
  std::array<double, kSprings> defl = ws.level, rate = ws.level_rate;
  addSpringGeometry(x.data(), defl, rate);
  for (int s = 0; s < kSprings; ++s) out[k++] = defl[s];
  for (int c = 0; c < kCoils; ++c) out[k++] = ws.gap[c];
  for (int c = 0; c < kCoils; ++c) out[k++] = ws.force[c];
}

}  // namespace maglev::plant
