"""The scenario configuration: one frozen object of nested sections, built once at the edge (the
command line, ``gymnasium.make``, a study's cell) and passed on as the object.

Each section is a frozen dataclass whose fields carry their unit and valid range
(``setting``); the object validates itself on creation, range by range and across fields
(hrl_mujoco/envs/config_checks.py).
Every field also has a flat name, unique over the sections: the keyword that
``gymnasium.make(id, **overrides)`` and ``--set NAME=VALUE`` take (``tyre_friction``,
``mpc_horizon``, ``reward_success``); the section form (``vehicle.tyre_friction``,
``mpc.horizon``, ``rewards.success``) is accepted too. Run files record the sections
(``to_dict``); records with flat names read back (``flat_record``).

Defaults follow the paper (Naveed, Qiao, Dolan: "Trajectory Planning for Autonomous Vehicles
Using Hierarchical Reinforcement Learning") and the figures of the authors' public code as listed
in docs/DESIGN.md section 5; where a number is our choice, the comment says so.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import typing
from typing import Any, ClassVar

from hrl_mujoco.envs.config_checks import (
    PATCHES_FORM,  # noqa: F401  (importable from here)
    check_scenario,
    friction_patches,
)
from hrl_mujoco.envs.planner import ChoiceTable, choice_table
from hrl_mujoco.sim.vehicle import (
    SCENARIO_FIELDS,
    TYRE_MODELS,
    VehicleParams,
    load_vehicle,
    validate,
)

# The observation noise that --noise switches on (std as a fraction of each value's scale). The
# paper gives no level; at 0.25 the slot rule loses about as much as the paper's (99% -> 81%).
NOISE_STD = 0.25

# Scenario fields (flat names) that can change between episodes without rebuilding the model
# (``LaneChangeEnv.set_conditions``): what sweeps and randomised training vary.
CONDITION_FIELDS = ("tyre_friction", "ego_mass_scale", "actuator_delay", "obs_dropout",
                    "noise_std", "traffic_speed_min", "traffic_speed_max",
                    "obstacle_distance_min", "obstacle_distance_max")

# Scenario fields (flat names) that only CommonRoad scenario files use: the lane-change env
# refuses them away from their defaults rather than ignore them.
COMMONROAD_ONLY_FIELDS = ("start_offset_max", "start_speed_spread", "start_along_max",
                          "start_heading_max", "start_time_offset_max", "reactive_idm_spread")

TRAFFIC_MODELS = ("script", "idm")
DYNAMICS = ("mujoco", "single_track", "kinematic")
CONTROLS = ("pid", "direct")  # values of control.mode (flat: 'control')
CONTROLLERS = ("pid", "mpc")  # values of control.controller

# Named reward terms, each with a weight in the rewards section (flat: ``reward_<term>``), split
# between the option (high-level) reward and the planner (low-level) reward as in the paper,
# section IV-E.
OPTION_REWARD_TERMS = ("progress", "collision", "off_road", "success", "option_not_required")
PLANNER_REWARD_TERMS = ("time", "collision", "off_road", "unsafe", "choice_not_required",
                        "unsmoothness")


def setting(default: Any, unit: str, low: float | None = None, high: float | None = None, *,
            low_open: bool = False, choices: tuple[str, ...] | None = None,
            flat: str | None = None, integer: bool = False) -> Any:
    """A config field with its unit ('' for names and switches, '1' for ratios) and valid
    range [low, high] ((low, high] with ``low_open``), or its choices; ``flat``: its flat name
    when that is not the field's own."""
    return dataclasses.field(default=default, metadata={
        "unit": unit, "range": None if low is None else (low, high, low_open),
        "choices": choices, "flat": flat, "integer": integer})


