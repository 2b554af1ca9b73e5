/// `maglev._core`: the pybind11 extension behind the Python package `maglev` (issue 7,
/// docs/python.md). Scenarios (the CLI's reader, overrides and validation), runs (with optional
/// Python controllers on any unit), and, in models.cc, the force law, Sperling index and track
/// profiles. The pure-Python package (python/maglev) adds the argument handling and the Result.
///
/// GIL: a run releases the GIL for its whole duration; a Python controller re-acquires it for
/// each update() call (docs/python.md gives the measured cost). A run without Python controllers
/// goes on a worker thread so that Ctrl-C can stop it.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <future>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "convert.h"
#include "maglev/control/controller.h"
#include "maglev/control/custom.h"
#include "maglev/io/config.h"
#include "maglev/io/files.h"
#include "maglev/magnet/force.h"
#include "maglev/plant/single_point.h"
#include "maglev/plant/vehicle.h"
#include "maglev/sim/run.h"
#include "maglev/track/track.h"

namespace maglev::python {

// ---- conversions -------------------------------------------------------------------------------

py::object toPython(const nlohmann::json& j) {
  using T = nlohmann::json::value_t;
  switch (j.type()) {
    case T::boolean:
      return py::bool_(j.get<bool>());
    case T::number_integer:
      return py::int_(j.get<std::int64_t>());
    case T::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case T::number_float: {
      const double x = j.get<double>();
      // metrics.json holds null for a non-finite number (nlohmann::json writes it so).
      return std::isfinite(x) ? py::object(py::float_(x)) : py::object(py::none());
    }
    case T::string:
      return py::str(j.get_ref<const std::string&>());
    case T::array: {
      py::list out;
      for (const auto& e : j) out.append(toPython(e));
      return out;
    }
    case T::object: {
      py::dict out;
      for (auto it = j.begin(); it != j.end(); ++it) out[py::str(it.key())] = toPython(it.value());
      return out;
    }
    default:
      return py::none();
  }
}

namespace {

/// Calls `sink` with the native TOML value of a scalar Python object; false if it has none.
template <class Sink>
bool scalarToToml(py::handle value, Sink&& sink) {
  PyObject* o = value.ptr();
  if (PyBool_Check(o) || std::string_view(Py_TYPE(o)->tp_name) == "numpy.bool_") {
    const int truth = PyObject_IsTrue(o);
    if (truth < 0) throw py::error_already_set();
    sink(truth == 1);
    return true;
  }
  if (PyUnicode_Check(o)) {
    sink(py::cast<std::string>(value));
    return true;
  }
  if (PyFloat_Check(o)) {
    sink(PyFloat_AS_DOUBLE(o));
    return true;
  }
  if (PyLong_Check(o) || PyIndex_Check(o)) {
    py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(o));
    if (!index) throw py::error_already_set();
    int overflow = 0;
    const long long x = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
    if (overflow != 0) {
      sink(PyLong_AsDouble(index.ptr()));  // the range check then reports it
    } else {
      if (x == -1 && PyErr_Occurred()) throw py::error_already_set();
      sink(static_cast<std::int64_t>(x));
    }
    return true;
  }
  if (PyNumber_Check(o)) {
    const double x = PyFloat_AsDouble(o);
    if (x == -1.0 && PyErr_Occurred()) {
      PyErr_Clear();
      return false;
    }
    sink(x);
    return true;
  }
  return false;
}

}  // namespace

std::optional<toml::table> toToml(py::handle value) {
  toml::table out;
  PyObject* o = value.ptr();
  if (PyList_Check(o) || PyTuple_Check(o)) {
    toml::array items;
    for (py::handle item : value) {
      if (!scalarToToml(item, [&](auto x) { items.push_back(x); })) return std::nullopt;
    }
    out.insert("v", std::move(items));
    return out;
  }
  if (!scalarToToml(value, [&](auto x) { out.insert("v", x); })) return std::nullopt;
  return out;
}

py::array_t<double> toNumpy(std::vector<double>&& v) {
  auto* owned = new std::vector<double>(std::move(v));
  py::capsule owner(owned, [](void* p) { delete static_cast<std::vector<double>*>(p); });
  return py::array_t<double>({static_cast<py::ssize_t>(owned->size())}, {sizeof(double)},
                             owned->data(), owner);
}

