"""maglev: levitation control of EMS maglev vehicles, from Python.

Bindings of the C++ simulator (docs/python.md). In short::

    import maglev
    sc = maglev.load("scenarios/single_point_pid_sine.toml")
    sc["controller.pidsat.kp"] = 4000          # the CLI's checks; maglev.ConfigError if bad
    r = maglev.run(sc)                         # the GIL is released during the run
    r.metrics["e_rms_front_mm"], r["gap"]      # metrics.json as a dict, columns as NumPy arrays

    class PD:                                  # a controller of your own, on any unit
        def reset(self): pass
        def update(self, m): return 28.38 + 6000 * (m.gap - 0.010) + 60 * m.gap_rate
    maglev.run(sc, controllers={"unit": PD()})

Scenarios: Scenario, load, keys. Runs: run, Result, Measurement. Models over NumPy arrays:
ForceLaw, force_law, xi, force, peak_current, equilibrium_current, eddy_factor_lead,
sperling_index, sperling_weight, sperling_rating, amplitude_spectrum, comfort, weighting,
weighted, random_profile,
german_low_psd, natural_rms, rail_profile, SampledProfile. Errors: ConfigError (ValueError),
UnknownKeyError (also KeyError), UnknownUnitError (KeyError).
"""

from . import _core
from ._api import (
    Result,
    equilibrium_current,
    force,
    force_law,
    load,
    peak_current,
    run,
    xi,
)
from ._core import (
    ForceLaw,
    Measurement,
    SampledProfile,
    Scenario,
    amplitude_spectrum,
    comfort,
    eddy_factor_lead,
    german_low_psd,
    keys,
    natural_rms,
    rail_profile,
    random_profile,
    sperling_index,
    sperling_rating,
    sperling_weight,
    weighted,
    weighting,
)
from ._errors import ConfigError, UnknownKeyError, UnknownUnitError

__version__ = _core.__version__

__all__ = [
    "ConfigError",
    "ForceLaw",
    "Measurement",
    "Result",
    "SampledProfile",
    "Scenario",
    "UnknownKeyError",
    "UnknownUnitError",
    "amplitude_spectrum",
    "comfort",
    "eddy_factor_lead",
    "equilibrium_current",
    "force",
    "force_law",
    "german_low_psd",
    "keys",
    "load",
    "natural_rms",
    "peak_current",
    "rail_profile",
    "random_profile",
    "run",
    "sperling_index",
    "sperling_rating",
    "sperling_weight",
    "weighted",
    "weighting",
    "xi",
]
