"""The MMG standard model against shipmmg (an independent implementation of Yasukawa and
Yoshimura 2015): the hull, propeller and rudder forces agree to rounding on random states
and inputs given shipmmg's wake fraction and x_G = 0 (shipmmg takes U and beta at
v - x_G r, its wake model is another, and its force helper's Y_R has (1 - t_R) for
(1 + a_H); tests/data/shipmmg_kvlcc2.json is shipmmg 0.0.11's output); the midship motion
equations solve as a linear system; the ship turns the way its rudder says."""

import json
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from usvjax.vessels.mmg import kvlcc2, mmg_acceleration, mmg_forces

TABLE = json.loads((Path(__file__).resolve().parents[1] / "data" / "shipmmg_kvlcc2.json")
                   .read_text())  # fmt: skip
SHIP = kvlcc2(x_G=0.0)


def test_forces_equal_shipmmgs_given_its_wake_fraction():
    ins = TABLE["inputs"]
    for i in range(len(ins["u"])):
        nu = (ins["u"][i], ins["v"][i], ins["r"][i])
        f = mmg_forces(SHIP, nu, ins["n"][i], ins["delta"][i], w_P=TABLE["w_P"][i])
        for name in ("X_H", "X_R", "X_P", "Y_H", "Y_R", "N_H", "N_R"):
            ours, theirs = float(getattr(f, name)), TABLE[name][i]
            if name == "Y_R":
                # shipmmg's helper writes -(1 - t_R) F_N cos(delta); its simulator, and
                # the paper, -(1 + a_H) F_N cos(delta)
                theirs *= (1 + 0.312) / (1 - 0.387)
            assert ours == pytest.approx(theirs, rel=1e-10, abs=1e-9), (name, i)


def test_the_wake_fraction_is_the_drift_correction_not_shipmmgs():
    ins = TABLE["inputs"]
    ours = [float(mmg_forces(SHIP, (ins["u"][i], ins["v"][i], ins["r"][i]), ins["n"][i],
                             ins["delta"][i]).w_P) for i in range(len(ins["u"]))]  # fmt: skip
    beta_P = np.asarray(TABLE["beta_P"])
    C_2 = np.where(beta_P > 0, 1.6, 1.1)
    expected = 1 - 0.6 * (1 + (1 - np.exp(-2.0 * np.abs(beta_P))) * (C_2 - 1))
    np.testing.assert_allclose(ours, expected, rtol=1e-12)
    # straight ahead both are w_P0; in a turn they part
    assert float(mmg_forces(SHIP, (1.0, 0.0, 0.0), 15.0, 0.0).w_P) == pytest.approx(0.40)
    assert not np.allclose(ours, TABLE["w_P"], rtol=1e-3)


def test_the_motion_equations_solve_as_a_linear_system():
    ship = kvlcc2()  # x_G != 0 couples sway and yaw
    nu, n, delta = (1.1, 0.05, -0.02), 17.0, math.radians(20.0)
    a = mmg_acceleration(ship, nu, n, delta)
    f = mmg_forces(ship, nu, n, delta)
    m, xg = float(ship.m), float(ship.x_G)
    M = np.array([[m + float(ship.m_x), 0, 0], [0, m + float(ship.m_y), xg * m],
                  [0, xg * m, float(ship.I_zG) + xg**2 * m + float(ship.J_z)]])  # fmt: skip
    u, v, r = nu
    rhs = np.array([float(f.X) + (m + float(ship.m_y)) * v * r + xg * m * r**2,
                    float(f.Y) - (m + float(ship.m_x)) * u * r,
                    float(f.N) - xg * m * u * r])  # fmt: skip
    np.testing.assert_allclose([float(x) for x in a], np.linalg.solve(M, rhs), rtol=1e-12)


