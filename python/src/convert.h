#pragma once
/// Conversions between the C++ core's values and Python objects for the `maglev._core` module:
/// JSON (metrics, scenario values) to Python, Python values to TOML nodes (scenario keys), and
/// std::vector<double> to a NumPy array without a copy.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <toml++/toml.h>

#include "maglev/io/scenario.h"
#include "maglev/track/track.h"

namespace maglev::python {

namespace py = pybind11;

/// JSON to Python: null -> None, booleans, integers, floats, strings, arrays -> list,
/// objects -> dict (in the JSON object's key order, alphabetical for nlohmann::json).
py::object toPython(const nlohmann::json& j);

/// A Python value as the one-entry TOML table {v = value} that a scenario file would hold: bool
/// (also numpy.bool_), int (and anything with __index__, e.g. numpy integers), float (and anything
/// with __float__), str, a list/tuple of those. nullopt for any other object.
std::optional<toml::table> toToml(py::handle value);

/// A 1-D float64 NumPy array that takes ownership of `v` (no copy; freed with the array).
py::array_t<double> toNumpy(std::vector<double>&& v);

/// The track a run of `sc` builds (the same sampled range, hence the same random profile).
track::Track runTrack(const Scenario& sc,
                      std::size_t whole_limit = track::Track::kWholeProfileNodes);

/// Registers the model functions (force law, Sperling index, track profiles) on `m`.
void bindModels(py::module_& m);

/// Registers linearize() and design() (linear.cc) on `m`.
void bindLinear(py::module_& m);

}  // namespace maglev::python
