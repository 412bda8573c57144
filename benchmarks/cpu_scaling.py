"""How much work two processes get done on this machine against one: a pure-Python loop
(no library, no memory traffic) timed alone, then as two processes at once, in rounds.
The vector env's speed-up over one env cannot exceed what this prints.

    python benchmarks/cpu_scaling.py [--rounds 3] [--additions 30000000]
"""

import argparse
import multiprocessing as mp
import os
import time


def spin(additions: int) -> float:
    """Wall seconds for ``additions`` integer additions in a Python loop."""
    start, x = time.perf_counter(), 0
    for i in range(additions):
        x += i
    return time.perf_counter() - start


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--additions", type=int, default=30_000_000)
    a = p.parse_args()
    ctx = mp.get_context("fork")
    print(f"{os.cpu_count()} cores, 1-minute load {os.getloadavg()[0]:.1f}")
    for r in range(a.rounds):
        alone = spin(a.additions)
        with ctx.Pool(2) as pool:
            pair = pool.map(spin, [a.additions, a.additions])
        scaling = 2 * alone / (sum(pair) / 2)
        print(f"round {r}: alone {alone:.2f} s, two at once {pair[0]:.2f} / {pair[1]:.2f} s: "
              f"two processes do {scaling:.2f}x the work of one")


if __name__ == "__main__":
    main()