@dataclasses.dataclass(frozen=True)
class RoadConfig:
    """The straight two-lane road."""

    lane_width: float = setting(3.5, "m", 2.5, 5.0)  # authors' code
    road_length: float = setting(160.0, "m", 50.0, 2000.0)  # from road_start; covers the goal
    #                                                         and the follow points
    road_start: float = setting(-30.0, "m", -200.0, -10.0)  # x of the road's rear end (the ego
    #                                                         starts at x = 0)
    target_lane: int = setting(1, "1", 1, 1, integer=True)  # the target lane's index (lane 0 is
    #                                                         the ego lane, +y to the left)
    friction_patches: tuple[tuple[float, float, float], ...] = setting((), "m, m, 1")  # road
    #     friction that varies along the road (hrl_mujoco/sim/road_friction.py): patches
    #     (x_start, x_end, mu) where mu replaces tyre_friction over x_start <= x < x_end, the
    #     road's whole width; each wheel's contact takes the mu under it. On the command line
    #     X_START:X_END:MU, comma-separated (--set friction_patches=40:60:0.2,80:90:0.5; 'none'
    #     for none); in a .toml/.json file a list of [x_start, x_end, mu]. Inside the road,
    #     x_end > x_start, mu in tyre_friction's range, no two overlapping

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction_patches", friction_patches(self.friction_patches))


@dataclasses.dataclass(frozen=True)
class VehicleConfig:
    """The ego car, its model and the physical conditions it drives in."""

    name: str = setting("default", "", flat="vehicle")  # preset (default, ford_escort,
    #     bmw_320i, vw_vanagon) or a .json / .toml file of vehicle fields (hrl_mujoco/sim/vehicle.py)
    dynamics: str = setting("mujoco", "", choices=DYNAMICS)  # 'mujoco' (contact physics),
    #     'single_track' or 'kinematic' (CommonRoad ST / KS; hrl_mujoco/sim/reduced.py)
    physics_dt: float = setting(0.005, "s", 0.0, 0.02, low_open=True)  # MuJoCo timestep
    #     (docs/DESIGN.md 6: matched the bicycle model)
    ego_start_speed: float = setting(0.0, "m/s", 0.0, 20.0)  # the ego starts at x = 0 in lane 0
    tyre_friction: float = setting(1.0, "1", 0.1, 1.5)  # tyre-road friction coefficient: dry
    #     asphalt ~1.0, wet ~0.7, snow ~0.3 (MuJoCo takes the larger of the two geoms' values,
    #     so the road and the tyres are both set to it)
    ego_mass_scale: float = setting(1.0, "1", 0.5, 2.0)  # factor on the ego chassis mass and
    #     inertia (1520 kg car)
    actuator_delay: float = setting(0.0, "s", 0.0, 0.5)  # steering and pedal commands reach
    #     the car this late; a whole number of control periods
    # The ego's tyres and driver assists; None: the vehicle's own (hrl_mujoco/sim/vehicle.py)
    tyre_model: str | None = setting(None, "", choices=TYRE_MODELS)  # 'coulomb' or 'peak'
    #     (hrl_mujoco/sim/tyres.py)
    abs: bool | None = setting(None, "")  # anti-lock brakes
    traction_control: bool | None = setting(None, "")
    stability_control: bool | None = setting(None, "")


@dataclasses.dataclass(frozen=True)
class ControlConfig:
    """How decisions become commands: the planner's waypoints and their tracker, or direct
    control."""

    mode: str = setting("pid", "", choices=CONTROLS, flat="control")  # 'pid' (waypoints +
    #     a tracker) or 'direct' (held throttle/steer/brake primitives)
    controller: str = setting("pid", "", choices=CONTROLLERS)  # the waypoints' tracker: 'pid'
    #     (speed and heading PIDs, controllers/tracking.py) or 'mpc' (controllers/mpc.py)
    gains: str | None = setting(None, "")  # path of a PID gains file; None: the committed
    #     gains of the vehicle
    control_period: float = setting(0.05, "s", 0.0, 0.5, low_open=True)  # PID and traffic
    #     rate; a whole number of physics steps
    max_subtrajectory_time: float = setting(8.0, "s", 0.0, 60.0, low_open=True)  # bound on one
    #     environment step (one waypoint)
    wait_time: float = setting(0.65, "s", 0.0, 10.0, low_open=True)  # the 'wait' choice's
    #     duration (authors' code)
    max_accel: float = setting(1.5, "m/s^2", 0.0, 5.0, low_open=True)  # speed-reference ramp
    #     up (comfortable urban driving)
    max_decel: float = setting(3.0, "m/s^2", 0.0, 8.0, low_open=True)  # speed-reference ramp
    #     down (below the 4.9 m/s^2 comfort bound)
    max_jerk: float = setting(2.5, "m/s^3", 0.0, 100.0, low_open=True)  # jerk limit of the
    #     speed reference (comfort bound: 4.13); ours
    emergency_jerk: float = setting(2.5, "m/s^3", 0.0, 100.0, low_open=True)  # the speed
    #     reference's jerk limit into braking on a planner's emergency stop (PlannedStep's
    #     ``emergency``), at least max_jerk
    emergency_decel: float = setting(3.0, "m/s^2", 0.0, 10.0, low_open=True)  # the speed
    #     reference's braking bound on a planner's emergency stop, at least max_decel
    lookahead_time: float = setting(0.8, "s", 0.0, 5.0)  # look-ahead point distance per m/s
    #     of speed (lateral tracking)
    lookahead_min: float = setting(4.0, "m", 0.5, 50.0)  # shortest look-ahead distance
    heading_gain_speed: float = setting(0.0, "m/s", 0.0, 60.0)  # above this speed the PID
    #     pair's heading loop is scaled by it / speed, holding its yaw response time at its
    #     value there (controllers/tracking.py WaypointTracker); 0: never
    waypoint_tolerance: float = setting(1.0, "m", 0.0, 5.0)  # a waypoint counts as reached
    #     this far before its x
    speed_limit: float = setting(17.0 / 3.6, "m/s", 1.0, 40.0)  # the fastest choice's target
    #     speed (paper: 17 km/h); the choices scale with it (hrl_mujoco/envs/planner.py
    #     choice_table: same time headways)
    direct_hold_time: float = setting(0.5, "s", 0.0, 5.0, low_open=True)  # how long one
    #     direct-control primitive is held


