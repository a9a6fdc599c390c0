#!/usr/bin/python3
"""Robustness families flown with `cotrans run --summary-only` (docs/robustness.md, "Robust across
teams"): until `cotrans sweep` is available, the measurement behind that section.

  teams: `cotrans init N` (N = 3..8) with vehicle mass log-uniform 0.03..5 kg, thrust-to-weight
         1.7..4 (F_Mi = tw m_i g), cables log-uniform 0.3..4 m, payload/vehicle mass ratio 0.2..3,
         vehicle inertia Section V's x m^(5/3) x (0.1..10, log-uniform), payload inertia the
         generator's x (0.1..10), the team shifted up to 0.4 m and each cable tilted by up to
         0.25 rad (a team that took off where it was);
  paper: Section V (scenarios/paper.yaml) with masses +-20 %, each inertia x (0.1..10), the
         whole team shifted up to 1 m.
Inertias are the plant's only: the controller never sees them. Member k's draw depends only on
(--seed, k). --old gives the former fixed defaults explicitly (and start: balanced).
Prints one line per member and the held count with its 95 % Wilson interval.
Usage: /usr/bin/python3 scripts/robust_families.py teams --bin BUILD/cotrans --n 40 --dur 20
"""
import sys, os, json, math, random, subprocess, yaml, argparse, concurrent.futures as cf

ap = argparse.ArgumentParser()
ap.add_argument("family", choices=["teams", "paper"])
ap.add_argument("--bin", default="build/cotrans")
ap.add_argument("--n", type=int, default=20)
ap.add_argument("--seed", type=int, default=1)
ap.add_argument("--dur", type=float, default=20.0)
ap.add_argument("--jobs", type=int, default=1)
ap.add_argument("--out", default="out/robust-families")
ap.add_argument("--only", type=int, default=-1)
ap.add_argument("--keep", action="store_true")
ap.add_argument("--old", action="store_true", help="the former fixed defaults given explicitly")
ap.add_argument("--set", action="append", default=[], help="controller KEY=VALUE, or start=balanced")
a = ap.parse_args()
os.makedirs(a.out, exist_ok=True)

def init_yaml(N):
    return yaml.safe_load(subprocess.run([a.bin, "init", str(N)], capture_output=True, text=True, check=True).stdout)