namespace {

// ---- errors ------------------------------------------------------------------------------------

/// Raises maglev.ConfigError (or maglev.UnknownKeyError) with the ConfigError's parts.
void raiseConfigError(const std::string& what, const std::string& file, int line,
                      const std::string& key, const std::string& message) {
  py::module_ errors = py::module_::import("maglev._errors");
  const bool unknown = message.rfind("unknown key", 0) == 0;
  py::object cls = errors.attr(unknown ? "UnknownKeyError" : "ConfigError");
  py::object exc = cls(what, file, line, key, message);
  PyErr_SetObject(cls.ptr(), exc.ptr());
}

void translateErrors(std::exception_ptr p) {
  try {
    if (p) std::rethrow_exception(p);
  } catch (const ConfigError& e) {
    raiseConfigError(e.what(), e.file, e.line, e.key, e.message);
  } catch (const sim::ColumnError& e) {
    // "key 'output.columns': unknown column ..." -> a ConfigError on that key.
    raiseConfigError(e.what(), "", 0, "output.columns", e.detail);
  } catch (const io::IoError& e) {
    // An output that cannot be written (the file and errno's reason): OSError, as open() raises.
    PyErr_SetString(PyExc_OSError, e.what());
  }
}

// ---- scenarios ---------------------------------------------------------------------------------

/// Control-unit names of the scenario's plant, in unit order.
std::vector<std::string> unitNames(const Scenario& sc) {
  if (sc.sim.plant != "vehicle") return {"unit"};
  std::vector<std::string> names;
  for (int u = 0; u < plant::Vehicle::kUnits; ++u)
    names.push_back(plant::Vehicle::unitSuffix(u).substr(1));
  return names;
}

template <class Plant>
double feedforwardOf(const Scenario& sc) {
  // The static current does not depend on the track: a flat one (a long random track would
  // cost its synthesis, or the streamed profile's scaling pass, for nothing).
  const Scenario flat = withFlatTrack(sc);
  const magnet::LevitationForce force(flat.force);
  const track::Track trk(flat.track, -1.0, 1.0);
  const Plant plant(flat, force, trk);
  return plant.feedforwardCurrent();
}

/// PIDSAT's feedforward current for `sc` (0 when controller.pidsat.feedforward is false).
double feedforwardCurrent(const Scenario& sc) {
  if (!sc.controller.pidsat.feedforward) return 0.0;
  if (sc.controller.pidsat.feedforward_current > 0.0) return sc.controller.pidsat.feedforward_current;
  try {
    return sc.sim.plant == "vehicle" ? feedforwardOf<plant::Vehicle>(sc)
                                     : feedforwardOf<plant::SinglePoint>(sc);
  } catch (const std::domain_error& e) {
    throw py::value_error(std::string("the static load cannot be levitated at sim.target_gap: ") +
                          e.what());
  }
}

bool isKey(const std::string& key) {
  static const std::vector<std::string> keys = allKeys();
  return key == "fault" || std::find(keys.begin(), keys.end(), key) != keys.end();
}

/// sc["fault"] = [{"kind": ..., "unit": ..., "time": ...}, ...]: the [[fault]] list, each entry
/// checked as the CLI checks a file's [[fault]] tables.
void setFaults(Scenario& s, py::handle value) {
  if (!(PyList_Check(value.ptr()) || PyTuple_Check(value.ptr())))
    throw py::type_error("key 'fault': expected a list of dicts {kind, unit, time, value, duration}");
  toml::array list;
  for (py::handle item : value) {
    if (!PyDict_Check(item.ptr()))
      throw py::type_error("key 'fault': every entry must be a dict, got " +
                           std::string(Py_TYPE(item.ptr())->tp_name));
    toml::table entry;
    for (auto kv : py::reinterpret_borrow<py::dict>(item)) {
      const std::string name = py::cast<std::string>(py::str(kv.first));
      std::optional<toml::table> node = toToml(kv.second);
      if (!node) throw py::type_error("key 'fault': entry field '" + name + "' is not a number or str");
      entry.insert(name, *node->get("v"));
    }
    list.push_back(std::move(entry));
  }
  setValue(s, "fault", list, "", 0);
}

/// sc[key] = value: the CLI's type and range checks (ConfigError without a file part).
void setKey(Scenario& s, const std::string& key, py::handle value) {
  if (key == "fault") {
    setFaults(s, value);
    return;
  }
  const nlohmann::json current = getValue(s, key);  // raises for an unknown key
  if (PyDict_Check(value.ptr())) {
    setValue(s, key, toml::table{}, "", 0);  // "expected ..., got a table"
    return;
  }
  if (current.is_array() && PyUnicode_Check(value.ptr())) {
    // A string for a list-of-strings key is split at commas, as `--set` does.
    applyOverride(s, key + "=" + py::cast<std::string>(value));
    return;
  }
  std::optional<toml::table> node = toToml(value);
  if (!node) {
    throw py::type_error("key '" + key + "': cannot use a Python '" +
                         std::string(Py_TYPE(value.ptr())->tp_name) +
                         "' as a scenario value (give a number, bool, str or list of str)");
  }
  setValue(s, key, *node->get("v"), "", 0);
}

/// Sets every key of a (possibly nested) dict; dotted keys and nested tables both work.
void setFromDict(Scenario& s, const py::dict& d, const std::string& prefix) {
  for (auto item : d) {
    if (!PyUnicode_Check(item.first.ptr()))
      throw py::type_error("scenario keys must be str, got " +
                           std::string(Py_TYPE(item.first.ptr())->tp_name));
    const std::string name = py::cast<std::string>(item.first);
    const std::string key = prefix.empty() ? name : prefix + "." + name;
    if (PyDict_Check(item.second.ptr()) && !isKey(key)) {
      setFromDict(s, py::reinterpret_borrow<py::dict>(item.second), key);
    } else {
      setKey(s, key, item.second);
    }
  }
}

/// Every key with its value, flat (dotted keys, registry order).
py::dict flatDict(const Scenario& s) {
  py::dict out;
  const nlohmann::json tree = scenarioToJson(s);
  for (const std::string& key : allKeys()) {
    const nlohmann::json* node = &tree;
    std::size_t begin = 0;
    for (std::size_t dot = key.find('.');; dot = key.find('.', begin)) {
      node = &(*node)[key.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin)];
      if (dot == std::string::npos) break;
      begin = dot + 1;
    }
    out[py::str(key)] = toPython(*node);
  }
  out[py::str("fault")] = toPython(tree["fault"]);
  return out;
}

