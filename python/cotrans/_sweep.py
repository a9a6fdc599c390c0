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


class _RowFile:
    """members.csv, appended to chunk by chunk (written, flushed and fsynced)."""

    def __init__(self, path, header, keep_bytes):
        self.path = path
        fresh = keep_bytes == 0
        self.f = open(path, "r+b" if not fresh else "wb")
        if fresh:
            self.f.write(header.encode())
        else:
            self.f.truncate(keep_bytes)  # drop a torn last line
            self.f.seek(keep_bytes)
        self.sync()

    def write(self, lines):
        self.f.write("".join(lines).encode())
        self.sync()

    def sync(self):
        self.f.flush()
        os.fsync(self.f.fileno())

    def close(self):
        self.f.close()


def _prepare(plan, out, resume, force):
    """(folder, bytes of members.csv to keep, members already done)."""
    out = pathlib.Path(out)
    csv = out / "members.csv"
    if out.exists() and not resume and not force:
        raise SweepError(f"output folder {out} exists",
                         fix="pass resume=True (--resume) to fly only the missing members, "
                             "force=True to start again, or another out")
    if resume and csv.exists():
        text = csv.read_bytes().decode()
        keep, done, columns = _cotrans.parse_members_csv(text, str(csv))
        if columns != plan.columns:
            raise SweepError(f"{csv} has other columns than {plan.file} makes",
                             fix="resume with the sweep file that started it, or another out")
        return out, keep, set(done)
    if out.exists() and force:
        for name in ("members.csv", "summary.json", "sweep.html"):
            (out / name).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    return out, 0, set()


def _chunks(todo, size):
    return [todo[i:i + size] for i in range(0, len(todo), size)]


def _write_summary(plan, out, command, wall, run, jobs, complete):
    text = (out / "members.csv").read_bytes().decode()
    summary = plan.summary_json(text, str(out / "members.csv"), command, str(out), wall, run,
                                jobs, complete)
    tmp = out / f".summary.json.tmp-{os.getpid()}"
    tmp.write_text(summary)
    os.replace(tmp, out / "summary.json")
    return summary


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
    rows = _RowFile(out / "members.csv", plan.header(), keep)
    start = time.perf_counter()
    finished = 0
    if not done:
        _write_summary(plan, out, command, 0.0, 0, slots, False)
    try:
        for chunk_rows in runner.run(_chunks(todo, size)):
            rows.write([line for _, _, line in chunk_rows])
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
