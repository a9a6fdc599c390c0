#!/usr/bin/env python3
"""Figures of a finished cotrans run: the paper's Figures 4-10 and more.

    python3 plot.py DIR [--out FIGDIR] [--format png] [--format pdf]

Reads DIR/trajectory.csv (the header is the source of truth: columns are looked up by name,
extra ones are ignored) and DIR/summary.json (the resolved scenario in
provenance.scenario: payload shape, attachment points, obstacles, thrust limits), and writes
FIGDIR (default DIR/figures) / figNN_<name>.png and .pdf:

  fig04_initial_configuration   Figure 4: payload, attachment points, cables, UAVs at t = 0
  fig05_trajectories            Figure 5: payload and UAV paths, references, obstacles
  fig06_tracking_errors         Figure 6: d_eL with Omega_dHL, d_ei with Omega_dHi
  fig07_separation_errors       Figure 7: d_eij between -Omega_Wij and Omega_Hij
  fig08_attitudes               Figure 8: Theta_L, Theta_i and their references
  fig09_thrusts                 Figure 9: F_i commanded and applied, the limit F_Mi
  fig10_torques                 Figure 10: tau_phi_i, tau_theta_i, tau_psi_i
  fig11_tensions                cable tensions T_i and desired tensions T_di
  fig12_adaptive_estimates      every column whose name contains "hat"
  fig13_normalised_margins      d / Omega per constraint family, max over members

3-D views draw height = -z upwards (the world z axis points down, docs/notation.md) and
reverse the y axis, which keeps the picture a proper rotation of the world (not a mirror).
The payload is drawn as its scenario shape (payload.shape: box or prism), else as the convex
hull of its attachment points; never from its inertia.

Exit status: 0 figures written; 2 bad input; 3 numpy or matplotlib missing.
"""
import argparse
import itertools
import json
import math
import os
import re
import sys

EXIT_BAD_INPUT = 2
EXIT_NO_MATPLOTLIB = 3

np = plt = Poly3DCollection = None  # imported by load_libraries(), after the input is checked
COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
          "#bcbd22", "#17becf"]  # matplotlib's tab10
PAYLOAD_COLOR = "0.1"
BOUND_COLOR = "#c00000"
LOWER_COLOR = "#7030a0"


def load_libraries():
    """Imports numpy and matplotlib (Agg backend); exits with EXIT_NO_MATPLOTLIB if missing."""
    global np, plt, Poly3DCollection
    try:
        import numpy
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection as P3
    except ImportError as exc:  # reported by cotrans as "figures not drawn: ..."
        name = getattr(exc, "name", None) or str(exc)
        print(f"plot.py: the Python module '{name}' is missing; install Debian's python3-numpy and "
              f"python3-matplotlib (apt-get install python3-numpy python3-matplotlib)", file=sys.stderr)
        sys.exit(EXIT_NO_MATPLOTLIB)
    np, plt, Poly3DCollection = numpy, matplotlib.pyplot, P3


def uav_color(i):
    return COLORS[(i - 1) % len(COLORS)]


