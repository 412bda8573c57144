"""Why the PDM planner's timeouts miss the goal, file by file (not a timing: it reruns episodes
and reads their decisions).

    python benchmarks/planner_timeouts.py results/commonroad/benchmark/real_pdm_planner/records.csv \
        [--dynamics mujoco] [--workers 2] \
        --out results/commonroad/benchmark/real_pdm_planner/timeouts.md

For every file a run's records end in a timeout (each traffic mode; the reactive part lists the
files that time out with reactive traffic only), the episode is driven again (seed 0, the
planner's config, as the benchmark drives it) with every decision's scored proposals kept.
One line per file: its slack (the goal window's end less the least time a point needs to the
goal area within the planner's bounds, goal_reachability.py), where the episode ended (the
lanelet and its lane changes still needed to the goal, the route's length left to the goal
area, the straight distance to the area, the speed and the goal's velocity interval), the
leader then, what the planner chose in its last decisions and, where a faster proposal or one
on another lane lost, the terms it lost on, and the cause class (CAUSES, judged in that order
from the episode's states).
"""

from __future__ import annotations

import argparse
import csv
import math
from collections import Counter
from multiprocessing import Pool
from pathlib import Path

import numpy as np
import shapely
from goal_reachability import TRACKER_ACCEL, least_time, route_length, window_end

from hrl_mujoco.agent.commonroad_planner import (
    PLANNER_CONTROL,
    WEIGHTS,
    best,
    planner_config,
    proposals,
    step_for,
)
from hrl_mujoco.agent.planner_goal import interval
from hrl_mujoco.agent.planner_speed import JAM_GAP
from hrl_mujoco.agent.planner_traffic import in_lane_frame, leader, recorded_traffic
from hrl_mujoco.envs.commonroad.planning import MAX_SPEED

# A leader nearer than this time gap at the ego's speed (plus IDM's jam distance) holds the
# ego back: the decisions' share with one that near is reported, and over FOLLOWING_SHARE of
# the last LAST_DECISIONS makes the cause "behind a leader".
FOLLOWING_GAP_S = 2.0
FOLLOWING_SHARE = 0.5
LAST_DECISIONS = 6  # the last 3 s of decisions (REPLAN_PERIOD 0.5 s)
LOST_LANE = 10.0  # m: a proposal starting this far from its lane's centre line lost its lane
CAUSES = {
    "velocity": "in the goal area within its window, speed outside its velocity interval",
    "orientation": "in the goal area within its window, heading outside its orientation interval",
    "early": "in the goal area only before its window",
    "between steps": "in the goal area only between the file's time steps",
    "lane lost": f"the lane's projection put the ego over {LOST_LANE:.0f} m off its centre line",
    "off route": "the planner followed a lanelet with no way to the goal (a fork's other branch)",
    "wrong lane": "on a lane that still needs lane changes to the goal",
    "bend off road": "every faster proposal (or all) leaves the road before the goal (a bend)",
    "road end": "every faster proposal (or all) leaves the road past the goal (the road's end)",
    "contact": "every faster proposal (or all) meets a vehicle in the forecast",
    "leader": "behind a leader",
    "slow": "free road, driven too slow for the window",
}


def _state_checks(env) -> dict[str, list[int]]:
    """The file's time steps of the episode at which the ego was inside a goal state's area:
    all of them, those within the time window, and among those the ones whose velocity and
    orientation held too."""
    sc = env.scenario
    found = {"in area": [], "in window": [], "speed ok": [], "heading ok": []}
    if sc.goal_areas is None:
        return found
    for st in env.driven:
        for k, goal in enumerate(sc.goal.state_list):
            if not sc.goal_areas[k].contains(shapely.Point(st.x, st.y)):
                continue
            found["in area"].append(st.time_step)
            steps = interval(getattr(goal, "time_step", None))
            if steps is not None and not steps[0] <= st.time_step <= steps[1]:
                continue
            found["in window"].append(st.time_step)
            v = interval(getattr(goal, "velocity", None))
            if v is not None and not v[0] <= st.speed <= v[1]:
                continue
            found["speed ok"].append(st.time_step)
            o = interval(getattr(goal, "orientation", None))
            if o is not None and not _angle_in(st.yaw, o):
                continue
            found["heading ok"].append(st.time_step)
    return found


def _angle_in(yaw: float, bounds: tuple[float, float]) -> bool:
    lo, hi = bounds
    return any(lo <= yaw + turn <= hi for turn in (-2 * math.tau, -math.tau, 0.0, math.tau,
                                                   2 * math.tau))


