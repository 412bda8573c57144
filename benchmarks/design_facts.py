"""The measured facts of docs/DESIGN.md section 6, measured again: what the wheel's shape does to
the car's turn, what one MuJoCo step and one CommonRoad model call cost, how far RK4 at one
step per control period is from 2 ms steps, and how often IDM drivers rear-end a car cutting
in too close, and how often the paper's scripted followers do. Measures and prints (not a test); ``--json`` also writes the figures with the
provenance record (command, code version, libraries, machine and its load, wall time), which
``hrl-mujoco report`` turns into DESIGN's tables.

    OMP_NUM_THREADS=1 python benchmarks/design_facts.py [--json PATH]

Wheel shape: the ego car with its tyres as written (ellipsoids) and as cylinders of the same
radius and width, on MuJoCo's Coulomb contact (no tyre curve, no assists: what the wheel's
geometry alone does), held at a constant speed by the throttle with the steering at a fixed
angle; after the turn settles, the yaw rate against the kinematic bicycle's
v cos(beta) tan(delta) / L at the same speed, at the front wheels' measured angle and at the
commanded one (where the steering servo cannot hold the command, the two differ). The tyre
contacts' count over the turn shows whether contacts flicker; the straight run's lateral drift
a sideways creep.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
from vehiclemodels.utils.vehicle_dynamics_ks_cog import vehicle_dynamics_ks_cog
from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

from hrl_mujoco.agent.policies import CAR_A, CAR_B, SlotPolicy
from hrl_mujoco.base.provenance import begin, provenance
from hrl_mujoco.envs.lane_change import LaneChangeEnv
from hrl_mujoco.envs.rollout import rollout
from hrl_mujoco.mjcf_scenes.builder import WHEELS, SceneSpec, build_mjcf, mjcf
from hrl_mujoco.sim import reduced
from hrl_mujoco.sim.physics import ScenePhysics

# The turn: 5 m/s with the front wheels at about 0.1 rad is about 1 m/s^2 of lateral
# acceleration, far below the friction limit, where the kinematic bicycle is the reference.
TURN_SPEED = 5.0  # m/s
TURN_STEER = 0.1  # rad, the steering servo's command
SETTLE = 8.0  # s before the yaw rate is averaged
AVERAGE = 4.0  # s over which it is averaged
STRAIGHT_SPEED = 10.0  # m/s, the straight run for the drift
STRAIGHT_TIME = 10.0  # s
WHEEL_DTS = (0.002, 0.005, 0.01)  # s, physics steps compared

# The cut-in: dense traffic, a slot rule that cuts in whenever both observed target-lane cars
# are at least this far (centre to centre) from the ego.
CUT_IN_GAPS = (5.0, 7.0, 9.0, 12.0, 16.0)  # m
CUT_IN_EPISODES = 20


def _compile(root) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())


def _ego_root(dt: float, shape: str):
    """The ego car alone on the road (no traffic), its tyres ellipsoids or cylinders (MJCF)."""
    root = build_mjcf(SceneSpec(timestep=dt, traffic=(), road_length=400.0))
    if shape == "ellipsoid":
        return root
    model = _compile(root)
    for w in WHEELS:
        # The tyre's size comes from its default class: read it off the compiled ellipsoid.
        radius, half_width = model.geom_size[model.geom(f"ego/{w}_tyre").id, :2]
        geom = root.find("geom", f"ego/{w}_tyre")
        geom.type = "cylinder"
        geom.size = [float(radius), float(half_width)]
        geom.euler = [math.pi / 2, 0.0, 0.0]  # the cylinder's axis along the wheel's axle
    return root


def _ego_model(dt: float, shape: str) -> mujoco.MjModel:
    return _compile(_ego_root(dt, shape))


class _Car:
    """The raw model's ego: state by name, a throttle that holds a speed."""

    def __init__(self, model: mujoco.MjModel, speed: float):
        self.m, self.d = model, mujoco.MjData(model)
        joint = model.joint("ego/ego_root/")
        self.qpos, self.qvel = int(joint.qposadr[0]), int(joint.dofadr[0])
        self.root = int(model.body("ego/").id)
        self.steer_qpos = [int(model.joint(f"ego/{w}_steer").qposadr[0]) for w in WHEELS[:2]]
        self.tyres = {int(model.geom(f"ego/{w}_tyre").id) for w in WHEELS}
        self.radius = float(model.geom_size[model.geom("ego/rear_left_tyre").id, 0])
        front = float(model.body("ego/front_left_knuckle").pos[0])
        rear = float(model.body("ego/rear_left_knuckle").pos[0])
        self.wheelbase, self.rear_arm = front - rear, -rear
        self.throttle = int(model.actuator("ego/throttle").id)
        self.steer = int(model.actuator("ego/steer").id)
        self.target = speed
        self.d.qvel[self.qvel] = speed
        for w in WHEELS:
            self.d.qvel[model.joint(f"ego/{w}_spin").dofadr[0]] = speed / self.radius
        mujoco.mj_forward(self.m, self.d)

    def speed(self) -> float:
        """At the centre of mass (the chassis origin pitches); mj_step does not fill it."""
        mujoco.mj_subtreeVel(self.m, self.d)
        v = self.d.subtree_linvel[self.root]
        return math.hypot(float(v[0]), float(v[1]))

    def yaw_rate(self) -> float:
        return float(self.d.qvel[self.qvel + 5])

    def tyre_contacts(self) -> int:
        return sum(1 for c in self.d.contact[:self.d.ncon]
                   if c.geom1 in self.tyres or c.geom2 in self.tyres)

    def step(self, steer: float) -> None:
        self.d.ctrl[self.steer] = steer
        self.d.ctrl[self.throttle] = min(1.0, max(0.0, 0.5 * (self.target - self.speed())))
        mujoco.mj_step(self.m, self.d)


