#include "maglev/plant/single_point.h"

namespace maglev::plant {

SinglePoint::SinglePoint(const Scenario& sc, const magnet::LevitationForce& force,
                         const track::Track& trk)
    : force_(force),
      track_(trk),
      contact_(sc.contact),
      mass_(sc.single_point.mass),
      g_(sc.sim.gravity),
      gap0_(sc.sim.target_gap),
      initial_gap_(sc.sim.initial_gap),
      step_force_(sc.single_point.external_force == "step"),
      step_time_(sc.single_point.step_time),
      step_value_(sc.single_point.step_force) {
  const double lead = force.usesEddy() ? magnet::eddyFactorLead(sc.track.speed,
                                                                 sc.eddy.time_constant,
                                                                 sc.eddy.coil_length)
                                       : 1.0;
  // Coil 1 leads and is attenuated; coil 2 runs on rail already magnetised (SPEC 2).
  phi_[0] = sc.eddy.coils == "none" ? 1.0 : lead;
  phi_[1] = sc.eddy.coils == "all" ? lead : 1.0;
}

SinglePoint::State SinglePoint::initialState() const { return {initial_gap_ - gap0_, 0.0}; }

double SinglePoint::feedforwardCurrent() const {
  return force_.equilibriumCurrent(gap0_, staticLoadPerCoil(), 1.0);
}

double SinglePoint::externalForce(double t) const {
  return (step_force_ && t >= step_time_) ? step_value_ : 0.0;
}

void SinglePoint::railAt(double t, double& z, double& rate) const {
  double dz;
  track_.rail(0, track_.position(t), z, dz);
  rate = dz * track_.speed();
}

void SinglePoint::trackSample(double t, Sample& smp) const {
  smp.t = t;
  double zr, zr_rate;
  railAt(t, zr, zr_rate);
  smp.rail.fill(zr);
  smp.rail_rate.fill(zr_rate);
}

void SinglePoint::kinematicsAt(const double* x, const Sample& smp, Workspace& ws) const {
  const double gap = gap0_ + x[0] - smp.rail[0];
  const double gap_rate = x[1] - smp.rail_rate[0];
  for (int c = 0; c < kCoils; ++c) ws.gap[c] = gap, ws.gap_rate[c] = gap_rate, ws.rail[c] = smp.rail[0];
}

void SinglePoint::kinematics(double t, const State& x, Workspace& ws) const {
  Sample smp;
  trackSample(t, smp);
  kinematics(x, smp, ws);
}

void SinglePoint::dynamicsAt(double t, const double* x, const Currents& current, Workspace& ws,
                             double* dx, bool flags) const {
  // Both coils see the same gap (kinematics) and carry the same current (in series): the force
  // law's common part and the contact are evaluated once.
  double total = mass_ * g_ + externalForce(t);
  magnet::ForceFlags ff;
  double f[kCoils];
  force_.forcesShared(ws.gap[0], current[0], phi_.data(), f, kCoils, flags ? &ff : nullptr);
  const double fc = contactForce(contact_, ws.gap[0], ws.gap_rate[0]);
  const Contact which = contactKind(contact_, ws.gap[0]);
  for (int c = 0; c < kCoils; ++c) {
    total += fc - f[c];
    ws.force[c] = f[c], ws.contact_force[c] = fc, ws.contact[c] = which;
    if (flags) ws.deep_saturation[c] = ff.deep_saturation, ws.out_of_fit[c] = ff.out_of_fit;
  }
  dx[0] = x[1];
  dx[1] = total / mass_;
}

void SinglePoint::derivative(double t, const State& x, const Currents& current, State& dx,
                             Workspace* ws) const {
  Workspace local;
  Workspace& w = ws ? *ws : local;
  kinematics(t, x, w);
  dynamics(t, x, current, w, dx, ws != nullptr);
}

void SinglePoint::senseFrom(double t, const Workspace& ws,
                            std::array<control::Measurement, kUnits>& m) const {
  m[0].t = t;
  m[0].gap = ws.gap[0];
  m[0].gap_rate = ws.gap_rate[0];
}

void SinglePoint::sense(double t, const State& x,
                        std::array<control::Measurement, kUnits>& m) const {
  Workspace ws;
  kinematics(t, x, ws);
  senseFrom(t, ws, m);
}

}  // namespace maglev::plant

namespace maglev::plant {

void SinglePoint::metricSignals(double t, const State&, const State& dx, MetricSignals& ms) const {
  double z, dz, d2z;
  track_.geometry(track_.position(t), z, dz, d2z);
  const double v = track_.speed();
  ms.magnet_accel = dx[1];
  ms.magnet_accel_geo = v * v * d2z;
  ms.body_accel.fill(dx[1]);
  ms.body_accel_geo.fill(ms.magnet_accel_geo);
}

std::vector<std::string> SinglePoint::signalNames() {
  return {"gap", "gap_rate", "current", "z_r", "z_r_rate", "accel", "z", "velocity",
          "force", "force_coil1", "force_coil2", "contact_force", "external_force"};
}

std::vector<std::string> SinglePoint::defaultColumns() {
  return {"gap", "gap_rate", "current", "z_r", "accel", "force"};
}

void SinglePoint::signals(double t, const State& x, const State& dx, const Currents& current,
                          const Workspace& ws, double* out) const {
  double zr, zr_rate;
  railAt(t, zr, zr_rate);
  out[0] = ws.gap[0];
  out[1] = ws.gap_rate[0];
  out[2] = current[0];
  out[3] = zr;
  out[4] = zr_rate;
  out[5] = dx[1];
  out[6] = x[0];
  out[7] = x[1];
  out[8] = ws.force[0] + ws.force[1];
  out[9] = ws.force[0];
  out[10] = ws.force[1];
  out[11] = ws.contact_force[0] + ws.contact_force[1];
  out[12] = externalForce(t);
}

}  // namespace maglev::plant
