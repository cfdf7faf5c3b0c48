"""The Otter USV (Maritime Robotics, L = 2.0 m) as a 3-DOF horizontal-plane preset.

Source: T. I. Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd
ed., Wiley 2021, and its Python Vehicle Simulator (``vehicles/otter.py``, the MSS
toolbox's ``otter.m``). The 6-DOF model is reduced to surge, sway and yaw (the rows and
columns u, v, r) with the simulator's default payload::

    m   = 55 kg hull + 25 kg payload = 80 kg
    r_g = (55 (0.2, 0, -0.2) + 25 (0.05, 0, -0.35)) / 80  ->  x_g = 0.153125 m
    I_g = 55 diag(R44^2, R55^2, R66^2) - 55 S(r_g)^2 - 25 S(r_p)^2,  R66 = L/4
          ->  I_g,zz = 15.1021 kg m^2;  I_z (about the origin, H^T M_CG H) = 16.9779
    added mass  X_udot = -0.1 * 55,  Y_vdot = -1.5 * 55,  N_rdot = -1.7 I_g,zz
    damping     X_u = -24.4 g / U_max (U_max = 6 kn),  Y_v = -M_22 / T_sway,
                N_r = -M_66 / T_yaw,  T_sway = T_yaw = 1 s

so ``M' = [[85.5, 0, 0], [0, 162.5, 12.25], [0, 12.25, 42.651]]`` (8). Left out, as the
paper leaves CyberShip II's: the cross-flow drag and the quadratic yaw damping, the
hydrostatics of heave, roll and pitch (absent in 3 DOF) and the propellers (usvjax
applies tau directly). :data:`OTTER_GAINS` are gains of C2-C4 for this vessel, which
is 3.3 to 15.5 times heavier than CyberShip II per axis of M': ``scenarios/otter.toml``
tracks a waypoint mission with them.
"""

from __future__ import annotations

from usvjax.vessels.hull import register_vessel

__all__ = ["OTTER", "OTTER_GAINS"]

#: The Otter's coefficients (module docstring), VesselParams field names.
OTTER = dict(
    m=80.0, Iz=16.97788, xg=0.153125,
    X_udot=-5.5, Y_vdot=-82.5, Y_rdot=0.0, N_vdot=0.0, N_rdot=-25.67357,
    X_u=-77.55443, Y_v=-162.5, Y_r=0.0, N_v=0.0, N_r=-42.65145,
)  # fmt: skip

#: Gain overrides of C2-C4 for the Otter (``usvjax.resolve_gains(c, OTTER_GAINS[c])``):
#: the paper's section V gains times the ratio of the diagonals of M' (8), Otter over
#: CyberShip II (3.3, 4.8, 15.5 per axis, rounded), so that each axis's PD part of (43)
#: and the linear term Kv s of (22) give the same closed-loop rates on the heavier hull.
OTTER_GAINS: dict[str, dict] = {
    "C2": {"Kp": [330.0, 480.0, 1550.0], "Kd": [330.0, 480.0, 1550.0], "Ki": [66.0, 96.0, 310.0]},
    "C3": {"Kv": [330.0, 480.0, 1550.0]},
    "C4": {"Kv": [330.0, 480.0, 1550.0]},
}

register_vessel("otter", OTTER)