@dataclasses.dataclass(frozen=True)
class MPCConfig:
    """The model predictive tracker (controller='mpc'; flat names ``mpc_<field>``)."""

    horizon: float = setting(1.5, "s", 0.0, 10.0, low_open=True)  # prediction horizon: a
    #     whole number of sample periods
    sample_period: float = setting(0.1, "s", 0.0, 0.5, low_open=True)  # one solve per period,
    #     a whole number of control periods (each change of the commands spread over them).
    #     Ours, measured (results/mpc/report.md): 0.1 s keeps the env above 100x real time;
    #     0.05 s (one control period) tracks closer and runs at half the speed
    # Stage-cost weights, each 1/scale^2 of its term (an error of one scale costs 1); ours,
    # chosen on the scenario (results/mpc/report.md): the path's tracking error matters most,
    # steering off the path's own steering and changing it fast cost a little, the speed loop
    # follows the jerk-limited reference with smooth acceleration changes.
    weight_lateral: float = setting(400.0, "1/m^2", 0.0, 1e8, low_open=True)  # scale: 5 cm of
    #     cross-track error
    weight_heading: float = setting(100.0, "1/rad^2", 0.0, 1e8)  # 0.1 rad of heading error
    weight_steer: float = setting(11.1, "1/rad^2", 0.0, 1e8)  # 0.3 rad of steering off the
    #     path's own
    weight_steer_rate: float = setting(4.0, "s^2/rad^2", 0.0, 1e8, low_open=True)  # 0.5 rad/s
    weight_speed: float = setting(25.0, "s^2/m^2", 0.0, 1e8, low_open=True)  # 0.2 m/s off the
    #     reference speed
    weight_accel: float = setting(1.0, "s^4/m^2", 0.0, 1e8)  # 1 m/s^2 off the reference's
    #     acceleration
    weight_jerk: float = setting(0.25, "s^6/m^2", 0.0, 1e8, low_open=True)  # 2 m/s^3 of jerk
    # Hard limits on the MPC's commands: above the speed reference's own (max_accel,
    # max_decel, max_jerk), which leaves room to correct around it.
    steer_max: float | None = setting(None, "rad")  # None: the vehicle's steering limit
    #     (checked against it: (0, the vehicle's])
    steer_rate_max: float = setting(3.0, "rad/s", 0.0, 100.0, low_open=True)  # as the tuned
    #     PID's steering rate limit
    accel_max: float = setting(2.0, "m/s^2", 0.0, 10.0, low_open=True)
    decel_max: float = setting(3.5, "m/s^2", 0.0, 15.0, low_open=True)
    jerk_max: float = setting(4.0, "m/s^3", 0.0, 100.0, low_open=True)  # below the 4.13 m/s^3
    #     comfort bound (eval/smoothness.py)

    FLAT_PREFIX: ClassVar[str] = "mpc_"


