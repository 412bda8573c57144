"""Running many independent units of work (grid cells, sweep points) in parallel, resumably.

Each unit is ``fn(*args)``, which keeps its own result on disk (its ``done`` file) and returns
it; a unit whose file exists is not run again, only read. Units run on a local process pool (one
core each, spawned: torch and MuJoCo state are not fork-safe) or as Ray tasks (a local Ray
runtime, or a cluster with ``address``). Both call the same function, so they give the same
numbers for the same seeds.
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class Unit:
    name: str  # shown in the progress bar
    args: tuple  # fn(*args)
    done: Path  # the unit's kept result; when it exists the unit is finished


def run_units(units: Sequence[Unit], fn: Callable[..., Any], runner: str = "local",
              workers: int = 1, address: str | None = None, progress: bool = True,
              desc: str = "table") -> list[Any]:
    """``fn(*unit.args)`` for every unit; results in unit order. Finished units are read in this
    process (``fn`` only reads their kept file)."""
    results: dict[int, Any] = {i: fn(*u.args) for i, u in enumerate(units) if u.done.exists()}
    todo = [i for i in range(len(units)) if i not in results]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(units), initial=len(results), desc=desc, unit="cell",
                   dynamic_ncols=True)

    def finished(i: int, value: Any, left: int) -> None:
        results[i] = value
        if bar is not None:
            bar.update(1)
            bar.set_postfix(running=min(workers, left), left=left, last=units[i].name)

    if runner == "ray":
        _run_ray(units, todo, fn, workers, address, finished)
    else:
        import multiprocessing

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=max(1, workers), mp_context=ctx,
                                 initializer=_exit_with_parent, initargs=(os.getpid(),)) as pool:
            pending = {pool.submit(fn, *units[i].args): i for i in todo}
            while pending:
                ready, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in ready:
                    i = pending.pop(future)
                    finished(i, future.result(), len(pending))
    if bar is not None:
        bar.close()
    return [results[i] for i in range(len(units))]


def _exit_with_parent(parent: int) -> None:
    """In a pool worker: exit when the process that started it is gone. A pool's workers
    outlive a parent killed by a signal (measured: a killed ``table``'s worker trained on for
    minutes beside the restarted command); the units keep their files atomically, so stopping
    mid-unit loses only the work since the unit's last checkpoint."""
    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="exit-with-parent").start()


def _run_ray(units, todo, fn, workers, address, finished) -> None:
    try:
        import ray
    except ImportError:
        raise RuntimeError("the Ray runner needs ray: pip install 'ray>=2.9'") from None
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(fn)
        pending = {remote.remote(*units[i].args): i for i in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                i = pending.pop(ref)
                finished(i, ray.get(ref), len(pending))
    finally:
        if started_here:
            ray.shutdown()