class Run:
    """The log of one run, its columns looked up by name."""

    def __init__(self, folder):
        csv_path = os.path.join(folder, "trajectory.csv")
        if not os.path.isfile(csv_path):
            raise ValueError(f"{csv_path} not found (is {folder} the output folder of `cotrans run`?)")
        with open(csv_path) as f:
            header = f.readline().strip()
        self.names = [c.strip() for c in header.split(",")]
        data = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2, comments="#")
        if data.shape[0] == 0 or data.shape[1] != len(self.names):
            raise ValueError(f"{csv_path} has no rows or its rows do not match its header")
        self.cols = {n: data[:, k] for k, n in enumerate(self.names)}
        if "t" not in self.cols:
            raise ValueError(f"{csv_path} has no time column 't'")
        self.t = self.cols["t"]
        self.summary = {}
        summary_path = os.path.join(folder, "summary.json")
        if os.path.isfile(summary_path):
            try:
                with open(summary_path) as f:
                    self.summary = json.load(f)
            except (OSError, ValueError) as exc:
                print(f"plot.py: warning: {summary_path} unreadable ({exc}); drawing without it",
                      file=sys.stderr)
        prov = self.summary.get("provenance") if isinstance(self.summary, dict) else None
        scen = prov.get("scenario") if isinstance(prov, dict) else None
        self.scenario = scen if isinstance(scen, dict) else {}
        self.n = 0
        while f"x{self.n + 1}" in self.cols:
            self.n += 1
        self.uavs = list(range(1, self.n + 1))
        self.pairs = [(i, j) for i in self.uavs for j in self.uavs if i < j and f"de{i}_{j}" in self.cols]
        self.hats = [c for c in self.names if "hat" in c]

    def has(self, *names):
        return all(n in self.cols for n in names)

    def col(self, name):
        return self.cols.get(name)

    def quad(self, i):
        q = self.scenario.get("quadrotors")
        return q[i - 1] if isinstance(q, list) and i - 1 < len(q) and isinstance(q[i - 1], dict) else {}

    def attachments(self):
        out = []
        for i in self.uavs:
            a = self.quad(i).get("attachment")
            out.append(np.array(a, float) if isinstance(a, list) and len(a) == 3 else None)
        return out

    def name(self):
        s = self.summary if isinstance(self.summary, dict) else {}
        prov = s.get("provenance") if isinstance(s.get("provenance"), dict) else {}
        return s.get("scenario_name") or prov.get("name") or ""


# ---------------------------------------------------------------- geometry (world frame W)

