"""The training task on CommonRoad scenario files: named reward terms at the two levels of the
hierarchical action, and the observation's normalisation for the agents' networks.

``ScenarioTaskEnv`` is ``CommonRoadEnv`` (hrl_mujoco/envs/commonroad/env.py) with these rewards:
its episodes, actions, observations and ends are the same. As in the lane-change task
(hrl_mujoco/envs/task.py) a step's reward is the sum of an option reward (what the option
achieved: progress, route, the episode's outcome) and a planner reward (how the waypoint was
driven: time, comfort, the outcome's penalty), each a dict of named terms in ``info``:

option terms
    ``progress``   per m driven along the lane's centre line (the ego's lane at the step's
                   start, its route successors included: the route towards the goal)
    ``route``      per lane change fewer still needed to reach the goal's lanelets (negative
                   for one more; 0 where the goal has no position)
    ``goal``       on reaching the goal region
    ``score``      per point of the episode's closed-loop score (eval/planner_score.py, 0-100)
                   at its end, whatever the end (a timeout too)
    ``collision``, ``off_road``, ``loss_of_control`` on that end (a MuJoCo fault, ``physics``,
                   counts as a loss of control); with ``at_fault_only`` a collision counts
                   only where the score finds the ego at fault
planner terms
    ``time``       per s of simulated time
    ``comfort``    per (m/s^3)^2 s: the integral of the squared longitudinal jerk over the step
                   (jerk from the speed at the control rate), at most ``comfort_bound`` in size
                   per step (a MuJoCo fault's jerk would otherwise outweigh every other term)
    ``collision``, ``off_road``, ``loss_of_control`` as above

Two sets of weights (``REWARD_SETS``, the config's ``task.scenario_rewards``): ``terms``, the
lane-change task's kind (a goal bonus, every collision penalised), and ``score``, the planning
score's own: no goal bonus but 10 per point of the episode's score at its end (a goal reached
with a clean drive scores 100 points, the goal bonus's 1000), and a collision penalised only
where the score finds the ego at fault (a replayed car that drives into the ego from behind
ends the episode with the score's partial progress, as the score counts it).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from hrl_mujoco.envs.commonroad.env import OBS_SIZE, CommonRoadEnv

OPTION_TERMS = ("progress", "route", "goal", "score", "collision", "off_road",
                "loss_of_control")
PLANNER_TERMS = ("time", "comfort", "collision", "off_road", "loss_of_control")

# Scale of each observation value for the networks' input (the observation divided by it):
# speed, acceleration, yaw rate, lane offset, heading error, three curvatures, two edge
# distances, goal distance and direction, goal flag, two lane flags, then per (lane, side)
# gap, offset, relative speed, presence, then the time to the goal window's start and end.
OBS_SCALE = np.array([30.0, 5.0, 0.5, 2.0, 0.5, 0.05, 0.05, 0.05, 10.0, 10.0, 200.0, math.pi,
                      1.0, 1.0, 1.0] + [100.0, 2.0, 10.0, 1.0] * 6 + [10.0, 10.0],
                     dtype=np.float64)
assert len(OBS_SCALE) == OBS_SIZE


@dataclasses.dataclass(frozen=True)
class ScenarioRewards:
    """The weights of the reward terms (module docstring)."""

    progress: float = 5.0  # per m along the lane (the lane-change task's progress weight)
    route: float = 50.0  # per lane change fewer to the goal
    goal: float = 1000.0  # on reaching the goal (the lane-change task's success)
    score: float = 0.0  # per point (0-100) of the episode's closed-loop score, at its end
    collision: float = -200.0  # on a collision, at each level
    off_road: float = -200.0  # on leaving the road, at each level
    loss_of_control: float = -200.0  # on a loss of control or a physics fault, at each level
    time: float = -1.0  # per s of simulated time
    comfort: float = -0.02  # per (m/s^3)^2 s of squared longitudinal jerk
    comfort_bound: float = 100.0  # the comfort term's largest size in one step
    at_fault_only: bool = False  # a collision penalised only where the score finds the ego at fault


# The config's ``task.scenario_rewards`` names one (module docstring).
REWARD_SETS = {"terms": ScenarioRewards(),
               "score": ScenarioRewards(goal=0.0, score=10.0, at_fault_only=True)}


def step_rewards(w: ScenarioRewards, termination: str | None, progress: float,
                 changes_before: float, changes_after: float, duration: float,
                 jerk_sq_integral: float, score: float | None = None,
                 at_fault: bool | None = None) -> tuple[dict[str, float], dict[str, float]]:
    """The option and planner terms of one step; ``score`` (0-100) and ``at_fault`` (the
    collision's, by the score's rule) where the step ends the episode."""
    collided = termination == "collision" and (not w.at_fault_only or bool(at_fault))
    ended = {"collision": collided, "off_road": termination == "off_road",
             "loss_of_control": termination in ("loss_of_control", "physics")}
    fewer = (changes_before - changes_after
             if math.isfinite(changes_before) and math.isfinite(changes_after) else 0.0)
    option = {"progress": w.progress * progress, "route": w.route * fewer,
              "goal": w.goal * (termination == "goal"),
              "score": w.score * (score or 0.0),
              **{k: getattr(w, k) * v for k, v in ended.items()}}
    comfort = w.comfort * jerk_sq_integral
    planner = {"time": w.time * duration,
               "comfort": max(-w.comfort_bound, min(w.comfort_bound, comfort)),
               **{k: getattr(w, k) * v for k, v in ended.items()}}
    return ({k: float(option[k]) for k in OPTION_TERMS},
            {k: float(planner[k]) for k in PLANNER_TERMS})


class ScenarioTaskEnv(CommonRoadEnv):
    """``CommonRoadEnv`` with the training rewards; ``info`` adds ``reward_option``,
    ``reward_planner``, ``reward_terms`` ({'option': ..., 'planner': ...}), ``step_duration``
    and ``sim_time`` [s], and the lane-change env's ``lane_invasion`` (False: not judged on
    scenario files) and ``min_gap`` (inf: not measured) so the same episode loop runs it."""

    def __init__(self, *args: Any, rewards: ScenarioRewards | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.rewards = rewards or REWARD_SETS[self.config.task.scenario_rewards]
        self.obs_size = OBS_SIZE

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        obs, info = super().reset(seed=seed, options=options)
        return obs, self._task_info(info, {k: 0.0 for k in OPTION_TERMS},
                                    {k: 0.0 for k in PLANNER_TERMS}, 0.0)

    def step(self, action):
        if self._done:
            return super().step(action)  # raises
        lane, net = self.lane, self.scenario.network
        ego = self.physics.ego()
        s_before, _ = lane.project(ego.x, ego.y)
        changes_before = net.lane_changes_to_goal(self.lanelet)
        t_before, jerk_before = self.physics.time, self.jerk_sq
        obs, _, terminated, truncated, info = super().step(action)
        ego = self.physics.ego()
        s_after, _ = lane.project(ego.x, ego.y)
        duration = self.physics.time - t_before
        score = at_fault = None
        if (terminated or truncated) and (self.rewards.score or self.rewards.at_fault_only):
            figures = self._score_record()  # the episode's score (records.py)
            score, at_fault = figures["score"], figures["at_fault"]
        option, planner = step_rewards(
            self.rewards, self.termination, s_after - s_before, changes_before,
            net.lane_changes_to_goal(self.lanelet), duration,
            (self.jerk_sq - jerk_before) * self.config.control.control_period, score, at_fault)
        info = self._task_info(info, option, planner, duration)
        return obs, info["reward_option"] + info["reward_planner"], terminated, truncated, info

    def _task_info(self, info: dict[str, Any], option: dict[str, float],
                   planner: dict[str, float], duration: float) -> dict[str, Any]:
        return {**info, "reward_option": sum(option.values()),
                "reward_planner": sum(planner.values()),
                "reward_terms": {"option": option, "planner": planner},
                "step_duration": duration, "sim_time": self.physics.time,
                "lane_invasion": False, "min_gap": math.inf}


def obs_scale() -> np.ndarray:
    """The networks' input scale for the observation (OBS_SIZE values; a copy)."""
    return OBS_SCALE.copy()
