"""C3 (DOB sliding-mode control, ref. [16]) and C4 (adaptive SMC with RBFNN and DOB).

Sliding surface (20): ``s = K e + e_dot``. Control law (22), as resolved in docs/design.md
section 6::

    R tau = -(rho + Kv s + d_m_hat + xi sat(s) + d_s_hat)
    rho   = M0 (K e_dot - eta_d_ddot) - C0 (eta_d_dot - K e) - D0 eta_dot

The paper prints ``C0 (eta_d_dot - k e_dot)`` in one line of (21) and ``C0 (eta_d_dot -
k e)`` in (22); ``K e`` is the one for which (39) holds, since
``eta_dot = s + eta_d_dot - K e``. ``sat`` (23) is elementwise ``clip(s / Delta, -1, 1)``.
M0, C0, D0 are the controller's *nominal* model at the measured psi and V.

C4 adds the RBFNN estimate ``d_m_hat = W_hat h(p)`` with ``W_hat_dot = s h^T / delta``
(24)-(30); C3 is the same law with ``d_m_hat = 0`` (same K, Kv, xi, H, Delta).

The earth-frame matrices are applied as products, never built: with ``R^T eta_dot = V``,
``rho = R (M' R^T a - (C'(V) - M' S(r)) R^T b - D' V)`` for ``a = K e_dot - eta_d_ddot``,
``b = eta_d_dot - K e`` is exactly ``M0 a - C0 b - D0 eta_dot`` of (22) (a test checks
it against :func:`usvjax.vessels.matrices.earth_frame_matrices`).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from usvjax.controllers.base import Controller, ControllerOutput
from usvjax.controllers.observer import (
    observer_derivative,
    observer_estimate,
    observer_initial_state,
)
from usvjax.controllers.rbf import (
    INPUT_SIZE,
    default_centres,
    input_scale_of,
    rbf_features,
    rbf_input,
)
from usvjax.validation import (
    _concrete,
    as_float_array,
    broadcast3,
    check_fields_finite,
    check_nonnegative,
    check_positive,
    integer,
)
from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.hull import Heading, coriolis_times, damping_times, mass_times, skew_times

__all__ = ["SMCGains", "SMCState", "smc_gains", "DOB_SMC", "ASMC", "saturation"]


class SMCGains(NamedTuple):
    """Gains of C3/C4 (section V values by default).

    Attributes:
        K, Kv, xi, H: diagonals (3,) of the surface slope K (20), the linear gain Kv,
            the switching gain xi (22) and the observer gain H (32)-(33).
        delta: adaptation constant of the RBFNN law (30) (C4 only).
        Delta: boundary-layer width of sat (23).
        centres: (n, 12) RBF centres c_j, in the mapped space ``s * p`` (C4 only).
        width: RBF width b (26) (C4 only).
        input_scale: (12,) per-component scale s of the network input p (25), the input
            map of :mod:`usvjax.controllers.rbf` (ones: the paper's (26)) (C4 only).
    """

    K: jnp.ndarray
    Kv: jnp.ndarray
    xi: jnp.ndarray
    H: jnp.ndarray
    delta: jnp.ndarray
    Delta: jnp.ndarray
    centres: jnp.ndarray
    width: jnp.ndarray
    input_scale: jnp.ndarray


class SMCState(NamedTuple):
    Z: Vec3  # observer internal state
    #: RBF output weights (24), W_hat (3 x n) by rows: a Vec3 whose components are the
    #: (n,) weight rows of the surge, sway and yaw outputs; ``()`` in C3, which has no
    #: network. (Rows, not n Vec3 columns: three state leaves instead of 3 n; every leaf
    #: costs its own small loops per RK4 step, in the reverse pass most of all.)
    W_hat: Vec3 | tuple


def saturation(s, Delta):
    """sat(s) (23), elementwise with boundary layer Delta."""
    if isinstance(s, Vec3):
        return s.map(lambda a: jnp.clip(a / Delta, -1.0, 1.0))
    return jnp.clip(s / Delta, -1.0, 1.0)


def validate_smc_gains(g: SMCGains) -> SMCGains:
    if not isinstance(g, SMCGains):
        raise ValueError(f"gains must be SMCGains, got {type(g).__name__}")
    check_fields_finite(g, "SMC gain ")
    # The signs the method needs: s = K e + e_dot (20) is a stable surface only for K > 0;
    # Kv > 0 and xi >= 0 make V = s^T M0 s / 2 decrease (39); H > 0 makes the observer
    # error decay, d_tilde_dot = -L d_tilde (35), L = H^-1 M0^-1.
    check_positive(g.K, "K (sliding-surface slope (20))")
    check_positive(g.Kv, "Kv (linear gain of (22))")
    check_nonnegative(g.xi, "xi (switching gain of (22))")
    check_positive(g.Delta, "Delta (boundary layer of sat (23))")
    check_positive(g.delta, "delta (RBFNN adaptation constant (30))")
    check_positive(g.width, "width (RBF width b (26))")
    check_positive(g.H, "H (observer gain (32)-(33))")
    centres = jnp.asarray(g.centres)
    if centres.ndim < 2 or centres.shape[-1] != INPUT_SIZE:
        raise ValueError(f"RBF centres must have shape (n, {INPUT_SIZE}), got {centres.shape}")
    scale = jnp.asarray(g.input_scale)
    if scale.shape[-1:] != (INPUT_SIZE,):
        raise ValueError(f"RBF input_scale must have shape ({INPUT_SIZE},), got {scale.shape}")
    check_nonnegative(scale, "input_scale (RBF input map)")
    kept = _concrete(scale)  # on the host: jnp here would compile a program per operation
    if kept is not None and not np.all(np.any(kept > 0, axis=-1)):
        raise ValueError("RBF input_scale must keep at least one input component (all are 0)")
    return g


def smc_gains(
    K=10.0,
    Kv=100.0,
    xi=100.0,
    H=0.1309,
    delta=0.1,
    Delta=0.1,
    centres=None,
    width=10.0,
    n_nodes: int = 5,
    input_map: str = "paper",
    input_scale=None,
) -> SMCGains:
    """Gains for C3/C4; scalars broadcast to the three axes. Defaults: section V.

    Args:
        K: surface slope (20), > 0.
        Kv: linear gain of (22), > 0.
        xi: switching gain of (22), >= 0.
        H: observer gain (32)-(33), > 0.
        delta: RBFNN adaptation constant (30), > 0.
        Delta: boundary layer of sat (23), > 0.
        centres: (n, 12) RBF centres in the mapped space ``s * p``; None for ``n_nodes``
            evenly spaced in [-1, 1] (:func:`~usvjax.controllers.rbf.default_centres`).
        width: RBF width b (26), > 0.
        n_nodes: the number of default centres.
        input_map: the network's input map, "paper" (26), "errors" or "scaled"
            (:mod:`usvjax.controllers.rbf`).
        input_scale: (12,) scale s replacing the map's (the map still picks the
            default centres); None for the map's own.

    >>> from usvjax.controllers.smc import smc_gains
    >>> smc_gains(Kv=50.0).Kv.tolist()
    [50.0, 50.0, 50.0]
    """

    def diag3(v, name):
        return jnp.asarray(broadcast3(v, name))

    def scalar(v, name):
        return jnp.asarray(as_float_array(v, name))

    if not isinstance(input_map, str):
        raise ValueError(f"input_map must be a string, got {input_map!r}")
    map_scale = input_scale_of(input_map)
    gains = SMCGains(
        K=diag3(K, "K"), Kv=diag3(Kv, "Kv"), xi=diag3(xi, "xi"), H=diag3(H, "H"),
        delta=scalar(delta, "delta"), Delta=scalar(Delta, "Delta"),
        centres=(default_centres(integer(n_nodes, "n_nodes", minimum=1), input_map)
                 if centres is None else scalar(centres, "centres")),
        width=scalar(width, "width"),
        input_scale=map_scale if input_scale is None else scalar(input_scale, "input_scale"),
    )  # fmt: skip
    return validate_smc_gains(gains)


def _make_init(use_rbf: bool):
    def init(gains: SMCGains, model, ref0, eta0, eta_dot0) -> SMCState:
        Z0 = observer_initial_state(gains.H, eta_dot0)
        if not use_rbf:
            return SMCState(Z0, ())
        n = gains.centres.shape[-2]
        return SMCState(Z0, Z0.map(lambda z: jnp.zeros((n,), jnp.result_type(z))))

    return init


def rho_term(model, heading: Heading, V: Vec3, a, b) -> Vec3:
    """``M0 a - C0 b - D0 eta_dot`` of (22) as products (module docstring)."""
    a_b, b_b = heading.to_body(a), heading.to_body(b)
    body = (
        mass_times(model, a_b)
        - (coriolis_times(model, V, b_b) - mass_times(model, skew_times(V.r, b_b)))
        - damping_times(model, V, V)
    )
    return heading.to_earth(body)


def _make_law(use_rbf: bool):
    def law(ctx, gains: SMCGains, model, state: SMCState, ref, e, e_dot):
        e, e_dot = ctx.share((as_vec3(e), as_vec3(e_dot)))  # (20)
        heading = ctx.heading(ref.eta_d.psi + e.psi)  # R(psi), psi = psi_d + e_psi
        eta_dot = ref.eta_d_dot + e_dot
        V = heading.to_body(eta_dot)
        s = e * gains.K + e_dot  # (20)
        a, b = e_dot * gains.K - ref.eta_d_ddot, ref.eta_d_dot - e * gains.K
        rho = ctx.share(rho_term(model, heading, V, a, b))  # (22)
        d_s_hat = observer_estimate(state.Z, gains.H, eta_dot)  # (31), (33)
        if use_rbf:
            p = rbf_input(ref, e, e_dot)  # (25)
            # h as one (n,) array, stacked after sharing: shared as a stacked array, the
            # exps fused into one loop writing interleaved nodes (slower).
            h = ctx.share(rbf_features(p, gains.centres, gains.width, gains.input_scale))
            h = jnp.stack(h)  # (26)
            d_m_hat = state.W_hat.map(lambda w_row: jnp.sum(w_row * h))  # W_hat h (24)
            h_over_delta = h / gains.delta
            W_dot = s.map(lambda s_i: s_i * h_over_delta)  # s h^T / delta (30)
        else:
            d_m_hat = 0.0
            W_dot = ()
        R_tau = ctx.share(
            -(rho + s * gains.Kv + d_m_hat + saturation(s, gains.Delta) * gains.xi + d_s_hat)
        )  # (22)
        Z_dot = observer_derivative(gains.H, model, heading, V, R_tau, d_s_hat)  # (31)-(32)
        estimates = {"d_s_hat": d_s_hat, "d_m_hat": d_m_hat} if use_rbf else {"d_s_hat": d_s_hat}
        return ControllerOutput(heading.to_body(R_tau), estimates), SMCState(Z_dot, W_dot)

    return law


_INF = float("inf")
#: Valid ranges (20), (22), (23), (26), (30), (32)-(33): see validate_smc_gains.
_SMC_RANGES = {
    "K": (0.0, _INF), "Kv": (0.0, _INF), "xi": (0.0, _INF), "H": (0.0, _INF),
    "delta": (0.0, _INF), "Delta": (0.0, _INF), "width": (0.0, _INF),
}  # fmt: skip

DOB_SMC = Controller(
    name="C3",
    description="DOB sliding-mode control [16]",
    init=_make_init(use_rbf=False),
    law=_make_law(use_rbf=False),
    default_gains=smc_gains,
    validate_gains=validate_smc_gains,
    tunable=("K", "Kv", "xi", "H"),
    ranges=_SMC_RANGES,
    config_fields=("centres", "input_scale"),
    paper_row="C3",
    color="tab:green",
)

ASMC = Controller(
    name="C4",
    description="adaptive SMC with RBFNN and DOB (22)",
    init=_make_init(use_rbf=True),
    law=_make_law(use_rbf=True),
    default_gains=smc_gains,
    validate_gains=validate_smc_gains,
    tunable=("K", "Kv", "xi", "H", "delta"),
    ranges=_SMC_RANGES,
    config_fields=("input_scale",),
    signed_fields=("centres",),
    paper_row="C4",
    color="tab:blue",
)