def rotation(phi, theta, psi):
    """R(Theta) of eq. (3): ZYX Euler angles, body -> world."""
    cf, sf, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    return np.array([[ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
                     [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
                     [-st, sf * ct, cf * ct]])


def hull2d(points):
    """Convex hull of 2-D points, counter-clockwise (monotone chain)."""
    pts = sorted(set(map(tuple, points)))
    if len(pts) < 3:
        return [np.array(p) for p in pts]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return [np.array(p) for p in lower[:-1] + upper[:-1]]


def hull_faces(points):
    """Faces (lists of vertices) of the convex hull of a few 3-D points, payload frame.

    Brute force (a face is a plane through three points with every point on one side), fine
    for the handful of attachment points of a team; coplanar points give one flat polygon.
    """
    p = np.asarray(points, float)
    if len(p) < 3:
        return []
    c = p.mean(axis=0)
    span = max(np.linalg.norm(p - c, axis=1).max(), 1e-12)
    faces = {}
    for a, b, d in itertools.combinations(range(len(p)), 3):
        n = np.cross(p[b] - p[a], p[d] - p[a])
        if np.linalg.norm(n) < 1e-9 * span * span:
            continue
        n = n / np.linalg.norm(n)
        s = (p - p[a]) @ n
        tol = 1e-9 * span
        if (s <= tol).all() or (s >= -tol).all():
            key = tuple(np.round(n * (1 if (s <= tol).all() else -1), 9))
            on = [k for k in range(len(p)) if abs(s[k]) <= tol]
            faces[key] = (n, on)
    if not faces:
        return []
    out = []
    for n, on in faces.values():
        # Order the face's points around its centre, in the face plane.
        q = p[on]
        qc = q.mean(axis=0)
        u = q[0] - qc
        if np.linalg.norm(u) < 1e-12:
            continue
        u /= np.linalg.norm(u)
        v = np.cross(n, u)
        ring = hull2d([((x - qc) @ u, (x - qc) @ v) for x in q])
        out.append([qc + r[0] * u + r[1] * v for r in ring])
    return out


def payload_faces(run):
    """(faces in the payload frame L, kind): the scenario shape, else the attachment hull."""
    payload = run.scenario.get("payload") if isinstance(run.scenario.get("payload"), dict) else {}
    shape = payload.get("shape") if isinstance(payload.get("shape"), dict) else {}
    box = shape.get("box")
    if isinstance(box, list) and len(box) == 3:
        hx, hy, hz = (0.5 * float(v) for v in box)
        v = np.array([[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
        return [[v[k] for k in f] for f in quads], "box"
    prism = shape.get("prism")
    if isinstance(prism, dict) and isinstance(prism.get("vertices"), list) and len(prism["vertices"]) >= 3:
        h = 0.5 * float(prism.get("height", 0.05))
        ring = [np.array(v, float) for v in prism["vertices"]]
        bottom = [np.array([x, y, -h]) for x, y in ring]
        top = [np.array([x, y, h]) for x, y in ring]
        faces = [bottom, top]
        for k in range(len(ring)):
            m = (k + 1) % len(ring)
            faces.append([bottom[k], bottom[m], top[m], top[k]])
        return faces, "prism"
    pts = [a for a in run.attachments() if a is not None]
    return hull_faces(pts), "convex hull of the attachment points"


def to_view(p):
    """World point(s) -> plotted coordinates (x, y, height = -z)."""
    p = np.asarray(p, float)
    return np.stack([p[..., 0], p[..., 1], -p[..., 2]], axis=-1)


def setup_3d(ax, points):
    """Labels, equal scale on all axes, and the y axis reversed (proper view, see header)."""
    pts = to_view(np.asarray(points, float).reshape(-1, 3))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * max((hi - lo).max(), 1.0) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] + half, centre[1] - half)  # reversed: right-handed with -z up
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel(r"$x$ [m]")
    ax.set_ylabel(r"$y$ [m]")
    ax.set_zlabel(r"height $-z$ [m]")


def draw_payload(ax, run, k, faces, alpha=0.55, edge="0.2"):
    c = run.cols
    R = rotation(c["phiL"][k], c["thetaL"][k], c["psiL"][k]) if run.has("phiL", "thetaL", "psiL") else np.eye(3)
    pL = np.array([c["xL"][k], c["yL"][k], c["zL"][k]])
    polys = [to_view([pL + R @ v for v in f]) for f in faces]
    if polys:
        ax.add_collection3d(Poly3DCollection(polys, facecolor="#8d99ae", edgecolor=edge, linewidths=0.6, alpha=alpha))
    return pL, R


def draw_quadrotor(ax, run, i, k, arm):
    """Plus-frame quadrotor (rotors front, right, rear, left, as in Remark 8) at sample k."""
    c = run.cols
    p = np.array([c[f"x{i}"][k], c[f"y{i}"][k], c[f"z{i}"][k]])
    R = rotation(c[f"phi{i}"][k], c[f"theta{i}"][k], c[f"psi{i}"][k]) if run.has(f"phi{i}", f"theta{i}", f"psi{i}") else np.eye(3)
    col = uav_color(i)
    rotors = [np.array(v) * arm for v in ((1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0))]
    for a, b in ((0, 2), (1, 3)):
        seg = to_view([p + R @ rotors[a], p + R @ rotors[b]])
        ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color="0.2", lw=1.2)
    ang = np.linspace(0, 2 * np.pi, 24)
    for r in rotors:
        ring = to_view([p + R @ (r + 0.45 * arm * np.array([math.cos(a), math.sin(a), 0])) for a in ang])
        ax.plot(ring[:, 0], ring[:, 1], ring[:, 2], color=col, lw=1.0)
    return p


def draw_obstacles(ax, run):
    obs = run.scenario.get("obstacles")
    if not isinstance(obs, list):
        return 0
    count = 0
    ang = np.linspace(0, 2 * np.pi, 40)
    for ob in obs:
        if not isinstance(ob, dict) or not isinstance(ob.get("center"), list) or not ob.get("radius"):
            continue
        cx, cy = (float(v) for v in ob["center"][:2])
        r = float(ob["radius"])
        z = ob.get("z") if isinstance(ob.get("z"), list) and len(ob["z"]) == 2 else [0.0, 1.0]
        hgt = np.array([-float(z[0]), -float(z[1])])
        A, H = np.meshgrid(ang, hgt)
        ax.plot_surface(cx + r * np.cos(A), cy + r * np.sin(A), H, color="#b08968", alpha=0.35,
                        linewidth=0, shade=True)
        count += 1
    return count


def arm_length(run):
    rotor = run.quad(1).get("rotor") if isinstance(run.quad(1).get("rotor"), dict) else {}
    return float(rotor.get("arm_length", 0.2))


# ---------------------------------------------------------------- figures

def grid(n, cols=None):
    cols = cols or min(n, 3 if n > 4 else 2 if n > 1 else 1)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), sharex=True, squeeze=False)
    flat = axes.ravel()
    for ax in flat[n:]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel(r"$t$ [s]")
    for r in range(rows - 1):  # bottom visible panel of each column gets the time label too
        for cidx in range(cols):
            if r * cols + cidx < n and (r + 1) * cols + cidx >= n:
                axes[r][cidx].set_xlabel(r"$t$ [s]")
                axes[r][cidx].xaxis.set_tick_params(labelbottom=True)
    return fig, flat[:n]


