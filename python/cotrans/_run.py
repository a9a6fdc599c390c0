"""`cotrans.run`: one closed-loop flight, as `cotrans run` flies it."""
import json
import os
import warnings

from . import _cotrans
from ._scenario import Scenario, ScenarioError, ScenarioWarning


class Result:
    """One flight: ``summary`` (the content of summary.json), ``trajectory`` (numpy columns
    of trajectory.csv, viewing the C++ log without a copy), ``to_pandas()``, ``write(dir)``."""

    def __init__(self, raw):
        self._raw = raw
        self._summary = None
        self._trajectory = None

    @property
    def scenario(self):
        return Scenario(self._raw.scenario)

    @property
    def summary(self):
        """summary.json as a dict (written by the same C++ writer as the CLI)."""
        if self._summary is None:
            self._summary = json.loads(self._raw.summary_json())
        return self._summary

    @property
    def held(self):
        """True when constraints (11)-(13) held at every integration step."""
        return self._raw.held

    @property
    def numerical_failure(self):
        """The reason the flight stopped early on a numerical failure, or None."""
        return self._raw.numerical_failure

    @property
    def columns(self):
        return list(self._raw.columns)

    @property
    def trajectory(self):
        """{column: read-only float64 array}, the columns of trajectory.csv (docs/outputs.md).
        Empty for a summary-only run."""
        if self._trajectory is None:
            self._trajectory = {n: self._raw.column(k) for k, n in enumerate(self._raw.columns)}
        return self._trajectory

    def to_pandas(self):
        """The trajectory as a pandas DataFrame (pandas must be installed: python3-pandas)."""
        import pandas as pd
        return pd.DataFrame(self.trajectory, columns=self.columns, copy=False)

    def write(self, dir, force=False, figures=True):
        """Writes the folder `cotrans run --out DIR` writes (trajectory.csv, summary.json,
        trajectory.mat, report.html, figures/; summary.json only for a summary-only run).
        Returns the notes about optional files that could not be made."""
        ok, notes, error = self._raw.write(os.fspath(dir), bool(force), bool(figures))
        if not ok:
            raise OSError(error)
        return list(notes)

    def __repr__(self):
        verdict = "held" if self.held else "CROSSED"
        if self.numerical_failure:
            verdict = "numerical failure"
        return f"<cotrans.Result {self._raw.scenario.name!r}: {verdict}, {self._raw.rows} rows>"


def run(scenario, summary_only=False):
    """Flies a scenario (a Scenario, or a path to a scenario file) in closed loop.

    Refuses, as `cotrans run` does, a flight whose start is inconsistent (ScenarioError).
    A numerical failure or a crossed constraint is not an exception: it is in the result
    (``held``, ``numerical_failure``, ``summary``) with the log up to that time. The GIL is
    released while the flight runs.
    """
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario)
    for w in scenario.warnings:
        warnings.warn(w, ScenarioWarning, stacklevel=2)
    why = scenario.preflight()
    if why is not None:
        raise ScenarioError(f"refusing to start {scenario.name}: {why}", file=scenario.source or None)
    return Result(_cotrans.run(scenario._data, bool(summary_only)))
