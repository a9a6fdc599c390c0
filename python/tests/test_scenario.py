"""cotrans.Scenario and cotrans.init: the same scenarios and the same refusals as the CLI."""
import json

import numpy as np
import pytest

import cotrans
from conftest import run_cli


def test_given_a_scenario_file_when_loaded_then_it_resolves_like_cotrans_check(cli, source):
    path = source / "scenarios" / "paper.yaml"
    sc = cotrans.Scenario.load(path)
    checked = json.loads(run_cli(cli, "check", path, "--json").stdout)
    assert sc.to_dict() == checked
    assert sc.name == "paper" and sc.num_uavs == 4 and sc.duration == 40


def test_given_the_builtin_paper_when_loaded_then_it_is_the_shipped_file(source):
    assert cotrans.Scenario.builtin("paper").to_dict() == \
        cotrans.Scenario.load(source / "scenarios" / "paper.yaml").to_dict()
    assert "paper-printed" in cotrans.Scenario.builtin_names()
    with pytest.raises(cotrans.ScenarioError, match="no built-in scenario named 'nope'"):
        cotrans.Scenario.builtin("nope")


def test_given_a_bad_value_in_a_file_when_loaded_then_the_error_is_the_clis(cli, tmp_path):
    bad = tmp_path / "bad.yaml"
    text = cotrans.Scenario.builtin("paper").to_yaml().replace('"mass": 2.0', '"mass": -1', 1)
    assert text.count('"mass": -1') == 1
    bad.write_text(text)
    with pytest.raises(cotrans.ScenarioError) as e:
        cotrans.Scenario.load(bad)
    err = e.value
    assert err.key == "payload.mass" and err.file == str(bad)
    line = next(k for k, t in enumerate(text.splitlines(), 1) if '"mass": -1' in t)
    assert err.line == line and err.column > 0
    assert err.fix
    assert str(err) == run_cli(cli, "check", bad).stderr.strip()
    assert isinstance(err, ValueError)


def test_given_an_unknown_key_when_loaded_from_a_dict_then_it_is_named_without_a_line():
    d = cotrans.Scenario.builtin("paper").to_dict()
    d["payload"]["mas"] = 2.0
    with pytest.raises(cotrans.ScenarioError) as e:
        cotrans.Scenario.from_dict(d)
    assert e.value.key == "payload.mas" and e.value.line is None and e.value.file is None
    assert "mass" in str(e.value)  # the loader's "did you mean"


def test_given_a_perturbed_dict_when_loaded_then_the_value_is_taken_and_checked():
    d = cotrans.Scenario.builtin("paper").to_dict()
    d["payload"]["mass"] = np.float64(2.2)        # numpy scalars are numbers
    d["quadrotors"][0]["cable_length"] = np.array(2.6)
    sc = cotrans.Scenario.from_dict(d, name="heavier")
    assert sc.to_dict()["payload"]["mass"] == 2.2 and sc.name == "heavier"
    assert sc.to_dict()["quadrotors"][0]["cable_length"] == 2.6
    d["payload"]["mass"] = float("nan")
    with pytest.raises(cotrans.ScenarioError, match="finite"):
        cotrans.Scenario.from_dict(d)
    d["payload"]["mass"] = [2.0]
    with pytest.raises(cotrans.ScenarioError) as e:
        cotrans.Scenario.from_dict(d)
    assert e.value.key == "payload.mass"


def test_given_a_scenario_when_round_tripped_through_its_dict_then_nothing_changes():
    sc = cotrans.Scenario.builtin("paper-printed")
    assert cotrans.Scenario.from_dict(sc.to_dict()).to_dict() == sc.to_dict()
    assert cotrans.Scenario.from_yaml(sc.to_yaml()).to_dict() == sc.to_dict()


@pytest.mark.parametrize("args", [(4, "box", None), (5, "prism", 0.3), (9, "box", None)])
def test_given_a_team_size_when_init_then_it_is_the_scenario_cotrans_init_writes(cli, tmp_path, args):
    n, shape, spread = args
    out = tmp_path / "team.yaml"
    cmd = ["init", n, "--out", out, "--shape", shape] + ([] if spread is None else ["--spread", spread])
    assert run_cli(cli, *cmd).returncode == 0
    assert cotrans.init(n, shape=shape, spread=spread).to_dict() == cotrans.Scenario.load(out).to_dict()


@pytest.mark.parametrize("kw,key", [({"N": 2}, "N"), ({"N": 4.0}, "N"), ({"N": 4, "shape": "disc"}, "shape"),
                                    ({"N": 4, "spread": -1}, "spread")])
def test_given_bad_init_arguments_then_they_are_refused_by_name(kw, key):
    with pytest.raises(cotrans.ScenarioError) as e:
        cotrans.init(**kw)
    assert e.value.key == key


def test_given_paper_windy_with_a_late_gyro_when_checked_then_the_attitude_delay_is_named(source):
    # GIVEN paper-windy as shipped, and with its inertia estimates starting at 0.3 kg m^2
    #       and its sensing 30 ms late (the attitude loop's start rate gain x delay 3.9 > 2)
    windy = cotrans.Scenario.load(source / "scenarios" / "paper-windy.yaml")
    d = windy.to_dict()
    d["controller"]["rho_hat_Ji0"] = 0.3
    d["sensing"]["delay"] = 0.030
    late = cotrans.Scenario.from_dict(d, name="late")
    # WHEN checked
    ok, bad = windy.feasibility(), late.feasibility()
    # THEN the shipped one is feasible with every check passed and named; the late one is
    #      not, for the attitude loop, with the same reason the C++ check gives
    assert ok["feasible"] and ok["reason"] is None
    assert [c["name"] for c in ok["checks"]] == [
        "thrust", "formation_thrust", "payload_funnel", "uav_funnel", "attitude_delay"]
    assert all(c["ok"] and c["margin"] > 0 for c in ok["checks"])
    assert not bad["feasible"]
    assert bad["reason"].startswith("attitude_delay: quadrotor 1")
    delay = next(c for c in bad["checks"] if c["name"] == "attitude_delay")
    assert not delay["ok"] and delay["margin"] == pytest.approx(1 - 127.2 * 0.0305 / 2, abs=1e-3)
