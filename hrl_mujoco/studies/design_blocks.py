"""docs/DESIGN.md's measured facts (benchmarks/design_facts.py's file): the turn on ellipsoid and
cylinder tyres, and the costs of a step, of CommonRoad's model calls, of RK4 and the cut-in.
"""

from __future__ import annotations

from hrl_mujoco.eval.doc_blocks import markdown_table
from hrl_mujoco.studies.blocks import BlockSpec, Sources, made_by, wrap

DESIGN_FACTS = "benchmarks/results/design_facts.json"


def design_wheels(src: Sources) -> str:
    """docs/DESIGN.md: the ego's turn on ellipsoid and cylinder tyres against the kinematic
    bicycle (benchmarks/design_facts.py)."""
    rows = [[r["shape"], f"{r['dt_s']:g}", f"{r['front_wheel_angle_rad']:.4f}",
             f"{r['yaw_rate_rad_s']:.4f}", f"{r['yaw_rate_over_kinematic']:.3f}",
             f"{r['yaw_rate_over_kinematic_at_command']:.3f}",
             f"{r['tyre_contacts_min']}" if r["tyre_contacts_min"] == r["tyre_contacts_max"]
             else f"{r['tyre_contacts_min']}-{r['tyre_contacts_max']}",
             f"{r['straight_lateral_drift_m']:.0e}"]
            for r in src.json(DESIGN_FACTS)["wheel_shape"]]
    return markdown_table(["tyre", "dt [s]", "wheel angle [rad]", "yaw rate [rad/s]",
                           "over the bicycle at that angle", "over the bicycle at the command",
                           "tyre contacts", "straight drift [m]"], rows)


def design_costs(src: Sources) -> str:
    """docs/DESIGN.md: one MuJoCo step, dm_control's step(), CommonRoad's model calls, RK4's
    substep and the IDM cut-in (benchmarks/design_facts.py)."""
    d = src.json(DESIGN_FACTS)
    rows = [[name.replace("_", " "), f"{r['mj_step_us']:.1f}", f"{r['mj_step_nstep_us']:.1f}",
             f"{r['realtime_factor']:.0f}x", f"{r['dm_control_step_us']:.1f}",
             f"{r['dm_control_overhead_us']:.1f}"] for name, r in d["step_costs"].items()]
    ref, rk4 = d["reference_models"], d["rk4_substep"]
    cuts = {c["traffic_model"]: c for c in d["cut_in"]}

    def cut(model: str) -> str:
        return ", ".join(f"{r['collisions']} at {r['gap_m']:g} m" for r in cuts[model]["gaps"])

    episodes = cuts["idm"]["gaps"][0]["episodes"]
    text = (f"CommonRoad's `vehicle_dynamics_st` costs {ref['vehicle_dynamics_st_us']:.1f} us a "
            f"call, `vehicle_dynamics_ks_cog` {ref['vehicle_dynamics_ks_cog_us']:.1f} us. RK4 "
            f"on ST at one step per {rk4['max_substep_s']:g} s control period against "
            f"{1000 * rk4['fine_step_s']:g} ms steps, slot-rule seeds "
            f"{', '.join(map(str, rk4['seeds']))}: the lateral position within "
            f"{1000 * rk4['max_lateral_difference_m']:.2f} mm; ST's fastest mode has "
            f"k = {rk4['st_fastest_mode_k_per_s']:.0f} /s (lambda about k / v). The cut-in rule "
            f"on `dense`, collisions in {episodes} episodes by the smallest centre-to-centre "
            f"gap it cuts into: with the IDM drivers {cut('idm')}; with the paper's scripted "
            f"followers (speed servo lag {cuts['script']['servo_time_s']:.2f} s) "
            f"{cut('script')}.")
    return (markdown_table(["model", "mj_step [us]", "mj_step(nstep) [us]", "real time",
                            "dm_control step() [us]", "dm_control's extra [us]"], rows)
            + "\n\n" + wrap(text) + "\n\n" + made_by(src, DESIGN_FACTS))


BLOCKS: dict[str, BlockSpec] = {
    "design-wheels": BlockSpec((DESIGN_FACTS,), design_wheels),
    "design-costs": BlockSpec((DESIGN_FACTS,), design_costs),
}
