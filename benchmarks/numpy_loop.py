"""An independent plain-NumPy float64 implementation of the paper's closed loop.

Written from docs/design.md sections 2-7 without importing anything else of usvjax, with
Python loops and explicit matrices, so that a shared mistake is unlikely. Used by
``tests/simulation/test_numpy_reference.py`` to check the JAX rollouts to 1e-8 relative
(and by ``tests/simulation/test_scipy_reference.py`` as solve_ivp's right-hand side), and
by ``benchmarks/numpy_baseline.py`` as the hand-written-loop baseline. It is not part of
the package: a reference written apart from the library stays apart from it.

``Sim(..., coordinates="error")`` integrates the same equations with the pose replaced by
the tracking error e = eta - eta_d, as usvjax's loop does (usvjax/simulation/closed_loop.py): the
same ODE, a different RK4 discretisation. Their MIAC agree to 3e-11 relative where the
right-hand side is smooth (C2 on SET1/SET2, C3/C4 on SET1, dt = 2e-3). C3/C4 on SET2 differ
by up to 4e-8 (14 s) and 2e-7 (full horizon): their right-hand side jumps at SET2's joints
(the feedforward eta_d_ddot) and has sat's kinks (23) where the joints push s out of the
boundary layer (1e-9 with the layer widened to Delta = 1e3); there RK4 is off its order
and both are 4e-5 from the solve_ivp reference (tests/simulation/test_scipy_reference.py).
"""

from __future__ import annotations

import math

import numpy as np

# CyberShip II, Skjetne et al. 2004 (docs/design.md section 2)
P = dict(
    m=23.8,
    Iz=1.76,
    xg=0.046,
    Xud=-2.0,
    Yvd=-10.0,
    Yrd=0.0,
    Nvd=0.0,
    Nrd=-1.0,
    Xu=-0.72253,
    Yv=-0.88965,
    Yr=-7.25,
    Nv=0.0313,
    Nr=-1.9,
)


def matrices(p):
    m11 = p["m"] - p["Xud"]
    m22 = p["m"] - p["Yvd"]
    m23 = p["m"] * p["xg"] - p["Yrd"]
    m32 = p["m"] * p["xg"] - p["Nvd"]
    m33 = p["Iz"] - p["Nrd"]
    M = np.array([[m11, 0, 0], [0, m22, m23], [0, m32, m33]], dtype=float)
    D = -np.array([[p["Xu"], 0, 0], [0, p["Yv"], p["Yr"]], [0, p["Nv"], p["Nr"]]], dtype=float)
    return M, D, (m11, m22, m23)


def Rot(psi):
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def Cor(mm, V):
    m11, m22, m23 = mm
    u, v, r = V
    return np.array(
        [[0, 0, -m22 * v - m23 * r], [0, 0, m11 * u], [m22 * v + m23 * r, -m11 * u, 0]], dtype=float
    )


def set1(t):
    a = 3 * math.sqrt(2) / 2
    return (np.array([a * t, a * t, math.pi / 4]), np.array([a, a, 0.0]), np.zeros(3))


T = [0.0, 10.0, 10 + 5 * math.pi, 20 + 5 * math.pi, 30 + 5 * math.pi, 30 + 10 * math.pi]