// ---- runs --------------------------------------------------------------------------------------

/// One Python update() call for unit `unit`, with the GIL taken for the call only.
double callPythonLaw(PyObject* update, const control::Measurement& m, const std::string& unit) {
  py::gil_scoped_acquire gil;
  py::object arg = py::cast(m);
  py::object result = py::reinterpret_steal<py::object>(PyObject_CallOneArg(update, arg.ptr()));
  if (!result) throw py::error_already_set();
  const double current = PyFloat_AsDouble(result.ptr());
  if (current == -1.0 && PyErr_Occurred()) {
    PyErr_Clear();
    throw py::type_error("controller of unit '" + unit +
                         "': update() must return a number (the coil current in A, or with "
                         "actuator.type = \"voltage\" the chopper voltage in V), got " +
                         std::string(Py_TYPE(result.ptr())->tp_name));
  }
  return current;
}

/// A run on this thread with the GIL released (Python laws take it per call, and a Ctrl-C then
/// raises KeyboardInterrupt inside their update()).
sim::RunResult runReleased(const Scenario& sc, const sim::RunOptions& opt) {
  py::gil_scoped_release nogil;
  return sim::runScenario(sc, opt);
}

/// A pure C++ run on a worker thread, stopped by a Ctrl-C (interruptible, convert.h).
sim::RunResult runInterruptible(const Scenario& sc, sim::RunOptions opt) {
  return interruptible<sim::RunResult>([&](const std::atomic<bool>* stop) {
    opt.stop = stop;
    return sim::runScenario(sc, opt);
  });
}

/// _core.run(scenario, laws, out_dir, keep_series): `laws` maps unit indices to callables
/// update(measurement) -> current. Returns {status, report, columns, series, wall_time}.
py::dict run(const Scenario& scenario, const py::dict& laws, const std::string& out_dir,
             bool keep_series) {
  const Scenario sc = scenario;  // the caller's object may change while the GIL is released
  validateScenario(sc, "");
  const std::vector<std::string> names = unitNames(sc);
  // Own references, taken and dropped with the GIL; the run uses the borrowed pointers.
  std::vector<py::object> keep;
  std::vector<PyObject*> law_of(names.size(), nullptr);
  for (auto item : laws) {
    const int u = py::cast<int>(item.first);
    if (u < 0 || u >= static_cast<int>(names.size()))
      throw py::index_error("unit index " + std::to_string(u) + " out of range (the plant has " +
                            std::to_string(names.size()) + " units)");
    if (!PyCallable_Check(item.second.ptr()))
      throw py::type_error("the controller of unit '" + names[u] + "' is not callable");
    keep.push_back(py::reinterpret_borrow<py::object>(item.second));
    law_of[u] = item.second.ptr();
  }

  sim::RunOptions opt;
  opt.out_dir = out_dir;
  opt.keep_series = keep_series;
  if (!keep.empty()) {
    opt.custom_controller = [&](int u) -> control::ControlLaw {
      PyObject* update = law_of[u];
      if (!update) return {};
      const std::string* unit = &names[u];
      return [update, unit](const control::Measurement& m) {
        return callPythonLaw(update, m, *unit);
      };
    };
  }
  sim::RunResult r = keep.empty() ? runInterruptible(sc, opt) : runReleased(sc, opt);
  py::dict out;
  out["status"] = sim::statusName(r.status);
  out["report"] = toPython(r.report);
  out["columns"] = py::cast(r.columns);
  if (keep_series) {
    py::dict series;
    for (std::size_t i = 0; i < r.columns.size(); ++i)
      series[py::str(r.columns[i])] = toNumpy(std::move(r.series[i]));
    out["series"] = series;
  } else {
    out["series"] = py::none();
  }
  out["wall_time"] = r.wall_time;
  return out;
}

}  // namespace

}  // namespace maglev::python

