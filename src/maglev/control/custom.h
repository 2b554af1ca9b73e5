#pragma once
/// A user-supplied control law on one control unit (issue 7: custom controllers, e.g. written in
/// Python): the law sees the unit's Measurement at every control sample and returns a current;
/// the amplifier limits [0, I_max] are applied after it, as for the built-in controllers.
/// `UnitController` lets a run mix user laws and the scenario's built-in controller unit by unit.

#include <functional>
#include <type_traits>
#include <utility>
#include <variant>

#include "maglev/control/controller.h"

namespace maglev::control {

/// A control law: measurement at a sample -> commanded current [A] (before the limits). It may
/// throw; the exception ends the run and reaches the caller of sim::runScenario.
using ControlLaw = std::function<double(const Measurement&)>;

/// One unit driven by a user law. I = clamp(law(m), 0, I_max); a NaN command is passed on (the
/// run then stops as diverged, with a non_finite event). With actuator.type = "voltage" the law
/// returns the chopper voltage instead (voltageLaw: not clamped here; the chopper clamps it to
/// [-U_dc, U_dc]).
class CustomController {
 public:
  /// `law` must not be empty; `current_max` [A] is the amplifier limit controller.current_max.
  CustomController(ControlLaw law, double current_max);
  /// A law whose output is the chopper voltage command [V] (no clamp here).
  static CustomController voltageLaw(ControlLaw law);
  /// True for a voltageLaw.
  bool outputsVoltage() const { return voltage_; }
  /// Clears the telemetry (the law's own state is the law's business).
  void reset();
  /// One control sample: returns the current to hold until the next sample [A].
  double update(const Measurement& m);
  const Telemetry& telemetry() const { return tel_; }
  /// 0: a user law has no adaptive estimate (keeps UnitController uniform with RobustPi).
  double bHat() const { return 0.0; }

 private:
  ControlLaw law_;
  double current_max_;
  bool voltage_ = false;
  Telemetry tel_;
};

/// The controller of one unit in a run with user laws: the scenario's built-in controller
/// (`Builtin` = PidSat or RobustPi) or a CustomController. One branch per sample, no heap.
template <class Builtin>
class UnitController {
 public:
  using BuiltinType = Builtin;
  explicit UnitController(Builtin c) : c_(std::in_place_index<0>, std::move(c)) {}
  explicit UnitController(CustomController c) : c_(std::in_place_index<1>, std::move(c)) {}
  /// True when this unit runs a user law.
  bool isCustom() const { return c_.index() == 1; }
  /// True when this unit's user law returns the chopper voltage.
  bool outputsVoltage() const {
    const auto* c = std::get_if<1>(&c_);
    return c && c->outputsVoltage();
  }
  double update(const Measurement& m) {
    return std::visit([&](auto& c) { return c.update(m); }, c_);
  }
  /// The built-in controller's telemetry, or the user law's (adaptive fields 0).
  Telemetry telemetry() const {
    return std::visit([](const auto& c) -> Telemetry { return c.telemetry(); }, c_);
  }
  /// RobustPi's b_hat; 0 on a user law (and for PidSat, which has none).
  double bHat() const {
    if constexpr (requires(const Builtin& b) { b.bHat(); }) {
      if (const auto* c = std::get_if<0>(&c_)) return c->bHat();
    }
    return 0.0;
  }

 private:
  std::variant<Builtin, CustomController> c_;
};

/// True for UnitController<...> (runs that have at least one user law).
template <class T>
inline constexpr bool kIsUnitController = false;
template <class B>
inline constexpr bool kIsUnitController<UnitController<B>> = true;

}  // namespace maglev::control
