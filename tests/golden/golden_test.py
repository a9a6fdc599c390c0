"""The golden comparison itself: it must tell bit-identical, within-tolerance and changed apart."""
import copy
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import golden  # noqa: E402


def csv_print():
    return {"sha256": "a", "header": ["t", "xL"], "rows": 3,
            "sum": [0.3, 4.5], "sum_sq": [0.05, 6.75]}


def test_given_a_column_changed_by_a_part_in_a_million_then_it_is_reported_by_name():
    want = csv_print()
    got = copy.deepcopy(want)
    got["sum"][1] *= 1 + 1e-6
    problems = golden.compare("paper/trajectory.csv", want, got)
    assert len(problems) == 1 and "'xL'" in problems[0]


def test_given_last_bit_differences_then_the_numbers_agree():
    want = csv_print()
    got = copy.deepcopy(want)
    got["sum"][1] *= 1 + 1e-14
    got["sum_sq"][0] *= 1 - 1e-14
    assert golden.compare("paper/trajectory.csv", want, got) == []


def test_given_a_summary_key_gone_or_a_verdict_flipped_then_both_are_reported():
    want = {"sha256": "a", "leaves": {"constraints_held": True, "errors.d_eL.max": 0.1}}
    got = {"sha256": "b", "leaves": {"constraints_held": False}}
    problems = golden.compare("paper/summary.json", want, got)
    assert any("d_eL" in p and "missing" in p for p in problems)
    assert any("constraints_held" in p for p in problems)


def test_given_volatile_keys_then_they_are_not_part_of_the_fingerprint():
    data = {"wall_time": 1.0, "scenario": {"source": "/x", "name": "p"}, "held": True}
    assert dict(golden.leaves(data)) == {"scenario.name": "p", "held": True}
