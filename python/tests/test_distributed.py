"""cotrans.sweep on a real Dask cluster (scheduler and workers as processes on 127.0.0.1):
the same rows as a local sweep when a worker dies mid-sweep, and clear errors in seconds for
a wrong address, a worker without cotrans and a worker with another cotrans."""
import os
import sys
import threading
import time

import pytest

import cotrans
from cluster import cluster, free_port
from sweeps import comparable_summary, sorted_rows, write_sweep

distributed = pytest.importorskip("distributed")
pytestmark = pytest.mark.skipif(not cotrans._cotrans.have_sweep, reason="built without the sweep engine")


def test_given_a_worker_killed_mid_sweep_then_the_sweep_completes_with_the_local_rows(source, tmp_path):
    spec = write_sweep(tmp_path, source, count=40)
    local = cotrans.sweep(spec, jobs=2, out=tmp_path / "local")
    with cluster(tmp_path) as c, distributed.Client(c.address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=60)
        killed = threading.Event()

        def progress(done, todo):
            if done >= 6 and not killed.is_set():
                killed.set()
                c.kill(c.workers[0])

        r = cotrans.sweep(spec, client=client, out=tmp_path / "dask", chunk_size=2, progress=progress)
        assert killed.is_set(), "the sweep ended before a worker could be killed"
        assert len(client.nthreads()) == 1, c.logs()
    assert r.complete and r.members_run == 40
    assert sorted_rows(tmp_path / "dask" / "members.csv") == sorted_rows(tmp_path / "local" / "members.csv")
    assert comparable_summary(r.summary) == comparable_summary(local.summary)


def test_given_no_scheduler_at_the_address_then_the_error_comes_in_seconds():
    t0 = time.perf_counter()
    with pytest.raises(cotrans.SweepError, match="cannot reach the Dask scheduler"):
        cotrans._distributed.connect(f"tcp://127.0.0.1:{free_port()}", timeout=3)
    assert time.perf_counter() - t0 < 20


def _cluster_error(tmp_path, source, env, cwd):
    spec = write_sweep(tmp_path, source, count=4)
    with cluster(tmp_path, workers=1, worker_env=env, worker_cwd=cwd) as c, \
            distributed.Client(c.address, timeout="30s") as client:
        client.wait_for_workers(1, timeout=60)
        t0 = time.perf_counter()
        with pytest.raises(cotrans.SweepError) as e:
            cotrans.sweep(spec, client=client, out=tmp_path / "o")
        assert time.perf_counter() - t0 < 20
    assert not (tmp_path / "o" / "members.csv").exists() or \
        len((tmp_path / "o" / "members.csv").read_text().splitlines()) <= 1
    return str(e.value)


def test_given_a_worker_without_cotrans_then_the_sweep_stops_before_flying(source, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    msg = _cluster_error(tmp_path, source, env, cwd=tmp_path)
    assert "cannot import cotrans" in msg and "No module named 'cotrans'" in msg


def test_given_a_worker_with_another_cotrans_then_the_mismatch_is_named(source, tmp_path):
    fake = tmp_path / "other" / "cotrans"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text('__version__ = "0.0.1"\ngit_commit = "0123456789ab"\n')
    (fake / "_cotrans.py").write_text("have_sweep = True\n")
    env = dict(os.environ, PYTHONPATH=str(fake.parent))
    msg = _cluster_error(tmp_path, source, env, cwd=tmp_path)
    assert "version mismatch" in msg and "0.0.1" in msg and cotrans.__version__ in msg


def test_given_local_cluster_when_swept_from_the_command_line_then_rows_are_the_local_ones(source, tmp_path):
    import subprocess
    spec = write_sweep(tmp_path, source, count=12)
    cotrans.sweep(spec, jobs=2, out=tmp_path / "local")
    p = subprocess.run([sys.executable, "-m", "cotrans", "sweep", str(spec), "--local-cluster", "2",
                        "--out", str(tmp_path / "lc"), "--quiet"], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert sorted_rows(tmp_path / "lc" / "members.csv") == sorted_rows(tmp_path / "local" / "members.csv")
