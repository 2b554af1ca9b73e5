"""Scenarios from Python: the CLI's reader, overrides, validation and messages (issue 7)."""

import copy
import pickle

import pytest

import maglev
from conftest import SCENARIOS

SP_PID = SCENARIOS / "single_point_pid_sine.toml"


def test_import_and_version():
    assert maglev.__version__
    assert "controller.pidsat.kp" in maglev.keys()


def test_defaults_and_item_access():
    sc = maglev.Scenario()
    assert sc["controller.pidsat.kp"] == 6000.0
    assert sc["sim.plant"] == "single_point"
    assert sc["output.columns"] == ["default"]
    sc["controller.pidsat.kp"] = 4000
    assert sc["controller.pidsat.kp"] == 4000.0
    sc["controller.type"] = "robustpi"
    sc["controller.pidsat.feedforward"] = False
    sc["track.irregularity.seed"] = 7
    sc["output.columns"] = ["gap", "current"]
    assert sc["output.columns"] == ["gap", "current"]
    sc["output.columns"] = "gap, accel"  # a str is split at commas, as --set does
    assert sc["output.columns"] == ["gap", "accel"]
    assert "sim.dt" in sc and "sim.nope" not in sc
    assert len(sc) == len(maglev.keys()) == len(list(sc))


def test_numpy_values_are_accepted():
    np = pytest.importorskip("numpy")
    sc = maglev.Scenario()
    sc["controller.pidsat.kp"] = np.float64(4500.0)
    sc["track.irregularity.seed"] = np.int64(3)
    sc["controller.pidsat.feedforward"] = np.bool_(False)
    assert (sc["controller.pidsat.kp"], sc["track.irregularity.seed"]) == (4500.0, 3)
    assert sc["controller.pidsat.feedforward"] is False


def test_load_equals_cli_overrides():
    sc = maglev.load(SP_PID, set=["controller.pidsat.kp=4000", "sim.duration=3"])
    assert sc["controller.pidsat.kp"] == 4000.0 and sc["sim.duration"] == 3.0
    assert sc.to_dict()["name"] == "single_point_pid_sine"


def test_from_dict_nested_and_dotted():
    sc = maglev.Scenario.from_dict(
        {"sim": {"plant": "vehicle", "duration": 3.0}, "controller.type": "robustpi"}
    )
    assert sc["sim.plant"] == "vehicle" and sc["controller.type"] == "robustpi"
    assert sc.units[0] == "1L_front" and sc.units[-1] == "5R_rear" and len(sc.units) == 20
    flat = sc.to_dict(flat=True)
    assert flat["sim.duration"] == 3.0
    assert maglev.Scenario.from_dict(flat) == sc
    assert maglev.Scenario.from_dict(sc.to_dict()) == sc


def test_copy_pickle_toml_roundtrip(tmp_path):
    sc = maglev.load(SP_PID)
    sc["controller.pidsat.kd"] = 55.5
    for other in (sc.copy(), copy.copy(sc), copy.deepcopy(sc), pickle.loads(pickle.dumps(sc))):
        assert other == sc
    c = sc.copy()
    c["controller.pidsat.kd"] = 1.0
    assert sc["controller.pidsat.kd"] == 55.5
    path = tmp_path / "s.toml"
    sc.save(str(path))
    assert maglev.load(path) == sc
    assert maglev.Scenario.from_toml(sc.to_toml()) == sc