def figure_3d(figsize):
    """A figure with one 3-D axes (see setup_3d for its limits and labels)."""
    fig = plt.figure(figsize=figsize)
    return fig, fig.add_subplot(projection="3d")


def style_panel(ax, ylabel=None, fontsize=7, loc="upper right", ncol=1):
    """What every time-series panel shares: its y label, a light grid, a small legend."""
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=fontsize, loc=loc, ncol=ncol)


def finish(fig, text, run):
    """Titles the figure (with the scenario's name) and lays it out; returns it."""
    name = run.name()
    fig.suptitle(f"{text}" + (f"  ({name})" if name else ""), fontsize=11)
    fig.tight_layout()
    return fig


def fig04_initial(run):
    faces, kind = payload_faces(run)
    fig, ax = figure_3d((7, 6.2))
    pL, R = draw_payload(ax, run, 0, faces)
    pts = [pL]
    arm = arm_length(run)
    for i, r in zip(run.uavs, run.attachments()):
        p = draw_quadrotor(ax, run, i, 0, arm)
        pts.append(p)
        if r is not None:
            a = pL + R @ r
            seg = to_view([p, a])
            ax.plot(seg[:, 0], seg[:, 1], seg[:, 2], color=uav_color(i), lw=1.2)
            av = to_view(a)
            ax.scatter([av[0]], [av[1]], [av[2]], color=uav_color(i), s=18, depthshade=False)
            ax.text(av[0], av[1], av[2], f"  $r_{{{i}}}$", fontsize=8)
            pts.append(a)
        pv = to_view(p)
        ax.text(pv[0], pv[1], pv[2] + 0.15, f"UAV {i}", fontsize=8, color=uav_color(i))
    setup_3d(ax, pts)
    ax.set_title(f"Fig. 4: initial configuration at $t = {run.t[0]:g}$ s\n(payload: {kind})", fontsize=10)
    return fig


