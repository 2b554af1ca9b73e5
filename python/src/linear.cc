/// `maglev._core.linearize` and `maglev._core.design`: the linear analysis (docs/analysis.md) with
/// its matrices as NumPy arrays (pybind11's Eigen conversion copies them) and names as lists.

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>

#include "convert.h"
#include "maglev/analysis/design.h"
#include "maglev/analysis/export.h"
#include "maglev/analysis/linear_system.h"

namespace maglev::python {

namespace {

py::dict blockDict(const analysis::Lti& s) {
  py::dict d;
  d["A"] = s.a;
  d["B"] = s.b;
  d["C"] = s.c;
  d["D"] = s.d;
  d["ts"] = s.ts;
  d["states"] = s.states;
  d["state_groups"] = s.state_groups;
  d["inputs"] = s.inputs;
  d["outputs"] = s.outputs;
  return d;
}

analysis::LinearSystem linearized(const Scenario& sc, const std::string& integrators) {
  analysis::LinearOptions opt;
  opt.integrators = analysis::parseIntegratorMode(integrators);
  py::gil_scoped_release release;
  return analysis::linearize(sc, opt);
}

py::dict linearizeDict(const Scenario& sc, const std::string& integrators) {
  const analysis::LinearSystem ls = linearized(sc, integrators);
  py::dict out;
  out["plant"] = blockDict(ls.plant);
  out["plant_discrete"] = blockDict(ls.plant_discrete);
  out["closed_loop_continuous"] = blockDict(ls.closed_continuous);
  out["closed_loop_discrete"] = blockDict(ls.closed_discrete);
  out["operating_point"] = toPython(analysis::operatingPointJson(ls));
  out["x0"] = Eigen::VectorXd(ls.op.x);
  out["u0"] = Eigen::VectorXd(ls.op.u);
  out["units"] = ls.units;
  out["jacobian"] = toPython(nlohmann::json{{"method", ls.jacobian},
                                            {"max_relative_difference", std::isfinite(ls.jacobian_check)
                                                                            ? nlohmann::json(ls.jacobian_check)
                                                                            : nlohmann::json(nullptr)}});
  out["modes_continuous"] = toPython(analysis::modesJson(analysis::modes(ls.closed_continuous)));
  out["modes_discrete"] = toPython(analysis::modesJson(analysis::modes(ls.closed_discrete)));
  return out;
}

py::object designDict(const Scenario& sc, const std::string& integrators) {
  const analysis::LinearSystem ls = linearized(sc, integrators);
  nlohmann::json j;
  {
    py::gil_scoped_release release;
    j = analysis::designJson(ls, analysis::summarize(ls));
  }
  return toPython(j);
}

}  // namespace

void bindLinear(py::module_& m) {
  m.def("linearize", &linearizeDict, py::arg("scenario"), py::arg("integrators") = "automatic",
        "Low-level linearisation; use maglev.linearize().");
  m.def("design", &designDict, py::arg("scenario"), py::arg("integrators") = "automatic",
        "Low-level design figures; use maglev.design().");
}

}  // namespace maglev::python
