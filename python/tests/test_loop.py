"""cotrans.Plant / Controller / References: the closed loop flown from Python, part by part."""
import numpy as np
import pytest

import cotrans


def shortened(name, duration):
    d = cotrans.Scenario.builtin(name).to_dict()
    d["duration"] = duration
    return cotrans.Scenario.from_dict(d, name=f"{name}-short")


def fly_own_loop(sc, on_instant):
    """Flies sc as `run` does, calling on_instant(k, plant, controller, F, tau) after the
    controller's step at each control instant t_k (estimates still those used at t_k)."""
    plant, ctl, refs = cotrans.Plant(sc), cotrans.Controller(sc), cotrans.References(sc)
    Tc = ctl.control_period
    ctl.reset(plant.measure())
    n = round(sc.duration / Tc)
    for k in range(n + 1):
        t = k * Tc
        estimates = ctl.estimates
        meas = plant.measure()
        F, tau = ctl.step(t, meas, refs.sample(t, ctl.formation_load(t)))
        on_instant(k, meas, estimates, F, tau)
        if k == n:
            break
        plant.advance(F, tau, (k + 1) * Tc)
        refs.advance((k + 1) * Tc)
    return plant, ctl


@pytest.mark.parametrize("name,duration", [("paper", 2.0), ("paper-printed", 0.5)])
def test_given_a_scenario_when_flown_in_a_python_loop_then_it_is_runs_trajectory(name, duration):
    # GIVEN Section V (both faces of the law), shortened, and its run
    sc = shortened(name, duration)
    tr = cotrans.run(sc).trajectory
    rate = sc.to_dict()["simulation"]
    every = round(rate["control_rate"] / rate["output_rate"])
    N = sc.num_uavs
    worst = {"state": 0.0, "commands": 0.0, "estimates": 0.0}
    rows = []
    names = cotrans.Controller(sc).estimate_names

    def compare(k, meas, estimates, F, tau):
        if k % every:
            return
        r = k // every
        rows.append(r)
        assert tr["t"][r] == pytest.approx(k * (1.0 / rate["control_rate"]), abs=1e-15)
        state = np.concatenate([meas.p_L, meas.Theta_L, meas.v_L, meas.w_L])
        logged = np.array([tr[c][r] for c in ("xL", "yL", "zL", "phiL", "thetaL", "psiL",
                                                "vxL", "vyL", "vzL", "wxL", "wyL", "wzL")])
        for i in range(N):
            state = np.concatenate([state, meas.p_i[:, i], meas.Theta_i[:, i], meas.v_i[:, i],
                                    meas.w_i[:, i]])
            logged = np.concatenate([logged, [tr[f"{c}{i + 1}"][r] for c in (
                "x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "wx", "wy", "wz")]])
        worst["state"] = max(worst["state"], np.max(np.abs(state - logged)))
        cmd = np.concatenate([F, tau.T.ravel()])
        logged_cmd = np.concatenate([[tr[f"F{i + 1}"][r] for i in range(N)],
                                     [tr[f"tau{a}{i + 1}"][r] for i in range(N) for a in "xyz"]])
        worst["commands"] = max(worst["commands"], np.max(np.abs(cmd - logged_cmd)))
        logged_est = np.array([tr[n][r] for n in names])
        worst["estimates"] = max(worst["estimates"], np.max(np.abs(estimates - logged_est)))

    # WHEN it is flown from Python, part by part
    fly_own_loop(sc, compare)
    # THEN every logged row is run's: states, commands and adaptive estimates bit for bit (the
    # same C++ steps in the same order; a 1e-12 tolerance would miss a formation filter
    # advanced at the wrong instants, which moves the payload by ~1e-16 m within 0.5 s)
    assert rows == list(range(len(tr["t"])))
    assert worst["state"] == 0.0, worst
    assert worst["commands"] == 0.0, worst
    assert worst["estimates"] == 0.0, worst


def test_given_a_measurement_of_the_wrong_team_when_stepped_then_valueerror_names_it():
    # GIVEN the paper's controller (N = 4) and a measurement made for three vehicles
    sc = cotrans.Scenario.builtin("paper")
    ctl, refs, plant = cotrans.Controller(sc), cotrans.References(sc), cotrans.Plant(sc)
    ctl.reset(plant.measure())
    # WHEN it is stepped THEN the error names the measurement's field and the controller is unharmed
    with pytest.raises(ValueError, match="measurement"):
        ctl.step(0.0, cotrans.Measurement(3), refs.sample(0.0))
    assert ctl.steps == 0
    F, tau = ctl.step(0.0, plant.measure(), refs.sample(0.0))
    assert F.shape == (4,) and tau.shape == (3, 4) and np.all(np.isfinite(F))


def test_given_a_measurement_when_its_fields_are_written_then_the_controller_sees_them():
    # GIVEN the plant's measurement at t = 0 and a copy written field by field from numpy
    sc = cotrans.Scenario.builtin("paper")
    plant = cotrans.Plant(sc)
    m = plant.measure()
    copy = cotrans.Measurement(sc.num_uavs)
    for f in ("p_L", "v_L", "Theta_L", "w_L", "p_i", "v_i", "Theta_i", "w_i", "n_i"):
        setattr(copy, f, np.array(getattr(m, f)))
    # WHEN two fresh controllers step on them THEN their commands are equal bit for bit
    out = []
    for meas in (m, copy):
        ctl, refs = cotrans.Controller(sc), cotrans.References(sc)
        ctl.reset(meas)
        out.append(ctl.step(0.0, meas, refs.sample(0.0)))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])
    # AND a field of the wrong shape is refused, naming it
    with pytest.raises(ValueError, match=r"p_i: expected an array of shape \(3, 4\)"):
        copy.p_i = np.zeros((3, 3))


def test_given_a_reference_sample_when_read_then_its_views_are_read_only_and_consistent():
    # GIVEN the paper's references at t = 1 s, the formation filter advanced there
    sc = cotrans.Scenario.builtin("paper")

    def sample(t, Tc=1e-3):
        refs = cotrans.References(sc)
        for k in range(1, int(t / Tc + 1e-9) + 1):
            refs.advance(k * Tc)
        return refs.sample(t)

    s = sample(1.0)
    # THEN each jet's derivative column agrees with a central difference of its value
    h = 1e-4
    ahead, behind = sample(1.0 + h), sample(1.0 - h)
    assert np.allclose(s.p_dL[:, 1], (ahead.p_dL[:, 0] - behind.p_dL[:, 0]) / (2 * h), atol=1e-6)
    assert np.allclose(s.p_di[0][:, 1], (ahead.p_di[0][:, 0] - behind.p_di[0][:, 0]) / (2 * h),
                       atol=1e-5)
    assert len(s.p_di) == sc.num_uavs and s.p_di[0].shape == (3, 5)
    # AND the views cannot be written
    with pytest.raises(ValueError):
        s.p_dL[0, 0] = 1.0
