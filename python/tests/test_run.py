"""cotrans.run: the flight `cotrans run` flies, its files, and its log as numpy columns."""
import filecmp
import json
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import cotrans
from conftest import run_cli


def short_paper(duration=1.0):
    d = cotrans.Scenario.builtin("paper").to_dict()
    d["duration"] = duration
    return cotrans.Scenario.from_dict(d, name="paper-short")


def without_wall_time(tree):
    if isinstance(tree, dict):
        return {k: without_wall_time(v) for k, v in tree.items()
                if k not in ("wall_time", "real_time_factor")}
    if isinstance(tree, list):
        return [without_wall_time(v) for v in tree]
    return tree


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    d = tmp_path_factory.mktemp("flown")
    (d / "paper-short.yaml").write_text(short_paper().to_yaml())
    sc = cotrans.Scenario.load(d / "paper-short.yaml")
    return sc, cotrans.run(sc), d


def test_given_a_scenario_when_run_and_written_then_the_files_are_the_clis(cli, flown):
    sc, r, d = flown
    assert run_cli(cli, "run", d / "paper-short.yaml", "--out", d / "cli", "--quiet",
                   "--no-figures").returncode == 0
    notes = r.write(d / "py", figures=False)
    assert filecmp.cmp(d / "cli" / "trajectory.csv", d / "py" / "trajectory.csv", shallow=False)
    cli_summary = json.loads((d / "cli" / "summary.json").read_text())
    py_summary = json.loads((d / "py" / "summary.json").read_text())
    assert without_wall_time(py_summary) == without_wall_time(cli_summary)
    assert without_wall_time(r.summary) == without_wall_time(cli_summary)
    assert sorted(p.name for p in (d / "py").iterdir()) == sorted(p.name for p in (d / "cli").iterdir())
    assert isinstance(notes, list)
    with pytest.raises(OSError, match="exists"):
        r.write(d / "py")
    r.write(d / "py", force=True, figures=False)


def test_given_a_run_then_its_columns_view_the_log_without_a_copy(flown):
    sc, r, _ = flown
    t = r.trajectory["t"]
    assert t.dtype == np.float64 and not t.flags.owndata and not t.flags.writeable
    assert np.shares_memory(t, r._raw.column(0))  # the same C++ buffer each time
    assert t[0] == 0.0 and t[-1] == pytest.approx(1.0)
    assert len(t) == 101 and r.columns[0] == "t"
    assert set(r.trajectory) == set(r.columns)
    with pytest.raises(ValueError):
        t[0] = 1.0
    x = r._raw.column(1)
    del r, t
    assert x.base is not None and np.isfinite(x).all()  # the array keeps the log alive


def test_given_a_run_when_converted_to_pandas_then_columns_and_values_match(flown):
    _, r, _ = flown
    df = r.to_pandas()
    assert list(df.columns) == r.columns and len(df) == len(r.trajectory["t"])
    assert np.array_equal(df["xL"].to_numpy(), r.trajectory["xL"])


def test_given_summary_only_when_run_then_the_summary_is_the_same_and_no_log(flown, tmp_path):
    sc, full, _ = flown
    r = cotrans.run(sc, summary_only=True)
    assert r.trajectory == {} and r.columns == []
    assert without_wall_time(r.summary) == without_wall_time(full.summary)
    r.write(tmp_path / "s")
    assert [p.name for p in (tmp_path / "s").iterdir()] == ["summary.json"]


def test_given_a_flight_when_it_runs_then_other_python_threads_run_too():
    sc = short_paper(3.0)
    done = threading.Event()
    ticks = 0

    def fly():
        cotrans.run(sc, summary_only=True)
        done.set()

    th = threading.Thread(target=fly)
    start = time.perf_counter()
    th.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    th.join()
    elapsed = time.perf_counter() - start
    # With the GIL held the main loop would tick only at the thread's start and end.
    assert elapsed > 0.05 and ticks >= 10


def test_given_a_start_outside_a_constraint_when_run_then_it_is_refused_before_flying():
    d = cotrans.Scenario.builtin("paper").to_dict()
    d["constraints"]["payload"]["start"] = 0.01  # the start is ~0.4 m off its reference
    d["constraints"]["payload"]["end"] = 0.005
    sc = cotrans.Scenario.from_dict(d)
    with pytest.raises(cotrans.ScenarioError, match="refusing to start"):
        cotrans.run(sc)


def test_given_a_path_when_run_then_it_is_loaded(short_scenario):
    r = cotrans.run(short_scenario, summary_only=True)
    assert r.summary["scenario_name"] == "test-short"


WRITE_AFTER_FLIGHT = """
import sys, cotrans
r = cotrans.run(cotrans.Scenario.builtin("paper"))
r.write(sys.argv[1], figures=False)
"""


def test_given_a_write_when_the_process_is_stopped_by_sigterm_then_no_temporary_folder_is_left(
        tmp_path):
    # GIVEN a Python process that flies Section V and writes its folder (~1 s of writing)
    proc = subprocess.Popen([sys.executable, "-c", WRITE_AFTER_FLIGHT, str(tmp_path / "o")],
                            env=os.environ.copy(), stderr=subprocess.DEVNULL)
    # WHEN SIGTERM reaches it while the temporary folder .o.tmp-PID exists
    deadline = time.monotonic() + 120
    while not any(p.name.startswith(".o.tmp-") for p in tmp_path.iterdir()):
        assert proc.poll() is None, "the process ended before it began writing"
        assert time.monotonic() < deadline, "no temporary folder appeared"
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)
    status = proc.wait(timeout=60)
    # THEN it died of the signal and left nothing: no temporary folder, no half-written target
    assert status == -signal.SIGTERM
    assert list(tmp_path.iterdir()) == []
