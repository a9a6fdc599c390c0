"""cotrans.References.from_waypoints: a payload path from sampled waypoints."""
import numpy as np
import pytest

import cotrans


def test_given_waypoints_when_sampled_then_the_path_passes_through_them_with_exact_derivatives():
    # GIVEN the paper's team and a few waypoints (world frame, z down)
    sc = cotrans.Scenario.builtin("paper")
    t = np.array([0.0, 5.0, 10.0, 20.0])
    p = np.array([[0.0, 0.0, -2.0], [1.0, 0.5, -2.2], [2.0, 0.0, -2.1], [3.0, -1.0, -2.0]])
    refs = cotrans.References.from_waypoints(sc, t, p)
    # WHEN sampled at the waypoint times THEN p_dL is at the waypoints
    for tj, pj in zip(t, p):
        assert np.allclose(refs.sample(tj).p_dL[:, 0], pj, atol=1e-12)
    # AND the velocity is the central difference of the position between the waypoints
    h = 1e-5
    s, ahead, behind = refs.sample(7.0), refs.sample(7.0 + h), refs.sample(7.0 - h)
    assert np.allclose(s.p_dL[:, 1], (ahead.p_dL[:, 0] - behind.p_dL[:, 0]) / (2 * h), atol=1e-8)


def test_given_waypoints_at_constant_velocity_when_sampled_then_the_acceleration_is_zero():
    sc = cotrans.Scenario.builtin("paper")
    t = np.array([0.0, 2.0, 3.0, 8.0])
    v = np.array([0.2, -0.1, 0.05])
    p = np.array([-2.0, 0.0, -2.0]) + np.outer(t, v)
    refs = cotrans.References.from_waypoints(sc, t, p)
    s = refs.sample(4.5)
    assert np.allclose(s.p_dL[:, 1], v, atol=1e-13)
    assert np.allclose(s.p_dL[:, 2:], 0.0, atol=1e-13)


def test_given_bad_waypoints_when_made_then_the_error_names_the_entry():
    sc = cotrans.Scenario.builtin("paper")
    with pytest.raises(ValueError, match=r"waypoints\.t\[2\]"):
        cotrans.References.from_waypoints(sc, np.array([0.0, 1.0, 1.0]), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"shape \(n, 3\)"):
        cotrans.References.from_waypoints(sc, np.array([0.0, 1.0]), np.zeros((2, 2)))
