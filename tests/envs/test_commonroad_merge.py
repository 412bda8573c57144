"""The merge scenario of the set (mjcf_scenes/commonroad/ZAM_Merge-1_1_T-1.xml): its script
writes the committed file, and the rule merges from the on-ramp and reaches the goal."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from hrl_mujoco.agent.commonroad_rule import commonroad_rule
from hrl_mujoco.envs.commonroad.env import CommonRoadEnv

SET = Path(__file__).resolve().parents[2] / "mjcf_scenes" / "commonroad"
MERGE = SET / "ZAM_Merge-1_1_T-1.xml"


def _undated(text: str) -> str:
    return re.sub(r' date="[^"]*"', "", text, count=1)


def test_the_script_writes_the_committed_file(tmp_path):
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import make_merge; "
            "from pathlib import Path; make_merge.write(Path(sys.argv[2]))")
    out = tmp_path / "merge.xml"
    subprocess.run([sys.executable, "-W", "ignore", "-c", code, str(SET), str(out)],
                   check=True, env={**os.environ, "PYTHONHASHSEED": "0"})
    assert _undated(out.read_text()) == _undated(MERGE.read_text())


def test_the_rule_merges_behind_the_recorded_car_and_reaches_the_goal():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = CommonRoadEnv(scenario=MERGE)
    obs, info = env.reset(seed=0)
    assert (env.start_ego.x, env.start_ego.y) == pytest.approx((10.0, -19.538), abs=1e-3)
    assert obs[0] == pytest.approx(15.0, abs=1e-4)
    assert info["lanelet"] == 11  # the on-ramp
    lanelets, changes = [info["lanelet"]], []
    while True:
        action = commonroad_rule(env)
        if action[0] == 1:
            changes.append((env.lanelet, round(env.physics.ego().x, 1)))
        _, _, terminated, truncated, info = env.step(action)
        lanelets.append(info["lanelet"])
        if terminated or truncated:
            break
    assert info["termination"] == "goal"
    assert env.physics.time == pytest.approx(15.3, abs=1e-6)
    # From the ramp (11) to the acceleration lane (12), one change left into the main road (2).
    assert [k for i, k in enumerate(lanelets) if i == 0 or k != lanelets[i - 1]] == [11, 12, 2, 3]
    assert changes == [(12, 100.4)]
    record = env.episode_record()
    assert record["min_ttc_s"] is None  # the recorded car ahead is faster (20 m/s)
    assert record["min_thw_s"] == pytest.approx(2.418, abs=1e-3)
