#pragma once
/// The scenario: every parameter of a run, in plain structs (SI units), with defaults.
/// Keys, units, valid ranges and doc text live in one visitor, `visitScenario` (io/params.h),
/// shared by the TOML reader, the `--set` overrides, the validator, the JSON dump and `maglev keys`.

#include <cstdint>
#include <string>
#include <vector>

namespace maglev {

/// Force model selector (SPEC 2).
struct ForceParams {
  std::string model = "saturation+eddy";  ///< classic | saturation | saturation+eddy
  double turns = 270.0;                   ///< coil turns N [-]
  double pole_area = 0.024;               ///< effective pole area A [m^2]
  double mu0 = 4.0e-7 * 3.14159265358979323846;  ///< vacuum permeability [H/m]
  double p[11] = {0.0403,   326.0743, -11.1900, 0.3290,   0.1610,  2927.8870,
                  706.9010, 0.0413,   -0.0117,  116.5270, 252.0050};  ///< Table 1, p1..p11
  double fit_gap_min = 0.005;      ///< declared domain of the fit, lower gap [m]
  double fit_gap_max = 0.025;      ///< declared domain of the fit, upper gap [m]
  double fit_current_max = 100.0;  ///< declared domain of the fit, upper current [A]
};

/// Eddy-current factor phi_lead(v) (SPEC 2).
struct EddyParams {
  double time_constant = 3.5e-3;  ///< rail field-diffusion time constant tau_e [s]
  double coil_length = 0.7;       ///< coil length L_c [m]
  std::string coils = "leading";  ///< leading | all | none: which coils are attenuated
};

/// Skid and rail penalty contacts, per coil (SPEC 4).
struct ContactParams {
  double stiffness = 1.0e8;  ///< [N/m]
  double damping = 1.0e5;    ///< [N s/m]
  double skid_gap = 0.020;   ///< skids hold the gap at or below this [m]
  double rail_gap = 0.002;   ///< rail contact when the gap falls under this [m]
};

/// Single-point levitation unit (SPEC 3).
struct SinglePointParams {
  double mass = 750.0;                 ///< m [kg]
  std::string external_force = "none";  ///< none | step
  double step_time = 3.0;               ///< time of the F_e step [s]
  double step_force = 0.0;              ///< F_e after the step, z down positive [N]
};

/// 23-DOF vehicle (SPEC 4, Tables 2-3).
struct VehicleParams {
  double body_mass = 16770.0;        ///< m_c [kg]
  double body_inertia_roll = 19700.0;   ///< I_cx [kg m^2]
  double body_inertia_pitch = 350000.0;  ///< I_cy [kg m^2]
  double module_mass = 1000.0;       ///< m_m [kg]
  double module_inertia_pitch = 400.0;  ///< I_my [kg m^2]
  double bogie_spacing = 2.9;        ///< c_jx = (3-j) * spacing [m]
  double spring_offset = 1.3;        ///< b_ix = +-offset [m]
  double spring_lateral = 0.93;      ///< b_y [m]
  double coil_pitch = 0.7;           ///< e_kx = (2.5-k) * pitch [m]
  double spring_stiffness = 6.0e5;   ///< k_z [N/m]
  double spring_damping = 3.0e3;     ///< c_z [N s/m]
  std::string leveling = "ideal";    ///< ideal | none (SPEC 4)
};

/// Generalized-PI robust adaptive controller (SPEC 5, eqs. 9-15).
struct RobustPiParams {
  double kp = 5000.0;           ///< constant gain k_p [A^2 s/m]
  double integral_ratio = 3.0;  ///< theta: k_i = theta k_p [1/s]
  double beta1 = 0.0;           ///< filter gain beta_1 [1/s]; 0 = design rule (docs/model.md)
  double sigma = 0.1;           ///< adaptation rate sigma [-]
  double gamma = 1.0;           ///< leakage gamma [-]
  double zeta = 0.01;           ///< small constant zeta [m/s]
  double varphi = 9.81;         ///< bound function varphi(x,t), a constant [-]
  double b_hat0 = 0.0;          ///< initial estimate b_hat(0) [-]
};

/// PID with saturation and anti-windup (SPEC 5).
struct PidSatParams {
  double kp = 6000.0;      ///< [A/m]
  double ki = 0.1;         ///< [A/(m s)]
  double kd = 60.0;        ///< [A s/m]
  bool feedforward = true;  ///< add the static-equilibrium current at the target gap
  /// The feedforward current I_ff [A]; 0 = the static-equilibrium current of the scenario's own
  /// plant (a value models a controller whose plant model differs from the plant).
  double feedforward_current = 0.0;
};

struct ControllerParams {
  std::string type = "pidsat";  ///< pidsat | robustpi
  double current_max = 100.0;   ///< amplifier limit I_max [A]
  PidSatParams pidsat;
  RobustPiParams robustpi;
};

/// Track irregularity (SPEC 6).
struct IrregularityParams {
  std::string type = "none";     ///< none | sine | random
  double amplitude = 0.003;      ///< sine amplitude / random peak |z_r| [m]
  double wavelength = 23.0;      ///< sine wavelength [m]
  std::string spectrum = "german_low";  ///< PSD of the random profile
  double psd_av = 4.032e-7;      ///< A_v [m^2 rad/m]
  double psd_omega_c = 0.8246;   ///< Omega_c [rad/m]
  double psd_omega_r = 0.0206;   ///< Omega_r [rad/m]
  double wavelength_min = 1.0;   ///< shortest wavelength [m]
  double wavelength_max = 120.0;  ///< longest wavelength [m]
  std::int64_t bands = 2000;     ///< harmonics N [-]
  std::int64_t seed = 1;         ///< seed of the phases [-]
  double grid = 0.01;            ///< sampling grid of the profile [m]
  double max_terms = 1e12;       ///< bound on grid nodes x bands of the profile's synthesis [-]
  std::string rails = "same";    ///< same | independent (left/right)
  double onset_length = 10.0;    ///< raised-cosine fade-in length L_on [m], 0 = off
};

/// Vertical curve (paper 3.2.2, SPEC 6).
struct CurveParams {
  std::string type = "none";  ///< none | vertical
  double start = 50.0;        ///< track position where the sag starts [m]
  double radius = 1000.0;     ///< R of both transitions [m]
  double transition_length = 70.0;  ///< length of each transition [m]
  double grade_length = 140.0;      ///< length of the constant grade [m]
};

struct TrackParams {
  double speed = 40.0;       ///< v [m/s]
  double start_time = 1.0;   ///< t_track: x(t) = x_0 + v (t - t_track) [s]
  double start_position = 0.0;  ///< x_0: the reference point's position at t_track [m]
  IrregularityParams irregularity;
  CurveParams curve;
};

struct SimParams {
  std::string plant = "single_point";  ///< single_point | vehicle
  double duration = 5.0;        ///< [s]
  double dt = 1.0e-4;           ///< RK4 step [s]
  double control_period = 1.0e-4;  ///< controller sample period T_s [s]
  double gravity = 9.81;        ///< g [m/s^2]
  double initial_gap = 0.020;   ///< [m]
  double target_gap = 0.010;    ///< [m]
  double metrics_from = 2.0;    ///< metrics window start [s]
  double max_steps = 1.0e8;     ///< refuse runs longer than this many steps [-]
};

struct OutputParams {
  double every = 1.0e-3;  ///< time series row period [s]
  std::vector<std::string> columns = {"default"};  ///< column names or groups
  double max_rows = 5.0e6;  ///< refuse outputs with more rows [-]
  std::string format = "csv";  ///< time-series file: csv (timeseries.csv) | hdf5 (timeseries.h5)
};

// ---- Part II (SPEC 9-11): every model off by default ----------------------------------------

/// Coil electrics, chopper and current loop (SPEC 9; actuator/coil.h).
struct ActuatorParams {
  std::string type = "ideal";        ///< ideal | coil | voltage
  double resistance = 1.0;           ///< R_u per unit [ohm]
  double leakage_inductance = 0.011;  ///< L_s per coil [H]
  double dc_voltage = 330.0;         ///< U_dc [V]
  std::string current_loop = "pi";   ///< pi (pole-zero cancellation) | p ("voltage control")
  double loop_bandwidth = 300.0;     ///< omega_c / (2 pi) of the PI design [Hz]
  double loop_kp = 0.0;              ///< K_p [V/A]; 0 = designed (omega_c L_u(delta_0))
  double loop_ki = 0.0;              ///< K_i [V/(A s)]; 0 = designed (omega_c R_u)
  bool operator==(const ActuatorParams&) const = default;
};

/// Gap, acceleration and current sensors and the gap-rate estimate (SPEC 10; sensor/).
struct SensorParams {
  std::string type = "ideal";        ///< ideal | real
  std::string rate = "true";         ///< true | difference | observer
  double gap_cutoff = 2000.0;        ///< gap low-pass f_g [Hz]; 0 = none
  double gap_bias = 0.0;             ///< [m]
  double gap_noise = 20.0e-6;        ///< RMS sigma_g [m]
  double gap_quantum = 0.03 / 4096;  ///< quantisation step q [m]; 0 = none
  std::int64_t gap_delay = 1;        ///< delay d [control periods]
  double accel_cutoff = 200.0;       ///< accelerometer low-pass f_a [Hz]; 0 = none
  double accel_bias = 0.0;           ///< [m/s^2]
  double accel_noise = 0.05;         ///< RMS sigma_a [m/s^2]
  double current_noise = 0.1;        ///< RMS sigma_I [A]
  double rate_cutoff = 200.0;        ///< low-pass f_r after the backward difference [Hz]
  double observer_bandwidth = 200.0;  ///< omega_o / (2 pi) [Hz]
  double observer_damping = 0.707;   ///< [-]
  std::int64_t noise_seed = 1;       ///< seed of the sensors' noise streams
  bool operator==(const SensorParams&) const = default;
};

/// A scalar function of time (SPEC 11): none | step | ramp | sine | gust ("1 - cos") | table.
struct TimeFunctionParams {
  std::string type = "none";
  double amplitude = 0.0;  ///< step/ramp final value, sine amplitude, gust peak [N or N m]
  double time = 0.0;       ///< start time t_0 [s]
  double duration = 1.0;   ///< ramp rise time, gust length [s]
  double period = 1.0;     ///< sine period [s]
  std::string table;       ///< CSV file of (t, value) rows, linear interpolation
  bool operator==(const TimeFunctionParams&) const = default;
};

/// Payload and time-varying external forces (SPEC 11; load/).
struct LoadParams {
  double payload_mass = 0.0;   ///< point mass added to the body (single point: to the magnet) [kg]
  double payload_x = 0.0;      ///< its longitudinal position on the body [m]
  double payload_y = 0.0;      ///< its lateral position (left +) [m]
  double payload_time = 0.0;   ///< when it starts to be added [s]
  double payload_ramp = 0.0;   ///< over how long (boarding) [s]; 0 = a step
  bool feedforward_payload = false;  ///< PIDSAT's feedforward told the payload
  TimeFunctionParams force;         ///< vertical force on the body centre / the single point, z down [N]
  TimeFunctionParams pitch_moment;  ///< on the body, positive lifts the front [N m]
  TimeFunctionParams roll_moment;   ///< on the body, positive lifts the left side [N m]
  bool operator==(const LoadParams&) const = default;
};

/// One entry of the [[fault]] list (SPEC 11; fault/).
struct FaultParams {
  std::string kind;        ///< amplifier_off | current_stuck | sensor_stuck | sensor_bias |
                           ///< sensor_dropout | sensor_noise | accelerometer_off
  std::string unit;        ///< the unit's name ("unit"; "1L_front" .. "5R_rear")
  double time = 0.0;       ///< when it starts [s]
  double value = 0.0;      ///< sensor_bias [m]; sensor_noise: the factor on sigma [-]
  double duration = 0.0;   ///< how long it lasts [s]; 0 = to the end of the run
  bool operator==(const FaultParams&) const = default;
};

/// The elastic guideway (SPEC 12; guideway/): a row of simply supported modal Euler-Bernoulli
/// spans, one girder line under both rails.
struct GuidewayParams {
  std::string type = "rigid";         ///< rigid | spans
  double span_length = 25.0;          ///< L_g [m]
  double mass_per_length = 5000.0;    ///< mu [kg/m]
  double bending_stiffness = 2.5e10;  ///< EI [N m^2]
  double damping_ratio = 0.02;        ///< zeta_n of every mode [-]
  std::int64_t modes = 5;             ///< modes per span N [-]
  double first_pier = 0.0;            ///< track position of the first pier [m]
  std::int64_t span_count = 0;        ///< spans in the row; 0 = as many as the track needs [-]
  bool operator==(const GuidewayParams&) const = default;
};

struct Scenario {
  std::string name = "unnamed";  ///< free text
  SimParams sim;
  ForceParams force;
  EddyParams eddy;
  ContactParams contact;
  SinglePointParams single_point;
  VehicleParams vehicle;
  ControllerParams controller;
  TrackParams track;
  OutputParams output;
  ActuatorParams actuator;
  SensorParams sensor;
  LoadParams load;
  std::vector<FaultParams> faults;  ///< the [[fault]] list (key "fault")
  GuidewayParams guideway;
};

/// True when the guideway is elastic (guideway.type = "spans", SPEC 12).
inline bool usesSpans(const Scenario& sc) { return sc.guideway.type == "spans"; }

/// True when some Part II model (SPEC 9-12) differs from its default: such a scenario runs in
/// the chain loop (sim/chain.h); otherwise the loop of sim/simulation.h, unchanged. The other
/// guideway keys matter only with guideway.type = "spans".
inline bool usesChain(const Scenario& sc) {
  return !(sc.actuator == ActuatorParams{}) || !(sc.sensor == SensorParams{}) ||
         !(sc.load == LoadParams{}) || !sc.faults.empty() || usesSpans(sc);
}

/// The same scenario on a level, smooth track (no irregularity, no vertical curve): what the
/// static quantities (the feedforward current, the design rule's linearisation) are computed on.
inline Scenario withFlatTrack(Scenario sc) {
  sc.track.irregularity.type = "none";
  sc.track.curve.type = "none";
  return sc;
}

}  // namespace maglev
