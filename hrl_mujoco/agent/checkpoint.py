"""Checkpoint files: plain tensors, numbers and strings, written atomically, read safely.

``torch.save`` of a dict holding only tensors and plain Python values, read back with
``torch.load(weights_only=True)``: loading never runs code from the file. A save writes a
temporary file in the same folder, flushes it to disk, then ``os.replace``s it over the old one,
so a kill at any moment leaves either the old checkpoint or the new one, never half of one.
Every problem with a file a user gave (missing, truncated, corrupted, from another method or
observation size) is one ``UserError`` line.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import torch

from hrl_mujoco.agent.methods import TRAINED_METHODS
from hrl_mujoco.base.errors import UserError
from hrl_mujoco.base.files import write_atomic

FORMAT = "hrl-mujoco-checkpoint"
VERSION = 2  # 2: the replay holds step durations (the discount per second of simulated time)
FILENAME = "checkpoint.pt"


def checkpoint_file(path: str | os.PathLike) -> Path:
    """A run folder or a checkpoint file -> the checkpoint file."""
    path = Path(path)
    return path / FILENAME if path.is_dir() else path


def training_checkpoint(*, method: str, obs_size: int, obs_scale: Any, history: int, hierarchical: bool,
                        lstm_size: int, hidden: tuple[int, ...], n_options: int,
                        env_overrides: dict[str, Any],
                        scenario: dict[str, Any], args: dict[str, Any], episode: int,
                        agent: dict[str, Any], replay: dict[str, Any], progress: dict[str, Any],
                        rng: dict[str, Any], demo_replay: dict[str, Any] | None = None
                        ) -> dict[str, Any]:
    """The checkpoint of a training run (the schema, version ``VERSION``): what a greedy policy
    needs (method, observation size and scale, history, network shape and option count, the
    scenario fields it runs with), and what ``--resume`` needs (arguments, scenario, episodes
    done, agent and replay states (the learner's, and the kept warm-start episodes' or None),
    epsilon and counters, RNG states). Plain tensors and Python values only."""
    return {
        "format": FORMAT, "version": VERSION, "method": method, "obs_size": obs_size,
        "history": history, "obs_scale": [float(s) for s in obs_scale],
        "network": {"hierarchical": hierarchical, "lstm_size": lstm_size,
                    "hidden": list(hidden), "n_options": n_options},
        "env_overrides": env_overrides, "noise_std": env_overrides["noise_std"],
        "scenario": scenario, "args": args, "episode": episode, "agent": agent,
        "replay": replay, "demo_replay": demo_replay, "progress": progress, "rng": rng,
    }


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> None:
    """Atomically, flushed to disk before the rename."""

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:  # a file object: the archive's name is then fixed
            torch.save(payload, f)

    write_atomic(path, write, fsync=True)


def load_checkpoint(path: str | os.PathLike, method: str | None = None,
                    obs_size: int | None = None) -> dict[str, Any]:
    """Read and check a checkpoint; ``method``/``obs_size``: what the caller needs it to be."""
    file = checkpoint_file(path)
    if not file.exists():
        where = f"{path} holds no {FILENAME}" if Path(path).is_dir() else f"{path} does not exist"
        raise UserError(f"checkpoint not found: {where}")
    try:
        ckpt = torch.load(file, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - truncated zip, bad pickle, foreign objects...
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        reason = reason.split(". ")[0]  # torch's first sentence says what failed
        raise UserError(f"{file} is not a readable checkpoint (truncated or corrupted?): "
                        f"{reason[:160]}; restore it, or train again into another --out"
                        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise UserError(f"{file} is not an hrl-mujoco checkpoint")
    if ckpt.get("version") != VERSION:
        raise UserError(f"{file} has checkpoint version {ckpt.get('version')!r}; this version "
                         f"reads {VERSION}")
    if ckpt.get("method") not in TRAINED_METHODS:
        raise UserError(f"{file} holds unknown method {ckpt.get('method')!r}")
    if method is not None and ckpt["method"] != method:
        raise UserError(f"{file} was trained with method {ckpt['method']}, not {method}")
    if obs_size is not None and ckpt.get("obs_size") != obs_size:
        raise UserError(f"{file} expects observations of size {ckpt.get('obs_size')}, the "
                         f"environment gives {obs_size}")
    return ckpt


def export_policy(checkpoint: str | os.PathLike, policy: str | os.PathLike) -> None:
    """The greedy policy's part of a training checkpoint (online weights and the metadata to
    rebuild it; no replay, optimiser or RNG state), saved as its own small checkpoint file."""
    ckpt = load_checkpoint(checkpoint)
    kept = {k: ckpt[k] for k in ("format", "version", "method", "obs_size", "history",
                                 "obs_scale", "network", "env_overrides", "noise_std",
                                 "scenario", "args", "episode") + tuple(
                                     k for k in ("scenario_files",) if k in ckpt)}
    kept["agent"] = {"levels": {name: {"online": level["online"]}
                                for name, level in ckpt["agent"]["levels"].items()}}
    save_checkpoint(policy, kept)
