"""cotrans.sweep on this machine's threads: the outputs of `cotrans sweep`, resumable."""
import json
import subprocess
import sys
import time

import pytest

import cotrans
from conftest import run_cli
from sweeps import comparable_summary, sorted_rows, write_sweep

pytestmark = pytest.mark.skipif(not cotrans._cotrans.have_sweep, reason="built without the sweep engine")


def test_given_a_sweep_when_run_from_python_then_rows_and_summary_are_the_clis(cli, source, tmp_path):
    spec = write_sweep(tmp_path, source)
    assert run_cli(cli, "sweep", spec, "--out", tmp_path / "cli", "--jobs", 2, "--quiet").returncode == 0
    r = cotrans.sweep(spec, jobs=2, out=tmp_path / "py")
    assert r.complete and r.members_run == 24
    assert sorted_rows(tmp_path / "py" / "members.csv") == sorted_rows(tmp_path / "cli" / "members.csv")
    cli_summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert comparable_summary(r.summary) == comparable_summary(cli_summary)
    assert (tmp_path / "py" / "sweep.html").exists() == (tmp_path / "cli" / "sweep.html").exists()
    assert list(r.members()["member"]) == list(range(24))


def test_given_an_existing_folder_when_swept_again_then_it_is_refused_or_resumed(source, tmp_path):
    spec = write_sweep(tmp_path, source, count=6)
    cotrans.sweep(spec, jobs=1, out=tmp_path / "o")
    with pytest.raises(cotrans.SweepError, match="exists"):
        cotrans.sweep(spec, out=tmp_path / "o")
    again = cotrans.sweep(spec, out=tmp_path / "o", resume=True)
    assert again.members_run == 0 and again.complete


def test_given_a_bad_sweep_file_then_the_error_names_key_and_line(source, tmp_path):
    spec = write_sweep(tmp_path, source)
    spec.write_text(spec.read_text().replace("uniform: [1.6, 2.4]", "uniform: [2.4, 1.6]"))
    with pytest.raises(cotrans.SweepError) as e:
        cotrans.sweep(spec, out=tmp_path / "o")
    assert e.value.key == "payload.mass" and e.value.line == 6 and e.value.file == str(spec)
    assert not (tmp_path / "o").exists()


def test_given_a_killed_driver_when_resumed_then_only_missing_members_fly(source, tmp_path):
    spec = write_sweep(tmp_path, source, count=60)
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "cotrans", "sweep", str(spec), "--out", str(out), "--jobs", "1",
           "--chunk-size", "2", "--quiet"]
    p = subprocess.Popen(cmd)
    try:
        csv = out / "members.csv"
        t0 = time.time()
        while time.time() - t0 < 60:
            if csv.exists() and len(csv.read_text().splitlines()) > 8:
                break
            time.sleep(0.01)
        p.kill()
    finally:
        p.wait(timeout=30)
    kept = len(csv.read_text().splitlines()) - 1
    assert 0 < kept < 60, "the driver finished before it could be killed"
    r = cotrans.sweep(spec, jobs=2, out=out, resume=True)
    assert r.complete and r.members_run == 60 - kept
    cotrans.sweep(spec, jobs=2, out=tmp_path / "whole")
    assert sorted_rows(out / "members.csv") == sorted_rows(tmp_path / "whole" / "members.csv")
