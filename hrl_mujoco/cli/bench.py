"""``hrl-mujoco bench``: simulated seconds per wall second of the env, of bare mj_step and of
highway-env (hrl_mujoco/studies/bench.py)."""

from __future__ import annotations

import dataclasses

from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.fields import arg
from hrl_mujoco.base.files import check_writable, write_json
from hrl_mujoco.base.provenance import provenance
from hrl_mujoco.cli.arguments import ScenarioArgs
from hrl_mujoco.cli.common import check_positive, print_json, scenario_config
from hrl_mujoco.cli.scenario_files import file_config, is_scenario_file, scenario_paths


@dataclasses.dataclass
class BenchArgs(ScenarioArgs):
    """Measure simulated seconds per wall second: env, bare mj_step, highway-env."""

    episodes: int = arg(30, "slot-policy episodes to time (in 3 interleaved rounds)")
    render: bool = arg(False, "also time the video renderer at 640x480 (needs EGL or OSMesa)")
    json: str | None = arg(None, "also write the figures to this JSON file")


def cmd_bench(a: BenchArgs) -> int:
    from hrl_mujoco.studies.bench import render_fps, run_bench

    check_positive("episodes", a.episodes)
    check_writable(a.json)
    if a.render:
        from hrl_mujoco.envs.rendering import RenderError, select_backend

        try:
            select_backend()
        except RenderError as exc:
            raise UserError(str(exc)) from None
    if is_scenario_file(a.scenario):
        from hrl_mujoco.studies.commonroad_study import bench_scenarios

        figures = bench_scenarios(scenario_paths(a.scenario), file_config(a), a.episodes)
        figures["provenance"] = provenance()
        print_json(figures)
        if a.json:
            write_json(a.json, figures)
        return 0
    figures = run_bench(a.episodes, config=scenario_config(a))
    if a.render:
        figures.update(render_fps(config=scenario_config(a)))
    figures["provenance"] = provenance()
    print_json(figures)
    if a.json:
        write_json(a.json, figures)
    return 0