def test_unknown_key_suggests():
    sc = maglev.Scenario()
    with pytest.raises(maglev.UnknownKeyError) as e:
        sc["controller.pidsat.kpp"] = 1
    assert str(e.value) == "unknown key 'controller.pidsat.kpp'; did you mean 'controller.pidsat.kp'?"
    assert isinstance(e.value, KeyError) and isinstance(e.value, ValueError)
    assert e.value.key == "controller.pidsat.kpp"
    with pytest.raises(KeyError, match="did you mean 'controller.pidsat.kp'"):
        sc["controller.pidsat.kpp"]
    with pytest.raises(maglev.UnknownKeyError, match="controller.pidsat.kp"):
        sc["kp"] = 4000  # a key in the wrong table: the keys with that last part are suggested
    assert sc.get("nope", 5) == 5


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("controller.pidsat.kp", -1, "key 'controller.pidsat.kp': value -1 is out of range [0, 1e+06] A/m"),
        ("controller.pidsat.kp", "fast", "key 'controller.pidsat.kp': expected a number (A/m), got string \"fast\""),
        ("controller.type", "pid", "key 'controller.type': value 'pid' is not one of 'pidsat', 'robustpi'"),
        ("controller.pidsat.feedforward", 1, "key 'controller.pidsat.feedforward': expected true or false, got integer 1"),
        ("sim.dt", {"a": 1}, "key 'sim.dt': expected a number (s), got a table"),
    ],
)
def test_bad_values_raise_config_error(key, value, message):
    sc = maglev.Scenario()
    with pytest.raises(maglev.ConfigError) as e:
        sc[key] = value
    assert str(e.value).startswith(message), str(e.value)
    assert e.value.key == key and not isinstance(e.value, KeyError)


def test_unconvertible_value_is_type_error():
    with pytest.raises(TypeError, match="cannot use a Python 'object'"):
        maglev.Scenario()["sim.dt"] = object()


def test_messages_equal_the_cli(cli, tmp_path):
    """The same bad --set gives the same text in the CLI's stderr and in the Python exception."""
    cases = [
        "controller.pidsat.kp=-1",
        "controller.type=pidsatt",
        "controller.pidsat.kpp=3",
        "sim.dt=0.001",  # cross-field: dt > control_period
    ]
    for kv in cases:
        proc = cli("run", SP_PID, "--out", tmp_path / "o", "--set", kv, check=False)
        assert proc.returncode == 2, proc.stderr
        with pytest.raises(maglev.ConfigError) as e:
            maglev.load(SP_PID, set=[kv])
        assert proc.stderr.strip() == f"maglev run: {e.value}", (proc.stderr, str(e.value))
        # Set from Python: the same message without the "--set: " location.
        sc = maglev.load(SP_PID)
        with pytest.raises(maglev.ConfigError) as e2:
            sc.set(kv)
            sc.validate()
        assert (e2.value.key, e2.value.message) == (e.value.key, e.value.message)
        assert e.value.message in proc.stderr


def test_cross_field_validation_on_run():
    sc = maglev.Scenario()
    sc["sim.dt"] = 0.001  # > control_period: fine until validated
    with pytest.raises(maglev.ConfigError, match="sim.dt = 0.001 s must not exceed sim.control_period"):
        sc.validate()
    with pytest.raises(maglev.ConfigError, match="must not exceed"):
        maglev.run(sc)
    with pytest.raises(maglev.ConfigError, match="must not exceed"):
        maglev.Scenario.from_dict({"sim.dt": 0.001})


def test_bad_column_is_config_error():
    sc = maglev.Scenario()
    sc["output.columns"] = ["gapp"]
    with pytest.raises(maglev.ConfigError) as e:
        maglev.run(sc)
    assert e.value.key == "output.columns" and "did you mean 'gap'" in str(e.value)


def test_missing_file():
    with pytest.raises(maglev.ConfigError, match="nope.toml: cannot open scenario file"):
        maglev.load("nope.toml")


def test_helpers():
    sc = maglev.load(SP_PID)
    assert sc.units == ["unit"]
    assert abs(sc.feedforward_current() - 28.380) < 1e-3
    assert sc.columns()[0] == "t" and "gap" in sc.columns()
    assert "force_coil1" in sc.available_columns()
    sc["controller.pidsat.feedforward"] = False
    assert sc.feedforward_current() == 0.0