PAPER = None
def paper_yaml():
    global PAPER
    if PAPER is None:
        PAPER = yaml.safe_load(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenarios", "paper.yaml")))
    return json.loads(json.dumps(PAPER))

def rot_small(e, ang, rng):
    # tilt unit vector e by up to ang rad in a random direction, keep e_z > 0.5
    import math
    while True:
        v = [e[0] + rng.gauss(0, ang), e[1] + rng.gauss(0, ang), e[2]]
        n = math.sqrt(sum(x*x for x in v)); v = [x/n for x in v]
        if v[2] > 0.6: return v

def member(k):
    rng = random.Random(a.seed * 100003 + k)
    d = {}
    if a.family == "teams":
        N = rng.randint(3, 8)
        s = init_yaml(N)
        m = math.exp(rng.uniform(math.log(0.03), math.log(5.0)))
        tw = rng.uniform(1.7, 4.0)
        l = math.exp(rng.uniform(math.log(0.3), math.log(4.0)))
        ratio = rng.uniform(0.2, 3.0)
        jscale = math.exp(rng.uniform(math.log(0.1), math.log(10.0)))
        jl_scale = math.exp(rng.uniform(math.log(0.1), math.log(10.0)))
        J0 = [0.109, 0.103, 0.0625]
        Jgen = [x * m ** (5.0 / 3.0) for x in J0]
        q = s["quadrotor_defaults"]
        q["mass"] = m; q["max_thrust"] = tw * m * 9.81; q["cable_length"] = l
        q["inertia"] = [x * jscale for x in Jgen]
        mL0 = s["payload"]["mass"]
        s["payload"]["mass"] = ratio * m
        s["payload"]["inertia"] = [x * ratio * m / mL0 * jl_scale for x in s["payload"]["inertia"]]
        off = [rng.uniform(-1, 1) for _ in range(3)]
        n = math.sqrt(sum(x*x for x in off)); r = rng.uniform(0, 0.4)
        off = [x / n * r for x in off]
        s["payload"]["position"] = [p + o for p, o in zip(s["payload"]["position"], off)]
        tilt = rng.uniform(0, 0.25)
        for qq in s["quadrotors"]:
            qq["cable_direction"] = rot_small(qq["cable_direction"], tilt, rng)
        d = dict(N=N, m=m, tw=tw, l=l, ratio=ratio, J=jscale, JL=jl_scale, off=r, tilt=tilt)
    else:
        s = paper_yaml()
        m = [rng.uniform(0.8, 1.2) for _ in range(4)]
        js = [math.exp(rng.uniform(math.log(0.1), math.log(10.0))) for _ in range(4)]
        jl = math.exp(rng.uniform(math.log(0.1), math.log(10.0)))
        s["payload"]["mass"] = 2.0 * rng.uniform(0.8, 1.2)
        s["payload"]["inertia"] = [x * jl for x in s["payload"]["inertia"]]
        for i, qq in enumerate(s["quadrotors"]):
            qq["mass"] = m[i]; qq["inertia"] = [x * js[i] for x in [0.109, 0.103, 0.0625]]
        off = [rng.uniform(-1, 1) for _ in range(3)]
        n = math.sqrt(sum(x*x for x in off)); r = rng.uniform(0, 1.0)
        off = [x / n * r for x in off]
        s["payload"]["position"] = [p + o for p, o in zip(s["payload"]["position"], off)]
        d = dict(J=js, JL=jl, off=r)
    s["duration"] = a.dur
    if a.old:
        c = s.setdefault("controller", {}) or {}
        c.update(dict(rho_hat_Ji0=0.05, rho_Ji_min=0.005, rho_Ji_max=1.0, rho_hat_JL0=0.5, rho_JL_min=0.01,
                      rho_JL_max=5.0, a_max_i=6.0, a_br_i=4.0, a_max_L=4.0, a_br_L=4.0, k_sw_i=0.5, n_rhoJi=0.15,
                      n_rhoJL=0.25, K_2L=6.0, kappa_L=0.02, n_delta1L=0.25, n_rhomi=0.005, use_C10=0))
        s["controller"] = c
        s["reference"].setdefault("formation", {})["start"] = "balanced"
    for kv in a.set:
        k, v = kv.split("=", 1)
        if k == "start":
            s["reference"].setdefault("formation", {})["start"] = v
        else:
            c = s.get("controller") or {}
            c[k] = float(v)
            s["controller"] = c
    path = f"{a.out}/m{k}.yaml"
    yaml.safe_dump(s, open(path, "w"))
    o = f"{a.out}/m{k}"
    p = subprocess.run([a.bin, "run", path, "--summary-only", "--out", o, "--force", "--quiet"], capture_output=True, text=True)
    verdict, why = "?", ""
    if p.returncode == 2:
        verdict, why = "refused", p.stderr.strip().splitlines()[-1][:200]
    else:
        try:
            j = json.load(open(o + "/summary.json"))
        except Exception as e:
            return k, d, "error", p.stderr[-300:]
        r = j.get("result", j)
        nf = r.get("numerical_failure") if isinstance(r, dict) else None
        held = r.get("constraints_held") if isinstance(r, dict) else None
        if nf: verdict, why = "failed", str(nf)[:200]
        elif held: verdict = "held"
        else:
            verdict = "crossed"; why = json.dumps(r.get("first_violation"))[:200]
        d["maxF"] = (r.get("thrust") or {}).get("max_commanded")
    if not a.keep:
        os.remove(path)
    return k, d, verdict, why

ks = [a.only] if a.only >= 0 else range(a.n)
cnt = {}
with cf.ThreadPoolExecutor(a.jobs) as ex:
    for k, d, v, why in ex.map(member, ks):
        cnt[v] = cnt.get(v, 0) + 1
        dd = {x: (round(y, 3) if isinstance(y, float) else y) for x, y in d.items()}
        print(k, v, dd, why, flush=True)
n = sum(cnt.values()); h = cnt.get("held", 0)
z = 1.96
def wilson(h, n):
    if n == 0: return (0, 0)
    p = h / n; den = 1 + z*z/n; c = p + z*z/(2*n); w = z*math.sqrt(p*(1-p)/n + z*z/(4*n*n))
    return ((c - w)/den, (c + w)/den)
print("COUNTS", cnt, "held %d/%d" % (h, n), "wilson95 %.3f-%.3f" % wilson(h, n))