PYBIND11_MODULE(_core, m) {
  using namespace maglev;
  using namespace maglev::python;
  m.doc() = "C++ core of the maglev Python package (use `import maglev`; docs/python.md).";
  m.attr("__version__") = MAGLEV_VERSION;
  py::register_exception_translator(&translateErrors);

  py::class_<control::Measurement>(m, "Measurement",
                                   "What a controller sees at a control sample: t [s], gap [m], "
                                   "gap_rate [m/s] of its unit's sensor, accel [m/s^2] (its "
                                   "module's vertical acceleration at the unit, z down) and "
                                   "current [A] (its coil current), as the sensors measure them.")
      .def(py::init([](double t, double gap, double gap_rate, double accel, double current) {
             return control::Measurement{t, gap, gap_rate, accel, current};
           }),
           py::arg("t") = 0.0, py::arg("gap") = 0.0, py::arg("gap_rate") = 0.0,
           py::arg("accel") = 0.0, py::arg("current") = 0.0)
      .def_readwrite("t", &control::Measurement::t, "sample time [s]")
      .def_readwrite("gap", &control::Measurement::gap, "measured gap delta [m]")
      .def_readwrite("gap_rate", &control::Measurement::gap_rate, "measured gap rate [m/s]")
      .def_readwrite("accel", &control::Measurement::accel,
                     "measured module acceleration at the unit's point [m/s^2], z down")
      .def_readwrite("current", &control::Measurement::current, "measured coil current [A]")
      .def("__repr__", [](const control::Measurement& x) {
        return "Measurement(t=" + py::repr(py::float_(x.t)).cast<std::string>() +
               ", gap=" + py::repr(py::float_(x.gap)).cast<std::string>() +
               ", gap_rate=" + py::repr(py::float_(x.gap_rate)).cast<std::string>() +
               ", accel=" + py::repr(py::float_(x.accel)).cast<std::string>() +
               ", current=" + py::repr(py::float_(x.current)).cast<std::string>() + ")";
      });

  py::class_<Scenario>(m, "Scenario", R"doc(A simulation scenario: every key of `maglev keys`.

Scenario() holds the defaults; Scenario.load(path, set=[...]) reads a TOML file as
`maglev run PATH --set ...` does; Scenario.from_dict(d) takes nested or dotted keys.
sc["controller.pidsat.kp"] reads a key, sc["controller.pidsat.kp"] = 4000 sets it with the CLI's
type and range checks (maglev.ConfigError, maglev.UnknownKeyError); cross-field checks run in
validate() and before every run.)doc")
      .def(py::init<>(), "A scenario with every key at its default.")
      .def_static(
          "load",
          [](const std::string& path, const std::vector<std::string>& set) {
            return loadScenario(path, set);
          },
          py::arg("path"), py::arg("set") = std::vector<std::string>{},
          "Reads a TOML scenario file, applies the 'KEY=VALUE' overrides in order and validates, "
          "exactly as `maglev run PATH --set KEY=VALUE ...`.")
      .def_static(
          "from_toml",
          [](const std::string& text, const std::string& name, const std::vector<std::string>& set) {
            return parseScenario(text, name, set);
          },
          py::arg("text"), py::arg("name") = "<string>", py::arg("set") = std::vector<std::string>{},
          "As load(), from TOML text; `name` is the file name used in messages.")
      .def_static(
          "from_dict",
          [](const py::dict& d, bool validate) {
            Scenario s;
            setFromDict(s, d, "");
            if (validate) validateScenario(s, "");
            return s;
          },
          py::arg("values"), py::arg("validate") = true,
          "Defaults overridden by `values` (nested dicts like the TOML tables, or dotted keys), "
          "then validated.")
      .def("__getitem__",
           [](const Scenario& s, const std::string& key) { return toPython(getValue(s, key)); })
      .def("__setitem__", &setKey)
      .def(
          "get",
          [](const Scenario& s, const std::string& key, py::object dflt) -> py::object {
            if (!isKey(key)) return dflt;
            return toPython(getValue(s, key));
          },
          py::arg("key"), py::arg("default") = py::none(), "sc[key], or `default` for an unknown key.")
      .def(
          "set", [](Scenario& s, const std::string& kv) { applyOverride(s, kv); },
          py::arg("key_eq_value"),
          "Applies one 'KEY=VALUE' override exactly as the CLI's --set (same parsing, messages).")
      .def(
          "update", [](Scenario& s, const py::dict& d) { setFromDict(s, d, ""); },
          py::arg("values"), "Sets every key of a (nested or dotted) dict; not validated.")
      .def(
          "validate", [](const Scenario& s) { validateScenario(s, ""); },
          "Cross-field checks (timing, gaps, run size, wavelengths); raises maglev.ConfigError.")
      .def("__contains__", [](const Scenario&, const std::string& key) { return isKey(key); })
      .def("__len__", [](const Scenario&) { return allKeys().size(); })
      .def("__iter__", [](const Scenario&) { return py::iter(py::cast(allKeys())); })
      .def(
          "keys", [](const Scenario&) { return allKeys(); }, "Every dotted key, in registry order.")
      .def(
          "to_dict",
          [](const Scenario& s, bool flat) -> py::object {
            if (flat) return flatDict(s);
            return toPython(scenarioToJson(s));
          },
          py::arg("flat") = false,
          "Every key and value: nested dicts (as metrics.json's `scenario`), or flat dotted keys.")
      .def("to_toml", &scenarioToToml, "A complete TOML file of the scenario (read back exactly).")
      .def(
          "save",
          [](const Scenario& s, const std::string& path) { io::writeFileAtomic(path, scenarioToToml(s)); },
          py::arg("path"),
          "Writes to_toml() to `path` (a temporary file beside it, renamed when complete; OSError "
          "naming the file and the reason if it cannot be written).")
      .def("copy", [](const Scenario& s) { return s; })
      .def("__copy__", [](const Scenario& s) { return s; })
      .def("__deepcopy__", [](const Scenario& s, py::dict) { return s; }, py::arg("memo"))
      .def("__eq__",
           [](const Scenario& a, const Scenario& b) { return scenarioToJson(a) == scenarioToJson(b); })
      .def("__repr__",
           [](const Scenario& s) {
             return "<maglev.Scenario '" + s.name + "': " + s.sim.plant + ", " + s.controller.type +
                    ", " + s.track.irregularity.type + " track, " +
                    py::repr(py::float_(s.sim.duration)).cast<std::string>() + " s>";
           })
      .def(py::pickle([](const Scenario& s) { return scenarioToToml(s); },
                      [](const std::string& text) -> Scenario {
                        const std::string name = "<pickle>";
                        return scenarioFromToml(toml::parse(std::string_view(text), name), name);
                      }))
      .def_property_readonly("units", &unitNames,
                             "Control-unit names, in unit order: ['unit'] for the single point, "
                             "'1L_front', '1L_rear', ..., '5R_rear' for the vehicle.")
      .def("feedforward_current", &feedforwardCurrent,
           "PIDSAT's feedforward current I_ff [A]: the static-equilibrium current at the target "
           "gap (0 when controller.pidsat.feedforward is false).")
      .def("beta1", &sim::resolvedBeta1,
           "RobustPI's filter gain beta1 [1/s]: controller.robustpi.beta1, or the design rule's "
           "when it is 0 (docs/model.md).")
      .def("columns", &sim::resolveColumns, "The columns a run records (output.columns resolved).")
      .def("available_columns", &sim::availableColumns, "Every column a run can record.");

  m.def("keys", &allKeys, "Every scenario key, in registry order (`maglev keys`).");
  m.def("keys_markdown", &keysMarkdown, "The key table of docs/formats.md (Markdown).");
  m.def("run", &run, py::arg("scenario"), py::arg("laws"), py::arg("out_dir"),
        py::arg("keep_series"), "Low-level run; use maglev.run().");
  bindModels(m);
}
