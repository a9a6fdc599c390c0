#!/usr/bin/python3
"""Ablation study of the corrected design (docs/paper-notes.md) on the default scenario.

Runs `cotrans run` on scenarios/paper.yaml with every correction on, then once per
correction Ck with `use_Ck: 0` under `controller:` (an option, off by default, once with
`use_Ck: 1`), then the reference-side choices
(Section V's look-ahead formation instead of the balanced one; the formation filter off)
and finally the printed variant (scenarios/paper-printed.yaml). Reads each run's
summary.json and trajectory.csv (docs/outputs.md) and writes docs/ablation.md: a table,
the measured event timeline of every run, and the hand-written notes kept between the
markers below (regeneration keeps them; they name the commit they were measured on).

    /usr/bin/python3 scripts/ablation.py [COTRANS] [--out docs/ablation.md] [--keep DIR]

COTRANS defaults to build/cotrans. Exit status: 0 when the all-on run holds every
constraint, 1 when it does not (or did not run), 2 bad usage.
"""
import argparse
import datetime
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

import numpy as np

try:
    import yaml  # python3-yaml
except ImportError:  # the text edits are then not checked
    yaml = None

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTES_BEGIN = "<!-- notes:begin (hand-written; kept by scripts/ablation.py) -->"
NOTES_END = "<!-- notes:end -->"
LOOKAHEAD = {"rule": "lookahead", "phi": 0.35, "lookahead": 2}
TAIL_OBJECTIVE = 0.1  # m: the design aims at last-10-s max d_eL, d_ei below this


# ----------------------------------------------------------------------------- scenario edits
def _switches(repo, default):
    """{k: description} of the fields `bool name = DEFAULT;  ///< Ck: description` of
    controller.h's struct Corrections."""
    with open(os.path.join(repo, "include/cotrans/control/controller.h")) as f:
        text = f.read()
    block = re.search(r"struct Corrections \{(.*?)\n\};", text, re.S)
    pattern = r"\bbool \w+\s*=\s*%s;\s*///<\s*(C(\d+):.*)" % default
    return {int(k): d.strip() for d, k in re.findall(pattern, block.group(1) if block else "")}


def corrections(repo):
    """The corrections C1..Cn declared in controller.h's struct Corrections, in order: one
    `bool name = true;  ///< Ck: description` each, switched off by the key use_Ck."""
    descr = _switches(repo, "true")
    return sorted(descr), descr


def options(repo):
    """The options among them: `bool name = false;  ///< Ck: ...`, off by default and
    switched on by use_Ck: 1 (one row "with Ck" each)."""
    descr = _switches(repo, "false")
    return sorted(descr), descr


def edit_scenario(text, controller_keys=None, formation=None, formation_keys=None):
    """Scenario text with keys added under controller: / the formation replaced or edited.

    Edits the text (the rest of the file stays byte for byte, comments included); with
    python3-yaml the result is parsed back and checked, and a file whose layout the text
    edit does not recognise is rewritten from its parsed form instead.
    """
    controller_keys = controller_keys or {}
    formation_keys = formation_keys or {}
    try:
        out = edit_text(text, controller_keys, formation, formation_keys)
    except ValueError:
        if yaml is None:
            raise SystemExit("ablation.py: cannot edit the scenario text (install python3-yaml)")
        out = edit_parsed(text, controller_keys, formation, formation_keys)
    if yaml is not None:
        doc = yaml.safe_load(out)
        ctrl = doc.get("controller") or {}
        form = (doc.get("reference") or {}).get("formation") or {}
        ok = all(ctrl.get(k) == v for k, v in controller_keys.items())
        ok = ok and (formation is None or form == dict(formation))
        ok = ok and all(form.get(k) == v for k, v in formation_keys.items())
        if not ok:
            out = edit_parsed(text, controller_keys, formation, formation_keys)
    return out


def edit_text(text, controller_keys, formation, formation_keys):
    out = text
    if controller_keys:
        lines = "".join("  %s: %s\n" % (k, v) for k, v in controller_keys.items())
        out, n = re.subn(r"(?m)^controller:[ \t]*(#.*)?\n", lambda m: m.group(0) + lines, out,
                         count=1)
        if n == 0:
            raise ValueError("controller")
    if formation is not None:
        flow = "{" + ", ".join("%s: %s" % kv for kv in formation.items()) + "}"
        out, n = re.subn(r"(?m)^(\s+)formation:[ \t]*\{[^}\n]*\}",
                         lambda m: m.group(1) + "formation: " + flow, out, count=1)
        if n == 0:
            raise ValueError("formation")
    for k, v in formation_keys.items():
        out, n = re.subn(r"(?m)^(\s+formation:[ \t]*\{[^}\n]*\b%s:\s*)[^,}\s]+" % k,
                         lambda m: m.group(1) + str(v), out, count=1)
        if n == 0:
            raise ValueError("formation." + k)
    return out