@dataclasses.dataclass(frozen=True)
class TrafficConfig:
    """The parked obstacle and the cars in the target lane."""

    obstacle_distance_min: float = setting(29.0, "m", 10.0, 1000.0)  # ahead of the ego (centre
    obstacle_distance_max: float = setting(59.0, "m", 10.0, 1000.0)  # to centre), authors' code
    car_a_offset: float = setting(0.0, "m", -500.0, 50.0)  # car A starts beside the ego
    #     (authors' code); it may start behind the road's rear end (traffic needs no ground)
    car_b_gap: float = setting(9.0, "m", 4.5, 100.0)  # car B starts this far ahead of car A
    #     (authors' code)
    speed_min: float = setting(3.5, "m/s", 0.0, 25.0, flat="traffic_speed_min")  # 12.6 km/h;
    speed_max: float = setting(6.0, "m/s", 0.0, 25.0, flat="traffic_speed_max")  # 21.6 km/h:
    #     ours, urban flow around the ego's choice speeds (7 to 17 km/h)
    speed_variation: float = setting(0.5, "m/s", 0.0, 10.0, flat="traffic_speed_variation")
    #     amplitude of each car's sinusoidal speed profile
    speed_period: float = setting(8.0, "s", 0.0, 1000.0, low_open=True,
                                  flat="traffic_speed_period")  # that profile's period
    #     (random phase per car)
    min_gap: float = setting(2.0, "m", 0.0, 50.0, flat="traffic_min_gap")  # bumper gap a
    #     traffic car keeps at standstill
    time_gap: float = setting(1.0, "s", 0.0, 10.0, flat="traffic_time_gap")  # extra gap per m/s
    #     of speed (car following)
    target_lane_cars: int = setting(2, "1", 2, 30, integer=True)  # cars in the target lane:
    #     car A at car_a_offset, then a platoon ahead of it (the observation shows two of them)
    spacing_min: float = setting(0.0, "m", 0.0, 200.0, flat="traffic_spacing_min")  # centre
    spacing_max: float = setting(0.0, "m", 0.0, 200.0, flat="traffic_spacing_max")  # spacing
    #     of successive target-lane cars, drawn per gap from [min, max]; 0: car_b_gap (paper)
    model: str = setting("script", "", choices=TRAFFIC_MODELS, flat="traffic_model")
    #     'script': keep the gap, match a cutting-in ego at once (paper); 'idm': drivers (IDM
    #     with reaction delay and bounded braking, the fields below; hrl_mujoco/sim/traffic.py)
    idm_time_headway: float = setting(1.0, "s", 0.0, 5.0)  # T (Treiber & Kesting, "Traffic
    idm_min_gap: float = setting(2.0, "m", 0.0, 20.0)  # s0   Flow Dynamics", table 11.2, city)
    idm_accel: float = setting(1.0, "m/s^2", 0.0, 5.0, low_open=True)  # a
    idm_comfort_decel: float = setting(1.5, "m/s^2", 0.0, 8.0, low_open=True)  # b
    idm_max_decel: float = setting(4.0, "m/s^2", 0.0, 10.0, low_open=True)  # braking bound,
    #     the traffic car's 6 kN force cap (0.4 g)
    idm_reaction_time: float = setting(0.6, "s", 0.0, 3.0)  # a driver reacts to the gap as it
    #     was this long ago (0.6 to 1.2 s in Treiber & Kesting's human driver model); a whole
    #     number of control periods


