#pragma once
/// Single-point levitation unit (SPEC 3; paper eqs. 1, 3, 8): one mass m carried by two coils in
/// series (same current), one gap sensor.  m z'' = m g - F_1 - F_2 + F_e(t) + F_contact,
/// gap delta = delta_0 + z - z_r(x(t)), z = 0 at the target gap, z down positive.

#include <array>
#include <string>
#include <vector>

#include "maglev/control/controller.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/common.h"
#include "maglev/track/track.h"

namespace maglev::plant {

class SinglePoint {
 public:
  static constexpr int kStates = 2;  ///< z, z'
  static constexpr int kUnits = 1;
  static constexpr int kCoils = 2;
  using State = std::array<double, kStates>;
  using Currents = std::array<double, kUnits>;
  using Workspace = CoilWorkspace<kCoils>;
  using Sample = TrackSample<kCoils>;

  SinglePoint(const Scenario& sc, const magnet::LevitationForce& force, const track::Track& trk);

  /// At rest on the skids at the initial gap.
  State initialState() const;
  /// dx/dt at time t with the held unit currents; fills `ws` when given (step boundaries).
  void derivative(double t, const State& x, const Currents& current, State& dx,
                  Workspace* ws) const;
  /// Coil gaps, rates and the rail at time t (independent of the current).
  void kinematics(double t, const State& x, Workspace& ws) const;
  /// The same from a track sample taken at that time (see TrackCache).
  void kinematics(const State& x, const Sample& track, Workspace& ws) const {
    kinematicsAt(x.data(), track, ws);
  }
  /// The same on the kStates doubles at `x` (for a loop that composes the state; sim/chain.h).
  void kinematicsAt(const double* x, const Sample& track, Workspace& ws) const;
  /// The rail under the coils at time t.
  void trackSample(double t, Sample& s) const;
  /// dx/dt from the kinematics in `ws`; fills forces, contacts and (when `flags`) event flags.
  void dynamics(double t, const State& x, const Currents& current, Workspace& ws, State& dx,
                bool flags) const {
    dynamicsAt(t, x.data(), current, ws, dx.data(), flags);
  }
  /// The same on the kStates doubles at `x` and `dx`.
  void dynamicsAt(double t, const double* x, const Currents& current, Workspace& ws, double* dx,
                  bool flags) const;
  /// The gap sensor: true gap and gap rate at time t.
  void sense(double t, const State& x, std::array<control::Measurement, kUnits>& m) const;
  /// The gap sensor from precomputed kinematics.
  void senseFrom(double t, const Workspace& ws, std::array<control::Measurement, kUnits>& m) const;

  /// The accelerometer signal from a state derivative `dx`: the magnet's acceleration, z down.
  void unitAccelerations(const double* dx, double* accel) const { accel[0] = dx[1]; }

  /// Static-equilibrium current at the target gap, xi included, phi = 1, nominal load [A].
  double feedforwardCurrent() const;
  /// Load per coil at rest [N].
  double staticLoadPerCoil() const { return mass_ * g_ / kCoils; }
  /// Eddy factor of each coil.
  const std::array<double, kCoils>& phi() const { return phi_; }
  /// Track position of each coil relative to the reference point [m].
  double coilOffset(int) const { return 0.0; }
  /// Rail under the unit at time t and its time rate.
  void railAt(double t, double& z, double& rate) const;
  /// External force F_e(t), z down positive [N].
  double externalForce(double t) const;

  /// Coils of a control unit (first coil, count).
  static constexpr int unitFirstCoil(int) { return 0; }
  static constexpr int kCoilsPerUnit = 2;
  /// Every coordinate is the magnet's own.
  static constexpr bool isMagnetCoordinate(int) { return true; }
  double coordinateScale(int) const { return 1.0; }
  /// Units whose gap errors are the metrics' "front" and "rear" (the same unit here).
  static constexpr int kFrontUnit = 0, kRearUnit = 0;
  /// Names of units and coils for events and columns.
  std::vector<std::string> unitNames() const { return {"unit"}; }
  std::vector<std::string> coilNames() const { return {"coil1", "coil2"}; }
  /// Suffix of per-unit controller columns (b_hat, adaptive_gain): none for one unit.
  static std::string unitSuffix(int) { return ""; }
  /// Units whose controller columns are recorded by default.
  static std::vector<int> defaultControllerUnits() { return {0}; }
  /// Largest distance of a coil or sensor from the reference point [m].
  static double reach(const Scenario&) { return 0.0; }
  /// The signal whose Sperling index is reported as W.
  static constexpr const char* kSperlingSignal = "accel";
  static constexpr bool kHasBody = false;
  /// Eddy factor of the leading coil.
  double leadEddyFactor() const { return phi_[0]; }
  bool hasCurve() const { return track_.curve().enabled(); }

  /// Metric signals: the magnet acceleration (there is no car body: the body entries carry the
  /// magnet's acceleration too, so W is the magnet's).
  void metricSignals(double t, const State& x, const State& dx, MetricSignals& ms) const;
  /// Every signal the time series can record, in a fixed order (docs/formats.md).
  static std::vector<std::string> signalNames();
  /// The columns recorded by default.
  static std::vector<std::string> defaultColumns();
  /// Values of every signal at a step boundary, in `signalNames()` order.
  void signals(double t, const State& x, const State& dx, const Currents& current,
               const Workspace& ws, double* out) const;

  const magnet::LevitationForce& force() const { return force_; }
  const track::Track& track() const { return track_; }

 private:
  const magnet::LevitationForce& force_;
  const track::Track& track_;
  ContactParams contact_;
  double mass_, g_, gap0_, initial_gap_;
  bool step_force_;
  double step_time_, step_value_;
  std::array<double, kCoils> phi_{};
};

}  // namespace maglev::plant