def test_starboard_rudder_turns_to_starboard_and_the_gradient_is_finite():
    a = mmg_acceleration(kvlcc2(), (1.179, 0.0, 0.0), 17.95, math.radians(35.0))
    assert float(a.r) > 0  # r positive: towards starboard (z down)
    g = jax.grad(lambda c: mmg_acceleration(kvlcc2()._replace(N_r=c), (1.0, 0.1, 0.1), 17.0,
                                            0.3).r)(jnp.asarray(-0.049))  # fmt: skip
    assert np.isfinite(float(g)) and float(g) != 0.0


def test_off_the_first_quadrant_the_forces_stay_finite_and_signed():
    ship = kvlcc2()
    bollard = mmg_forces(ship, (0.0, 0.0, 0.0), 10.0, 0.2)  # u = 0: J = 0, the jet finite
    # in the propeller's jet a starboard rudder turns the bow to starboard (N > 0) at rest
    assert float(bollard.X_P) > 0 and np.isfinite(float(bollard.N_R)) and float(bollard.N_R) > 0
    idle = mmg_forces(ship, (0.5, 0.0, 0.0), 0.0, 0.0)  # n = 0: the windmilling k_2 term
    u_P = 0.5 * (1 - float(idle.w_P))
    expected = (1 - float(ship.t_P)) * float(ship.rho) * float(ship.D_p) ** 2 * float(ship.k_2)
    assert float(idle.X_P) == pytest.approx(expected * u_P**2, rel=1e-12)
    astern = mmg_forces(ship, (0.3, 0.0, 0.0), -10.0, 0.0)
    expected = -(1 - float(ship.t_P)) * float(ship.rho) * 100.0 * float(ship.D_p) ** 4
    assert float(astern.X_P) == pytest.approx(expected * float(ship.k_astern), rel=1e-12)
    backwards = mmg_forces(ship, (-0.2, 0.0, 0.0), 0.0, 0.0)
    assert float(backwards.X_H) > 0  # the resistance opposes the motion astern too
    # the screw's side force: rho n^2 D^4 (Y'_P, L N'_P) astern only, in Y and N
    walking = kvlcc2(Y_P_astern=-0.03, N_P_astern=0.005)
    scale = float(ship.rho) * 100.0 * float(ship.D_p) ** 4
    kicked = mmg_forces(walking, (0.3, 0.0, 0.0), -10.0, 0.0)
    assert float(kicked.Y_P) == pytest.approx(-0.03 * scale, rel=1e-12)
    assert float(kicked.N_P) == pytest.approx(0.005 * scale * float(ship.L), rel=1e-12)
    assert float(kicked.Y - astern.Y) == pytest.approx(float(kicked.Y_P), rel=1e-9)
    ahead = mmg_forces(walking, (0.3, 0.0, 0.0), 10.0, 0.0)
    assert float(ahead.Y_P) == float(ahead.N_P) == 0.0
    g = jax.grad(lambda n: mmg_acceleration(ship, (0.0, 0.0, 0.0), n, 0.1).u)(jnp.asarray(5.0))
    assert np.isfinite(float(g)) and float(g) > 0


def test_the_logged_wind_pushes_the_ship_downwind():
    from usvjax.vessels.mmg import wind_load

    ship = kvlcc2()
    head = wind_load(ship, 2.0, 0.0)  # from ahead: pushed astern
    assert float(head.u) < 0 and abs(float(head.v)) < 1e-12
    beam = wind_load(ship, 2.0, math.pi / 2)  # from starboard: pushed to port
    assert float(beam.v) < 0
    expected = 0.5 * float(ship.rho_a) * float(ship.c_y) * float(ship.A_L) * 4.0
    assert float(beam.v) == pytest.approx(-expected, rel=1e-9)
    nu = (1.0, 0.05, 0.01)
    plain = mmg_acceleration(ship, nu, 10.0, 0.1)
    windy = ship.driven_acceleration(jnp.asarray(nu), jnp.array([10.0, 0.1, 2.0, 0.0]))
    m11 = float(ship.m + ship.m_x)
    assert float(windy.u - plain.u) == pytest.approx(float(head.u) / m11, rel=1e-9)
