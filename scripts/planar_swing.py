#!/usr/bin/python3
"""Planar model of a payload's swing under C9 (docs/paper-notes.md, C17): damping ratios.

A rigid payload (mass m, pitch inertia J) hangs in the x-z plane (z down) on two stiff
cables from attachments at x = +-R; the cables lean outwards at th from the vertical, so
their lines meet below the payload. The vehicles hold their height and follow the
kinematic law in x exactly (an ideal velocity loop):

  C9 as it is:       u_dot = -K u + s
  C17 (slot moved):  q_dot = s - w_slot q,  u_dot = q_dot - K (u - q)

with s = k_sw g (n - e - m)_x (n the cable direction vehicle -> attachment, e its value at
rest) and C15's washout m_dot = w_sw (n - e - m) when w_sw is given. The model is linearised
about rest by central differences; the printed ratio is that of the swing mode (the one
oscillatory eigenvalue below 20 rad/s).

    /usr/bin/python3 scripts/planar_swing.py
"""
import numpy as np

G = 9.81


def rates(X, p):
    """Time derivative of X = [x, z, phi, x_dot, z_dot, phi_dot, u1, u2, extra...]."""
    R, m, J, l, th = p["R"], p["m"], p["J"], p["l"], p["th"]
    k, c = p["k"], p["c"]
    w_sw, w_slot = p.get("w_sw"), p.get("w_slot")
    r = [np.array([R, 0.0]), np.array([-R, 0.0])]
    v0 = [r[0] + l * np.array([np.sin(th), -np.cos(th)]), r[1] + l * np.array([-np.sin(th), -np.cos(th)])]
    T0 = m * G / (2 * np.cos(th))
    rest = l - T0 / k
    e = [(r[i] - v0[i]) / l for i in range(2)]
    dX = np.zeros_like(X)
    pos, vel, phi, phi_dot = X[0:2], X[3:5], X[2], X[5]
    rot = np.array([[np.cos(phi), np.sin(phi)], [-np.sin(phi), np.cos(phi)]])
    force, moment = np.array([0.0, m * G]), 0.0
    extra = 8
    for i in range(2):
        arm = rot @ r[i]
        a = pos + arm
        a_dot = vel + phi_dot * np.array([arm[1], -arm[0]])
        vehicle = np.array([v0[i][0] + X[6 + i], v0[i][1]])
        d = vehicle - a
        L = np.linalg.norm(d)
        up = d / L
        tension = max(k * (L - rest) - c * (a_dot @ up), 0.0)
        f = tension * up
        force += f
        moment += f[0] * arm[1] - f[1] * arm[0]
        lean = (-up - e[i])[0]
        if w_sw is not None:
            mean = X[extra + i]
            dX[extra + i] = w_sw * (lean - mean)
            lean -= mean
        s = p["k_sw"] * G * lean
        if w_slot is not None:
            q = X[extra + 2 + i]
            q_dot = s - w_slot * q
            dX[extra + 2 + i] = q_dot
            dX[6 + i] = q_dot - p["K"] * (X[6 + i] - q)
        else:
            dX[6 + i] = -p["K"] * X[6 + i] + s
    dX[0:3] = X[3:6]
    dX[3:5] = force / m
    dX[5] = moment / J
    return dX


def swing_damping(**kw):
    p = dict(R=2.73, m=2.36, J=5.9, l=2.5, th=np.radians(26.6), k=2e4, c=50.0, K=1.5, k_sw=0.5)
    p.update(kw)
    n = 8 + 4
    h = 1e-7
    A = np.zeros((n, n))
    for j in range(n):
        dx = np.zeros(n)
        dx[j] = h
        A[:, j] = (rates(dx, p) - rates(-dx, p)) / (2 * h)
    ev = np.linalg.eigvals(A)
    swing = [z for z in ev if 0.05 < z.imag < 20.0]
    assert len(swing) == 1, swing
    z = swing[0]
    return z.imag, -z.real / abs(z)


def main():
    rows = [("C9 as it is, no washout", {}),
            ("C9 as it is, C15 at 1 rad/s", {"w_sw": 1.0})]
    for w in (1.5, 1.0, 0.5, 0.25):
        rows.append(("slot moved, leak %.2f, C15 at 1 rad/s" % w, {"w_sw": 1.0, "w_slot": w}))
    rows.append(("slot moved, leak 0.20, no washout", {"w_slot": 0.2}))
    for name, kw in rows:
        w, zeta = swing_damping(**kw)
        print("%-40s swing %.2f rad/s, damping ratio %.3f" % (name, w, zeta))
    for R in (0.5, 1.36):
        w, zeta = swing_damping(R=R, J=5.9 * (R / 2.73) ** 2 + 0.05, w_sw=1.0)
        w2, zeta2 = swing_damping(R=R, J=5.9 * (R / 2.73) ** 2 + 0.05, w_sw=1.0, w_slot=0.25)
        print("R %.2f m, C15 at 1 rad/s: C9 %.3f, slot moved (leak 0.25) %.3f" % (R, zeta, zeta2))


if __name__ == "__main__":
    main()