def wheel_shape(shape: str, dt: float) -> dict[str, Any]:
    """The turn's yaw rate against the kinematic bicycle's (at the front wheels' measured angle
    and at the commanded one), the tyre contacts' count, the straight run's drift."""
    car = _Car(_ego_model(dt, shape), TURN_SPEED)
    settle, average = round(SETTLE / dt), round(AVERAGE / dt)
    yaw, kinematic, commanded, angle, speed, contacts = [], [], [], [], [], set()
    for k in range(settle + average):
        car.step(TURN_STEER)
        if k < settle:
            continue
        contacts.add(car.tyre_contacts())
        delta = statistics.fmean(float(car.d.qpos[a]) for a in car.steer_qpos)
        v = car.speed()
        for out, steer in ((kinematic, delta), (commanded, TURN_STEER)):
            beta = math.atan(car.rear_arm / car.wheelbase * math.tan(steer))
            out.append(v * math.cos(beta) * math.tan(steer) / car.wheelbase)
        yaw.append(car.yaw_rate())
        angle.append(delta)
        speed.append(v)
    straight = _Car(_ego_model(dt, shape), STRAIGHT_SPEED)
    for _ in range(round(STRAIGHT_TIME / dt)):
        straight.step(0.0)
    mean_yaw = statistics.fmean(yaw)
    return {"shape": shape, "dt_s": dt, "speed_m_s": statistics.fmean(speed),
            "front_wheel_angle_rad": statistics.fmean(angle), "steer_command_rad": TURN_STEER,
            "yaw_rate_rad_s": mean_yaw,
            "yaw_rate_over_kinematic": mean_yaw / statistics.fmean(kinematic),
            "yaw_rate_over_kinematic_at_command": mean_yaw / statistics.fmean(commanded),
            "tyre_contacts_min": min(contacts), "tyre_contacts_max": max(contacts),
            "straight_lateral_drift_m": float(straight.d.qpos[straight.qpos + 1])}


