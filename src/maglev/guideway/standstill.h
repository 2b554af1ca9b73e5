#pragma once
/// The standstill stability of a levitated vehicle on the elastic guideway (SPEC 12 (a);
/// docs/guideway.md): the closed loop's poles from a linearisation of the chain's composed
/// continuous derivative (sim/chain.h: plant, coil currents, girder modes) by central
/// differences at the levitated equilibrium, its exact zero-order-hold discretisation over the
/// control period, and the discrete controllers and current loops interconnected with it; and
/// the growth rate of the girder-mode oscillation in a simulation, by the matrix-pencil method.
///
/// A self-contained linearisation for this study: the linear analysis of issue 18
/// (src/maglev/analysis/) should take it over when it lands.

#include <complex>
#include <stdexcept>
#include <string>
#include <vector>

#include "maglev/io/scenario.h"

namespace maglev::guideway {

/// One closed-loop pole: z (discrete, per control period) and its continuous equivalent
/// s = ln(z) / T_s [1/s].
struct Pole {
  std::complex<double> z, s;
  double girder_share = 0.0;  ///< the eigenvector's first-bending-mode participation (0..1)
  double frequencyHz() const;
  double dampingRatio() const;
};

/// The linear closed loop at standstill.
struct StandstillLinear {
  std::vector<Pole> poles;     ///< every pole, the fastest-growing first
  Pole girder;                 ///< the oscillatory pole with the largest first-mode share
  Pole worst;                  ///< the oscillatory pole with the largest growth rate Re(s)
  Pole fastest;                ///< the pole of largest |z| (oscillatory or not): stable iff |z| < 1
  int states = 0;              ///< order of the discrete closed loop
  int newton_iterations = 0;   ///< to the equilibrium
  double residual = 0.0;       ///< largest |residual| at the equilibrium (scaled)
  double midspan = 0.0;        ///< the equilibrium's midspan deflection of the span under the centre [m]
  double current_centre = 0.0;  ///< unit current of the front unit of module 3L (1 unit: its current) [A]
};

/// There is no levitated equilibrium to linearise at (e.g. a P current loop too weak for the
/// controller's proportional droop to be carried within the current limit).
struct NoEquilibrium : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Linearises the scenario at its levitated standstill equilibrium (track.speed = 0; ideal
/// sensors; actuator ideal or coil; guideway rigid or spans; PIDSAT with its integral at 0,
/// or RobustPI at the gap target) and returns the closed loop's poles. Throws NoEquilibrium,
/// or std::invalid_argument for a scenario it does not cover.
StandstillLinear linearStandstill(const Scenario& sc);

/// One damped oscillation found in a sampled signal.
struct SignalPole {
  double growth = 0.0;     ///< Re(s) [1/s]
  double frequency = 0.0;  ///< Im(s) / (2 pi) [Hz]
  double amplitude = 0.0;  ///< its amplitude at the window's start
};

/// The damped sinusoids of `y` sampled every `dt` (matrix-pencil method, model order up to
/// `max_order`, singular values below 1e-9 of the largest dropped), oscillatory ones only,
/// the largest amplitude first.
std::vector<SignalPole> signalPoles(const std::vector<double>& y, double dt, int max_order = 24);

}  // namespace maglev::guideway
