#!/usr/bin/env python3
"""Golden outputs of the shipped flights: every `scenarios/*.yaml` flown by `cotrans run`, and the
example replay, fingerprinted against tests/golden/shipped.json.

    golden.py --cli build/cotrans --check    # the test (ctest: golden_shipped_flights)
    golden.py --cli build/cotrans --write    # after a deliberate change of behaviour

A fingerprint holds, per output file, its SHA-256 and its numbers: for a CSV the header, the row
count and each column's sum and sum of squares; for summary.json every leaf. Files that match
the SHA-256 are bit-identical, which is what a refactoring must keep. A file whose bytes differ
still passes when every number agrees to a relative 1e-7 (the last bits of libm's exp, sin, pow
may differ between CPUs), and the test says so; anything beyond that fails, naming the column or
the key. Volatile summary keys (wall time, the scenario's path, the commit) are left out.
"""
import argparse
import csv
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GOLDEN = os.path.join(HERE, "shipped.json")
VOLATILE = {"wall_time", "real_time_factor", "source", "commit"}
RTOL = 1e-7


def flights():
    """(name, argv after the CLI, output files) of every shipped flight."""
    out = []
    sc = os.path.join(ROOT, "scenarios")
    for f in sorted(os.listdir(sc)):
        if f.endswith(".yaml"):
            name = f[:-5]
            out.append((name, ["run", os.path.join(sc, f), "--quiet", "--no-figures",
                               "--out", "{dir}"], ["trajectory.csv", "summary.json"]))
    out.append(("replay:example-hover",
                ["replay", os.path.join(sc, "example-hover.yaml"), "--quiet", "--inputs",
                 os.path.join(sc, "example-hover-inputs.csv"), "--out", "{dir}/states.csv"],
                ["states.csv"]))
    return out


def leaves(node, path=""):
    if isinstance(node, dict):
        for k, v in node.items():
            if k not in VOLATILE:
                yield from leaves(v, f"{path}.{k}" if path else k)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from leaves(v, f"{path}[{i}]")
    else:
        yield path, node


def fingerprint(path):
    if path.endswith(".json"):
        with open(path) as f:
            data = dict(leaves(json.load(f)))
        text = json.dumps(data, sort_keys=True)
        return {"sha256": hashlib.sha256(text.encode()).hexdigest(), "leaves": data}
    with open(path, "rb") as f:
        sha = hashlib.sha256(f.read()).hexdigest()
    with open(path, newline="") as f:
        rows = csv.reader(f)
        header = next(rows)
        s = [0.0] * len(header)
        s2 = [0.0] * len(header)
        n = 0
        for r in rows:
            n += 1
            for j, v in enumerate(r):
                x = float(v)
                s[j] += x
                s2[j] += x * x
    return {"sha256": sha, "header": header, "rows": n, "sum": s, "sum_sq": s2}


def close(a, b, scale):
    if isinstance(a, float) or isinstance(b, float):
        if isinstance(a, (int, float)) and isinstance(b, (int, float)) and \
                not isinstance(a, bool) and not isinstance(b, bool):
            if math.isnan(a) or math.isnan(b):
                return math.isnan(a) and math.isnan(b)
            return abs(a - b) <= RTOL * max(scale, abs(a), abs(b), 1e-300)
    return a == b


def compare(name, want, got):
    """Problems (empty: numerically equal) of one file's fingerprint."""
    if "leaves" in want:
        w, g = want["leaves"], got["leaves"]
        bad = [f"{name}: key '{k}' is missing" for k in w if k not in g]
        bad += [f"{name}: key '{k}' is new" for k in g if k not in w]
        bad += [f"{name}: '{k}' was {w[k]!r}, now {g[k]!r}" for k in w
                if k in g and not close(w[k], g[k], 0.0)]
        return bad
    if want["header"] != got["header"]:
        return [f"{name}: the columns changed"]
    if want["rows"] != got["rows"]:
        return [f"{name}: {want['rows']} rows before, {got['rows']} now"]
    bad = []
    for j, col in enumerate(want["header"]):
        scale = math.sqrt(max(want["sum_sq"][j], 0.0) * max(want["rows"], 1))
        for key in ("sum", "sum_sq"):
            sc = scale if key == "sum" else max(want["sum_sq"][j], 0.0)
            if not close(want[key][j], got[key][j], sc):
                bad.append(f"{name}: column '{col}' {key} was {want[key][j]!r}, "
                           f"now {got[key][j]!r}")
    return bad


def fly(cli, argv, outdir):
    args = [a.replace("{dir}", outdir) for a in argv]
    r = subprocess.run([cli] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if r.returncode != 0:
        sys.exit(f"golden: `cotrans {' '.join(args)}` exited {r.returncode}: {r.stderr.strip()}")


def measure(cli):
    result = {}
    with tempfile.TemporaryDirectory(prefix="cotrans-golden-") as tmp:
        for name, argv, files in flights():
            d = os.path.join(tmp, name.replace(":", "_"))
            fly(cli, argv, d)
            for f in files:
                result[f"{name}/{f}"] = fingerprint(os.path.join(d, f))
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", required=True, help="the cotrans executable")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true")
    mode.add_argument("--write", action="store_true")
    a = ap.parse_args()
    got = measure(a.cli)
    if a.write:
        with open(GOLDEN, "w") as f:
            json.dump(got, f, indent=0, sort_keys=True)
            f.write("\n")
        print(f"golden: wrote {len(got)} fingerprints to {GOLDEN}")
        return 0
    with open(GOLDEN) as f:
        want = json.load(f)
    problems = [f"{k}: no longer produced" for k in want if k not in got]
    problems += [f"{k}: new output, not in the golden file (run --write)" for k in got
                 if k not in want]
    same = 0
    for k in sorted(set(want) & set(got)):
        if want[k]["sha256"] == got[k]["sha256"]:
            same += 1
        else:
            found = compare(k, want[k], got[k])
            problems += found
            if not found:
                print(f"golden: {k} differs in its bytes but every number agrees to {RTOL:g}")
    for p in problems:
        print(f"golden: FAIL {p}")
    print(f"golden: {same} of {len(want)} outputs bit-identical, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
