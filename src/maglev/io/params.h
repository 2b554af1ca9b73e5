#pragma once
/// The parameter registry: every field of Scenario with its dotted key, unit, valid range and doc.
/// One visitor, shared by the TOML reader, `--set`, the JSON/TOML writers and `maglev keys`.

#include <array>
#include <cstdint>
#include <limits>
#include <string_view>

#include "maglev/io/scenario.h"

namespace maglev {

/// Calls `v` once per Scenario field (in file order): v.real / v.integer / v.boolean / v.choice /
/// v.text / v.strings (see io/config.h for the signatures). Units "-" mean dimensionless.
/// Calls `v` once per field of one [[fault]] entry (keys relative to the entry: "kind", ...).
template <class V>
void visitFault(FaultParams& f, V& v) {
  v.choice("kind", f.kind,
           {"amplifier_off", "current_stuck", "sensor_stuck", "sensor_bias", "sensor_dropout",
            "sensor_noise", "accelerometer_off"},
           "what fails (required; SPEC 11, docs/model.md)");
  v.text("unit", f.unit, "the unit it fails on, as named in metrics.json (required)");
  v.real("time", f.time, "s", 0.0, 1e5, "when it starts (required)");
  v.real("value", f.value, "-", -1e6, 1e6,
         "sensor_bias: the bias [m]; sensor_noise: the factor on sigma_g (> 0); required by both");
  v.real("duration", f.duration, "s", 0.0, 1e5,
         "how long it lasts; 0 = to the end of the run (sensor_dropout: required > 0)");
}

template <class V>
void visitScenario(Scenario& s, V& v) {
  constexpr std::int64_t kInt64Max = std::numeric_limits<std::int64_t>::max();

  v.text("name", s.name, "free-text name of the scenario, copied into the results");

  SimParams& sim = s.sim;
  v.choice("sim.plant", sim.plant, {"single_point", "vehicle"}, "plant model (SPEC 3, 4)");
  v.real("sim.duration", sim.duration, "s", 1e-4, 1e5, "simulated time");
  v.real("sim.dt", sim.dt, "s", 1e-6, 1e-2, "RK4 integration step");
  v.real("sim.control_period", sim.control_period, "s", 1e-6, 0.1,
         "controller sample period T_s, an integer multiple of sim.dt");
  v.real("sim.gravity", sim.gravity, "m/s^2", 0.0, 30.0, "gravitational acceleration g");
  v.real("sim.initial_gap", sim.initial_gap, "m", 0.001, 0.05, "gap at rest at t = 0");
  v.real("sim.target_gap", sim.target_gap, "m", 0.001, 0.05, "desired levitation gap delta_d");
  v.real("sim.metrics_from", sim.metrics_from, "s", 0.0, 1e5,
         "start of the metrics window (window ends included)");
  v.real("sim.max_steps", sim.max_steps, "-", 1.0, 1e12,
         "refuse runs needing more integration steps than this");

  ForceParams& force = s.force;
  v.choice("force.model", force.model, {"classic", "saturation", "saturation+eddy"},
           "levitation force model: eq. 2, eq. 5 or eq. 6");
  v.real("force.turns", force.turns, "-", 1.0, 1e5, "coil turns N");
  v.real("force.pole_area", force.pole_area, "m^2", 1e-5, 1.0, "effective pole area A");
  v.real("force.mu0", force.mu0, "H/m", 1e-7, 1e-5, "vacuum permeability mu0");
  // Table 1: xi = (p1 + p3 d + p5 I + p7 d^2 + p9 I^2 + p11 d I)
  //             / (1 + p2 d + p4 I + p6 d^2 + p8 I^2 + p10 d I).
  static constexpr std::array<std::array<std::string_view, 3>, 11> kFitCoefficients = {{
      {"force.p1", "-", "xi fit (Table 1): numerator constant term"},
      {"force.p2", "1/m", "xi fit (Table 1): denominator coefficient of d"},
      {"force.p3", "1/m", "xi fit (Table 1): numerator coefficient of d"},
      {"force.p4", "1/A", "xi fit (Table 1): denominator coefficient of I"},
      {"force.p5", "1/A", "xi fit (Table 1): numerator coefficient of I"},
      {"force.p6", "1/m^2", "xi fit (Table 1): denominator coefficient of d^2"},
      {"force.p7", "1/m^2", "xi fit (Table 1): numerator coefficient of d^2"},
      {"force.p8", "1/A^2", "xi fit (Table 1): denominator coefficient of I^2"},
      {"force.p9", "1/A^2", "xi fit (Table 1): numerator coefficient of I^2"},
      {"force.p10", "1/(m A)", "xi fit (Table 1): denominator coefficient of d I"},
      {"force.p11", "1/(m A)", "xi fit (Table 1): numerator coefficient of d I"},
  }};
  for (std::size_t i = 0; i < kFitCoefficients.size(); ++i) {
    const auto& [key, unit, doc] = kFitCoefficients[i];
    v.real(key, force.p[i], unit, -1e6, 1e6, doc);
  }
  v.real("force.fit_gap_min", force.fit_gap_min, "m", 0.001, 0.05,
         "declared domain of the fit: smallest gap");
  v.real("force.fit_gap_max", force.fit_gap_max, "m", 0.001, 0.05,
         "declared domain of the fit: largest gap");
  v.real("force.fit_current_max", force.fit_current_max, "A", 1.0, 1000.0,
         "declared domain of the fit: largest current");

  EddyParams& eddy = s.eddy;
  v.real("eddy.time_constant", eddy.time_constant, "s", 0.0, 1.0,
         "rail field-diffusion time constant tau_e of phi_lead(v); 0 = no eddy loss");
  v.real("eddy.coil_length", eddy.coil_length, "m", 0.01, 10.0, "coil length L_c in phi_lead(v)");
  v.choice("eddy.coils", eddy.coils, {"leading", "all", "none"},
           "which coils the eddy factor attenuates");

  ContactParams& contact = s.contact;
  v.real("contact.stiffness", contact.stiffness, "N/m", 1e3, 1e11,
         "penalty stiffness of skid and rail contacts, per coil");
  v.real("contact.damping", contact.damping, "N s/m", 0.0, 1e9,
         "penalty damping of skid and rail contacts, per coil");
  v.real("contact.skid_gap", contact.skid_gap, "m", 0.001, 0.05,
         "skids hold the gap at or below this");
  v.real("contact.rail_gap", contact.rail_gap, "m", 0.0, 0.05,
         "rail contact when the gap falls under this");

  SinglePointParams& sp = s.single_point;
  v.real("single_point.mass", sp.mass, "kg", 1.0, 1e6, "mass m of the levitation unit");
  v.choice("single_point.external_force", sp.external_force, {"none", "step"},
           "external force F_e(t) on the unit");
  v.real("single_point.step_time", sp.step_time, "s", 0.0, 1e5, "time of the F_e step");
  v.real("single_point.step_force", sp.step_force, "N", -1e6, 1e6,
         "F_e after the step, z down positive");

  VehicleParams& veh = s.vehicle;
  v.real("vehicle.body_mass", veh.body_mass, "kg", 1.0, 1e6, "car-body mass m_c");
  v.real("vehicle.body_inertia_roll", veh.body_inertia_roll, "kg m^2", 1.0, 1e8,
         "car-body roll inertia I_cx");
  v.real("vehicle.body_inertia_pitch", veh.body_inertia_pitch, "kg m^2", 1.0, 1e9,
         "car-body pitch inertia I_cy");
  v.real("vehicle.module_mass", veh.module_mass, "kg", 1.0, 1e5, "levitation-module mass m_m");
  v.real("vehicle.module_inertia_pitch", veh.module_inertia_pitch, "kg m^2", 1.0, 1e6,
         "levitation-module pitch inertia I_my");
  v.real("vehicle.bogie_spacing", veh.bogie_spacing, "m", 0.1, 20.0,
         "bogie spacing: c_jx = (3 - j) * spacing");
  v.real("vehicle.spring_offset", veh.spring_offset, "m", 0.0, 10.0,
         "air-spring offset from the bogie centre: b_ix = +-offset");
  v.real("vehicle.spring_lateral", veh.spring_lateral, "m", 0.1, 5.0,
         "lateral air-spring and rail offset b_y");
  v.real("vehicle.coil_pitch", veh.coil_pitch, "m", 0.05, 5.0,
         "coil pitch: e_kx = (2.5 - k) * pitch");
  v.real("vehicle.spring_stiffness", veh.spring_stiffness, "N/m", 1.0, 1e9,
         "air-spring stiffness k_z");
  v.real("vehicle.spring_damping", veh.spring_damping, "N s/m", 0.0, 1e7, "air-spring damping c_z");
  v.choice("vehicle.leveling", veh.leveling, {"ideal", "none"},
           "air-spring leveling on vertical curves (SPEC 4)");

  ControllerParams& ctl = s.controller;
  v.choice("controller.type", ctl.type, {"pidsat", "robustpi"}, "levitation controller (SPEC 5)");
  v.real("controller.current_max", ctl.current_max, "A", 1.0, 1000.0,
         "amplifier current limit I_max (the lower limit is 0)");

  PidSatParams& pid = ctl.pidsat;
  v.real("controller.pidsat.kp", pid.kp, "A/m", 0.0, 1e6, "PID proportional gain k_P");
  v.real("controller.pidsat.ki", pid.ki, "A/(m s)", 0.0, 1e6, "PID integral gain k_I");
  v.real("controller.pidsat.kd", pid.kd, "A s/m", 0.0, 1e4, "PID derivative gain k_D");
  v.boolean("controller.pidsat.feedforward", pid.feedforward,
            "add the static-equilibrium current at the target gap");
  v.real("controller.pidsat.feedforward_current", pid.feedforward_current, "A", 0.0, 1000.0,
         "feedforward current I_ff; 0 = the static-equilibrium current of this plant (a value "
         "models a controller whose plant model differs from the plant)");

  RobustPiParams& rpi = ctl.robustpi;
  v.real("controller.robustpi.kp", rpi.kp, "A^2 s/m", 0.0, 1e8, "constant gain k_p (eq. 12)");
  v.real("controller.robustpi.integral_ratio", rpi.integral_ratio, "1/s", 0.0, 1000.0,
         "the paper's theta: k_i = theta k_p");
  v.real("controller.robustpi.beta1", rpi.beta1, "1/s", 0.0, 5000.0,
         "filter gain beta_1 of omega = beta_1 eps_1 + eps_2; 0 = the design rule (docs/model.md)");
  v.real("controller.robustpi.sigma", rpi.sigma, "-", 0.0, 1e6, "adaptation rate sigma (eq. 13)");
  v.real("controller.robustpi.gamma", rpi.gamma, "-", 0.0, 1e6, "adaptation leakage gamma");
  v.real("controller.robustpi.zeta", rpi.zeta, "m/s", 1e-9, 1e3,
         "small positive constant zeta in dk_p and the adaptation law");
  v.real("controller.robustpi.varphi", rpi.varphi, "-", 0.0, 1e6,
         "bound function varphi(x, t), taken constant");
  v.real("controller.robustpi.b_hat0", rpi.b_hat0, "-", 0.0, 1e9, "initial estimate b_hat(0)");

  TrackParams& track = s.track;
  v.real("track.speed", track.speed, "m/s", 0.0, 150.0, "vehicle speed v, constant");
  v.real("track.start_time", track.start_time, "s", 0.0, 1e5,
         "t_track: track position x(t) = x_0 + v (t - t_track)");
  v.real("track.start_position", track.start_position, "m", -1e6, 1e6,
         "x_0: track position of the reference point (body centre, single point) at t_track; "
         "with track.speed = 0 where the vehicle stands");

  IrregularityParams& irr = track.irregularity;
  v.choice("track.irregularity.type", irr.type, {"none", "sine", "random"},
           "track irregularity (SPEC 6)");
  v.real("track.irregularity.amplitude", irr.amplitude, "m", 0.0, 0.05,
         "sine amplitude, or peak |z_r| the random profile is scaled to");
  v.real("track.irregularity.wavelength", irr.wavelength, "m", 0.1, 1e4, "sine wavelength lambda");
  v.choice("track.irregularity.spectrum", irr.spectrum, {"german_low"},
           "PSD form of the random profile");
  v.real("track.irregularity.psd_av", irr.psd_av, "m^2 rad/m", 0.0, 1e-3, "PSD roughness A_v");
  v.real("track.irregularity.psd_omega_c", irr.psd_omega_c, "rad/m", 1e-4, 100.0,
         "PSD cut-off wavenumber Omega_c");
  v.real("track.irregularity.psd_omega_r", irr.psd_omega_r, "rad/m", 1e-5, 100.0,
         "PSD cut-off wavenumber Omega_r");
  v.real("track.irregularity.wavelength_min", irr.wavelength_min, "m", 0.01, 1e4,
         "shortest wavelength of the random profile");
  v.real("track.irregularity.wavelength_max", irr.wavelength_max, "m", 0.01, 1e4,
         "longest wavelength of the random profile");
  v.integer("track.irregularity.bands", irr.bands, "-", 1, 100000,
            "number of harmonics N of the random profile");
  v.integer("track.irregularity.seed", irr.seed, "-", 0, kInt64Max,
            "seed of the random phases (same seed, same profile)");
  v.real("track.irregularity.grid", irr.grid, "m", 1e-4, 1.0,
         "sampling grid of the random profile");
  v.real("track.irregularity.max_terms", irr.max_terms, "-", 1.0, 1e15,
         "refuse random profiles whose synthesis sums more grid node x band terms than this");
  v.choice("track.irregularity.rails", irr.rails, {"same", "independent"},
           "left and right rails: one profile or independent ones");
  v.real("track.irregularity.onset_length", irr.onset_length, "m", 0.0, 1000.0,
         "raised-cosine fade-in length L_on of the irregularity; 0 = off");

  CurveParams& curve = track.curve;
  v.choice("track.curve.type", curve.type, {"none", "vertical"},
           "vertical curve: sag, grade, crest (paper 3.2.2)");
  v.real("track.curve.start", curve.start, "m", 0.0, 1e5, "track position where the sag starts");
  v.real("track.curve.radius", curve.radius, "m", 10.0, 1e6, "radius R of both transitions");
  v.real("track.curve.transition_length", curve.transition_length, "m", 1.0, 1e4,
         "length of each transition; grade = length / radius");
  v.real("track.curve.grade_length", curve.grade_length, "m", 0.0, 1e5,
         "length of the constant grade");

  // ---- Part II (SPEC 9-11): every model off by default ----
  ActuatorParams& act = s.actuator;
  v.choice("actuator.type", act.type, {"ideal", "coil", "voltage"},
           "coil current: ideal (= the command), coil (circuit, chopper and current loop), "
           "voltage (a user controller returns the chopper voltage) (SPEC 9)");
  v.real("actuator.resistance", act.resistance, "ohm", 1e-3, 100.0,
         "resistance R_u of one unit's circuit (its two coils in series)");
  v.real("actuator.leakage_inductance", act.leakage_inductance, "H", 0.0, 10.0,
         "leakage inductance L_s per coil, added to L(delta) = 2k/delta");
  v.real("actuator.dc_voltage", act.dc_voltage, "V", 1.0, 1e5,
         "chopper DC-link voltage U_dc: the output is clamped to [-U_dc, U_dc]");
  v.choice("actuator.current_loop", act.current_loop, {"pi", "p"},
           "current loop: pi (pole-zero cancellation design) or p (P only, \"voltage control\")");
  v.real("actuator.loop_bandwidth", act.loop_bandwidth, "Hz", 0.1, 1e5,
         "bandwidth omega_c / (2 pi) of the PI design");
  v.real("actuator.loop_kp", act.loop_kp, "V/A", 0.0, 1e6,
         "current-loop gain K_p; 0 = designed, omega_c L_u(delta_0) (required > 0 for p)");
  v.real("actuator.loop_ki", act.loop_ki, "V/(A s)", 0.0, 1e9,
         "current-loop integral gain K_i; 0 = designed, omega_c R_u (unused for p)");

  SensorParams& sen = s.sensor;
  v.choice("sensor.type", sen.type, {"ideal", "real"},
           "sensors: ideal (the true gap, rate, acceleration, current) or real (low-pass, "
           "bias, noise, quantiser, delay; SPEC 10)");
  v.choice("sensor.rate", sen.rate, {"true", "difference", "observer"},
           "gap rate: true, difference (backward difference of the measured gap, then a "
           "low-pass) or observer (gap and accelerometer fused)");
  v.real("sensor.gap_cutoff", sen.gap_cutoff, "Hz", 0.0, 1e6,
         "gap sensor's first-order low-pass f_g; 0 = none");
  v.real("sensor.gap_bias", sen.gap_bias, "m", -0.01, 0.01, "gap sensor's bias");
  v.real("sensor.gap_noise", sen.gap_noise, "m", 0.0, 0.01, "gap sensor's white noise, RMS sigma_g");
  v.real("sensor.gap_quantum", sen.gap_quantum, "m", 0.0, 0.01,
         "gap sensor's quantisation step q; 0 = none");
  v.integer("sensor.gap_delay", sen.gap_delay, "periods", 0, 64,
            "gap sensor's delay d in whole control periods: the controller at sample n sees "
            "sample n - d");
  v.real("sensor.accel_cutoff", sen.accel_cutoff, "Hz", 0.0, 1e6,
         "accelerometer's first-order low-pass f_a; 0 = none");
  v.real("sensor.accel_bias", sen.accel_bias, "m/s^2", -100.0, 100.0, "accelerometer's bias");
  v.real("sensor.accel_noise", sen.accel_noise, "m/s^2", 0.0, 100.0,
         "accelerometer's white noise, RMS sigma_a");
  v.real("sensor.current_noise", sen.current_noise, "A", 0.0, 100.0,
         "current sensor's white noise, RMS sigma_I (the current loop reads it)");
  v.real("sensor.rate_cutoff", sen.rate_cutoff, "Hz", 0.0, 1e6,
         "low-pass f_r after the backward difference (rate = difference); 0 = none");
  v.real("sensor.observer_bandwidth", sen.observer_bandwidth, "Hz", 0.1, 1e5,
         "observer poles' natural frequency omega_o / (2 pi) (rate = observer)");
  v.real("sensor.observer_damping", sen.observer_damping, "-", 0.01, 10.0,
         "observer poles' damping ratio");
  v.integer("sensor.noise_seed", sen.noise_seed, "-", 0, kInt64Max,
            "seed of the sensors' noise streams (one per sensor, from the seed and its place)");

  LoadParams& load = s.load;
  v.real("load.payload_mass", load.payload_mass, "kg", -1e5, 1e5,
         "point mass added to the car body (single point: to the magnet); negative: a lighter "
         "body (SPEC 11)");
  v.real("load.payload_x", load.payload_x, "m", -20.0, 20.0,
         "its longitudinal position on the body (forward +; vehicle only)");
  v.real("load.payload_y", load.payload_y, "m", -5.0, 5.0,
         "its lateral position on the body (left +; vehicle only)");
  v.real("load.payload_time", load.payload_time, "s", 0.0, 1e5, "when the payload starts to board");
  v.real("load.payload_ramp", load.payload_ramp, "s", 0.0, 1e5,
         "boarding time: the mass rises linearly over it; 0 = a step");
  v.boolean("load.feedforward_payload", load.feedforward_payload,
            "tell PIDSAT's feedforward the payload (each unit's static share); false: nominal");
  const auto timeFunction = [&v](const std::string& table, TimeFunctionParams& f,
                                 std::string_view unit, std::string_view what) {
    const std::string doc = std::string(what) + ": ";
    v.choice(table + ".type", f.type, {"none", "step", "ramp", "sine", "gust", "table"},
             doc + "none, step, ramp, sine, gust (1 - cos) or a CSV table of (t, value)");
    v.real(table + ".amplitude", f.amplitude, unit, -1e8, 1e8,
           doc + "step and ramp final value, sine amplitude, gust peak");
    v.real(table + ".time", f.time, "s", 0.0, 1e5, doc + "start time t_0");
    v.real(table + ".duration", f.duration, "s", 1e-6, 1e5, doc + "ramp rise time, gust length");
    v.real(table + ".period", f.period, "s", 1e-6, 1e5, doc + "sine period");
    v.text(table + ".table", f.table,
           doc + "CSV file of (t [s], value) rows, linearly interpolated, end values held; a "
                 "relative path in a scenario file is relative to that file");
  };
  timeFunction("load.force", load.force, "N",
               "vertical force on the body centre (single point: on the magnet), z down");
  timeFunction("load.pitch_moment", load.pitch_moment, "N m",
               "pitch moment on the body, positive lifts the front (vehicle only)");
  timeFunction("load.roll_moment", load.roll_moment, "N m",
               "roll moment on the body, positive lowers the left side (vehicle only)");

  GuidewayParams& gw = s.guideway;
  v.choice("guideway.type", gw.type, {"rigid", "spans"},
           "guideway: rigid (the rail moves with the track profile only) or spans (a row of "
           "simply supported elastic girders, modal; SPEC 12)");
  v.real("guideway.span_length", gw.span_length, "m", 1.0, 1000.0, "span length L_g (pier to pier)");
  v.real("guideway.mass_per_length", gw.mass_per_length, "kg/m", 1.0, 1e6,
         "girder mass per length mu (both rails on one girder line)");
  v.real("guideway.bending_stiffness", gw.bending_stiffness, "N m^2", 1e3, 1e16,
         "girder bending stiffness EI");
  v.real("guideway.damping_ratio", gw.damping_ratio, "-", 0.0, 1.0,
         "modal damping ratio zeta_n of every mode");
  v.integer("guideway.modes", gw.modes, "-", 1, 8,
            "bending modes N per span, sin(n pi x / L_g), n = 1..N");
  v.real("guideway.first_pier", gw.first_pier, "m", -1e6, 1e6,
         "track position of the first pier: span k covers [first_pier + k L_g, first_pier + "
         "(k+1) L_g]; the track before it is rigid");
  v.integer("guideway.span_count", gw.span_count, "-", 0, 1000000000,
            "number of spans in the row (the track after them is rigid); 0 = unbounded");

  OutputParams& out = s.output;
  v.real("output.every", out.every, "s", 1e-6, 10.0,
         "time-series row period, an integer multiple of sim.dt");
  v.strings("output.columns", out.columns, "time-series column names or groups");
  v.real("output.max_rows", out.max_rows, "-", 1.0, 1e9,
         "refuse outputs with more time-series rows than this");
  v.choice("output.format", out.format, {"csv", "hdf5"},
           "time-series file: timeseries.csv, or timeseries.h5 (HDF5: one compressed dataset per column, units as attributes)");
}

}  // namespace maglev
