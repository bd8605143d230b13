"""The safety guarantee of docs/safety.md, tested on random teams.

Random teams of 2 to 6 robots with random starts and goals, delays and
loss: no two robots ever come closer than R_i + R_j. The check runs at
every sample of the trace, 10 ms apart. A dip between two samples is not
seen: at most 2 u_max (10 ms) / 2 = 1 cm for two robots passing at full
speed; the argument of docs/safety.md covers every instant, the test the
samples.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import manet_sim

RADIUS = 0.15


CELL = 0.6  # m; one robot per cell, jittered by at most JITTER: starts 0.4 m apart or more
JITTER = 0.1


def _points(draw, n, cells):
    chosen = draw(st.lists(st.integers(0, cells * cells - 1), min_size=n, max_size=n,
                           unique=True))
    jitter = draw(st.lists(st.floats(-JITTER, JITTER), min_size=2 * n, max_size=2 * n))
    return [((c % cells) * CELL + jitter[2 * k], (c // cells) * CELL + jitter[2 * k + 1])
            for k, c in enumerate(chosen)]


@st.composite
def teams(draw):
    n = draw(st.integers(2, 6))
    cells = draw(st.integers(3, 8))
    starts, goals = _points(draw, n, cells), _points(draw, n, cells)
    high = draw(st.floats(0.001, 0.02))
    return {
        "name": "random-team", "leader": 1, "seed": draw(st.integers(0, 1000)),
        "algorithm": draw(st.sampled_from(["adaptive", "collision-only"])),
        "time": {"t_max": 25.0, "sample_step": 0.01},
        "radio": {"delay": {"model": "uniform", "low": 0.001, "high": high},
                  "loss": draw(st.sampled_from([0.0, 0.1, 0.2]))},
        "robots": [{"id": i + 1, "start": [float(s[0]), float(s[1])],
                    "goal": [float(g[0]), float(g[1])]}
                   for i, (s, g) in enumerate(zip(starts, goals))],
    }


@pytest.mark.slow
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(teams())
def test_no_two_robots_ever_touch(doc):
    result = manet_sim.simulate(manet_sim.load_scenario(doc))
    pos = result.trace.pos
    n = pos.shape[1]
    i, j = np.triu_indices(n, 1)
    gaps = np.hypot(*(pos[:, i] - pos[:, j]).transpose(2, 0, 1)) - 2 * RADIUS
    assert gaps.min() >= 0.0, f"robots {i[gaps.min(0).argmin()] + 1} and " \
                              f"{j[gaps.min(0).argmin()] + 1} overlap by {-gaps.min():.4f} m"


def _circle(n: int, **planner) -> dict:
    return {"name": f"circle-{n}", "leader": 1, "seed": 0, "algorithm": "adaptive",
            "time": {"t_max": 40.0},
            "robots": {"generate": "circle-swap", "count": n, "spacing": 1.5},
            "planner": planner}


@pytest.mark.parametrize("count, rule", [
    # the textbook symmetric meeting of issue 13: without lanes straight ways
    # meet in a ring at the centre and take longer
    (6, {"lane": 0.0}),
    # in the roundabout the robots go round in file; with lines that halve
    # the slack a robot gains only half the gap to the one ahead per round
    (16, {"follow_share": 0.0}),
])
def test_a_circle_swap_arrives_within_one_and_a_half_times_direct_and_needs_its_rule(count, rule):
    direct = manet_sim.simulate(manet_sim.load_scenario(
        {**_circle(count), "algorithm": "direct"})).summary["travel_time_s"]
    safe = manet_sim.simulate(manet_sim.load_scenario(_circle(count))).summary
    without = manet_sim.simulate(manet_sim.load_scenario(_circle(count, **rule))).summary
    assert safe["collisions"] == 0 and without["collisions"] == 0
    assert all(r["arrival_s"] is not None for r in safe["robots"])
    assert safe["travel_time_s"] <= 1.5 * direct < without["travel_time_s"]


# A team of unequal robots (random, from a search of heterogeneous teams):
# robot 5 (R 0.285 m) makes for a goal behind robots 3 and 4, which arrive
# first and rest 1.00 m apart, leaving a gap of 0.53 m between their discs:
# too narrow for it, and its straight way runs into it.
WEDGE = [
    {"id": 1, "start": [1.743, 1.978], "goal": [0.619, 0.171], "radius": 0.085,
     "max_speed": 0.95, "max_accel": 0.68, "comm_range": 2.9},
    {"id": 2, "start": [0.793, 0.583], "goal": [0.169, 0.887], "radius": 0.224,
     "max_speed": 0.94, "max_accel": 1.02, "comm_range": 3.63},
    {"id": 3, "start": [1.118, 1.526], "goal": [1.07, 1.29], "radius": 0.167,
     "max_speed": 1.18, "max_accel": 1.28, "comm_range": 2.5},
    {"id": 4, "start": [1.959, 1.076], "goal": [1.648, 0.473], "radius": 0.299,
     "max_speed": 1.39, "max_accel": 1.69, "comm_range": 3.8},
    {"id": 5, "start": [0.386, 1.577], "goal": [2.166, 0.943], "radius": 0.285,
     "max_speed": 1.19, "max_accel": 0.43, "comm_range": 3.07},
]


# robot 1 drives between robots 5 and 6 towards its goal; robot 3 comes to
# rest at its own goal behind it, and the three leave it no gap to leave by
POCKET = [
    {"id": 1, "start": [2.022, 0.166], "goal": [0.076, 0.941], "radius": 0.256,
     "max_speed": 1.42, "max_accel": 0.6, "comm_range": 3.31},
    {"id": 2, "start": [2.098, 1.352], "goal": [1.993, 1.536], "radius": 0.111,
     "max_speed": 1.35, "max_accel": 0.67, "comm_range": 3.09},
    {"id": 3, "start": [0.463, 0.183], "goal": [1.42, 1.353], "radius": 0.169,
     "max_speed": 1.0, "max_accel": 0.51, "comm_range": 3.32},
    {"id": 4, "start": [1.217, 0.375], "goal": [1.667, 0.178], "radius": 0.269,
     "max_speed": 1.12, "max_accel": 1.83, "comm_range": 2.51},
    {"id": 5, "start": [1.524, 1.436], "goal": [0.748, 1.026], "radius": 0.2,
     "max_speed": 0.6, "max_accel": 1.06, "comm_range": 2.59},
    {"id": 6, "start": [0.279, 1.275], "goal": [0.785, 1.954], "radius": 0.287,
     "max_speed": 0.82, "max_accel": 0.84, "comm_range": 3.52},
    {"id": 7, "start": [0.205, 2.334], "goal": [0.572, 0.315], "radius": 0.234,
     "max_speed": 0.42, "max_accel": 0.79, "comm_range": 3.9},
]


def _arrived(name: str, seed: int, algorithm: str, robots: list, detour: bool) -> dict:
    """Run the team (collision-free, or the test fails) and say who arrived."""
    doc = {"name": name, "seed": seed, "leader": 1, "algorithm": algorithm,
           "time": {"t_max": 40.0}, "robots": robots, "planner": {"detour": detour}}
    s = manet_sim.simulate(manet_sim.load_scenario(doc)).summary
    assert s["collisions"] == 0
    return {r["id"]: r["arrival_s"] is not None for r in s["robots"]}


@pytest.mark.parametrize("detour", [True, False])
def test_robots_at_rest_that_wall_a_robot_in_make_way_for_it(detour):
    arrived = _arrived("pocket", 967, "collision-only", POCKET, detour)
    assert arrived == {1: detour, 2: True, 3: True, 4: True, 5: True, 6: True, 7: True}


@pytest.mark.parametrize("detour", [True, False])
def test_a_robot_whose_way_runs_into_a_gap_too_narrow_for_it_goes_round(detour):
    arrived = _arrived("wedge", 36, "adaptive", WEDGE, detour)
    assert arrived == {1: True, 2: True, 3: True, 4: True, 5: detour}