def _between_steps(env) -> bool:
    """Whether the ego's trace (every control period) entered a goal area."""
    areas = env.scenario.goal_areas
    if areas is None:
        return False
    xy = np.array([(x, y) for _, x, y, _, _ in env.trajectory])
    return any(bool(shapely.contains_xy(a, xy[:, 0], xy[:, 1]).any()) for a in areas)


def _leader_now(env) -> tuple[float | None, float]:
    ego = env.physics.ego()
    times = np.array([0.0, 0.2])
    cars = in_lane_frame(recorded_traffic(env, ego, times), env.lane, times)
    s, d = env.lane.project(ego.x, ego.y)
    hx, hy = env.physics.ego_half_extents
    return leader(cars, 0, s, d, hx, hy)


def _label(p, cruise: float) -> str:
    lane = ("own", "left", "right")[p.option]
    hurry = " at the bound" if p.free_accel > 2.0 + 1e-9 else ""
    return f"{lane} {p.target:.1f}{hurry} ({p.target / max(cruise, 1e-6):.2f}x)"


def _off_road_at(road, p, half: tuple[float, float]) -> float | None:
    """The lane arc length [m] of the proposal forecast's first sample with a footprint
    corner off the road (the planner's own test), or None."""
    m = p.motion
    c, s = np.cos(m.yaw), np.sin(m.yaw)
    off = np.zeros(len(m.s), dtype=bool)
    for fx, fy in ((half[0], half[1]), (half[0], -half[1]), (-half[0], half[1]),
                   (-half[0], -half[1])):
        off |= ~shapely.contains_xy(road, m.x + fx * c - fy * s, m.y + fx * s + fy * c)
    return float(m.s[np.argmax(off)]) if off.any() else None


def _reason(env, p) -> str:
    """What cut proposal ``p``'s score by a multiplier: 'bend off road' (leaving the road
    before its lane's goal stretch) or 'road end' (past it) where its score is 0 and it
    leaves the road (a zero whatever its contacts: a contact from behind or while standing
    only scales the score), else 'contact'."""
    at = _zeroed_off_road_at(env, p)
    if at is None:
        return "contact"
    ends = [g.s_range[1] for g in p.goals if g.s_range is not None]
    return "road end" if ends and at > min(ends) else "bend off road"


def _zeroed_off_road_at(env, p) -> float | None:
    """``_off_road_at`` of proposal ``p`` where its multiplier is 0, else None."""
    if p.terms["multiplier"] != 0.0:
        return None
    return _off_road_at(env.scenario.road, p, env.physics.ego_half_extents)


def _held_back(env, top, faster) -> str | None:
    """The multiplier that holds the decision back: the one most of the faster proposals
    have where every one of them is cut (at least as much as the chosen), else the chosen
    proposal's own; None where neither is cut."""
    if faster and all(p.terms["multiplier"] < 1.0
                      and p.terms["multiplier"] <= top.terms["multiplier"] for p in faster):
        return Counter(_reason(env, p) for p in faster).most_common(1)[0][0]
    if top.terms["multiplier"] < 1.0:
        return _reason(env, top)
    return None


def _lost_on(env, chosen, other) -> str:
    """The terms (weighted differences) and multipliers on which ``other`` scored below
    ``chosen``."""
    parts = []
    if other.terms["multiplier"] < chosen.terms["multiplier"]:
        why = "off road" if _zeroed_off_road_at(env, other) is not None else "contact"
        parts.append(f"x{other.terms['multiplier']:.1f} {why}")
    for k, w in WEIGHTS.items():
        diff = w * (chosen.terms[k] - other.terms[k])
        if diff > 0.05:
            parts.append(f"{k} -{diff:.1f}")
    return ", ".join(parts) or "equal"


def _decision(env, scored, top, cruise_of) -> dict:
    ego = env.physics.ego()
    gap, lead_speed = _leader_now(env)
    cruise = cruise_of(top)
    faster = [p for p in scored if p is not top and p.option == top.option
              and (p.target > top.target + 1e-6 or p.free_accel > top.free_accel + 1e-6)]
    other_lane = [p for p in scored if p.option != top.option]
    rival = max(faster, key=lambda p: p.score, default=None)
    lane_rival = max(other_lane, key=lambda p: p.score, default=None)
    return {"t": env.physics.time, "speed": ego.speed, "lanelet": env.lanelet,
            "gap": gap, "lead_speed": lead_speed, "chosen": _label(top, cruise),
            "offset": abs(float(top.motion.d[0])),
            "held back": _held_back(env, top, faster),
            "goal_time": top.terms["goal_time"],
            "faster": None if rival is None else
            f"{_label(rival, cruise)}: {_lost_on(env, top, rival)}",
            "other lane": None if lane_rival is None else
            f"{_label(lane_rival, cruise)}: {_lost_on(env, top, lane_rival)}"}


