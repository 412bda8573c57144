"""The one-line summaries the command line prints of an evaluation, and the words for a run of
seeds; README's examples are written from the same functions (``hrl-mujoco report``)."""

from __future__ import annotations

from typing import Any


def seed_range(seed: int, episodes: int) -> str:
    """The seeds of ``episodes`` episodes from ``seed`` on, in words."""
    return f"seed {seed}" if episodes == 1 else f"seeds {seed}-{seed + episodes - 1}"


def summary_line(metrics: dict[str, Any]) -> str:
    """evaluate's one line: the paper's three rates, the reward, the episodes."""
    return (f"{metrics['policy']}: success {metrics['success_rate']:.1f}%, collision "
            f"{metrics['collision_rate']:.1f}%, lane invasion "
            f"{metrics['lane_invasion_rate']:.1f}%, mean reward "
            f"{metrics['total_average_reward']:.0f} over {metrics['episodes']} episodes "
            f"({seed_range(metrics['seed'], metrics['episodes'])}, noise_std "
            f"{metrics['noise_std']:g}) in {metrics['wall_seconds']:.0f} s")


def evaluate_line(line: str, json_file: str | None = None) -> str:
    """What ``evaluate`` prints: its summary line, and where every figure is (or how to get
    them)."""
    return line + (f"; every figure in {json_file}" if json_file else
                   "; every figure: --json [FILE]")


def skipped_note(metrics: dict[str, Any]) -> str:
    """'(N skipped) ' where files of the folder or list could not be used, else ''."""
    n = len(metrics.get("skipped", []))
    return f"({n} skipped: cannot be used) " if n else ""


def scenario_summary_line(metrics: dict[str, Any]) -> str:
    """evaluate's one line for scenario files: how the episodes ended."""
    return (f"{metrics['method']}: goal {metrics['goal_rate']:.1f}%, collision "
            f"{metrics['collision_rate']:.1f}%, off road {metrics['off_road_rate']:.1f}%, "
            f"loss of control {metrics['loss_of_control_rate']:.1f}% over "
            f"{metrics['episodes']} episodes of {len(metrics['scenario_files'])} file(s) "
            f"{skipped_note(metrics)}"
            f"({seed_range(metrics['seed'], metrics['episodes'])}) in "
            f"{metrics['wall_seconds']:.0f} s")