def edit_parsed(text, controller_keys, formation, formation_keys):
    doc = yaml.safe_load(text)
    ctrl = doc.get("controller") or {}
    ctrl.update(controller_keys)
    doc["controller"] = ctrl
    ref = doc.setdefault("reference", {})
    if formation is not None:
        ref["formation"] = dict(formation)
    if formation_keys:
        form = ref.get("formation") or {}
        form.update(formation_keys)
        ref["formation"] = form
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def variants(repo, scenario, printed):
    with open(scenario) as f:
        base = f.read()
    ks, descr = corrections(repo)
    rows = [("all corrections on", "every correction on (the default scenario as is; options off)", base)]
    for k in ks:
        rows.append(("without C%d" % k, descr[k], edit_scenario(base, {"use_C%d" % k: 0})))
    oks, odescr = options(repo)
    for k in oks:
        rows.append(("with C%d" % k, odescr[k] + " (an option, off by default)",
                     edit_scenario(base, {"use_C%d" % k: 1})))
    rows.append(("look-ahead formation",
                 "Section V's rule instead of the balanced formation: formation: "
                 "{rule: lookahead, phi: 0.35, lookahead: 2} (no filter)",
                 edit_scenario(base, formation=LOOKAHEAD)))
    rows.append(("formation filter off", "balanced formation with filter_bandwidth: 0",
                 edit_scenario(base, formation_keys={"filter_bandwidth": 0})))
    rows.append(("balanced start", "the formation from t = 0 instead of the blend from the "
                 "initial configuration: formation start: balanced",
                 edit_scenario(base, formation_keys={"start": "balanced"})))
    with open(printed) as f:
        rows.append(("printed variant", "scenarios/paper-printed.yaml (the law as printed, "
                     "look-ahead formation, Section V's gains)", f.read()))
    return rows


# ----------------------------------------------------------------------------- runs
def run_one(cotrans, text, workdir, slug):
    scen = os.path.join(workdir, slug + ".yaml")
    with open(scen, "w") as f:
        f.write(text)
    out = os.path.join(workdir, slug)
    cmd = [cotrans, "run", scen, "--out", out, "--no-figures", "--quiet"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    res = {"rc": proc.returncode, "stderr": proc.stderr.strip(), "out": out, "summary": None,
           "traj": None}
    sp = os.path.join(out, "summary.json")
    if os.path.exists(sp):
        with open(sp) as f:
            res["summary"] = json.load(f)
    tp = os.path.join(out, "trajectory.csv")
    if os.path.exists(tp):
        res["traj"] = read_csv(tp)
    return res


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}


# ----------------------------------------------------------------------------- analysis
def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def n_uavs(tr):
    n = 0
    while ("x%d" % (n + 1)) in tr:
        n += 1
    return n


def first_time(t, mask):
    idx = np.flatnonzero(mask)
    return (float(t[idx[0]]), int(idx[0])) if idx.size else (None, None)


def rise(t, x, level):
    """First sample where x goes above level after having been at or below it (a start
    already above the level is not an event): (time, index) or (None, None)."""
    below = np.flatnonzero(x <= level)
    if not below.size:
        return None, None
    k0 = below[0]
    ts, k = first_time(t[k0:], x[k0:] > level)
    return (ts, k + k0) if ts is not None else (None, None)


ATT_LEVEL = 0.3     # rad, roll/pitch tracking error of a UAV
RATIO_LEVEL = 0.9   # d / Omega of a constraint family