def diagnose(job: tuple[str, str, str, dict]) -> dict:
    """One file's episode driven again, its decisions kept, and what it shows."""
    from hrl_mujoco.envs.commonroad.env import CommonRoadEnv
    from hrl_mujoco.envs.config import ScenarioConfig

    file, dynamics, traffic, row = job
    config = planner_config(ScenarioConfig.from_overrides(dynamics=dynamics, traffic=traffic))
    env = CommonRoadEnv(scenario=file, config=config)
    env.reset(seed=int(row["seed"]))
    sc = env.scenario
    net = sc.network
    decisions = []
    off_route_at = None
    while True:
        scored = proposals(env)
        top = best(scored)
        decisions.append(_decision(env, scored, top, lambda p: p.limit))
        if off_route_at is None and not math.isfinite(net.lane_changes_to_goal(top.lanelet)):
            off_route_at = (env.physics.time, top.lanelet)  # the lane the planner follows
        _, _, terminated, truncated, _ = env.drive(step_for(env, top))
        if terminated or truncated:
            break
    ego = env.physics.ego()
    r = env.route()
    progress = env.route_progress()
    length = route_length(row, sc)
    left = None if progress.route_length is None else progress.route_length - progress.driven
    area_gap = (min(a.distance(shapely.Point(ego.x, ego.y)) for a in sc.goal_areas)
                if sc.goal_areas is not None else None)
    changes = net.lane_changes_to_goal(env.lanelet)
    checks = _state_checks(env)
    v_goal = interval(getattr(sc.goal.state_list[0], "velocity", None))
    slack = window_end(sc) - least_time(length, sc.start.speed, TRACKER_ACCEL,
                                        PLANNER_CONTROL["max_decel"], MAX_SPEED,
                                        v_goal[1] if v_goal else math.inf)
    last = decisions[-LAST_DECISIONS:]
    following = [d["gap"] is not None and d["gap"] < JAM_GAP + FOLLOWING_GAP_S
                 * max(d["speed"], 1.0) for d in decisions]
    near = [d for d, f in zip(decisions[-LAST_DECISIONS:], following[-LAST_DECISIONS:],
                              strict=True) if f]
    if checks["in window"] and not checks["speed ok"]:
        cause = "velocity"
    elif checks["speed ok"] and not checks["heading ok"]:
        cause = "orientation"
    elif checks["in area"] and not checks["in window"]:
        cause = "early"
    elif not checks["in area"] and _between_steps(env):
        cause = "between steps"
    elif any(d["offset"] > LOST_LANE for d in decisions):
        cause = "lane lost"
    elif off_route_at is not None:
        cause = "off route"
    elif changes > 0:
        cause = "wrong lane"
    elif (lost := _lost_to_multipliers(last)) is not None:
        cause = lost
    elif len(near) > FOLLOWING_SHARE * len(last):
        cause = "leader"
    else:
        cause = "slow"
    end = decisions[-1]
    return {"file": Path(file).name.split(".")[0], "traffic": traffic, "ending": env.termination,
            "recorded": row["termination"], "slack": slack, "time": env.physics.time,
            "lanelet": env.lanelet, "changes": changes, "route_left": left,
            "area_gap": area_gap, "speed": ego.speed, "v_goal": v_goal,
            "gap": end["gap"], "lead_speed": end["lead_speed"], "near": len(near),
            "following": sum(following) / len(following),
            "mean_speed": progress.driven / max(env.physics.time, 1e-9),
            "needed_speed": length / max(window_end(sc), 1e-9),
            "last": len(last), "chosen": Counter(d["chosen"] for d in last).most_common(1)[0][0],
            "faster": next((d["faster"] for d in reversed(last) if d["faster"]), None),
            "other lane": next((d["other lane"] for d in reversed(last) if d["other lane"]),
                               None),
            "off_route_at": off_route_at, "cause": cause, "route_start": r.start_s}


def _lost_to_multipliers(last: list[dict]) -> str | None:
    """The multiplier ('contact', 'bend off road', 'road end') that held back most of the
    last decisions (``_held_back``), or None."""
    reasons = [d["held back"] for d in last if d["held back"] is not None]
    if len(reasons) <= FOLLOWING_SHARE * len(last):
        return None
    return Counter(reasons).most_common(1)[0][0]


def _fmt(x, spec=".1f", none="-") -> str:
    return none if x is None else format(x, spec)


