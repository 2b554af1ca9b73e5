#pragma once
/// The discrete parts of the chain loop (SPEC 9-10, sim/chain.h) as linear blocks for the linear
/// analysis (docs/analysis.md, "The actuator and the sensors"): every unit's sensor chain and
/// current loop, exactly as implemented at the control period, and a continuous-time
/// approximation of each. Noise, quantisation, the chopper's voltage limit and the integral's
/// freeze at the limit are left out (they are not linear); biases move the operating point and
/// are refused by linearize().
///
/// Sensor block of a unit (inputs sens_gap, sens_rate, sens_accel: the true gap, gap rate and
/// the accelerometer's reading; outputs meas_gap, meas_gap_rate: what the controller sees):
///   gap      low-pass y_n = a y_{n-1} + (1 - a) g_n, then d samples of delay
///   accel    low-pass (read by the observer only)
///   rate     true | backward difference of the delayed gap, then a low-pass | observer
///            x_n = Phi x_{n-1} + Gamma [g_n; a_n], the rate its second state
/// Continuous approximation: each low-pass its first-order lag (pole ln(a) / T_s), the delay a
/// first-order Pade of d T_s, the difference estimator the true rate through its low-pass, the
/// observer its continuous equations.
///
/// Current loop of a unit (inputs loop_cmd, loop_meas: the current command and the measured
/// current; output the chopper voltage on the plant's input voltage<suffix>):
///   U_n = K_p e_n + K_i z_n,  z_{n+1} = z_n + T_s e_n,  e = I_cmd - I_meas   (continuous: z' = e)

#include <string>

#include "maglev/actuator/coil.h"
#include "maglev/analysis/lti.h"
#include "maglev/sensor/sensors.h"

namespace maglev::analysis {

/// The names a unit's blocks use: its signals end in `suffix`, its state groups start with
/// `group` ("unit 1L_front ", or "" for the single point's one unit).
struct UnitNames {
  std::string suffix, group;
};

/// The sensor block of one unit (see the file comment); `accel_read` when some part reads the
/// accelerometer (the observer).
Lti sensorBlock(const sensor::SensorDesign& d, const UnitNames& n, bool discrete);

/// The current-loop block of one unit.
Lti currentLoopBlock(const actuator::LoopDesign& d, const UnitNames& n, bool discrete);

/// True when the sensor block has no dynamics and passes gap and rate through (the ideal
/// sensors with the true rate).
bool sensorsArePassThrough(const sensor::SensorDesign& d);

/// The discrete plant with its accelerometer outputs `accel_outputs` read with the held input of
/// the previous sample (the chain's order with the ideal actuator: the acceleration at t_n with
/// the currents held over the previous step): the plant's held inputs are delayed by one sample
/// into new states "held_prev_<input>" for these outputs.
Lti withPreviousHeldInputs(const Lti& plant_discrete, int held_inputs, const std::vector<std::string>& accel_outputs,
                           const std::vector<std::string>& unit_groups);

}  // namespace maglev::analysis
