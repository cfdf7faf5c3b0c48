"""Scenario texts that several test modules run, so that they share compiled programs:
a waypoint mission for C2 (``usvjax run``'s tests) and a short path-following mission on
the Otter (the path sweep and tuning tests)."""

#: C2 on three waypoints over 4 s, with a gain and an initial state to edit.
MISSION = """
[simulation]
dt = 0.002
t_final = 4.0

[trajectory]
kind = "waypoints"
points = [[0.0, 0.0], [4.0, 0.0], [4.0, 6.0]]
speed = 1.5
turn_radius = 1.0

[controllers]
list = ["C2"]

[gains.C2]
Kd = 40.0

[initial]
eta = [0.1, -0.1, 0.0]
"""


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
