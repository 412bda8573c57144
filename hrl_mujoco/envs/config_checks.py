"""The scenario config's checks: each field against its declaration (range, choices, type), the
road's friction patches (and their accepted forms), and the checks across fields.

The declarations (hrl_mujoco/envs/config.py: the sections, their fields by flat name and the
fields' types) come in as arguments, so this module imports nothing of config.py (which calls
``check_scenario`` when a ScenarioConfig is created); the config and its road section are typed
Any here for the same reason.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import typing
from typing import Any


def _check_number(name: str, value: Any, low: float, high: float, *, integer: bool = False,
                  low_open: bool = False) -> None:
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or (
            integer and not isinstance(value, int)):
        raise ValueError(f"scenario field '{name}' must be {kind}, got {value!r}")
    bad_low = value <= low if low_open else value < low
    if not math.isfinite(value) or bad_low or value > high:
        left = "(" if low_open else "["
        raise ValueError(f"scenario field '{name}' = {value!r} is outside its valid range "
                         f"{left}{low}, {high}]")


def _check_field(name: str, value: Any, field: dataclasses.Field, kind: Any) -> None:
    """One field against its declaration (``field``, of type ``kind``): range, choices or
    type."""
    meta = field.metadata
    optional = type(None) in typing.get_args(kind)
    if value is None and optional:
        return
    if bool in typing.get_args(kind):
        if not isinstance(value, bool):
            raise ValueError(f"scenario field '{name}' must be true, false or None, got "
                             f"{value!r}")
    elif meta["choices"] is not None:
        if value not in meta["choices"]:
            raise ValueError(f"scenario field '{name}' must be one of "
                             f"{', '.join(meta['choices'])}; got {value!r}")
    elif meta["range"] is not None:
        low, high, low_open = meta["range"]
        _check_number(name, value, low, high, integer=meta["integer"], low_open=low_open)
    elif kind is bool:
        if not isinstance(value, bool):
            raise ValueError(f"scenario field '{name}' must be true or false, got {value!r}")
    elif kind is str:
        if not isinstance(value, str):
            raise ValueError(f"scenario field '{name}' must be a preset name or a file path, "
                             f"got {value!r}")
    elif value is not None and not isinstance(value, str if str in typing.get_args(kind)
                                              else (int, float)):
        raise ValueError(f"scenario field '{name}' must be "
                         f"{'a path string' if str in typing.get_args(kind) else 'a number'} "
                         f"or None, got {value!r}")


PATCHES_FORM = ("X_START:X_END:MU patches separated by commas (e.g. 40:60:0.2,80:90:0.5) or "
                "a list of [x_start, x_end, mu]")


def friction_patches(value: Any) -> tuple[tuple[float, float, float], ...]:
    """The road field ``friction_patches`` as a tuple of (x_start, x_end, mu) from its
    command-line text, a list of triples (a scenario file, a run's record) or the tuple;
    ValueError naming the field for any other form (the values are checked with the road)."""
    if isinstance(value, str):
        text = value.strip()
        if text.lower() in ("", "none", "null"):
            return ()
        items: Any = [part.split(":") for part in text.split(",")]
    else:
        items = value
    if not isinstance(items, (list, tuple)):
        raise ValueError(f"scenario field 'friction_patches' must be {PATCHES_FORM}; got "
                         f"{value!r}")
    out = []
    for item in items:
        if not isinstance(item, (list, tuple)) or len(item) != 3:
            raise ValueError(f"scenario field 'friction_patches' must be {PATCHES_FORM}; got "
                             f"{value!r}")
        triple = []
        for number in item:
            if isinstance(number, bool):
                number = "bad"
            try:
                triple.append(float(number))
            except (TypeError, ValueError):
                raise ValueError(f"scenario field 'friction_patches' must be {PATCHES_FORM}; "
                                 f"got {value!r}") from None
        out.append(tuple(triple))
    return tuple(out)


def _patch_text(patch: tuple[float, float, float]) -> str:
    return ":".join(f"{v:g}" for v in patch)


def _check_patches(road: Any, mu_range: tuple[float, float, bool]) -> None:
    """Each patch on the road, forwards, with a valid mu (in ``mu_range``, tyre_friction's);
    no two overlapping."""
    low, high, _ = mu_range
    start, end = road.road_start, road.road_start + road.road_length
    for patch in road.friction_patches:
        x0, x1, mu = patch
        where = f"scenario field 'friction_patches': patch {_patch_text(patch)}"
        if not all(math.isfinite(v) for v in patch):
            raise ValueError(f"{where} must hold finite numbers")
        if x1 <= x0:
            raise ValueError(f"{where} ends where or before it starts (x_end must be > "
                             f"x_start)")
        if x0 < start or x1 > end:
            raise ValueError(f"{where} leaves the road, x from {start:g} to {end:g} m "
                             f"(road_start to road_start + road_length): keep it inside, or "
                             f"lengthen road_length")
        if not low <= mu <= high:
            raise ValueError(f"{where} has mu {mu:g} outside [{low}, {high}] (tyre_friction's "
                             f"range)")
    ordered = sorted(road.friction_patches)
    for first, second in itertools.pairwise(ordered):
        if second[0] < first[1]:
            raise ValueError(f"scenario field 'friction_patches': patches {_patch_text(first)} "
                             f"and {_patch_text(second)} overlap (end one where the next "
                             f"starts)")


def _whole_multiple(name: str, value: float, unit_value: float, unit_name: str,
                    at_least_one: bool = False) -> None:
    ratio = value / unit_value
    if abs(ratio - round(ratio)) > 1e-9 * max(ratio, 1.0) or (at_least_one and round(ratio) < 1):
        raise ValueError(f"scenario field '{name}' = {value} s must be a whole number of "
                         f"{unit_name}")


def check_scenario(cfg: Any, sections: dict[str, type],
                   fields: dict[str, dataclasses.Field], field_types: dict[str, Any]) -> None:
    """``cfg`` against the declarations: its sections' types, each field by flat name
    (``fields``, ``field_types``) and the checks across fields; ValueError naming the first
    field that fails."""
    for section, cls in sections.items():
        if not isinstance(getattr(cfg, section), cls):
            raise ValueError(f"scenario section '{section}' must be a {cls.__name__}")
    flat = cfg.to_flat()
    for name, value in flat.items():
        if name not in ("mpc_steer_max", "friction_patches"):
            _check_field(name, value, fields[name], field_types[name])
    _check_patches(cfg.road, fields["tyre_friction"].metadata["range"])
    road, vehicle, control, traffic = cfg.road, cfg.vehicle, cfg.control, cfg.traffic
    if control.mode == "direct" and control.speed_limit != fields["speed_limit"].default:
        raise ValueError("scenario field 'speed_limit' cannot change with control='direct': the "
                         "direct-control primitives are set for the paper's speeds (use "
                         "control='pid')")
    if cfg.task.reactive_idm_spread > 0.0 and cfg.task.traffic != "reactive":
        raise ValueError("scenario field 'reactive_idm_spread' draws the reactive vehicles' "
                         "IDM parameters: it needs traffic = 'reactive' (or leave it at 0)")
    if traffic.spacing_min > traffic.spacing_max:
        raise ValueError("scenario field 'traffic_spacing_min' must be <= 'traffic_spacing_max'")
    if traffic.target_lane_cars > 2 and traffic.spacing_max < 4.5:
        raise ValueError(f"scenario field 'target_lane_cars' = {traffic.target_lane_cars} needs "
                         f"'traffic_spacing_min'/'traffic_spacing_max' (the platoon's spacing, "
                         f">= 4.5 m: a car length)")
    if 0.0 < traffic.spacing_min < 4.5:
        raise ValueError(f"scenario field 'traffic_spacing_min' = {traffic.spacing_min} m "
                         f"is shorter than a car (>= 4.5 m, or 0 for the paper's car_b_gap)")
    if control.controller == "mpc" and control.mode == "direct":
        raise ValueError("scenario field 'controller' = 'mpc' needs control = 'pid': direct "
                         "control holds primitives and has no waypoints to track")
    steer_limit = cfg.vehicle_params.steer_max  # ValueError: an unknown preset, a bad file
    if cfg.mpc.steer_max is not None:
        _check_number("mpc_steer_max", cfg.mpc.steer_max, 0.0, steer_limit, low_open=True)
    if control.controller == "mpc":
        _validate_mpc(cfg)
    period = control.control_period
    ratio = period / vehicle.physics_dt
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ValueError(f"scenario field 'control_period' = {period} s must be a whole "
                         f"number of physics steps (physics_dt = {vehicle.physics_dt} s)")
    _whole_multiple("idm_reaction_time", traffic.idm_reaction_time, period,
                    f"control periods ({period} s)")
    _whole_multiple("actuator_delay", vehicle.actuator_delay, period,
                    f"control periods ({period} s)")
    if traffic.obstacle_distance_min > traffic.obstacle_distance_max:
        raise ValueError("scenario field 'obstacle_distance_min' must be <= 'obstacle_distance_max'")
    if traffic.speed_min > traffic.speed_max:
        raise ValueError("scenario field 'traffic_speed_min' must be <= 'traffic_speed_max'")
    road_end = road.road_start + road.road_length
    # The obstacle must sit on the road with room to pass it; the goal must lie on the road.
    if traffic.obstacle_distance_max + 30.0 > road_end:
        raise ValueError(f"scenario field 'obstacle_distance_max' = "
                         f"{traffic.obstacle_distance_max} m puts the obstacle beyond the road "
                         f"(valid range [10, {road_end - 30.0}] m for road_length "
                         f"{road.road_length} m)")
    if cfg.task.goal_distance + 20.0 > road_end:
        raise ValueError(f"scenario field 'goal_distance' = {cfg.task.goal_distance} m lies "
                         f"beyond the road (valid range [10, {road_end - 20.0}] m)")


def _validate_mpc(cfg: Any) -> None:
    """The MPC's cross-field checks (only with controller='mpc': they bind no PID run)."""
    mpc, control = cfg.mpc, cfg.control
    periods = mpc.sample_period / control.control_period
    if abs(periods - round(periods)) > 1e-9 * periods or round(periods) < 1:
        raise ValueError(f"scenario field 'mpc_sample_period' = {mpc.sample_period} s must "
                         f"be a whole number of control periods ({control.control_period} s)")
    steps = mpc.horizon / mpc.sample_period
    if abs(steps - round(steps)) > 1e-9 * steps or not 2 <= round(steps) <= 200:
        raise ValueError(f"scenario field 'mpc_horizon' = {mpc.horizon} s must be 2 to 200 "
                         f"whole sample periods ({mpc.sample_period} s)")
    # The speed reference must be trackable inside the MPC's limits.
    for limit, reference in (("accel_max", "max_accel"), ("decel_max", "max_decel"),
                             ("jerk_max", "max_jerk")):
        if getattr(mpc, limit) < getattr(control, reference):
            raise ValueError(f"scenario field 'mpc_{limit}' = {getattr(mpc, limit)} must be >= "
                             f"'{reference}' = {getattr(control, reference)} (the speed "
                             f"reference the MPC tracks)")
