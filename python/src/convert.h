#pragma once
/// Conversions between the C++ core's values and Python objects for the `maglev._core` module:
/// JSON (metrics, scenario values) to Python, Python values to TOML nodes (scenario keys), and
/// std::vector<double> to a NumPy array without a copy.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <atomic>
#include <chrono>
#include <future>
#include <optional>
#include <string>
#include <thread>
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

/// Runs `work(stop)` on a worker thread while this one, every 50 ms, takes the GIL to let Python
/// handle signals: a Ctrl-C (or any signal handler that raises) sets `stop`, waits for the worker
/// and raises the Python exception here; otherwise returns work's result (or rethrows its
/// exception). `work` must poll `stop` and return or throw soon after it is set.
template <class T, class Work>
T interruptible(Work&& work) {
  std::atomic<bool> stop{false};
  std::packaged_task<T()> task([&] { return work(&stop); });
  std::future<T> done = task.get_future();
  std::thread worker;
  {
    py::gil_scoped_release nogil;
    worker = std::thread(std::move(task));
  }
  for (;;) {
    std::future_status status;
    {
      py::gil_scoped_release nogil;
      status = done.wait_for(std::chrono::milliseconds(50));
    }
    if (status == std::future_status::ready) break;
    if (PyErr_CheckSignals() != 0) {
      stop.store(true, std::memory_order_relaxed);
      {
        py::gil_scoped_release nogil;
        worker.join();
      }
      throw py::error_already_set();
    }
  }
  worker.join();
  return done.get();  // rethrows the work's exception, if any
}

/// Registers the model functions (force law, Sperling index, track profiles) on `m`.
void bindModels(py::module_& m);

}  // namespace maglev::python
