"""The sweep's blocks (hrl_mujoco/studies/sweep_blocks.py) read the sweep's CSV files."""

from hrl_mujoco.studies.blocks import Sources
from hrl_mujoco.studies.sweep_blocks import (
    SWEEP_METHODS,
    SWEEP_RANDOMIZED,
    sweep_methods,
    sweep_randomized,
)


def test_the_sweep_blocks_read_the_sweep_csv(tmp_path):
    head = ("policy,tyre_friction,actuator_delay,success_rate,collision_rate,lane_invasion_rate,"
            "jerk_lat_rms\n")
    methods = ("rule,1.0,0.0,100.0,0.0,0.0,0.8\nrule,0.4,0.1,92.0,3.0,0.0,1.1\n"
               "agent,1.0,0.0,99.0,1.0,5.0,0.5\nagent,0.4,0.1,99.0,1.0,24.0,0.7\n")
    randomized = '"a, b",1.0,0.1,100.0,0.0,0.0,0.6\n"a, b",0.2,0.1,2.0,0.0,0.0,0.9\n'
    for name, body in ((SWEEP_METHODS, methods), (SWEEP_RANDOMIZED, randomized)):
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(head + body)
    src = Sources(tmp_path)
    lines = sweep_methods(src).splitlines()
    assert lines[2] == "| rule | 92 to 100 | mu 0.4, delay 100 ms | 3 | 0 | 0.80 to 1.10 |"
    assert lines[3] == "| agent | 99 | - | 1 | 24 | 0.50 to 0.70 |"
    assert sweep_randomized(src).splitlines()[2] == "| a, b | 100 | 2 |"