def line(d: dict) -> str:
    lane = ("no way to the goal" if not math.isfinite(d["changes"]) else
            f"{int(d['changes'])} lane change(s) to go" if d["changes"] else "on a goal way")
    v = "any" if d["v_goal"] is None else f"{d['v_goal'][0]:.1f}-{d['v_goal'][1]:.1f}"
    lead = ("none" if d["gap"] is None else f"{d['gap']:.1f} m at {d['lead_speed']:.1f} m/s"
            f" (near in {d['near']}/{d['last']})")
    off = ("" if d["off_route_at"] is None else
           f"; left the goal's ways at {d['off_route_at'][0]:.1f} s (lanelet "
           f"{d['off_route_at'][1]})")
    ending = d["ending"] if d["ending"] == d["recorded"] else (
        f"{d['ending']} (recorded: {d['recorded']})")
    return (f"| {d['file']} | {d['slack']:.1f} | {ending} at {d['time']:.1f} s | "
            f"{d['lanelet']}, {lane}{off} | {_fmt(d['route_left'])} | "
            f"{_fmt(d['area_gap'])} | {d['speed']:.1f} ({v}) | {d['mean_speed']:.1f} "
            f"({d['needed_speed']:.1f}) | {100 * d['following']:.0f}% | {lead} | {d['chosen']} | "
            f"{d['faster'] or '-'} | {d['other lane'] or '-'} | {d['cause']} |")


HEADER = ("| file | slack [s] | ending | lanelet at the end | route left [m] | to the area [m] "
          "| speed (goal's) [m/s] | mean speed (needed) [m/s] | following | leader at the end "
          "| chosen in the last 3 s (x cruise) | best faster one: lost on "
          "| best other lane: lost on | cause |\n"
          "| --- | ---: | --- | --- | ---: | ---: | --- | --- | ---: | --- | --- | --- | --- "
          "| --- |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("records", help="a pdm-planner benchmark run's records.csv")
    parser.add_argument("--dynamics", default="mujoco")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", required=True)
    a = parser.parse_args()
    with open(a.records) as f:
        rows = [r for r in csv.DictReader(f) if r["dynamics"] == a.dynamics]
    timeouts = {t: {r["scenario_id"]: r for r in rows if r["traffic"] == t
                    and r["termination"] == "timeout"} for t in ("replay", "reactive")}
    jobs = [(r["file"], a.dynamics, "replay", r) for r in timeouts["replay"].values()]
    jobs += [(r["file"], a.dynamics, "reactive", r) for k, r in timeouts["reactive"].items()
             if k not in timeouts["replay"]]
    with Pool(a.workers) as pool:
        found = pool.map(diagnose, sorted(jobs, key=lambda j: (j[2] != "replay", j[0])))
    out = [f"# Why the timeouts miss the goal ({Path(a.records).parent.name}, {a.dynamics})\n",
           ("From `benchmarks/planner_timeouts.py` (its docstring says how): each timeout's "
           "episode driven again with its decisions kept. Slack: the goal window's end less "
           "the least time to the goal area at 2.5 m/s^2 up, 6 down (goal_reachability.md); "
           "negative: no planner within these bounds reaches it. A proposal is its lane, its "
           "target speed [m/s] and its multiple of the cruise speed; 'at the bound': IDM's "
           "free acceleration at the tracker's bound. A lost term: its weight times the score "
           "difference. Mean speed: the route driven over the episode's time; needed: the "
           "route to the goal area over the window's end. Following: the decisions' share "
           f"with a leader within {FOLLOWING_GAP_S:.0f} s at the ego's speed plus "
           f"{JAM_GAP:.0f} m.\n"), "Cause classes, judged in this order:\n"]
    out += [f"- {k}: {v}" for k, v in CAUSES.items()]
    for traffic, title in (("replay", "replay traffic"),
                           ("reactive", "reactive traffic, files that time out only there")):
        mine = [d for d in found if d["traffic"] == traffic]
        reach = [d for d in mine if d["slack"] >= 0.0]
        out.append(f"\n## {title}: {len(mine)} files, {len(reach)} with slack >= 0\n")
        out.append("| cause | files (slack >= 0) | files (all) |\n| --- | ---: | ---: |")
        every = Counter(d["cause"] for d in mine)
        ok = Counter(d["cause"] for d in reach)
        out += [f"| {k} | {ok[k]} | {every[k]} |" for k in CAUSES if every[k]]
        out += ["", HEADER] + [line(d) for d in mine]
    text = "\n".join(out) + "\n"
    Path(a.out).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