def timeline(tr, summary):
    """Measured events of one run, in time order: list of (time, text)."""
    t = tr["t"]
    n = n_uavs(tr)
    quads = summary["provenance"]["scenario"].get("quadrotors", []) if summary else []
    F_M = np.array([q.get("max_thrust", np.inf) for q in quads] if len(quads) == n
                   else [np.inf] * n)
    ev = []
    F = np.stack([tr["F%d" % i] for i in range(1, n + 1)], 1)
    out_of_range = np.maximum(F - F_M[None, :], -F)
    ts, k = first_time(t, (out_of_range > 0).any(1))
    if ts is not None:
        i = int(np.argmax(out_of_range[k])) + 1
        ev.append((ts, "thrust command of UAV %d leaves [0, F_M] (F_%d = %.1f N)" %
                   (i, i, F[k, i - 1])))
    T = np.stack([tr["T%d" % i] for i in range(1, n + 1)], 1)
    if "slack_count" in tr:
        ts, k = first_time(t, tr["slack_count"] > 0)
        if ts is not None:
            slack = [str(i + 1) for i in range(n) if T[k, i] <= 0.0]
            ev.append((ts, "first slack cable (%s)" % ", ".join(slack) if slack else
                       "first slack cable"))
    att = np.stack([np.hypot(wrap(tr["phi%d" % i] - tr["phid%d" % i]),
                             wrap(tr["theta%d" % i] - tr["thetad%d" % i]))
                    for i in range(1, n + 1)], 1)
    ts, k = rise(t, att.max(1), ATT_LEVEL)
    if ts is not None:
        i = int(np.argmax(att[k])) + 1
        ev.append((ts, "UAV %d roll/pitch error vs. (86)-(87) rises above %.1f rad" %
                   (i, ATT_LEVEL)))
    rho = [("rho_hat_m%d" % i) for i in range(1, n + 1)]
    if all(c in tr for c in rho):
        R = np.stack([tr[c] for c in rho], 1)
        r0 = R[0]
        q = R / r0[None, :]
        for mask, pick, word in ((q > 1.5, np.argmax, "above 1.5x"),
                                 (q < 0.9, np.argmin, "below 0.9x")):
            ts, k = first_time(t, mask.any(1))
            if ts is not None:
                i = int(pick(q[k])) + 1
                ev.append((ts, "rho_hat_m%d %s its start (%.2f -> %.2f)" %
                           (i, word, r0[i - 1], R[k, i - 1])))
    for name, r in constraint_ratios(tr, n).items():
        ts, k = rise(t, r, RATIO_LEVEL)
        if ts is not None:
            ev.append((ts, "%s constraint ratio rises above %.1f" % (name, RATIO_LEVEL)))
    v = summary.get("first_violation") if summary else None
    if v:
        ev.append((v["time"], "%s constraint crossed" % family_text(v["family"], v["indices"])))
    nf = summary.get("numerical_failure") if summary else None
    if nf:
        ev.append((nf["time"], "numerical failure: %s" % nf["message"]))
    ev.sort(key=lambda e: e[0])
    return ev


def constraint_ratios(tr, n):
    """d / Omega per family from the logged plant-side signals (max over members)."""
    fam = {"payload": tr["deL"] / tr["OmegaL"]}
    fam["uav"] = np.max(np.stack([tr["de%d" % i] / tr["Omega%d" % i]
                                  for i in range(1, n + 1)], 1), 1)
    sep = []
    for i in range(1, n + 1):
        for j in range(i + 1, n + 1):
            d = tr["de%d_%d" % (i, j)]
            sep.append(np.maximum(d / tr["OmegaH%d_%d" % (i, j)],
                                  -d / tr["OmegaW%d_%d" % (i, j)]))
    fam["separation"] = np.max(np.stack(sep, 1), 1)
    return fam


def family_text(family, indices):
    return family + (" " + idx(indices) if indices else "")


def idx(indices):
    return "(" + ",".join(str(i) for i in indices) + ")" if indices else ""


def fmt(x, spec="%.3g"):
    return "—" if x is None else spec % x


def big(x):
    return "%.1f" % x if abs(x) < 1e4 else "%.2e" % x


def table_row(name, res):
    s = res["summary"]
    if s is None:
        return "| %s | did not run (exit %d) | %s | | | | | | |" % (
            name, res["rc"], res["stderr"].splitlines()[-1] if res["stderr"] else "")
    nf = s.get("numerical_failure")
    v = s.get("first_violation")
    if nf:
        held = "**aborted**: numerical failure at %.3f s (held until then)" % nf["time"]
    elif s["constraints_held"] and s["completed"]:
        held = "yes"
    elif s["constraints_held"]:
        held = "**not completed** (stopped at %.3f s)" % s["simulated_time"]
    else:
        held = "**no**"
    first = "%s at %.3f s" % (family_text(v["family"], v["indices"]), v["time"]) if v else "—"
    fam = s["families"]
    ratios = " / ".join("%.2f" % fam[f]["worst_ratio"] for f in ("payload", "uav", "separation"))
    e = s["errors"]
    tail = "—"
    if e["d_eL"]["last_10s_max"] is not None:
        tail = "%.3f / %.3f" % (e["d_eL"]["last_10s_max"], e["d_ei"]["last_10s_max"])
        if max(e["d_eL"]["last_10s_max"], e["d_ei"]["last_10s_max"]) >= TAIL_OBJECTIVE:
            tail += " (≥ %g)" % TAIL_OBJECTIVE
    th, ca = s["thrust"], s["cables"]
    return "| %s | %s | %s | %s | %s | %s | %s | %d | %.3f |" % (
        name, held, first, ratios, tail, big(th["max_commanded"]), fmt(ca["min_tension"], "%.2f"),
        ca["slack_events"], th["time_saturated"])


