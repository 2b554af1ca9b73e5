"""The GIL is released during C++ runs, and nothing leaks across many runs (issue 7)."""

import os
import resource
import threading
import time

import pytest

import maglev
from conftest import SCENARIOS
from reference_controllers import PyPidSat


class Counter(threading.Thread):
    """Counts in pure Python; `ticks(t0, t1)` is how many counts fell in [t0, t1]."""

    def __init__(self):
        super().__init__(daemon=True)
        self.stamps = []
        self.stop = False

    def run(self):
        n = 0
        while not self.stop:
            n += 1
            if n % 1000 == 0:
                self.stamps.append(time.perf_counter())

    def ticks(self, t0, t1):
        return 1000 * sum(1 for s in self.stamps if t0 <= s <= t1)


def long_enough_scenario(min_wall=0.4):
    """A vehicle scenario whose run takes at least `min_wall` s of wall time on this machine.

    The duration doubles from 1 s until one run is that long, so the test tells "released" from
    "held" whatever the machine's speed (a fixed duration was too short on an idle machine).
    """
    duration = 1.0
    while True:
        sc = maglev.load(SCENARIOS / "paper/straight_sine_pidsat.toml",
                         set=[f"sim.duration={duration:g}", "sim.metrics_from=0.5"])
        t0 = time.perf_counter()
        maglev.run(sc, series=False)
        if time.perf_counter() - t0 >= min_wall / 2 or duration >= 256:
            return maglev.load(SCENARIOS / "paper/straight_sine_pidsat.toml",
                               set=[f"sim.duration={2 * duration:g}", "sim.metrics_from=0.5"])
        duration *= 2


def test_gil_released_during_long_run():
    sc = long_enough_scenario()
    counter = Counter()
    counter.start()
    time.sleep(0.2)  # the counter's own rate, alone
    t0 = time.perf_counter()
    time.sleep(0.3)
    alone = counter.ticks(t0, time.perf_counter()) / (time.perf_counter() - t0)
    t1 = time.perf_counter()
    r = maglev.run(sc, series=False)
    t2 = time.perf_counter()
    counter.stop = True
    counter.join()
    during = counter.ticks(t1, t2) / (t2 - t1)
    assert r.status == "ok" and t2 - t1 > 0.2, "the run should be long enough to tell"
    # With the GIL held the counter would stand still (0); released, it keeps most of its rate
    # (less on a loaded machine: the bound only needs to tell the two apart).
    assert during > 0.1 * alone, (during, alone, t2 - t1)


def test_runs_in_threads_are_independent():
    """Runs in several Python threads at once (GIL released) give the sequential results."""
    from concurrent.futures import ThreadPoolExecutor

    paths = [SCENARIOS / "single_point_pid_sine.toml", SCENARIOS / "single_point_robustpi_sine.toml"] * 2
    sequential = [maglev.run(p, series=False).metrics for p in paths]
    with ThreadPoolExecutor(max_workers=4) as pool:
        parallel = [r.metrics for r in pool.map(lambda p: maglev.run(p, series=False), paths)]
    assert parallel == sequential


def maxrss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB


@pytest.mark.skipif("libasan" in os.environ.get("LD_PRELOAD", ""),
                    reason="under AddressSanitizer freed memory stays in its quarantine")
def test_memory_stable_over_200_runs():
    sc = maglev.load(SCENARIOS / "single_point_pid_sine.toml",
                     set=["sim.duration=1.2", "sim.metrics_from=0.2", "output.columns=all"])
    sc_py = maglev.load(SCENARIOS / "single_point_pid_sine.toml",
                        set=["sim.duration=0.3", "sim.metrics_from=0.1"])

    def one(i):
        if i % 2 == 0:
            r = maglev.run(sc)  # 1201 rows x 14 columns kept: ~135 kB of arrays per run
            assert len(r["t"]) == 1201
        else:
            r = maglev.run(sc_py, controllers=PyPidSat(sc_py))
        return r.status

    for i in range(20):  # warm-up: caches, allocator pools
        one(i)
    before = maxrss_mb()
    for i in range(200):
        assert one(i) == "ok"
    growth = maxrss_mb() - before
    # A leak of the arrays alone would be 100 x 135 kB = 13 MB.
    assert growth < 5.0, f"max RSS grew by {growth:.1f} MB over 200 runs"


def test_python_controller_lets_other_threads_run():
    """A Python controller takes the GIL per update() only: another thread still runs."""
    sc = maglev.load(SCENARIOS / "single_point_pid_sine.toml", set=["sim.duration=2.2"])
    counter = Counter()
    counter.start()
    t1 = time.perf_counter()
    r = maglev.run(sc, controllers=PyPidSat(sc), series=False)
    t2 = time.perf_counter()
    counter.stop = True
    counter.join()
    assert r.status == "ok"
    assert counter.ticks(t1, t2) > 0


class Stop(Exception):
    pass


@pytest.mark.parametrize("python_controller", [False, True], ids=["cpp", "python_controller"])
def test_a_signal_stops_a_long_run(python_controller):
    """Ctrl-C (here: SIGINT with a handler that raises Stop) ends a long run promptly."""
    import signal

    sc = maglev.load(SCENARIOS / "paper/straight_sine_pidsat.toml", set=["sim.duration=60"])
    controllers = {0: PyPidSat(sc)} if python_controller else None

    def handler(signum, frame):
        raise Stop()

    old = signal.signal(signal.SIGINT, handler)
    try:
        with pytest.raises(Stop):
            timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
            timer.start()
            t0 = time.perf_counter()
            maglev.run(sc, controllers=controllers, series=False)  # ~10 s of wall time if not stopped
        assert time.perf_counter() - t0 < 2.0
    finally:
        timer.join()
        signal.signal(signal.SIGINT, old)
    assert maglev.run(SCENARIOS / "single_point_pid_sine.toml", series=False).status == "ok"
