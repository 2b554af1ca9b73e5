#pragma once
/// The 23-DOF vehicle (SPEC 4; paper eqs. 21-27, Tables 2-3): car body bounce z_c, roll
/// theta_cx, pitch theta_cy; 10 levitation modules (5 bogie positions j x left/right) with bounce
/// z_m and pitch theta_m; 20 air springs; 40 coils; 20 control units (front = coils 1+2,
/// rear = coils 3+4 of each module). Full forces with gravity; z down positive; the static load
/// per coil is (m_c + 10 m_m) g / 40 and holds exactly at rest at the target gap.

#include <array>
#include <string>
#include <vector>

#include "maglev/control/controller.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/common.h"
#include "maglev/track/track.h"

namespace maglev::plant {

class Vehicle {
 public:
  static constexpr int kBogies = 5, kModules = 10, kCoilsPerModule = 4, kSpringsPerModule = 2;
  static constexpr int kDof = 3 + 2 * kModules;  ///< 23
  static constexpr int kStates = 2 * kDof;       ///< positions then rates
  static constexpr int kUnits = 20;
  static constexpr int kCoils = 40;
  static constexpr int kCoilsPerUnit = 2;
  static constexpr int kSprings = 20;
  // Indices into the position half of the state.
  static constexpr int kBodyZ = 0, kBodyRoll = 1, kBodyPitch = 2;
  static constexpr int moduleZ(int m) { return 3 + m; }
  static constexpr int modulePitch(int m) { return 3 + kModules + m; }
  /// Module index of bogie j (0..4, front first) and side (0 = left, 1 = right).
  static constexpr int module(int j, int side) { return 2 * j + side; }
  static constexpr int unitFirstCoil(int u) { return 2 * u; }
  /// True for the modules' coordinates and rates (the design rule's levitation modes).
  static constexpr bool isMagnetCoordinate(int i) { return (i % kDof) >= 3; }
  /// Length that turns coordinate i into a displacement [m per unit]: the body's roll and
  /// pitch at the outer springs, the modules' pitch at their end coils.
  double coordinateScale(int i) const {
    const int q = i % kDof;
    if (q == kBodyRoll) return b_y_;
    if (q == kBodyPitch) return bogie_x_[0] + spring_x_[0];
    if (q >= 3 + kModules) return coil_x_[0];
    return 1.0;
  }
  /// The left-right mirror image of state coordinate i (a position or its rate): the same
  /// coordinate of the module on the other side (module m = 2 j + side: m ^ 1); the body's
  /// bounce and pitch are their own images, its roll changes sign (`sign` = -1).
  static constexpr int mirrorState(int i, double& sign) {
    const int q = i % kDof, rate = i - q;
    sign = q == kBodyRoll ? -1.0 : 1.0;
    if (q < 3) return i;
    const int m = q < 3 + kModules ? q - 3 : q - 3 - kModules;
    return rate + (q - m) + (m ^ 1);
  }
  /// The mirror image of control unit u = 2 m + k (k = 0 front, 1 rear): the same unit of the
  /// other side's module.
  static constexpr int mirrorUnit(int u) { return u ^ 2; }
  /// Metrics units: front and rear unit of the left module of bogie 1.
  static constexpr int kFrontUnit = 0, kRearUnit = 1;
  static constexpr const char* kSperlingSignal = "body_accel_center";
  static constexpr bool kHasBody = true;

  using State = std::array<double, kStates>;
  using Currents = std::array<double, kUnits>;
  using Workspace = CoilWorkspace<kCoils, kSprings>;
  using Sample = TrackSample<kCoils, kSprings>;

  Vehicle(const Scenario& sc, const magnet::LevitationForce& force, const track::Track& trk);

  /// At rest on the skids: body and modules displaced by initial_gap - target_gap, springs at
  /// their static preload, rates zero.
  State initialState() const;
  void derivative(double t, const State& x, const Currents& current, State& dx,
                  Workspace* ws) const;
  /// Coil gaps, gap rates and rail positions at time t (the part of the derivative that does not
  /// depend on the currents).
  void kinematics(double t, const State& x, Workspace& ws) const;
  /// The same from a track sample taken at that time (see TrackCache).
  void kinematics(const State& x, const Sample& track, Workspace& ws) const {
    kinematicsAt(x.data(), track, ws);
  }
  /// The same on the kStates doubles at `x` (a loop that composes the plant's state into a
  /// larger one passes its slice; sim/chain.h).
  void kinematicsAt(const double* x, const Sample& track, Workspace& ws) const;
  /// Everything the track gives at time t: rails under the coils, levelling corrections.
  void trackSample(double t, Sample& s) const;
  /// The state derivative from the kinematics in `ws`; fills forces, contacts and (when
  /// `flags`) the event flags of `ws`.
  void dynamics(double t, const State& x, const Currents& current, Workspace& ws, State& dx,
                bool flags) const {
    dynamicsAt(t, x.data(), current, ws, dx.data(), flags);
  }
  /// The same on the kStates doubles at `x` and `dx`.
  void dynamicsAt(double t, const double* x, const Currents& current, Workspace& ws, double* dx,
                  bool flags) const;
  /// Each unit's sensor: the mean of its two coils' gaps and gap rates.
  void sense(double t, const State& x, std::array<control::Measurement, kUnits>& m) const;
  /// The sensors from precomputed kinematics.
  void senseFrom(double t, const Workspace& ws, std::array<control::Measurement, kUnits>& m) const;