@dataclasses.dataclass(frozen=True)
class TaskConfig:
    """The episode: its goal, its length and what counts as a collision."""

    goal_distance: float = setting(90.0, "m", 10.0, 1000.0)  # ahead of the ego start, in the
    #     target lane (authors' code)
    goal_tolerance: float = setting(12.0, "m", 0.0, 100.0)  # the goal counts as reached this
    #     far before it (authors)
    time_limit: float = setting(40.0, "s", 0.0, 600.0, low_open=True)  # simulated; ours
    #     (authors' episodes ran 20-25 s)
    safety_margin: float = setting(0.0, "m", 0.0, 5.0)  # > 0: a footprint gap below it counts
    #     as a collision too (collisions are MuJoCo contacts between the ego and a car)
    loss_of_control_sideslip: float = setting(0.175, "rad", 0.0, 1.5)  # > 0: a sideslip angle
    #     beyond it (above 2 m/s; at the rear axle, task.sideslip: the centre of mass's less
    #     its kinematic part) ends the episode as 'loss_of_control', never a success. 0.175
    #     (10 deg): van Zanten, Erhardt and Pfaff (Bosch VDC, SAE 950759, 1995) report that
    #     past about this sideslip on dry road (a few degrees on ice) steering hardly changes
    #     the yaw moment any more: the driver has lost control
    start_offset_max: float = setting(0.0, "m", 0.0, 1.0)  # CommonRoad files only: > 0 moves
    #     the ego's start sideways across its heading by a uniform draw in +-this, from the
    #     episode's seed; 0 keeps the planning problem's start. Our bound: 1 m keeps a 1.8 m
    #     car inside a 3.5 m lane's road
    start_speed_spread: float = setting(0.0, "m/s", 0.0, 5.0)  # CommonRoad files only: > 0
    #     adds a uniform draw in +-this to the start speed (never below 0)
    start_along_max: float = setting(0.0, "m", 0.0, 5.0)  # CommonRoad files only: > 0 moves
    #     the ego's start along its heading by a uniform draw in +-this (the start
    #     perturbation: hrl_mujoco/envs/commonroad/start.py). Our bound: 5 m, a car length
    start_heading_max: float = setting(0.0, "rad", 0.0, 0.2)  # CommonRoad files only: > 0
    #     adds a uniform draw in +-this to the start heading. Our bound: 0.2 rad, at which a
    #     car drifts 0.6 m sideways in 3 m of driving, a lane change's start
    start_time_offset_max: int = setting(0, "steps", 0, 50, integer=True)  # CommonRoad
    #     files only: > 0 starts the ego k file time steps later (the traffic k steps on),
    #     k uniform in 0 .. this, at most the goal window's width (start.py
    #     time_offset_limit). Our bound: 50 steps, 5 s at the usual 0.1 s
    reactive_idm_spread: float = setting(0.0, "1", 0.0, 0.5)  # CommonRoad files with
    #     traffic = 'reactive' only: > 0 draws each vehicle's IDM s0, T, a and b per episode,
    #     each times a uniform factor in 1 +- this about docs/reactive-traffic.md's (nuPlan's)
    #     values. Our bound: at 0.5, T 0.75-2.25 s, s0 0.5-1.5 m, a 0.5-1.5, b 1-3 m/s^2
    traffic: str = setting("replay", "", choices=("replay", "reactive"))  # CommonRoad files
    #     only: the recorded vehicles replay their trajectories, or react to the ego
    scenario_rewards: str = setting("terms", "", choices=("terms", "score"))  # CommonRoad
    #     training only: the reward weights (hrl_mujoco/envs/commonroad/task.py REWARD_SETS):
    #     'terms' (a goal bonus, every collision penalised) or 'score' (the planning score's
    #     points at the episode's end, only at-fault collisions penalised)


@dataclasses.dataclass(frozen=True)
class ObservationConfig:
    """What the agent observes, and how noisily."""

    safe_distance_stopped: float = setting(16.0, "m", 0.0, 200.0, low_open=True)  # safe range
    #     to a stopped car (paper)
    safe_distance_moving: float = setting(9.0, "m", 0.0, 200.0, low_open=True)  # safe range to
    #     a moving car (paper)
    noise_std: float = setting(0.0, "1", 0.0, 10.0)  # Gaussian noise, std as a fraction of
    #     each value's scale (hrl_mujoco/envs/lane_change.py obs_scale)
    obs_dropout: float = setting(0.0, "1", 0.0, 0.9)  # probability that an observation is
    #     missing (the last one is kept)
    obs_history: int = setting(3, "1", 1, 100, integer=True)  # steps of history the agents
    #     stack (paper); the env returns one step
    observe_pose: bool = setting(False, "")  # also observe the ego's lateral position y [m]
    #     and heading [rad] (16 values); ours: the paper's state has neither


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Reward weights (flat names ``reward_<term>``; the terms are named in
    OPTION/PLANNER_REWARD_TERMS) and the unsafe penalty's scales."""

    progress: float = setting(5.0, "1/m", -1e6, 1e6)  # per m of progress towards the goal
    #     (option)
    success: float = setting(1000.0, "1", -1e6, 1e6)  # on success (option), authors' code
    collision: float = setting(-100.0, "1", -1e6, 1e6)  # on collision (option and planner),
    #     authors' code
    off_road: float = setting(-100.0, "1", -1e6, 1e6)  # on leaving the road (option and
    #     planner): ours; the episode ends there, and an end must not pay better than driving on
    option_not_required: float = setting(-10.0, "1", -1e6, 1e6)  # lane-change option while
    #     already in the target lane (waypoint control; direct control's option 1 steers, in
    #     any lane)
    time: float = setting(-1.0, "1/s", -1e6, 1e6)  # per s of simulated time (planner)
    unsafe: float = setting(-5.0, "1/s", -1e6, 1e6)  # per s, times sum of exp(-gap/scale) to
    #     cars in the ego's path
    choice_not_required: float = setting(-5.0, "1", -1e6, 1e6)  # 'wait' chosen while the lane
    #     ahead is clear
    unsmoothness: float = setting(-5.0, "1", -1e6, 1e6)  # per choice-index step between the
    #     chosen and the speed-fit choice
    unsafe_scale_stopped: float = setting(10.0, "m", 0.0, 200.0, low_open=True,
                                          flat="unsafe_scale_stopped")  # the unsafe penalty's
    #     scale to a stopped car (authors)
    unsafe_scale_moving: float = setting(6.0, "m", 0.0, 200.0, low_open=True,
                                         flat="unsafe_scale_moving")  # ... to a moving car
    #     (authors)

    FLAT_PREFIX: ClassVar[str] = "reward_"


