"""Where a sweep's chunks fly: threads of this process, or the workers of a Dask cluster.

Both runners take a list of chunks (lists of member indices) and yield each chunk's rows
[(member, verdict, csv line)] as soon as it is done. On a cluster every worker must import
the same cotrans (version and commit) as the driver; this is checked on every worker before
any member flies, and again by each task (a worker may join later).
"""
import concurrent.futures
import os
import pathlib
import tempfile

from . import _cotrans
from ._scenario import ScenarioError

# Seconds to wait for a scheduler, and for a first worker to join it.
CONNECT_TIMEOUT = 10
WORKER_TIMEOUT = 30


class LocalRunner:
    """Chunks on a pool of threads of this process (the C++ flights release the GIL)."""

    def __init__(self, plan, jobs):
        self.plan = plan
        self.jobs = jobs or os.cpu_count() or 1
        self.pool = concurrent.futures.ThreadPoolExecutor(self.jobs)

    def slots(self):
        return self.jobs

    def run(self, chunks):
        futures = [self.pool.submit(self.plan.run_chunk, c, 1) for c in chunks]
        try:
            for f in concurrent.futures.as_completed(futures):
                yield f.result()
        finally:
            for f in futures:
                f.cancel()

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


def _files_of(plan, spec):
    """The sweep file and a base scenario file it names, as {path relative to the sweep
    file's folder: text}, for workers that do not share the driver's file system."""
    spec = pathlib.Path(spec).resolve()
    files = {spec.name: spec.read_text()}
    label = plan.base_label
    if not (label.startswith("builtin:") or label.startswith("init:")):
        base = pathlib.Path(label)
        base = base if base.is_absolute() else spec.parent / base
        if base.exists():
            files[os.path.relpath(base.resolve(), spec.parent)] = base.read_text()
    return files


def _probe_factory():
    def probe():  # defined inside a function: pickled by value, runs without cotrans
        try:
            import cotrans
            from cotrans import _cotrans as core
            return {"version": cotrans.__version__, "commit": cotrans.git_commit,
                    "sweep": bool(getattr(core, "have_sweep", False)), "path": cotrans.__file__}
        except Exception as e:  # noqa: BLE001 (any import failure is the answer)
            return {"error": f"{type(e).__name__}: {e}"}
    return probe


_PLANS = {}  # fingerprint -> plan, per worker process


def _plan_on_worker(payload):
    plan = _PLANS.get(payload["fingerprint"])
    if plan is not None:
        return plan
    depth = max(p.count("..") for p in payload["files"])  # room for "../base.yaml"
    root = pathlib.Path(tempfile.mkdtemp(prefix="cotrans-sweep-"))
    folder = root.joinpath(*(["s"] * depth))
    for rel, text in payload["files"].items():
        path = (folder / rel).resolve()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    name = payload["name"]
    plan, err = _cotrans.load_sweep_string(payload["files"][name], payload["source"], str(folder))
    if err is not None:
        raise RuntimeError(f"the worker cannot load the sweep file: {err['text']}")
    if plan.fingerprint != payload["fingerprint"]:
        raise RuntimeError("the worker built another plan from the same sweep file "
                           f"(fingerprint {plan.fingerprint}, driver {payload['fingerprint']})")
    _PLANS[payload["fingerprint"]] = plan
    return plan


def fly_chunk(payload, chunk):
    """A Dask task: the members of one chunk, flown by the C++ engine on this worker."""
    import cotrans
    mine = (cotrans.__version__, cotrans.git_commit)
    if mine != (payload["version"], payload["commit"]):
        raise RuntimeError(f"cotrans version mismatch: worker {mine[0]} (commit {mine[1]}), "
                           f"driver {payload['version']} (commit {payload['commit']})")
    return _plan_on_worker(payload).run_chunk(chunk, 1)


def connect(address, timeout=CONNECT_TIMEOUT):
    """A Client of the scheduler at `address`, or a SweepError within `timeout` seconds."""
    from distributed import Client
    from ._sweep import SweepError
    try:
        return Client(address, timeout=f"{timeout}s")
    except (OSError, TimeoutError) as e:
        raise SweepError(f"cannot reach the Dask scheduler at {address}: {e}",
                         fix="start `dask-scheduler` there, or check the address and port "
                             "(tcp://HOST:8786)") from None


class ClusterRunner:
    """Chunks as Dask tasks on the workers of `client`."""

    def __init__(self, plan, client, spec):
        from ._sweep import SweepError
        self.client, self.plan = client, plan
        try:
            client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
        except (TimeoutError, OSError):
            raise SweepError(f"no Dask worker joined the scheduler in {WORKER_TIMEOUT} s",
                             fix="start `dask-worker tcp://SCHEDULER:8786` on the machines "
                                 "(docs/distributed.md)") from None
        self._check_workers()
        self.payload = {"version": _version()[0], "commit": _version()[1],
                        "fingerprint": plan.fingerprint, "source": plan.file,
                        "name": pathlib.Path(spec).name, "files": _files_of(plan, spec)}
        self.futures = []

    def _check_workers(self):
        from ._sweep import SweepError
        answers = self.client.run(_probe_factory())
        for worker, a in sorted(answers.items()):
            if "error" in a:
                raise SweepError(f"Dask worker {worker} cannot import cotrans ({a['error']})",
                                 fix="install the same cotrans on every worker machine, or put "
                                     "its package folder on the worker's PYTHONPATH "
                                     "(docs/distributed.md)")
            if (a["version"], a["commit"]) != _version():
                raise SweepError(
                    f"cotrans version mismatch: Dask worker {worker} has {a['version']} "
                    f"(commit {a['commit']}, {a['path']}), the driver {_version()[0]} "
                    f"(commit {_version()[1]})",
                    fix="install the driver's cotrans on every worker (docs/distributed.md)")
            if not a["sweep"]:
                raise SweepError(f"Dask worker {worker}'s cotrans has no sweep engine",
                                 fix="rebuild cotrans with the sweep engine on that worker")

    def slots(self):
        return max(1, sum(self.client.nthreads().values()))

    def run(self, chunks):
        from distributed import as_completed
        from ._sweep import SweepError
        self.futures = [self.client.submit(fly_chunk, self.payload, c, pure=False,
                                           key=f"cotrans-{self.plan.fingerprint}-{c[0]}-{os.getpid()}")
                        for c in chunks]
        for f in as_completed(self.futures):
            try:
                rows = f.result()
            except Exception as e:  # a task's error: the same on any worker, so stop
                raise SweepError(f"a sweep task failed on the cluster: {type(e).__name__}: {e}") from e
            f.release()
            yield rows

    def close(self):
        # One cancel for the unfinished tasks only: Future.cancel() is a round trip to the
        # scheduler each (about 1 s apiece measured on a loaded host).
        pending = [f for f in self.futures if not f.done()]
        if pending:
            self.client.cancel(pending)
        self.futures = []


def _version():
    import cotrans
    return (cotrans.__version__, cotrans.git_commit)
