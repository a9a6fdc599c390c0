"""`cotrans.sweep`: a sweep file's members on this machine's cores or on a Dask cluster.

The members are flown by the C++ sweep engine, in chunks of member indices: on threads of
this process by default (the GIL is released), or, given a ``dask.distributed.Client``, as
Dask tasks, each running the engine on its chunk in a worker process. Rows come back as
chunks finish (``as_completed``) and are appended to ``members.csv``, flushed and fsynced
per chunk, so a driver that is killed loses only the chunks in flight and ``resume=True``
flies only the missing members. ``summary.json`` and ``sweep.html`` are then made by the
same C++ code as ``cotrans sweep``: the outputs are those of the command-line tool, and for
the same sweep file identical to its rows (sorted by member), wall times aside.
"""
import os
import pathlib
import sys
import time

from . import _cotrans
from ._scenario import ScenarioError


class SweepError(ScenarioError):
    """A sweep that cannot run: a bad sweep file (file, key, line and fix, as the CLI says),
    an output folder in the way, or a cluster that cannot fly it (unreachable scheduler,
    workers without cotrans or with another version)."""


def _need_engine():
    if not getattr(_cotrans, "have_sweep", False):
        raise RuntimeError("this cotrans was built without the sweep engine")


def load_plan(path):
    """The checked plan of a sweep file (docs/sweep.md); SweepError when it is bad."""
    _need_engine()
    plan, err = _cotrans.load_sweep_file(os.fspath(path))
    if err is not None:
        raise SweepError._from_loader(err)
    return plan


class SweepResult:
    """A finished (or interrupted) sweep: ``summary`` (summary.json), ``dir``, ``members_run``."""

    def __init__(self, dir, summary, members_run):
        self.dir, self.summary, self.members_run = pathlib.Path(dir), summary, members_run

    @property
    def complete(self):
        return bool(self.summary.get("complete"))

    def members(self):
        """members.csv as a pandas DataFrame sorted by member."""
        import pandas as pd
        return pd.read_csv(self.dir / "members.csv").sort_values("member").reset_index(drop=True)

    def __repr__(self):
        c = self.summary.get("counts", {})
        return f"<cotrans.SweepResult {self.dir}: {c.get('done')} of {c.get('members')} members>"


def _prepare(plan, out, resume, force):
    """(folder, bytes of members.csv to keep, members already done): the CLI's rules
    (src/io/sweep_folder.h), so a folder is refused, replaced or resumed alike."""
    out = pathlib.Path(out)
    try:
        keep, done = plan.prepare_folder(str(out), resume, force)
    except ValueError as e:
        raise SweepError(str(e)) from None
    return out, keep, set(done)


def _chunks(todo, size):
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _write_summary(plan, out, command, wall, run, jobs, complete):
    return plan.write_summary(str(out), command, wall, run, jobs, complete)


def sweep(spec, jobs=None, client=None, out=None, resume=False, force=False, chunk_size=None,
          progress=None, command=None):
    """Flies every member of a sweep file; returns a SweepResult.

    spec: the sweep file (docs/sweep.md). jobs: threads of this process (default: every
    core) when ``client`` is None. client: a ``dask.distributed.Client``: chunks go to its
    workers (each must import the same cotrans, checked before any flight). out: the output
    folder (default out/sweeps/<name>). resume: keep the rows of an existing members.csv and
    fly only the missing members. chunk_size: members per task (default: about 8 tasks per
    worker thread, at most 64 members). progress: called with (done, todo) after each chunk.
    """
    import json
    from ._distributed import ClusterRunner, LocalRunner
    plan = load_plan(spec)
    out, keep, done = _prepare(plan, out or pathlib.Path("out") / "sweeps" / plan.name, resume, force)
    todo = [k for k in range(plan.count) if k not in done]
    runner = LocalRunner(plan, jobs) if client is None else ClusterRunner(plan, client, spec)
    slots = runner.slots()
    size = chunk_size or max(1, min(64, len(todo) // (8 * slots) or 1))
    command = command or "cotrans.sweep(" + repr(os.fspath(spec)) + ")"
    rows = _cotrans.MembersFile(str(out / "members.csv"), keep, plan.header())
    start = time.perf_counter()
    finished = 0
    if not done:
        _write_summary(plan, out, command, 0.0, 0, slots, False)
    try:
        for chunk_rows in runner.run(_chunks(todo, size)):
            rows.write([line for _, _, line in chunk_rows])
            rows.sync()  # per chunk: a killed driver loses only the chunks in flight
            finished += len(chunk_rows)
            if progress:
                progress(finished, len(todo))
    finally:
        rows.close()
        complete = len(done) + finished == plan.count
        summary = _write_summary(plan, out, command, time.perf_counter() - start, finished,
                                 slots, complete)
        note = _cotrans.write_sweep_report(str(out))
        if note:
            print(f"note: sweep.html not written: {note}", file=sys.stderr)
        runner.close()
    return SweepResult(out, json.loads(summary), finished)