def set2(t):
    i = 0
    for j in range(1, 6):
        if t > T[j]:
            i = j
    k = t - T[i]
    pi = math.pi
    if i == 0:
        return (
            np.array([15.0, 5 * k - 0.1 * k * k, pi / 2]),
            np.array([0.0, 5 - 0.2 * k, 0.0]),
            np.array([0.0, -0.2, 0.0]),
        )
    if i == 1:
        c, s = math.cos(0.2 * k), math.sin(0.2 * k)
        return (
            np.array([15 * c, 40 + 15 * s, 0.2 * k + pi / 2]),
            np.array([-3 * s, 3 * c, 0.2]),
            np.array([-0.6 * c, -0.6 * s, 0.0]),
        )
    if i == 2:
        return (
            np.array([-15.0, 40 - 3 * k - 0.1 * k * k, 3 * pi / 2]),
            np.array([0.0, -3 - 0.2 * k, 0.0]),
            np.array([0.0, -0.2, 0.0]),
        )
    if i == 3:
        return (
            np.array([-15.0, -5 * k + 0.1 * k * k, 3 * pi / 2]),
            np.array([0.0, -5 + 0.2 * k, 0.0]),
            np.array([0.0, 0.2, 0.0]),
        )
    if i == 4:
        c, s = math.cos(0.2 * k), math.sin(0.2 * k)
        return (
            np.array([-15 * c, -40 - 15 * s, 0.2 * k + 3 * pi / 2]),
            np.array([3 * s, -3 * c, 0.2]),
            np.array([0.6 * c, 0.6 * s, 0.0]),
        )
    return (
        np.array([15.0, -40 + 3 * k + 0.1 * k * k, 5 * pi / 2]),
        np.array([0.0, 3 + 0.2 * k, 0.0]),
        np.array([0.0, 0.2, 0.0]),
    )


def dist_m(eta, eta_dot, qd, qd_dot):
    x, y, ps = eta
    xd_, yd_, pd_ = eta_dot
    return np.array(
        [
            2 * math.cos(qd_dot[0])
            + math.sin(qd[0])
            + 2 * math.sin(x - qd[0])
            + 2 * math.cos(xd_ - qd_dot[0]),
            3 * math.cos(qd_dot[1])
            + math.sin(qd[1])
            + 4 * math.sin(y - qd[1])
            + 2.5 * math.cos(yd_ - qd_dot[1]),
            0.4 * math.cos(qd_dot[2])
            + 0.3 * math.sin(qd[2])
            + 4 * math.sin(ps - qd[2])
            + 2 * math.cos(pd_ - qd_dot[2]),
        ]
    )


def dist_s(t):
    pi = math.pi
    return np.array(
        [
            15 + 0.2 * math.sin(0.1 * pi * t - pi / 3) + 0.3 * math.cos(0.3 * pi * t + pi / 4),
            17 + 0.3 * math.sin(0.2 * pi * t + pi / 4) + 0.4 * math.cos(0.1 * pi * t - pi / 6),
            7 + 0.5 * math.sin(0.3 * pi * t + pi / 6) + 0.15 * math.cos(0.2 * pi * t - pi / 3),
        ]
    )


