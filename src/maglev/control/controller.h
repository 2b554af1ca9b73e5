#pragma once
/// What a levitation controller sees and returns (SPEC 5). Controllers see measurements only,
/// never the plant state; each control unit owns one instance.

namespace maglev::control {

/// What the sensors of one control unit give at a sampling instant (SPEC 5, 10): the gap
/// sensor (the mean of the unit's two coils' gaps) and its rate, the accelerometer and the
/// current sensor. With every Part II model off (the loop of sim/simulation.h) accel and
/// current are not measured and stay 0; the chain loop (sim/chain.h) fills every field.
struct Measurement {
  double t = 0.0;         ///< sample time [s]
  double gap = 0.0;       ///< measured gap delta [m]
  double gap_rate = 0.0;  ///< measured gap rate d(delta)/dt [m/s]
  double accel = 0.0;     ///< module vertical acceleration at the unit's point [m/s^2], z down
  double current = 0.0;   ///< measured coil current of the unit [A]
};

/// What every controller exposes for recording after an update.
struct Telemetry {
  double current = 0.0;        ///< commanded coil current I [A], after the limits
  bool at_limit = false;       ///< the command was clamped to 0 or I_max
  double b_hat = 0.0;          ///< RobustPI: adaptive estimate b_hat [-] (0 for PIDSAT)
  double adaptive_gain = 0.0;  ///< RobustPI: Delta k_p [A^2 s/m] (0 for PIDSAT)
  double adaptive_share = 0.0;  ///< RobustPI: |Delta k_p s| / |u| [-] (0 for PIDSAT)
};

}  // namespace maglev::control
