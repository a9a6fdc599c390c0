"""cotrans: cooperative cable-suspended transport by a team of quadrotors, from Python.

The C++ library (the plant, the adaptive UBF controller, the simulator and the sweep engine)
seen from Python; docs/python.md describes the API with a walk-through.

    import cotrans
    sc = cotrans.Scenario.builtin("paper")
    r = cotrans.run(sc)
    r.summary["constraints_held"], r.trajectory["t"]
"""
from ._cotrans import git_commit, version as __version__  # noqa: F401
from ._scenario import Scenario, ScenarioError, ScenarioWarning, init  # noqa: F401
from ._run import Result, run  # noqa: F401
from ._sweep import SweepError, SweepResult, sweep  # noqa: F401
from ._loop import Controller, Measurement, Plant, References, ReferenceSample  # noqa: F401

__all__ = ["Scenario", "ScenarioError", "ScenarioWarning", "init", "run", "Result", "sweep", "SweepResult", "SweepError", "Plant", "Controller",
           "References", "Measurement", "ReferenceSample", "__version__", "git_commit"]