class Sim:
    """One closed loop; state vector = [eta(3), V(3), controller states...], or with
    ``coordinates="error"`` [e(3), V(3), controller states...] (module docstring)."""

    def __init__(self, ctrl, traj, dm=True, ds=True, coordinates="pose"):
        if coordinates not in ("pose", "error"):
            raise ValueError(f"coordinates must be 'pose' or 'error', got {coordinates!r}")
        self.coordinates = coordinates
        self.ctrl, self.traj = ctrl, set1 if traj == "SET1" else set2
        self.M, self.D, self.mm = matrices(P)
        self.Minv = np.linalg.inv(self.M)
        self.dm, self.ds = dm, ds
        self.K = np.full(3, 10.0)
        self.Kv = np.full(3, 100.0)
        self.xi = np.full(3, 100.0)
        self.H = np.full(3, 0.1309)
        self.delta, self.Delta, self.b = 0.1, 0.1, 10.0
        self.centres = np.array([np.full(12, -1 + 0.5 * j) for j in range(5)])
        if traj == "SET1":
            self.eta0 = np.array([0.0, 0.0, math.pi / 4])
            self.eta_dot0 = np.array([3 * math.cos(math.pi / 4), 3 * math.sin(math.pi / 4), 0.0])
        else:
            self.eta0 = np.array([15.0, 0.0, math.pi / 2])
            self.eta_dot0 = np.array([0.0, 5.0, 0.0])

    def initial(self):
        V0 = Rot(self.eta0[2]).T @ self.eta_dot0
        if self.ctrl == "C2":
            c0 = np.zeros(3)
        else:
            c0 = np.concatenate([-self.eta_dot0 / self.H, np.zeros(15)])
        x = np.concatenate([self.eta0, V0, c0])
        return self.from_pose(0.0, x)

    def from_pose(self, t, x):
        """The integrated state vector from the pose-coordinates one."""
        if self.coordinates == "pose":
            return x
        return np.concatenate([x[0:3] - self.traj(t)[0], x[3:]])

    def tracking_error(self, t, q):
        """e from the integrated position part q (eta, or e itself)."""
        return q - self.traj(t)[0] if self.coordinates == "pose" else q

    def to_pose(self, t, x, ref):
        """The pose-coordinates state vector (``ref``: the reference at t)."""
        if self.coordinates == "pose":
            return x
        return np.concatenate([x[0:3] + ref[0], x[3:]])

    def control(self, t, x, ref):
        """(tau, controller-state derivative, e) at time t from the state vector x
        (``ref``: the reference at t)."""
        eta, V = x[0:3], x[3:6]
        R = Rot(eta[2])
        eta_dot = R @ V
        qd, qd_dot, qd_ddot = ref
        e = eta - qd
        e_dot = eta_dot - qd_dot
        if self.ctrl == "C2":
            integ = x[6:9]
            f = 100.0 * (qd - eta) + 100.0 * (qd_dot - eta_dot) + 20.0 * integ
            return R.T @ f, qd - eta, e
        Z = x[6:9]
        W = x[9:24].reshape(3, 5)
        r = V[2]
        S = np.array([[0, -r, 0], [r, 0, 0], [0, 0, 0]])
        M0 = R @ self.M @ R.T
        C0 = R @ (Cor(self.mm, V) - self.M @ S) @ R.T
        D0 = R @ self.D @ R.T
        s = self.K * e + e_dot
        rho = M0 @ (self.K * e_dot - qd_ddot) - C0 @ (qd_dot - self.K * e) - D0 @ eta_dot
        ds_hat = Z + eta_dot / self.H
        sat = np.clip(s / self.Delta, -1.0, 1.0)
        if self.ctrl == "C4":
            p = np.concatenate([qd_dot, e_dot, qd, e])
            d = p - self.centres  # one row per node
            h = np.exp(-np.sum(d * d, axis=1) / self.b**2)
            dm_hat = W @ h
            W_dot = np.outer(s, h) / self.delta
        else:
            dm_hat = np.zeros(3)
            W_dot = np.zeros((3, 5))
        Rtau = -(rho + self.Kv * s + dm_hat + self.xi * sat + ds_hat)
        # diag(1/H) M0^-1, with M0^-1 = R M^-1 R^T (R is a rotation)
        L = (R @ self.Minv @ R.T) / self.H[:, None]
        Z_dot = L @ (C0 @ eta_dot + D0 @ eta_dot - Rtau) - L @ ds_hat
        return R.T @ Rtau, np.concatenate([Z_dot, W_dot.ravel()]), e

    def plant(self, t, eta, V, tau, ref):
        """(eta_dot, V_dot) at the pose (eta, V) under tau (``ref``: the reference at t)."""
        R = Rot(eta[2])
        eta_dot = R @ V
        qd, qd_dot, _ = ref
        d = np.zeros(3)
        if self.dm:
            d = d + dist_m(eta, eta_dot, qd, qd_dot)
        if self.ds:
            d = d + dist_s(t)
        V_dot = self.Minv @ (tau + R.T @ d - Cor(self.mm, V) @ V - self.D @ V)
        return eta_dot, V_dot

    def rhs(self, t, x):
        """d/dt of the integrated state vector, and e."""
        ref = self.traj(t)  # evaluated once
        x = self.to_pose(t, x, ref)
        tau, cdot, e = self.control(t, x, ref)
        eta_dot, V_dot = self.plant_rates(t, x[0:3], x[3:6], tau, ref)
        return np.concatenate([eta_dot, V_dot, cdot]), e

    def plant_rates(self, t, eta, V, tau, ref):
        """d/dt of the integrated plant state (eta or e, V) at the pose (eta, V)
        (``ref``: the reference at t)."""
        eta_dot, V_dot = self.plant(t, eta, V, tau, ref)
        if self.coordinates == "error":
            eta_dot = eta_dot - ref[1]
        return eta_dot, V_dot

    def joint_in(self, t, dt):
        """SET2's joint strictly inside (t, t + dt), else None: steps split there."""
        if self.traj is set1:
            return None
        for b in T[1:]:
            if t < b < t + dt:
                return b
        return None

    def start_of(self, t):
        """A step starting at a joint starts just right of it, on the new piece."""
        if self.traj is not set1 and t in T[1:]:
            return np.nextafter(t, np.inf)
        return t

    def run_continuous(self, dt, t_final):
        n = int(round(t_final / dt))
        x = self.initial()
        abs_e = []

        def rk4(t, x, h):
            k1, e = self.rhs(t, x)
            k2, _ = self.rhs(t + h / 2, x + h / 2 * k1)
            k3, _ = self.rhs(t + h / 2, x + h / 2 * k2)
            k4, _ = self.rhs(t + h, x + h * k3)
            return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), e

        for k in range(n):
            t = k * dt
            t0 = self.start_of(t)
            b = self.joint_in(t, dt)
            if b is None:
                x, e = rk4(t0, x, t + dt - t0)
            else:  # first part up to the joint, second part from just right of it
                x, e = rk4(t0, x, b - t0)
                b_right = np.nextafter(b, np.inf)
                x, _ = rk4(b_right, x, t + dt - b_right)
            abs_e.append(np.abs(e))
        abs_e.append(np.abs(self.rhs(n * dt, x)[1]))
        return trapezoid_miac(np.array(abs_e)), x

    def run_sampled(self, dt, ts, t_final):
        n = int(round(t_final / ts))
        sub = int(round(ts / dt))
        x = self.initial()
        abs_e = []
        for k in range(n):
            tk = k * ts
            ref = self.traj(tk)  # evaluated once for the sample
            tau, cdot, _ = self.control(tk, self.to_pose(tk, x, ref), ref)
            eta, V = x[0:3].copy(), x[3:6].copy()  # e in place of eta in error coordinates
            for j in range(sub):
                t = tk + j * dt
                abs_e.append(np.abs(self.tracking_error(t, eta)))

                def plant(t, q, V, tau):
                    ref = self.traj(t)
                    eta = self.to_pose(t, np.concatenate([q, V]), ref)[0:3]
                    return self.plant_rates(t, eta, V, tau, ref)

                def rk4(t, eta, V, h, tau=tau):
                    a1, b1 = plant(t, eta, V, tau)
                    a2, b2 = plant(t + h / 2, eta + h / 2 * a1, V + h / 2 * b1, tau)
                    a3, b3 = plant(t + h / 2, eta + h / 2 * a2, V + h / 2 * b2, tau)
                    a4, b4 = plant(t + h, eta + h * a3, V + h * b3, tau)
                    return (
                        eta + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4),
                        V + h / 6 * (b1 + 2 * b2 + 2 * b3 + b4),
                    )

                t0 = self.start_of(t)
                b = self.joint_in(t, dt)
                if b is None:
                    eta, V = rk4(t0, eta, V, t + dt - t0)
                else:
                    eta, V = rk4(t0, eta, V, b - t0)
                    b_right = np.nextafter(b, np.inf)
                    eta, V = rk4(b_right, eta, V, t + dt - b_right)
            x = np.concatenate([eta, V, x[6:] + ts * cdot])
        abs_e.append(np.abs(self.tracking_error(n * ts, x[0:3])))
        return trapezoid_miac(np.array(abs_e)), x


def trapezoid_miac(abs_e):
    n = abs_e.shape[0] - 1
    return (abs_e.sum(axis=0) - 0.5 * (abs_e[0] + abs_e[-1])) / n
