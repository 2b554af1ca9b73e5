#include "maglev/analysis/linear_system.h"

#include <cmath>
#include <stdexcept>

#include "maglev/analysis/beta1_rule.h"

namespace maglev::analysis {

Lti controllerBlock(const Scenario& sc, const OperatingPoint& op, int unit, const std::string& unit_name,
                    const std::string& suffix, bool discrete, double ts) {
  Lti c;
  c.ts = discrete ? ts : 0.0;
  c.inputs = {"ctrl_gap" + suffix, "ctrl_gap_rate" + suffix};
  c.outputs = {"current_cmd" + suffix};
  const bool robust = op.controller == "robustpi";
  // Without integral action (kI = 0, integral_ratio = 0) the integrator feeds nothing back: a
  // static block (its state would be a pole at exactly z = 1, unobservable, and make the
  // verdict "not stable").
  const bool integral = robust ? sc.controller.robustpi.integral_ratio > 0.0 : sc.controller.pidsat.ki > 0.0;
  const int n = integral ? 1 : 0;
  if (integral) {
    c.states = {"integral" + suffix};
    c.state_groups = {unit_name == "unit" ? "controller integral" : "unit " + unit_name + " controller integral"};
  }
  c.a = Eigen::MatrixXd::Constant(n, n, discrete ? 1.0 : 0.0);
  c.b.resize(n, 2), c.c.resize(1, n), c.d.resize(1, 2);
  const double step = discrete ? ts : 1.0;  // forward Euler over the period, or the integral
  if (robust) {
    const auto& p = sc.controller.robustpi;
    const ControllerPoint& cp = op.units[unit];
    const double k = (p.kp + cp.adaptive_gain) / (2.0 * cp.current);
    if (integral) {
      c.b << step * op.beta1, step;
      c.c << k * p.integral_ratio;
    }
    c.d << k * op.beta1, k;
  } else {
    const auto& p = sc.controller.pidsat;
    if (integral) {
      c.b << step, 0.0;
      c.c << p.ki;
    }
    c.d << p.kp, p.kd;
  }
  c.check();
  return c;
}

Lti closeLoop(const Lti& plant, const std::vector<Lti>& controllers, const ModelLayout& layout,
              const std::vector<std::string>& suffixes, int open_unit) {
  std::vector<const Lti*> blocks = {&plant};
  for (const Lti& c : controllers) blocks.push_back(&c);
  std::vector<Wire> wires;
  std::vector<ExternalInput> inputs;
  std::vector<std::string> outputs;
  const int nu = static_cast<int>(suffixes.size());
  for (int u = 0; u < nu; ++u) {
    const std::string& s = suffixes[u];
    wires.push_back({"gap" + s, "ctrl_gap" + s});
    wires.push_back({"gap_rate" + s, "ctrl_gap_rate" + s});
    if (u != open_unit) wires.push_back({"current_cmd" + s, "current" + s});
  }
  if (open_unit >= 0) {
    inputs.push_back({"loop_in", "current" + suffixes[open_unit]});
    outputs.push_back("current_cmd" + suffixes[open_unit]);
  } else {
    for (const std::string& w : layout.exogenous) inputs.push_back({w, w});
    for (int u = 0; u < nu; ++u) inputs.push_back({"current_disturbance" + suffixes[u], "current" + suffixes[u]});
    outputs = layout.outputs;
    for (int u = 0; u < nu; ++u) outputs.push_back("current_cmd" + suffixes[u]);
  }
  return connect(blocks, wires, inputs, outputs);
}

LinearSystem linearize(const Scenario& sc, const LinearOptions& opt) {
  LinearSystem ls;
  ls.scenario = sc;
  auto model = makeContinuousModel(sc);
  const ModelLayout& layout = model->layout();
  const double beta1 = sc.controller.type == "robustpi" ? resolvedBeta1(sc) : 0.0;
  ls.op = solveOperatingPoint(sc, *model, beta1, opt.integrators);
  ls.ts = sc.sim.control_period;
  ls.units = layout.units;
  for (int u = 0; u < model->nu(); ++u) {
    const std::string& n = layout.units[u];
    ls.suffixes.push_back(n == "unit" ? "" : "_" + n);
  }
  const Lti central = linearizeCentral(*model, ls.op.x, ls.op.u, ls.op.w, ls.steps);
  try {
    ls.plant = linearizeAnalytic(sc, *model, ls.op.x, ls.op.u);
    ls.jacobian = "closed form";
    ls.jacobian_check = std::max({relativeDifference(ls.plant.a, central.a), relativeDifference(ls.plant.b, central.b),
                                  relativeDifference(ls.plant.c, central.c), relativeDifference(ls.plant.d, central.d)});
    ls.jacobian_check_ab = std::max(relativeDifference(ls.plant.a, central.a), relativeDifference(ls.plant.b, central.b));
  } catch (const std::domain_error&) {
    ls.plant = central;
    ls.jacobian = "central differences";
    ls.jacobian_check = ls.jacobian_check_ab = std::nan("");
  }
  ls.plant_discrete = zeroOrderHold(ls.plant, ls.ts);
  for (int u = 0; u < model->nu(); ++u) {
    ls.controllers.push_back(controllerBlock(sc, ls.op, u, layout.units[u], ls.suffixes[u], false, ls.ts));
    ls.controllers_discrete.push_back(controllerBlock(sc, ls.op, u, layout.units[u], ls.suffixes[u], true, ls.ts));
  }
  ls.closed_continuous = closeLoop(ls.plant, ls.controllers, layout, ls.suffixes);
  ls.closed_discrete = closeLoop(ls.plant_discrete, ls.controllers_discrete, layout, ls.suffixes);
  ls.model = std::move(model);
  return ls;
}

Lti loopAtUnit(const LinearSystem& ls, int unit, bool discrete) {
  Lti l = closeLoop(discrete ? ls.plant_discrete : ls.plant, discrete ? ls.controllers_discrete : ls.controllers,
                    ls.model->layout(), ls.suffixes, unit);
  l.c = -l.c;
  l.d = -l.d;
  l.outputs = {"loop_out"};
  return l;
}

}  // namespace maglev::analysis
