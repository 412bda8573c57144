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
import sys
import tempfile
from pathlib import Path
from typing import Any

import torch

FORMAT = "hrl-mujoco-checkpoint"
VERSION = 1
FILENAME = "checkpoint.pt"


def user_error(message: str) -> Exception:
    """hrl_mujoco.cli.UserError(message): the one-line, exit-code-2 error of the command line."""
    # Under ``python -m hrl_mujoco.cli`` the running module is __main__, and importing
    # hrl_mujoco.cli would make a second copy whose UserError the running main() does not catch.
    main = sys.modules.get("__main__")
    if getattr(getattr(main, "__spec__", None), "name", None) == "hrl_mujoco.cli":
        return main.UserError(message)  # type: ignore[union-attr]
    # Imported here, not at the top: hrl_mujoco.cli imports hrl_mujoco.training, which uses this.
    from hrl_mujoco.cli import UserError

    return UserError(message)


def checkpoint_file(path: str | os.PathLike) -> Path:
    """A run folder or a checkpoint file -> the checkpoint file."""
    path = Path(path)
    return path / FILENAME if path.is_dir() else path


def save_checkpoint(path: str | os.PathLike, payload: dict[str, Any]) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes it private; give it a normal file's mode
        with os.fdopen(fd, "wb") as f:
            torch.save(payload, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_checkpoint(path: str | os.PathLike, method: str | None = None,
                    obs_size: int | None = None) -> dict[str, Any]:
    """Read and check a checkpoint; ``method``/``obs_size``: what the caller needs it to be."""
    from hrl_mujoco.agent.methods import METHODS

    file = checkpoint_file(path)
    if not file.exists():
        where = f"{path} holds no {FILENAME}" if Path(path).is_dir() else f"{path} does not exist"
        raise user_error(f"checkpoint not found: {where}")
    try:
        ckpt = torch.load(file, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - truncated zip, bad pickle, foreign objects...
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise user_error(f"{file} is not a readable checkpoint (truncated or corrupted?): "
                         f"{reason[:160]}") from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise user_error(f"{file} is not an hrl-mujoco checkpoint")
    if ckpt.get("version") != VERSION:
        raise user_error(f"{file} has checkpoint version {ckpt.get('version')!r}; this version "
                         f"reads {VERSION}")
    if ckpt.get("method") not in METHODS:
        raise user_error(f"{file} holds unknown method {ckpt.get('method')!r}")
    if method is not None and ckpt["method"] != method:
        raise user_error(f"{file} was trained with method {ckpt['method']}, not {method}")
    if obs_size is not None and ckpt.get("obs_size") != obs_size:
        raise user_error(f"{file} expects observations of size {ckpt.get('obs_size')}, the "
                         f"environment gives {obs_size}")
    return ckpt
