#pragma once
/// What a levitation controller sees and returns (SPEC 5). Controllers see measurements only,
/// never the plant state; each control unit owns one instance.

namespace maglev::control {

/// The gap sensor of one control unit at a sampling instant.
struct Measurement {
  double t = 0.0;         ///< sample time [s]
  double gap = 0.0;       ///< measured gap delta [m]
  double gap_rate = 0.0;  ///< measured gap rate d(delta)/dt [m/s]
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
