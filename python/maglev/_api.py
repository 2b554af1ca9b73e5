"""The Python-level API of maglev: run(), Result, and the model functions by force-law name."""

import difflib
import inspect
import os
from collections.abc import Mapping

from . import _core
from ._errors import UnknownUnitError

__all__ = [
    "load",
    "run",
    "Result",
    "force_law",
    "xi",
    "force",
    "peak_current",
    "equilibrium_current",
]


def load(path, set=()):
    """Reads a TOML scenario file exactly as ``maglev run PATH --set KEY=VALUE ...`` does.

    ``set`` is a sequence of ``"KEY=VALUE"`` overrides applied in order (the CLI's parsing and
    messages); the result is validated. Raises ConfigError / UnknownKeyError.
    """
    return _core.Scenario.load(os.fspath(path), list(set))


def _as_scenario(scenario, overrides):
    """A Scenario from a Scenario (copied when overrides are given), a path or a dict."""
    if isinstance(scenario, _core.Scenario):
        if not overrides:
            return scenario
        sc = scenario.copy()
        for kv in overrides:
            sc.set(kv)
        return sc
    if isinstance(scenario, (str, os.PathLike)):
        return load(scenario, overrides)
    if isinstance(scenario, Mapping):
        sc = _core.Scenario.from_dict(dict(scenario), validate=False)
        for kv in overrides:
            sc.set(kv)
        return sc
    raise TypeError(
        "scenario must be a maglev.Scenario, a path to a TOML file or a dict, got "
        + type(scenario).__name__
    )


def _unit_index(key, units):
    """The index of unit `key` (an int index or a unit name) in `units`."""
    if isinstance(key, bool) or not isinstance(key, (int, str)):
        raise TypeError(
            f"controller keys are unit indices or names, got {type(key).__name__} {key!r}"
        )
    if isinstance(key, int):
        if 0 <= key < len(units):
            return key
        raise UnknownUnitError(
            f"unit index {key} out of range: the plant has {len(units)} unit(s), 0..{len(units) - 1}"
        )
    if key in units:
        return units.index(key)
    close = difflib.get_close_matches(key, units, n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    shown = ", ".join(units) if len(units) <= 4 else f"{units[0]}, {units[1]}, ..., {units[-1]}"
    raise UnknownUnitError(f"unknown unit '{key}'{hint} (units: {shown})")


def _class_given(what, cls):
    """The TypeError for a controller class given where an instance is expected."""
    return TypeError(
        f"{what} is the class {cls.__name__}, not an instance of it: pass {cls.__name__}(...) "
        "(a controller object with update(measurement) -> current), a plain function "
        "m -> current, or a factory f(index, name) -> controller"
    )


def _positional_arity(func):
    """(required, accepted) positional parameters of `func`; accepted is None for *args, and
    the result is None when the signature cannot be read (some builtins)."""
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return None
    required = accepted = 0
    for p in sig.parameters.values():
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD):
            accepted += 1
            required += p.default is p.empty
        elif p.kind == p.VAR_POSITIONAL:
            return required, None
    return required, accepted


def _resolve_controllers(sc, controllers):
    """{unit index: update callable} from the forms run() accepts; calls every reset()."""
    if controllers is None:
        return {}
    units = sc.units
    if isinstance(controllers, type):
        raise _class_given("controllers", controllers)
    arity = None
    if callable(controllers) and not isinstance(controllers, Mapping) and not callable(
        getattr(controllers, "update", None)
    ):
        arity = _positional_arity(controllers)
    if arity is not None and arity[1] is not None and arity[0] <= 1 <= arity[1]:
        # A plain function m -> current: the law of the single point's one unit.
        if len(units) != 1:
            raise TypeError(
                f"one plain function m -> current for a plant with {len(units)} units: pass a dict "
                "{unit index or name: controller} or a factory f(index, name) -> controller"
            )
        items = [(0, controllers)]
    elif isinstance(controllers, Mapping):
        items = list(controllers.items())
    elif callable(getattr(controllers, "update", None)):
        if len(units) != 1:
            raise TypeError(
                f"one controller object for a plant with {len(units)} units: pass a dict "
                "{unit index or name: controller} or a factory f(index, name) -> controller"
            )
        items = [(0, controllers)]
    elif callable(controllers):
        if arity is not None and arity[0] > 2:
            raise TypeError(
                "controllers: a function is either a law m -> current (one argument) or a factory "
                f"f(index, name) -> controller (two arguments); this one requires {arity[0]}"
            )
        items = [(i, controllers(i, name)) for i, name in enumerate(units)]
    else:
        raise TypeError(
            "controllers must be a dict {unit: controller}, a factory f(index, name) -> "
            "controller, or (single point) one controller object, got " + type(controllers).__name__
        )
    laws, owner = {}, {}
    for key, ctrl in items:
        if ctrl is None:
            continue
        u = _unit_index(key, units)
        if u in laws:
            raise ValueError(f"unit '{units[u]}' is given more than one controller")
        if isinstance(ctrl, type):
            raise _class_given(f"the controller of unit '{units[u]}'", ctrl)
        update = getattr(ctrl, "update", None)
        if update is None and callable(ctrl):
            arity = _positional_arity(ctrl)
            if arity is not None and not (arity[0] <= 1 and (arity[1] is None or arity[1] >= 1)):
                raise TypeError(
                    f"the controller of unit '{units[u]}' is a function of {arity[0]} required "
                    "arguments: a plain-function controller takes one, the measurement "
                    "(m -> current)"
                )
            laws[u] = ctrl  # a plain function m -> current, no state, no reset
            continue
        if not callable(update):
            raise TypeError(
                f"the controller of unit '{units[u]}' has no update(measurement) method "
                f"(got {type(ctrl).__name__})"
            )
        if id(ctrl) in owner:
            raise ValueError(
                f"the same controller object is given for units '{units[owner[id(ctrl)]]}' and "
                f"'{units[u]}': controllers keep state, give each unit its own instance"
            )
        owner[id(ctrl)] = u
        reset = getattr(ctrl, "reset", None)
        if callable(reset):
            reset()
        laws[u] = update
    return laws


