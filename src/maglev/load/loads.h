#pragma once
/// Loads on the body (SPEC 11), composed by the chain loop after the plant's dynamics: the plant
/// computes its accelerations with its nominal inertia and no external load; this component
/// turns them into those of the loaded body.
///
/// Payload: a point mass m_p(t) fixed to the body at (x, y), m_p(t) = m_p ramp(t) (0 before
/// load.payload_time, linear over load.payload_ramp, then 1). A point at (x, y) moves by
/// J^T q with J = (1, y, -x) for the body's q = (z_c, theta_x, theta_y) (eq. 22), so the
/// payload adds m_p J J^T to the body's mass matrix M_0 = diag(m_c, I_cx, I_cy) and its weight
/// m_p g J to the generalised forces. With the body's generalised external forces Q(t) (vertical
/// force, roll and pitch moments):
///   (M_0 + m_p J J^T) a = M_0 a_nom + m_p g J + Q,
/// solved by Sherman-Morrison from a_0 = a_nom + M_0^-1 (m_p g J + Q):
///   a = a_0 - M_0^-1 J m_p (J^T a_0) / (1 + m_p J^T M_0^-1 J).
/// The boarding mass is taken to arrive with the body's velocity (no d(m_p)/dt q' term). The
/// single point is one coordinate (J = 1, M_0 = m): the payload adds to the magnet's mass.

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "maglev/io/scenario.h"
#include "maglev/load/time_function.h"

namespace maglev::load {

template <class Plant>
class Loads {
 public:
  /// The body's coordinates: bounce, roll, pitch (vehicle) or the magnet's z (single point).
  static constexpr int kDofs = Plant::kHasBody ? 3 : 1;

  Loads(const Scenario& sc, const Plant& /*plant*/)
      : force_(sc.load.force, "load.force"),
        pitch_(sc.load.pitch_moment, "load.pitch_moment"),
        roll_(sc.load.roll_moment, "load.roll_moment"),
        mass_(sc.load.payload_mass),
        start_(sc.load.payload_time),
        ramp_(sc.load.payload_ramp),
        g_(sc.sim.gravity) {
    if constexpr (Plant::kHasBody) {
      inertia_ = {sc.vehicle.body_mass, sc.vehicle.body_inertia_roll, sc.vehicle.body_inertia_pitch};
      jac_ = {1.0, sc.load.payload_y, -sc.load.payload_x};
      for (int i = 0; i < 3; ++i) accel_at_[i] = Plant::kStates / 2 + i;  // z_c'', roll'', pitch''
    } else {
      inertia_ = {sc.single_point.mass};
      jac_ = {1.0};
      accel_at_ = {1};
    }
    for (int i = 0; i < kDofs; ++i) {
      inv_inertia_[i] = 1.0 / inertia_[i];
      jm_[i] = jac_[i] * inv_inertia_[i];
      jmj_ += jac_[i] * jm_[i];
    }
    active_ = mass_ != 0.0 || force_.active() || pitch_.active() || roll_.active();
  }

  /// True when some load is set (else apply() changes nothing and is not called).
  bool active() const { return active_; }
  /// The payload's mass at time t [kg].
  double payloadMass(double t) const {
    if (mass_ == 0.0 || t < start_) return 0.0;
    if (ramp_ <= 0.0 || t >= start_ + ramp_) return mass_;
    return mass_ * (t - start_) / ramp_;
  }
  /// The body's generalised external forces at time t: z down [N], roll, pitch moments [N m].
  std::array<double, kDofs> externalForces(double t) const {
    std::array<double, kDofs> q{};
    q[0] = force_.at(t);
    if constexpr (kDofs == 3) {
      q[1] = roll_.at(t);
      q[2] = pitch_.at(t);
    }
    return q;
  }

  /// The loaded body's accelerations in the plant derivative `dx` (overwritten in place).
  void apply(double t, double* dx) const {
    const double mp = payloadMass(t);
    const std::array<double, kDofs> q = externalForces(t);
    std::array<double, kDofs> a0;
    double ja = 0.0;
    for (int i = 0; i < kDofs; ++i) {
      a0[i] = dx[accel_at_[i]] + (mp * g_ * jac_[i] + q[i]) * inv_inertia_[i];
      ja += jac_[i] * a0[i];
    }
    const double s = mp * ja / (1.0 + mp * jmj_);
    for (int i = 0; i < kDofs; ++i) dx[accel_at_[i]] = a0[i] - jm_[i] * s;
  }

  /// The payload's weight carried by each spring at rest (vehicle) with the body levelled: a
  /// rigid body on 20 equal springs shares a point load m_p g at (x, y) as
  /// m_p g (1/20 + y_s y / sum y_s^2 + x_s x / sum x_s^2) [N], springs in the plant's order.
  template <class P = Plant>
  static std::array<double, P::kSprings> springShares(const P& plant, double mass, double x,
                                                      double y, double g) {
    std::array<double, P::kSprings> out{};
    double sxx = 0.0, syy = 0.0;
    for (int s = 0; s < P::kSprings; ++s) {
      const int m = s / P::kSpringsPerModule, i = s % P::kSpringsPerModule;
      const double xs = plant.bogieX(m / 2) + plant.springX(i), ys = plant.lateral(m % 2);
      sxx += xs * xs, syy += ys * ys;
    }
    for (int s = 0; s < P::kSprings; ++s) {
      const int m = s / P::kSpringsPerModule, i = s % P::kSpringsPerModule;
      const double xs = plant.bogieX(m / 2) + plant.springX(i), ys = plant.lateral(m % 2);
      out[s] = mass * g * (1.0 / P::kSprings + ys * y / syy + xs * x / sxx);
    }
    return out;
  }

 private:
  TimeFunction force_, pitch_, roll_;
  double mass_, start_, ramp_, g_;
  std::array<double, kDofs> inertia_{}, inv_inertia_{}, jac_{}, jm_{};
  std::array<int, kDofs> accel_at_{};
  double jmj_ = 0.0;
  bool active_ = false;
};

}  // namespace maglev::load
