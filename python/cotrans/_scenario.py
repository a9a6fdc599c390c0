"""Scenarios: loaded from YAML files, built from dicts, shipped, or generated for N vehicles.

Every way in goes through the C++ loader and checks of `cotrans check`, so a bad value is
refused with the same message as the command-line tool, as a ScenarioError naming the file,
the key path (e.g. ``quadrotors[2].mass``), the line and the fix.
"""
import json
import os

from . import _cotrans


class ScenarioError(ValueError):
    """A scenario (or a generator argument) that cannot be flown.

    Attributes: ``file`` (the file, None for a dict), ``line`` and ``column`` (1-based, None
    when unknown), ``key`` (key path, None for file-level errors), ``message`` (what is
    wrong) and ``fix`` (what to do). ``str(e)`` is the command-line tool's message.
    """

    def __init__(self, message, file=None, line=None, column=None, key=None, fix=None,
                 text=None):
        self.file, self.line, self.column = file, line, column
        self.key, self.message, self.fix = key, message, fix
        super().__init__(text if text is not None else _format(self))

    @classmethod
    def _from_loader(cls, err, from_dict=False):
        if from_dict:  # the loader's lines and file are those of our JSON dump: not the user's
            return cls(err["message"], key=err["key"] or None, fix=err["fix"] or None)
        return cls(err["message"], file=err["file"] or None, line=err["line"] or None,
                   column=err["column"] or None, key=err["key"] or None,
                   fix=err["fix"] or None, text=err["text"])


class ScenarioWarning(UserWarning):
    """A scenario that flies as given but deserves a look (e.g. an inertia no rigid body has)."""


def _format(e):
    where = ""
    if e.file:
        where = e.file + (f":{e.line}" if e.line else "") + (f":{e.column}" if e.column else "")
        where += ": "
    text = f"{where}error: " + (f"{e.key}: " if e.key else "") + e.message
    return text + (f"\n  fix: {e.fix}" if e.fix else "")


def _json_default(value):
    """numpy scalars and arrays in a scenario dict, as plain numbers and lists."""
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a scenario value")


class Scenario:
    """A checked scenario: every default filled in, every value validated.

    Build one with :meth:`load`, :meth:`from_dict`, :meth:`builtin` or :func:`init`;
    :meth:`to_dict` gives the file-format tree (the keys of docs/scenario.md), which
    :meth:`from_dict` takes back, so ``Scenario.from_dict(s.to_dict())`` flies the same flight.
    """

    def __init__(self, data):
        if not isinstance(data, _cotrans.ScenarioData):
            raise TypeError("use Scenario.load, from_dict, builtin or cotrans.init")
        self._data = data

    @classmethod
    def load(cls, path):
        """Reads and checks a YAML scenario file (docs/scenario.md)."""
        data, err = _cotrans.load_file(os.fspath(path))
        if err is not None:
            raise ScenarioError._from_loader(err)
        return cls(data)

    @classmethod
    def from_yaml(cls, text, name="scenario"):
        """Checks scenario YAML text; ``name`` names it in messages and outputs."""
        data, err = _cotrans.load_string(text, name)
        if err is not None:
            raise ScenarioError._from_loader(err)
        return cls(data)

    @classmethod
    def from_dict(cls, tree, name="scenario"):
        """Checks a scenario given as a dict with the keys of the file format."""
        if not isinstance(tree, dict):
            raise ScenarioError(f"a scenario is a dict of the file format's keys, not "
                                f"{type(tree).__name__}", fix="see docs/scenario.md")
        try:
            text = json.dumps(tree, default=_json_default, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ScenarioError(f"not a scenario value: {e}",
                                fix="numbers, strings, lists and dicts only, all finite") from None
        data, err = _cotrans.load_string(text, name)
        if err is not None:
            raise ScenarioError._from_loader(err, from_dict=True)
        return cls(data)

    @classmethod
    def builtin(cls, name="paper"):
        """A scenario shipped in scenarios/ (``paper``, ``paper-printed``, ...)."""
        data, err = _cotrans.load_builtin(name)
        if err is not None:
            raise ScenarioError._from_loader(err)
        return cls(data)

    @staticmethod
    def builtin_names():
        return [n.strip() for n in _cotrans.builtin_names().split(",")]

    def to_dict(self):
        """The resolved scenario as the file-format tree (every default written out)."""
        return json.loads(self._data.to_json())

    def to_yaml(self):
        """A scenario file's text (JSON is YAML) that loads back to this scenario."""
        return json.dumps(self.to_dict(), indent=2) + "\n"

    @property
    def name(self):
        return self._data.name

    @property
    def source(self):
        return self._data.source

    @property
    def warnings(self):
        return list(self._data.warnings)

    @property
    def num_uavs(self):
        return self._data.num_uavs

    @property
    def duration(self):
        return self._data.duration

    def preflight(self):
        """Why the flight cannot start (rank of P, attitudes, initial state outside a
        constraint, ...), or None."""
        return _cotrans.preflight(self._data)

    def feasibility(self):
        """The feasibility check `cotrans run` prints and a sweep applies (thrust, the
        formation's thrust, the funnels against the initial errors, the attitude loop against
        the sensing delay): a dict {"feasible", "reason" (None when feasible), "checks": [{"name",
        "ok", "margin", "detail"}]}."""
        return _cotrans.feasibility(self._data)

    def __repr__(self):
        return f"<cotrans.Scenario {self.name!r}: {self.num_uavs} quadrotors, {self.duration:g} s>"

    def __getstate__(self):
        return {"data": self._data}

    def __setstate__(self, state):
        self._data = state["data"]


def init(N, shape="box", spread=None):
    """The scenario `cotrans init N [--shape S] [--spread X]` writes: N quadrotors on a box
    or prism payload, every body on its reference at t = 0 (include/cotrans/formation.h)."""
    if isinstance(N, bool) or not isinstance(N, int) or not 3 <= N <= 1000:
        raise ScenarioError(f"N = {N!r}: must be an integer in [3, 1000]", key="N",
                            fix="a team has at least 3 quadrotors")
    if shape not in ("box", "prism"):
        raise ScenarioError(f"shape = {shape!r}: must be box or prism", key="shape",
                            fix="box (default) or prism (a regular N-gon)")
    if spread is not None and not (isinstance(spread, (int, float)) and 0 <= spread < float("inf")):
        raise ScenarioError(f"spread = {spread!r}: must be a finite number >= 0", key="spread",
                            fix="formation.spread, default 0.5")
    data, err = _cotrans.init_team(N, shape, None if spread is None else float(spread))
    if err is not None:
        raise ScenarioError(err)
    return Scenario(data)