class Result:
    """The outcome of one run.

    Attributes:
        status: "ok" | "diverged" | "interrupted".
        failure: True if the run did not end "ok" or had a contact inside the metrics window.
        metrics: the ``metrics`` object of metrics.json (a dict; docs/formats.md 3).
        events: the ``events`` object of metrics.json (counts and episodes).
        report: the whole metrics.json content (status, failure, metrics, events, scenario, run).
        columns: the recorded column names, ``t`` first.
        series: {column: 1-D float64 NumPy array}, the time series rows (None with series=False).
        wall_time: wall-clock time of the run [s].
    ``result["gap"]`` is ``result.series["gap"]``.
    """

    __slots__ = ("status", "failure", "metrics", "events", "report", "columns", "series", "wall_time")

    def __init__(self, raw):
        self.report = raw["report"]
        self.status = raw["status"]
        self.failure = self.report["failure"]
        self.metrics = self.report["metrics"]
        self.events = self.report["events"]
        self.columns = raw["columns"]
        self.series = raw["series"]
        self.wall_time = raw["wall_time"]

    def __getitem__(self, column):
        if self.series is None:
            raise KeyError("no time series kept (run with series=True)")
        try:
            return self.series[column]
        except KeyError:
            close = difflib.get_close_matches(column, self.columns, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise KeyError(f"no column '{column}' in this run{hint}") from None

    def __repr__(self):
        m = self.metrics
        w = m.get("W")
        w_text = "None" if w is None else f"{w:.3f}"
        return (
            f"<maglev.Result {self.status}{' (failure)' if self.failure else ''}: "
            f"max|e| front {m['max_e_front_mm']:.4f} mm, e_RMS front {m['e_rms_front_mm']:.4f} mm, "
            f"W {w_text}, {len(self.columns)} columns, {self.wall_time:.3f} s wall>"
        )


def run(scenario, controllers=None, *, out_dir=None, series=True, set=()):
    """Runs a scenario and returns a Result.

    Args:
        scenario: a maglev.Scenario, a path to a TOML scenario file, or a dict of keys.
        controllers: user controllers replacing the scenario's controller on some units:
            a dict {unit index or unit name: controller}, a factory f(index, name) returning a
            controller or None (called once per unit), or, for the single point, one controller
            or one plain function m -> current (a function of one argument is such a law, one of
            two a factory). A class instead of an instance raises TypeError saying so.
            A controller is an object with update(measurement) -> current [A] and optionally
            reset() (called once before the run); a plain function m -> current also works.
            ``measurement`` has t [s], gap [m], gap_rate [m/s], accel [m/s^2] and current [A]
            (docs/python.md); the returned current is clamped to [0, controller.current_max]
            like the built-in controllers' output. With ``actuator.type = "voltage"`` the
            controller returns the chopper voltage [V] instead (clamped to [-U_dc, U_dc]).
        out_dir: if given, timeseries.csv and metrics.json are written there (as `maglev run
            --out`); by default no file is written.
        series: keep the time series in memory (Result.series).
        set: "KEY=VALUE" overrides applied first (on a copy), as the CLI's --set.

    The GIL is released for the whole run; a Python controller takes it back for each update()
    call (docs/python.md: about a microsecond per call). Raises ConfigError for a bad scenario,
    UnknownUnitError for a unit the plant does not have, and whatever a controller raises.
    """
    sc = _as_scenario(scenario, list(set))
    laws = _resolve_controllers(sc, controllers)
    raw = _core.run(sc, laws, "" if out_dir is None else os.fspath(out_dir), bool(series))
    return Result(raw)


_FORCE_LAWS = {}


def force_law(model="saturation+eddy"):
    """The default-parameter ForceLaw of `model` (cached): classic | saturation | saturation+eddy."""
    law = _FORCE_LAWS.get(model)
    if law is None:
        law = _FORCE_LAWS[model] = _core.ForceLaw(model=model)
    return law


def xi(gap, current, model="saturation+eddy"):
    """Saturation factor xi(delta, I) of eq. (4); gap [m], current [A], arrays broadcast."""
    return force_law(model).xi(gap, current)


def force(gap, current, phi=1.0, model="saturation+eddy"):
    """Force [N] of one coil, eq. (6), with the monotone envelope; arrays broadcast."""
    return force_law(model).force(gap, current, phi)


def peak_current(gap, model="saturation+eddy"):
    """I_peak(delta) [A]: the current that maximises xi I^2 at `gap` (inf for classic)."""
    return force_law(model).peak_current(gap)


def equilibrium_current(gap, load, phi=1.0, model="saturation+eddy"):
    """Current [A] carrying `load` [N] per coil at `gap` (NaN where it cannot be carried)."""
    return force_law(model).equilibrium_current(gap, load, phi)