BINARY_INPUTS = ("src/", "include/", "apps/", "scenarios/", "cmake/", "CMakeLists.txt")


def git_state(repo):
    """(HEAD short hash, uncommitted paths that go into the binary, other uncommitted count)."""
    def git(*a):
        p = subprocess.run(["git", "-C", repo] + list(a), capture_output=True, text=True)
        return p.stdout.rstrip("\n") if p.returncode == 0 else ""
    head = git("log", "-1", "--format=%h").strip() or "?"
    paths = [l[3:] for l in git("status", "--porcelain").splitlines() if len(l) > 3]
    inputs = [q for q in paths if q.startswith(BINARY_INPUTS) and "_test" not in q
              and not q.startswith("src/testing/")]
    return head, inputs, len(paths) - len(inputs)


def newer_sources(repo, binary):
    """Source files (src/, include/, apps/, scenarios/) modified after the binary."""
    t_bin = os.path.getmtime(binary)
    found = []
    for top in ("src", "include", "apps", "scenarios"):
        for root, _, files in os.walk(os.path.join(repo, top)):
            for f in files:
                q = os.path.join(root, f)
                if not f.endswith("_test.cc") and os.path.getmtime(q) > t_bin:
                    found.append(os.path.relpath(q, repo))
    return sorted(found)


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:12]