def _rate(run, n: int, rounds: int = 5) -> float:
    """Median over rounds of the wall time per call [us] of ``run(n)`` doing n calls."""
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        run(n)
        times.append(time.perf_counter() - start)
    return 1e6 * statistics.median(times) / n


def step_costs() -> dict[str, Any]:
    """One physics step of the ego alone and of the lane-change scene: ``mj_step`` called per
    step from Python, ``mj_step(nstep=n)`` in one call, and dm_control's ``Physics.step()``
    (on its own compiled copy of the same MJCF, in the same state)."""
    out: dict[str, Any] = {}
    dt = 0.005
    scene = ScenePhysics(lane_width=3.5, road_length=400.0, road_start=-30.0, physics_dt=dt)
    roots = {"ego_alone": _ego_root(dt, "ellipsoid"), "lane_change_scene": build_mjcf(scene.spec)}
    for name, root in roots.items():
        model = _compile(root)
        data = _Car(model, STRAIGHT_SPEED).d

        def per_call(n: int, m=model, d=data) -> None:
            for _ in range(n):
                mujoco.mj_step(m, d)

        def one_call(n: int, m=model, d=data) -> None:
            mujoco.mj_step(m, d, nstep=n)

        physics = mjcf.Physics.from_mjcf_model(root)
        physics.data.qpos[:], physics.data.qvel[:] = data.qpos, data.qvel
        physics.forward()

        def dm_control_step(n: int, p=physics) -> None:
            for _ in range(n):
                p.step()

        row = {"mj_step_us": _rate(per_call, 2000), "mj_step_nstep_us": _rate(one_call, 2000),
               "dm_control_step_us": _rate(dm_control_step, 2000)}
        row["steps_per_s"] = 1e6 / row["mj_step_nstep_us"]
        row["realtime_factor"] = dt * row["steps_per_s"]
        row["dm_control_overhead_us"] = row["dm_control_step_us"] - row["mj_step_us"]
        out[name] = row
    return out


def reference_model_costs() -> dict[str, float]:
    """One call of CommonRoad's ST and KS right-hand sides (BMW 320i parameters), in us."""
    p = parameters_vehicle2()
    x = [0.0, 0.0, 0.02, 8.0, 0.0, 0.01, 0.001]
    u = [0.01, 0.5]

    def st(n: int) -> None:
        for _ in range(n):
            vehicle_dynamics_st(x, u, p)

    def ks(n: int) -> None:
        for _ in range(n):
            vehicle_dynamics_ks_cog(x[:5], u, p)

    return {"vehicle_dynamics_st_us": _rate(st, 20000),
            "vehicle_dynamics_ks_cog_us": _rate(ks, 20000)}


def rk4_substep(seeds: tuple[int, ...] = (0, 1, 2)) -> dict[str, Any]:
    """Slot-rule episodes on the ST env with RK4 steps of at most one control period against
    steps of 2 ms: the largest difference of the ego's lateral position."""
    def traces(max_substep: float) -> list[np.ndarray]:
        saved = reduced.MAX_SUBSTEP
        reduced.MAX_SUBSTEP = max_substep
        try:
            env = LaneChangeEnv(dynamics="single_track")
            return [np.array([row[2] for row in e.trace])
                    for e in rollout(env, SlotPolicy(env.config), seeds, trace=True)]
        finally:
            reduced.MAX_SUBSTEP = saved

    coarse, fine = traces(reduced.MAX_SUBSTEP), traces(0.002)
    diffs = [float(np.max(np.abs(a - b))) if len(a) == len(b) else math.inf
             for a, b in zip(coarse, fine)]
    env = LaneChangeEnv(dynamics="single_track")
    env.reset(seed=0)
    stiffness = float(env.unwrapped.physics._stiffness)
    return {"seeds": list(seeds), "max_substep_s": reduced.MAX_SUBSTEP, "fine_step_s": 0.002,
            "max_lateral_difference_m": max(diffs), "per_episode_m": diffs,
            "st_fastest_mode_k_per_s": stiffness,
            "rk4_stable_step_bound": f"2.8 v / {stiffness:.0f} s (|lambda dt| < 2.8, lambda ~ k/v)"}