  /// Each unit's accelerometer signal from a state derivative `dx`: its module's vertical
  /// acceleration at the unit's point (the mean position of its two coils, +-0.7 m), z down.
  void unitAccelerations(const double* dx, double* accel) const {
    const double* acc = dx + kDof;
    const double xu = 0.5 * (coil_x_[0] + coil_x_[1]);
    for (int u = 0; u < kUnits; ++u) {
      const int m = u / 2;
      accel[u] = acc[moduleZ(m)] - (u % 2 == 0 ? xu : -xu) * acc[modulePitch(m)];
    }
  }

  /// Static-equilibrium current per coil at the target gap (phi = 1, nominal load) [A].
  double feedforwardCurrent() const;
  double staticLoadPerCoil() const;
  double leadEddyFactor() const { return lead_phi_; }
  const std::array<double, kCoils>& phi() const { return phi_; }

  /// Air-spring deflections z_cm (eq. 22, levelled as configured) and their rates.
  void springDeflections(double t, const State& x, std::array<double, kSprings>& defl,
                         std::array<double, kSprings>& rate) const;
  /// Levelling correction d_i added to each spring's deflection (0 for leveling = none).
  void levelingCorrection(double t, std::array<double, kSprings>& d,
                          std::array<double, kSprings>& rate) const;

  /// Longitudinal offsets from the reference point [m].
  double bogieX(int j) const { return bogie_x_[j]; }
  double springX(int i) const { return spring_x_[i]; }
  double coilX(int k) const { return coil_x_[k]; }
  /// Track position of coil c relative to the reference point [m] (c = 4 m + k, m = 2 j + side).
  double coilOffset(int c) const {
    return bogie_x_[c / kCoilsPerModule / 2] + coil_x_[c % kCoilsPerModule];
  }
  double lateral(int side) const { return side == 0 ? b_y_ : -b_y_; }

  std::vector<std::string> unitNames() const;
  std::vector<std::string> coilNames() const;
  static std::string moduleName(int m);
  static std::string unitSuffix(int u);
  static std::vector<int> defaultControllerUnits() { return {0, 1}; }
  static double reach(const Scenario& sc);
  bool hasCurve() const { return track_.curve().enabled(); }

  void metricSignals(double t, const State& x, const State& dx, MetricSignals& ms) const;
  static std::vector<std::string> signalNames();
  static std::vector<std::string> defaultColumns();
  void signals(double t, const State& x, const State& dx, const Currents& current,
               const Workspace& ws, double* out) const;

  const magnet::LevitationForce& force() const { return force_; }
  const track::Track& track() const { return track_; }

 private:
  const magnet::LevitationForce& force_;
  const track::Track& track_;
  ContactParams contact_;
  double g_, gap0_, initial_gap_;
  double m_c_, i_cx_, i_cy_, m_m_, i_my_, k_z_, c_z_, b_y_;
  double preload_;
  bool level_;
  std::array<double, kBogies> bogie_x_{};
  std::array<double, kSpringsPerModule> spring_x_{};
  std::array<double, kCoilsPerModule> coil_x_{};
  std::array<double, kCoils> phi_{};
  bool independent_rails_ = false;
  // Inverse masses and inertias: the accelerations multiply instead of divide.
  double inv_m_c_, inv_i_cx_, inv_i_cy_, inv_m_m_, inv_i_my_;
  double lead_phi_ = 1.0;
  // Least-squares line through the 10 spring positions of a side (levelling).
  std::array<double, kBogies * kSpringsPerModule> level_x_{};
  double level_sxx_ = 0.0;
  // The rails at the 20 longitudinal coil positions (bogie j, coil k at index 4 j + k): one
  // probe, or one per side with independent rails.
  std::vector<track::RailProbe> probes_;

  /// eq. (22)/(23) from given levelling corrections (`defl`, `rate` hold them on entry).
  void addSpringGeometry(const double* x, std::array<double, kSprings>& defl,
                         std::array<double, kSprings>& rate) const;
};

}  // namespace maglev::plant