# ----------------------------------------------------------------------------- main
def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cotrans", nargs="?", default=os.path.join(REPO, "build/cotrans"))
    ap.add_argument("--scenario", default=os.path.join(REPO, "scenarios/paper.yaml"))
    ap.add_argument("--printed", default=os.path.join(REPO, "scenarios/paper-printed.yaml"))
    ap.add_argument("--out", default=os.path.join(REPO, "docs/ablation.md"),
                    help="Markdown file to write ('-' for stdout only)")
    ap.add_argument("--keep", help="keep the runs (scenarios and outputs) in this folder")
    ap.add_argument("--only", help="comma-separated row names or slugs (debugging)")
    args = ap.parse_args()
    cotrans = os.path.abspath(args.cotrans)
    if not os.access(cotrans, os.X_OK):
        print("ablation.py: %s is not an executable" % cotrans, file=sys.stderr)
        return 2

    workdir = args.keep or tempfile.mkdtemp(prefix="cotrans-ablation-")
    os.makedirs(workdir, exist_ok=True)
    rows = variants(REPO, args.scenario, args.printed)
    if args.only:
        want = set(args.only.split(","))
        rows = [r for r in rows if r[0] in want or slug_of(r[0]) in want or r is rows[0]]
    results = []
    for name, what, text in rows:
        slug = slug_of(name)
        if args.keep and os.path.exists(os.path.join(workdir, slug)):
            shutil.rmtree(os.path.join(workdir, slug))
        print("ablation: %-22s ..." % name, end="", flush=True, file=sys.stderr)
        res = run_one(cotrans, text, workdir, slug)
        print(" exit %d" % res["rc"], file=sys.stderr)
        results.append((name, what, res))

    head, inputs, others = git_state(REPO)
    stale = newer_sources(REPO, cotrans)
    if stale:
        print("ablation: WARNING: the binary is older than %s" % ", ".join(stale),
              file=sys.stderr)
    commit_bin = "?"
    version = "?"
    for _, _, res in results:
        if res["summary"]:
            commit_bin = res["summary"]["provenance"].get("commit", "?")
            version = res["summary"]["provenance"].get("version", "?")
            break
    md = []
    md.append("# Ablation of the corrected design (generated)")
    md.append("")
    md.append("<!-- Generated by scripts/ablation.py: do not edit except between the notes "
              "markers. -->")
    md.append("Regenerate: `ninja -C BUILD cotrans && /usr/bin/python3 scripts/ablation.py "
              "BUILD/cotrans` (writes this file; exit status 1 if the all-on run crosses a "
              "constraint).")
    md.append("")
    tree = "`%s`" % head
    if inputs:
        tree += (" plus uncommitted changes to the binary's inputs (%s)" % ", ".join(inputs))
    else:
        tree += " with no uncommitted change to the binary's inputs"
    if others:
        tree += " and %d other uncommitted path(s)" % others
    md.append("Made on %s from tree %s; binary `%s` (sha256 %s, version %s, its embedded commit "
              "`%s`)%s." % (datetime.datetime.now().strftime("%Y-%m-%d %H:%M"), tree, cotrans,
                            sha256(cotrans), version, commit_bin,
                            "; **older than %s**" % ", ".join(stale) if stale else
                            ", newer than every non-test source file"))
    md.append("")
    md.append("Scenario: `%s` (Section V, balanced formation, corrected law), 40 s; each row "
              "changes one thing. Ratios are d/Ω (below 1 = held) for payload / UAV / "
              "separation; `last 10 s` is max d_eL / max_i d_ei over t in [30, 40] s (— when the "
              "run stopped earlier); thrust is the commanded (85) before saturation; saturated "
              "time is the time with any command outside [0, F_M]." %
              os.path.relpath(args.scenario, REPO))
    md.append("")
    md.append("| variant | constraints held? | first violation (family, indices, time) | worst "
              "ratio payload / uav / sep | last-10-s max d_eL / d_ei [m] | max commanded thrust "
              "[N] | min tension [N] | slack events | saturated time [s] |")
    md.append("|---|---|---|---|---|---|---|---|---|")
    for name, _, res in results:
        md.append(table_row(name, res))
    md.append("")
    md.append("## What each row changes")
    md.append("")
    for name, what, _ in results:
        md.append("- **%s**: %s" % (name, what))
    md.append("")
    md.append("## Measured events (from each run's trajectory.csv at 100 Hz and summary.json)")
    md.append("")
    md.append("First time of: a thrust command outside [0, F_M]; a slack cable; a UAV's "
              "roll/pitch error against the logged desired attitude (86)-(87) rising above "
              "%.1f rad; an estimate rho_hat_mi above 1.5x or below 0.9x its start (logged "
              "estimates are the raw integrator states; the corrected law uses them clamped to "
              "their projection intervals); a constraint ratio rising above %.1f; the first "
              "crossing; a numerical failure. Times are output samples (100 Hz) except the "
              "crossing and failure times from summary.json." % (ATT_LEVEL, RATIO_LEVEL))
    md.append("")
    for name, _, res in results:
        if res["traj"] is None:
            md.append("- **%s**: no trajectory" % name)
            continue
        ev = timeline(res["traj"], res["summary"])
        text = "; ".join("%.2f s %s" % (t, e) for t, e in ev) if ev else "none"
        md.append("- **%s**: %s." % (name, text))
    md.append("")
    md.append("## What breaks first, and why")
    md.append("")
    table = [l for l in md if l.startswith("| ")]
    table_sha = hashlib.sha256("\n".join(table).encode()).hexdigest()[:12]
    notes = read_notes(args.out) if args.out != "-" else NOTES_BEGIN + "\n" + NOTES_END
    m = re.search(r"table-sha:\s*([0-9a-f]+)", notes)
    if m and m.group(1) != table_sha:
        md.append("**The table has changed since the notes below were written (table-sha %s, "
                  "notes for %s): re-check them against the runs.**" % (table_sha, m.group(1)))
        md.append("")
        print("ablation: WARNING: the table changed since the notes were written",
              file=sys.stderr)
    elif not m:
        md.append("(table-sha of this table: %s; put it in the notes when they are written.)" %
                  table_sha)
        md.append("")
    md.append(notes)
    md.append("")
    doc = "\n".join(md)
    if args.out != "-":
        with open(args.out, "w") as f:
            f.write(doc)
    print(doc)
    if not args.keep:
        shutil.rmtree(workdir, ignore_errors=True)
    else:
        print("ablation: runs kept in %s" % workdir, file=sys.stderr)

    base = results[0][2]["summary"]
    if (base is None or not base["constraints_held"] or not base["completed"]
            or base.get("numerical_failure")):
        print("ablation: FAIL: the all-on run does not hold every constraint", file=sys.stderr)
        return 1
    return 0


def slug_of(name):
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def read_notes(path):
    """The hand-written block of an existing file, or an empty one."""
    try:
        with open(path) as f:
            text = f.read()
    except OSError:
        return NOTES_BEGIN + "\n" + NOTES_END
    a, b = text.find(NOTES_BEGIN), text.find(NOTES_END)
    if a < 0 or b < a:
        return NOTES_BEGIN + "\n" + NOTES_END
    return text[a:b + len(NOTES_END)]


if __name__ == "__main__":
    sys.exit(main())