class CutInPolicy(SlotPolicy):
    """The slot rule that cuts in whenever both observed target-lane cars are at least ``gap``
    metres from the ego, centre to centre, whatever their speeds."""

    def __init__(self, config, gap: float):
        super().__init__(config)
        self.gap = gap

    def slot_free(self, obs: np.ndarray) -> bool:
        return all(abs(float(obs[k + 1])) >= self.gap for k in (CAR_A, CAR_B)
                   if round(float(obs[k + 3])) == self.target_lane)


def cut_in(traffic_model: str) -> dict[str, Any]:
    """Collisions of the cut-in rule on the dense preset, per gap, with its IDM drivers or with
    the paper's scripted followers (traffic_model 'script'), and the followers' speed servo lag."""
    env = LaneChangeEnv(scenario="dense", traffic_model=traffic_model)
    rows = []
    for gap in CUT_IN_GAPS:
        episodes = list(rollout(env, CutInPolicy(env.config, gap), range(CUT_IN_EPISODES)))
        rows.append({"gap_m": gap, "episodes": len(episodes),
                     "collisions": sum(e.collision for e in episodes),
                     "successes": sum(e.success for e in episodes)})
    return {"traffic_model": traffic_model, "servo_time_s": env.physics.traffic_servo_time,
            "gaps": rows}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", default=None, help="also write the figures here")
    a = parser.parse_args()
    begin(" ".join(["python", *sys.argv]))
    record: dict[str, Any] = {}
    record["wheel_shape"] = [wheel_shape(s, dt) for s in ("ellipsoid", "cylinder")
                             for dt in WHEEL_DTS]
    for r in record["wheel_shape"]:
        print(f"{r['shape']:9s} dt {r['dt_s']:.3f} s: wheels at {r['front_wheel_angle_rad']:.4f} "
              f"rad, yaw rate {r['yaw_rate_over_kinematic']:.3f} of the kinematic bicycle's "
              f"({r['yaw_rate_over_kinematic_at_command']:.3f} at the command), "
              f"{r['tyre_contacts_min']}-{r['tyre_contacts_max']} tyre contacts, straight drift "
              f"{r['straight_lateral_drift_m']:+.2e} m")
    record["step_costs"] = step_costs()
    for name, r in record["step_costs"].items():
        print(f"{name:18s} mj_step {r['mj_step_us']:.1f} us, nstep {r['mj_step_nstep_us']:.1f} us "
              f"({r['realtime_factor']:.0f}x real time), dm_control step() "
              f"{r['dm_control_step_us']:.1f} us (+{r['dm_control_overhead_us']:.1f})")
    record["reference_models"] = reference_model_costs()
    print("CommonRoad calls:", {k: round(v, 2) for k, v in record["reference_models"].items()})
    record["rk4_substep"] = rk4_substep()
    print(f"RK4 at {record['rk4_substep']['max_substep_s']} s against 2 ms: lateral position "
          f"within {1000 * record['rk4_substep']['max_lateral_difference_m']:.3f} mm; "
          f"k = {record['rk4_substep']['st_fastest_mode_k_per_s']:.0f} /s")
    record["cut_in"] = [cut_in(model) for model in ("idm", "script")]
    for c in record["cut_in"]:
        for r in c["gaps"]:
            print(f"{c['traffic_model']:6s} cut in at gaps >= {r['gap_m']:4.1f} m: "
                  f"{r['collisions']} collisions, {r['successes']} successes in "
                  f"{r['episodes']} dense episodes")
    record["provenance"] = provenance()
    if a.json:
        Path(a.json).write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