def fig05_trajectories(run):
    if not run.has("xL", "yL", "zL"):
        return None
    faces, kind = payload_faces(run)
    fig, ax = figure_3d((8, 7))
    c = run.cols
    pts = [np.stack([c["xL"], c["yL"], c["zL"]], 1)]
    v = to_view(pts[0])
    ax.plot(v[:, 0], v[:, 1], v[:, 2], color=PAYLOAD_COLOR, lw=1.6, label="payload $p_L$")
    if run.has("xdL", "ydL", "zdL"):
        d = to_view(np.stack([c["xdL"], c["ydL"], c["zdL"]], 1))
        ax.plot(d[:, 0], d[:, 1], d[:, 2], color=PAYLOAD_COLOR, lw=1.0, ls="--", label="reference $p_{dL}$")
    for i in run.uavs:
        p = np.stack([c[f"x{i}"], c[f"y{i}"], c[f"z{i}"]], 1)
        pts.append(p)
        v = to_view(p)
        ax.plot(v[:, 0], v[:, 1], v[:, 2], color=uav_color(i), lw=1.1, label=f"UAV {i} $p_{{{i}}}$")
        if run.has(f"xd{i}", f"yd{i}", f"zd{i}"):
            d = to_view(np.stack([c[f"xd{i}"], c[f"yd{i}"], c[f"zd{i}"]], 1))
            ax.plot(d[:, 0], d[:, 1], d[:, 2], color=uav_color(i), lw=0.8, ls="--")
    # The payload's shape at the start, the middle and the end.
    for k in sorted({0, len(run.t) // 2, len(run.t) - 1}):
        draw_payload(ax, run, k, faces, alpha=0.45)
    n_obs = draw_obstacles(ax, run)
    setup_3d(ax, np.concatenate(pts))
    ax.legend(loc="upper left", fontsize=7, ncol=2)
    ax.set_title("Fig. 5: trajectories of the payload and the UAVs (dashed: references)"
                 + (f"\n{n_obs} obstacles (cylinders)" if n_obs else ""), fontsize=10)
    return fig


def fig06_tracking(run):
    members = ([("L", "deL", "OmegaL", r"d_{eL}", r"\Omega_{dHL}", PAYLOAD_COLOR)] if run.has("deL", "OmegaL") else [])
    members += [(str(i), f"de{i}", f"Omega{i}", f"d_{{e{i}}}", f"\\Omega_{{dH{i}}}", uav_color(i))
                for i in run.uavs if run.has(f"de{i}", f"Omega{i}")]
    if not members:
        return None
    fig, axes = grid(len(members))
    for ax, (_, d, om, sd, so, col) in zip(axes, members):
        ax.plot(run.t, run.cols[d], color=col, lw=1.3, label=f"${sd}$")
        ax.plot(run.t, run.cols[om], color=BOUND_COLOR, lw=1.0, ls="--", label=f"${so}$")
        ax.set_ylim(bottom=0)
        style_panel(ax, f"${sd}$ [m]", fontsize=8)
    return finish(fig, r"Fig. 6: LOS tracking errors $d_{eL}$ with $\Omega_{dHL}$ and $d_{ei}$ with $\Omega_{dHi}$", run)


def fig07_separation(run):
    pairs = [(i, j) for i, j in run.pairs if run.has(f"OmegaH{i}_{j}", f"OmegaW{i}_{j}")]
    if not pairs:
        return None
    if len(pairs) > 12:  # a big team: every pair in one panel with the bounds' envelope
        fig, axes = grid(1)
        ax = axes[0]
        d = np.array([run.cols[f"de{i}_{j}"] for i, j in pairs])
        if len(pairs) <= 60:
            for k in range(len(pairs)):
                ax.plot(run.t, d[k], lw=0.6, color=COLORS[k % len(COLORS)])
        else:  # very many pairs: their envelope
            ax.fill_between(run.t, d.min(0), d.max(0), color="#1f77b4", alpha=0.4, label=r"range of $d_{eij}$")
        ax.plot(run.t, np.min([run.cols[f"OmegaH{i}_{j}"] for i, j in pairs], 0), color=BOUND_COLOR, ls="--", label=r"$\min\ \Omega_{Hij}$")
        ax.plot(run.t, -np.min([run.cols[f"OmegaW{i}_{j}"] for i, j in pairs], 0), color=LOWER_COLOR, ls="--", label=r"$-\min\ \Omega_{Wij}$")
        style_panel(ax, r"$d_{eij}$ [m]", fontsize=8, loc="best")
    else:
        fig, axes = grid(len(pairs), cols=3 if len(pairs) > 4 else 2)
        for ax, (i, j) in zip(axes, pairs):
            ax.plot(run.t, run.cols[f"de{i}_{j}"], color="#1f77b4", lw=1.3, label=f"$d_{{e{i}{j}}}$")
            ax.plot(run.t, run.cols[f"OmegaH{i}_{j}"], color=BOUND_COLOR, lw=1.0, ls="--", label=f"$\\Omega_{{H{i}{j}}}$")
            ax.plot(run.t, -run.cols[f"OmegaW{i}_{j}"], color=LOWER_COLOR, lw=1.0, ls="--", label=f"$-\\Omega_{{W{i}{j}}}$")
            ax.axhline(0, color="0.6", lw=0.5)
            style_panel(ax, f"$d_{{e{i}{j}}}$ [m]")
    return finish(fig, r"Fig. 7: inter-UAV distance errors $d_{eij}$ with $\Omega_{Hij}$ and $-\Omega_{Wij}$", run)


def fig08_attitudes(run):
    bodies = []
    if run.has("phiL", "thetaL", "psiL"):
        bodies.append(("payload", "L", "phiL", "thetaL", "psiL", "phidL", "thetadL", "psidL"))
    for i in run.uavs:
        if run.has(f"phi{i}", f"theta{i}", f"psi{i}"):
            bodies.append((f"UAV {i}", str(i), f"phi{i}", f"theta{i}", f"psi{i}", f"phid{i}", f"thetad{i}", f"psid{i}"))
    if not bodies:
        return None
    fig, axes = grid(len(bodies))
    for ax, (label, s, *names) in zip(axes, bodies):
        for k, (sym, col) in enumerate(((r"\phi", COLORS[0]), (r"\theta", COLORS[1]), (r"\psi", COLORS[2]))):
            ax.plot(run.t, run.cols[names[k]], color=col, lw=1.2, label=f"${sym}_{{{s}}}$")
            ref = run.col(names[k + 3])
            if ref is not None:
                ax.plot(run.t, ref, color=col, lw=0.9, ls="--", label=f"${sym}_{{d{s}}}$")
        ax.set_title(label, fontsize=9)
        style_panel(ax, f"$\\Theta_{{{s}}}$ [rad]", ncol=2)
    return finish(fig, r"Fig. 8: attitudes of the payload and the UAVs (dashed: references)", run)


def fig09_thrusts(run):
    uavs = [i for i in run.uavs if run.has(f"F{i}") or run.has(f"Fsat{i}")]
    if not uavs:
        return None
    fig, axes = grid(len(uavs))
    for ax, i in zip(axes, uavs):
        if run.has(f"F{i}"):
            ax.plot(run.t, run.cols[f"F{i}"], color=uav_color(i), lw=0.9, ls="--", label=f"commanded $F_{{{i}}}$")
        if run.has(f"Fsat{i}"):
            ax.plot(run.t, run.cols[f"Fsat{i}"], color=uav_color(i), lw=1.3, label=f"applied sat$(F_{{{i}}})$")
        fm = run.quad(i).get("max_thrust")
        if isinstance(fm, (int, float)):
            ax.axhline(fm, color=BOUND_COLOR, lw=1.0, ls=":", label=f"$F_{{M{i}}} = {fm:g}$ N")
        style_panel(ax, f"$F_{{{i}}}$ [N]")
    return finish(fig, r"Fig. 9: thrusts $F_i$ with the saturation limit $F_{Mi}$", run)


def fig10_torques(run):
    comps = [(ax_, sym) for ax_, sym in (("x", r"\tau_{\phi"), ("y", r"\tau_{\theta"), ("z", r"\tau_{\psi"))
             if any(run.has(f"tau{ax_}{i}") for i in run.uavs)]
    if not comps:
        return None
    fig, axes = grid(len(comps), cols=1)
    fig.set_size_inches(8, 2.4 * len(comps))
    for ax, (a, sym) in zip(axes, comps):
        for i in run.uavs:
            if run.has(f"tau{a}{i}"):
                ax.plot(run.t, run.cols[f"tau{a}{i}"], color=uav_color(i), lw=1.0, label=f"${sym} {i}}}$")
        style_panel(ax, f"${sym} i}}$ [N m]", ncol=min(4, run.n))
    return finish(fig, r"Fig. 10: torques $\tau_{\phi i}$, $\tau_{\theta i}$, $\tau_{\psi i}$", run)


def fig11_tensions(run):
    uavs = [i for i in run.uavs if run.has(f"T{i}") or run.has(f"Td{i}")]
    if not uavs:
        return None
    fig, axes = grid(len(uavs))
    for ax, i in zip(axes, uavs):
        if run.has(f"T{i}"):
            ax.plot(run.t, run.cols[f"T{i}"], color=uav_color(i), lw=1.2, label=f"actual $T_{{{i}}}$")
        if run.has(f"Td{i}"):
            ax.plot(run.t, run.cols[f"Td{i}"], color="0.25", lw=0.9, ls="--", label=f"desired $T_{{d{i}}}$")
        style_panel(ax, f"$T_{{{i}}}$ [N]")
    return finish(fig, r"Cable tensions $T_i$ (actual) and $T_{di} = \|t_{di}\|$ (desired, eq. (35))", run)


GREEK = {"delta": r"\delta", "rho": r"\rho", "zeta": r"\zeta", "eta": r"\eta", "sigma": r"\sigma"}


def hat_label(name):
    """delta_hat_1L -> $\\hat{\\delta}_{1L}$, rho_hat_m1 -> $\\hat{\\rho}_{m1}$."""
    m = re.match(r"^([A-Za-z]+)_hat_?(.*)$", name)
    if not m:
        return name.replace("_", r"\_")
    sym = GREEK.get(m.group(1), m.group(1))
    sub = m.group(2).replace("_", "")
    return f"$\\hat{{{sym}}}_{{{sub}}}$" if sub else f"$\\hat{{{sym}}}$"


def estimate_groups(hats):
    """One panel per estimate kind: the payload's (names ending in L), and each per-vehicle
    estimate with its vehicle index stripped (rho_hat_m1, rho_hat_m2 -> rho_hat_m)."""
    groups = {}
    for c in hats:
        m = re.match(r"^(.*?)(\d+)$", c)
        key = "payload" if c.endswith("L") else (m.group(1) if m else c)
        groups.setdefault(key, []).append(c)
    return groups


def fig12_estimates(run):
    if not run.hats:
        return None
    groups = estimate_groups(run.hats)
    fig, axes = grid(len(groups))
    for ax, (key, cols) in zip(axes, groups.items()):
        for k, c in enumerate(cols):
            m = re.match(r"^.*?(\d+)$", c)
            col = uav_color(int(m.group(1))) if m and key != "payload" else COLORS[k % len(COLORS)]
            ax.plot(run.t, run.cols[c], color=col, lw=1.1, label=hat_label(c))
        if key == "payload":
            ax.set_title("payload estimates", fontsize=9)
        else:
            ax.set_title(hat_label(key if key.endswith("i") else key + "i"), fontsize=9)
        style_panel(ax, loc="best", ncol=2)
    return finish(fig, "Adaptive estimates (eqs. (22), (29)-(31), (43)-(44), (60)-(61))", run)


def margins(run):
    """d / Omega per family, max over members (eqs. (11)-(13) as ratio < 1)."""
    out = {}
    if run.has("deL", "OmegaL"):
        out["payload"] = run.cols["deL"] / run.cols["OmegaL"]
    u = [run.cols[f"de{i}"] / run.cols[f"Omega{i}"] for i in run.uavs if run.has(f"de{i}", f"Omega{i}")]
    if u:
        out["uav"] = np.max(u, axis=0)
    s = []
    for i, j in run.pairs:
        if run.has(f"OmegaH{i}_{j}", f"OmegaW{i}_{j}"):
            d = run.cols[f"de{i}_{j}"]
            s.append(np.maximum(d / run.cols[f"OmegaH{i}_{j}"], -d / run.cols[f"OmegaW{i}_{j}"]))
    if s:
        out["separation"] = np.max(s, axis=0)
    return out


def fig13_margins(run):
    m = margins(run)
    if not m:
        return None
    fig, ax = plt.subplots(figsize=(8, 3.6))
    labels = {"payload": r"payload $d_{eL}/\Omega_{dHL}$",
              "uav": r"UAVs $\max_i\ d_{ei}/\Omega_{dHi}$",
              "separation": r"pairs $\max_{ij}\ \max(d_{eij}/\Omega_{Hij},\ -d_{eij}/\Omega_{Wij})$"}
    colors = {"payload": PAYLOAD_COLOR, "uav": COLORS[0], "separation": COLORS[2]}
    fams = run.summary.get("families", {}) if isinstance(run.summary, dict) else {}
    for key, r in m.items():
        worst = fams.get(key, {}).get("worst_ratio") if isinstance(fams.get(key), dict) else None
        extra = f" (worst {worst:.3f})" if isinstance(worst, (int, float)) else ""
        ax.plot(run.t, r, color=colors[key], lw=1.4, label=labels[key] + extra)
    ax.axhline(1.0, color=BOUND_COLOR, ls="--", lw=1.0, label="bound (ratio 1)")
    ax.set_ylim(0, max(1.1, min(2.0, max(float(np.nanmax(r)) for r in m.values()) * 1.05)))
    ax.set_xlabel(r"$t$ [s]")
    style_panel(ax, r"$d/\Omega$ [-]", fontsize=8)
    return finish(fig, "Normalised constraint margins (below 1: constraint held)", run)


FIGURES = [
    ("fig04_initial_configuration", fig04_initial),
    ("fig05_trajectories", fig05_trajectories),
    ("fig06_tracking_errors", fig06_tracking),
    ("fig07_separation_errors", fig07_separation),
    ("fig08_attitudes", fig08_attitudes),
    ("fig09_thrusts", fig09_thrusts),
    ("fig10_torques", fig10_torques),
    ("fig11_tensions", fig11_tensions),
    ("fig12_adaptive_estimates", fig12_estimates),
    ("fig13_normalised_margins", fig13_margins),
]


def main(argv=None):
    ap = argparse.ArgumentParser(description="Figures of a cotrans run (the paper's Figures 4-10 and more).")
    ap.add_argument("dir", help="output folder of `cotrans run` (holds trajectory.csv, summary.json)")
    ap.add_argument("--out", help="folder for the figures (default DIR/figures)")
    ap.add_argument("--format", action="append", choices=["png", "pdf", "svg"],
                    help="file format, repeatable (default: png and pdf)")
    ap.add_argument("--only", action="append", help="draw only figures whose name contains this")
    args = ap.parse_args(argv)
    csv_path = os.path.join(args.dir, "trajectory.csv")
    if not os.path.isfile(csv_path):
        print(f"plot.py: {csv_path} not found (is {args.dir} the output folder of `cotrans run`?)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    load_libraries()
    try:
        run = Run(args.dir)
    except (ValueError, OSError) as exc:
        print(f"plot.py: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if run.n == 0 or not run.has("xL", "yL", "zL"):
        print(f"plot.py: {args.dir}/trajectory.csv has no payload or UAV position columns", file=sys.stderr)
        return EXIT_BAD_INPUT
    out = args.out or os.path.join(args.dir, "figures")
    os.makedirs(out, exist_ok=True)
    formats = args.format or ["png", "pdf"]
    plt.rcParams.update({"figure.dpi": 100, "savefig.dpi": 150, "font.size": 9, "axes.titlesize": 9})
    written = []
    for name, make in FIGURES:
        if args.only and not any(o in name for o in args.only):
            continue
        fig = make(run)
        if fig is None:
            print(f"plot.py: {name} skipped (its columns are not in the log)")
            continue
        for fmt in formats:
            path = os.path.join(out, f"{name}.{fmt}")
            fig.savefig(path)
            written.append(path)
        plt.close(fig)
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
