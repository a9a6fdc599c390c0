"""The parts of the closed loop, for a loop of your own (docs/python.md, "Your own loop").

``Plant``, ``Controller`` and ``References`` are the C++ plant, the model/data controller and
the reference generator with its formation filter, each built from a :class:`Scenario`. Flown
as ``cotrans run`` flies them (the controller at each control instant t_k = k Tc, its
commands held over the period, the formation filter advanced to t_k+1), they reproduce
``run``'s trajectory bit for bit; a robot or another simulator can take the plant's place by
writing its own state into a :class:`Measurement`.

    plant, ctl, refs = cotrans.Plant(sc), cotrans.Controller(sc), cotrans.References(sc)
    ctl.reset(plant.measure())
    for k in range(n):
        t = k * ctl.control_period
        F, tau = ctl.step(t, plant.measure(), refs.sample(t, ctl.formation_load(t)))
        plant.advance(F, tau, (k + 1) * ctl.control_period)
        refs.advance((k + 1) * ctl.control_period)

Wrong sizes and calls out of order raise ValueError naming the input; a failure of the law
(outside a barrier, a non-finite result) or of the plant raises RuntimeError. The disturbance
models of a scenario (wind, sensing, actuators, events) are not applied here: the loop is
yours; ``Plant.advance`` takes the wind you give it. The corrected design's formation leans
into its own estimate of a steady force on the payload (docs/paper-notes.md, C14): pass
``ctl.formation_load(t)`` to ``refs.sample`` as above, or the references are those of still air.
"""
from . import _cotrans
from ._scenario import Scenario

Measurement = _cotrans.Measurement
ReferenceSample = _cotrans.ReferenceSample


def _data(scenario):
    if not isinstance(scenario, Scenario):
        raise TypeError("expected a cotrans.Scenario (Scenario.load, from_dict, builtin or init)")
    return scenario._data


class Plant(_cotrans.Plant):
    """The scenario's plant (payload, vehicles, hybrid taut/slack cables) on its integrator,
    at the scenario's initial state. ``advance(F, tau, t_end, wind=None)`` holds thrusts F (N,)
    and body torques tau (3, N) to t_end; ``measure()`` gives the exact state as a
    Measurement; ``state`` is State::x (13 (N + 1),) and ``t`` its time."""

    def __init__(self, scenario):
        super().__init__(_data(scenario))


class Controller(_cotrans.Controller):
    """The scenario's controller (its variant and gains, told ``controller.known``), as a
    model and its data: ``reset(measurement)`` once, then ``step(t, measurement, reference)``
    once per ``control_period``, which returns (F, tau) and advances the adaptive estimates
    (``estimates``, named by ``estimate_names``) to t + Tc."""

    def __init__(self, scenario):
        super().__init__(_data(scenario))


class References(_cotrans.References):
    """The scenario's references: ``sample(t, load=None)`` gives a ReferenceSample (each jet's
    column k is the k-th derivative; ``load``, a Controller's ``formation_load(t)``, leans the
    balanced formation into a steady force); ``advance(t)`` moves the formation filter to t,
    once a period."""

    def __init__(self, scenario):
        super().__init__(_data(scenario))