SECTIONS: dict[str, type] = {
    "road": RoadConfig, "vehicle": VehicleConfig, "control": ControlConfig, "mpc": MPCConfig,
    "traffic": TrafficConfig, "task": TaskConfig, "observation": ObservationConfig,
    "rewards": RewardConfig,
}


def _flat_name(section: type, f: dataclasses.Field) -> str:
    return f.metadata.get("flat") or getattr(section, "FLAT_PREFIX", "") + f.name


# flat name -> (section, field), and the field's declaration
FLAT: dict[str, tuple[str, str]] = {}
FIELDS: dict[str, dataclasses.Field] = {}
for _section, _cls in SECTIONS.items():
    for _f in dataclasses.fields(_cls):
        _name = _flat_name(_cls, _f)
        assert _name not in FLAT, f"flat name {_name} twice"
        FLAT[_name] = (_section, _f.name)
        FIELDS[_name] = _f
FIELD_TYPES: dict[str, Any] = {
    name: typing.get_type_hints(SECTIONS[section])[field] for name, (section, field) in
    FLAT.items()}


def flat_name(name: str) -> str:
    """A field's flat name, from its flat or its section form ('mpc.horizon'); ValueError for
    a name no section has."""
    if name in FLAT:
        return name
    section, dot, field = name.partition(".")
    if dot and section in SECTIONS:
        for flat, where in FLAT.items():
            if where == (section, field):
                return flat
    raise ValueError(f"unknown scenario field '{name}'")


