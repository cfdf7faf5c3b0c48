"""A short path-following mission on the Otter for the path sweep and tuning tests: two
legs joined by a 5 m turn, LOS and ILOS, d_m and d_s off."""


def otter_mission(points, t_final: float, current_deg: float | None = None) -> str:
    """The mission's TOML text: ``points`` the waypoints, a 0.2 m/s current flowing
    towards ``current_deg`` (None: none).

    Args:
        points: the waypoints [[x, y], ...] [m].
        t_final: the horizon [s].
        current_deg: the current's direction [deg], or None.
    """
    text = f"""
[simulation]
dt = 0.05
t_final = {t_final}

[vessel]
preset = "otter"

[trajectory]
kind = "waypoints"
points = {points}
speed = 1.0
turn_radius = 5.0

[guidance]
kind = ["los", "ilos"]
lookahead = 5.0
kappa = 0.5
wn = 1.0

[disturbance]
dm = false
ds = false
"""
    if current_deg is not None:
        text += f"\n[environment.current]\nspeed = 0.2\ndirection_deg = {current_deg}\n"
    return text