@dataclasses.dataclass(frozen=True)
class ScenarioConfig:
    """The whole scenario, in sections; built with ``from_overrides`` (flat or section names),
    derived with ``replace``."""

    road: RoadConfig = dataclasses.field(default_factory=RoadConfig)
    vehicle: VehicleConfig = dataclasses.field(default_factory=VehicleConfig)
    control: ControlConfig = dataclasses.field(default_factory=ControlConfig)
    mpc: MPCConfig = dataclasses.field(default_factory=MPCConfig)
    traffic: TrafficConfig = dataclasses.field(default_factory=TrafficConfig)
    task: TaskConfig = dataclasses.field(default_factory=TaskConfig)
    observation: ObservationConfig = dataclasses.field(default_factory=ObservationConfig)
    rewards: RewardConfig = dataclasses.field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        check_scenario(self, SECTIONS, FIELDS, FIELD_TYPES)

    # --- derived figures ----------------------------------------------------------------------
    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        return round(self.control.control_period / self.vehicle.physics_dt)

    @property
    def delay_periods(self) -> int:
        """Control periods of actuator delay."""
        return round(self.vehicle.actuator_delay / self.control.control_period)

    @property
    def reaction_periods(self) -> int:
        """Control periods of the IDM drivers' reaction delay."""
        return round(self.traffic.idm_reaction_time / self.control.control_period)

    @property
    def mpc_steps(self) -> int:
        """Sample periods in the MPC's horizon."""
        return round(self.mpc.horizon / self.mpc.sample_period)

    @property
    def choices(self) -> ChoiceTable:
        """The planner's choices at this speed limit (hrl_mujoco/envs/planner.py choice_table)."""
        return choice_table(self.control.speed_limit)

    @functools.cached_property
    def vehicle_params(self) -> VehicleParams:
        """The vehicle the config names (hrl_mujoco/sim/vehicle.py load_vehicle; a file read
        once), with the tyre and assist fields the config sets (not None)."""
        vehicle = _vehicle(self.vehicle.name)
        fields = {name: getattr(self.vehicle, name) for name in SCENARIO_FIELDS
                  if getattr(self.vehicle, name) is not None}
        return validate(dataclasses.replace(vehicle, **fields)) if fields else vehicle

    # --- building and recording ---------------------------------------------------------------
    @classmethod
    def from_overrides(cls, **overrides: Any) -> ScenarioConfig:
        """The default scenario with some fields replaced (flat or section names); an unknown
        field or a bad value raises ValueError naming it."""
        return cls(**_sections({}, overrides))

    def replace(self, **overrides: Any) -> ScenarioConfig:
        """This scenario with some fields replaced (flat or section names), validated."""
        if not overrides:
            return self
        return dataclasses.replace(self, **_sections(
            {s: getattr(self, s) for s in SECTIONS}, overrides))

    def get(self, name: str) -> Any:
        """A field's value by its flat or section name."""
        section, field = FLAT[flat_name(name)]
        return getattr(getattr(self, section), field)

    def to_flat(self) -> dict[str, Any]:
        """{flat name: value} for every field."""
        return {name: getattr(getattr(self, s), f) for name, (s, f) in FLAT.items()}

    def overrides(self) -> dict[str, Any]:
        """{flat name: value} of the fields that differ from the defaults."""
        default = _default_flat()
        return {k: v for k, v in self.to_flat().items() if v != default[k]}

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """The sections as plain dicts (what run files record)."""
        return {s: dataclasses.asdict(getattr(self, s)) for s in SECTIONS}


def _vehicle(name: str) -> VehicleParams:
    """load_vehicle, read once per file version: a config and every config replaced from it
    share one read (a file is read again when it changes)."""
    stamp = None
    if name.endswith((".json", ".toml")):
        try:
            st = os.stat(name)
            stamp = (st.st_mtime_ns, st.st_size)
        except OSError:
            stamp = None  # load_vehicle names the problem
    return _vehicle_read(name, stamp)


@functools.lru_cache(maxsize=32)
def _vehicle_read(name: str, stamp: tuple[int, int] | None) -> VehicleParams:
    return load_vehicle(name)


def _sections(current: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """The sections ``overrides`` (flat or section names) change, built from ``current``'s
    (or the defaults where ``current`` has none)."""
    per_section: dict[str, dict[str, Any]] = {}
    for name, value in overrides.items():
        section, field = FLAT[flat_name(name)]
        per_section.setdefault(section, {})[field] = value
    return {s: (dataclasses.replace(current[s], **fields) if s in current
                else SECTIONS[s](**fields)) for s, fields in per_section.items()}


@functools.lru_cache(maxsize=1)
def _default_flat() -> dict[str, Any]:
    return ScenarioConfig().to_flat()


# Fields whose default changed after run records began, with the value they had before: a
# record that lacks the field (written before the field existed) ran with that value. The
# peak tyre, traction and stability control and the loss-of-control end became the defaults
# together; records written since hold all four.
RECORDED_BEFORE: dict[str, Any] = {"tyre_model": "coulomb", "traction_control": False,
                                   "stability_control": False, "loss_of_control_sideslip": 0.0}


def fields_before(data: dict[str, Any] | None) -> dict[str, Any]:
    """{flat name: value} of the RECORDED_BEFORE fields a recorded scenario lacks (all of them
    for a run that recorded no scenario): the values that run ran with."""
    held = flat_record(data or {})
    return {k: v for k, v in RECORDED_BEFORE.items() if k not in held}


def flat_record(data: dict[str, Any]) -> dict[str, Any]:
    """A recorded scenario (sections or flat names) as {flat name: value}, with only the
    fields it holds."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        if key in SECTIONS and isinstance(value, dict):
            out.update({flat_name(f"{key}.{k}"): v for k, v in value.items()})
        else:
            out[key] = value
    return out

