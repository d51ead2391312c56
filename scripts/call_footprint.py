"""What a compiled call costs warm, cold and after a sleep: many small kernels against one.

Usage::

    .venv/bin/python scripts/call_footprint.py [--kernels 30] [--repeats 300]

Builds ``--kernels`` distinct small numba kernels (each a 50-element loop and a 3-vector result,
as the step's kernels are) and one kernel that runs all their loops, and times, per variant, the
median of ``--repeats`` calls:

- ``warm``: back to back;
- ``cold``: after the caches were evicted (a 64 MB array read, as ``loadshare bench``'s
  ``control_step_cold_*``);
- ``sleep``: after a 9 ms sleep (``control_step_paced_*``).

The arithmetic is the same in both variants; what differs is the number of calls from Python
(dispatch, argument checks, a boxed result each) and the code they touch. A measuring aid for
issue 16 (README, "Benchmarks, session 12"), not a benchmark.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


def _source(n: int) -> str:
    """``k0 … k{n-1}``, ``fused`` (all their loops in one kernel) and ``sequence`` (calls them)."""
    lines = ["import numba", "import numpy as np", ""]
    for i in range(n):
        lines += [
            "@numba.njit(cache=False)",
            f"def k{i}(a, x, y):",
            "    s = 0.0",
            "    for j in range(a.shape[0]):",
            f"        s += a[j] * {i + 1}.0 + x * y - {i}.5",
            "    out = np.empty(3)",
            f"    out[0] = s; out[1] = x + {i}; out[2] = y * {i}",
            "    return out",
            "",
        ]
    lines += ["@numba.njit(cache=False)", "def fused(a, x, y):", "    total = 0.0"]
    for i in range(n):
        lines += [
            "    s = 0.0",
            "    for j in range(a.shape[0]):",
            f"        s += a[j] * {i + 1}.0 + x * y - {i}.5",
            f"    total += s + (x + {i}) + y * {i}",
        ]
    lines += ["    return total", "", "def sequence(a, x, y):", "    total = 0.0"]
    for i in range(n):
        lines += [f"    o = k{i}(a, x, y)", "    total += o[0] + o[1] + o[2]"]
    lines += ["    return total", ""]
    return "\n".join(lines)


def _kernels(n: int) -> dict[str, Any]:
    """Compile the generated module (numba needs the source in a file to compile it)."""
    with tempfile.TemporaryDirectory(prefix="call-footprint-") as tmp:
        path = Path(tmp) / "call_footprint_kernels.py"
        path.write_text(_source(n))
        namespace: dict[str, Any] = {"__name__": "call_footprint_kernels"}
        exec(compile(path.read_text(), str(path), "exec"), namespace)
        a = np.ones(50)
        namespace["sequence"](a, 1.0, 2.0)  # compile every kernel now
        namespace["fused"](a, 1.0, 2.0)
        return namespace


def _median_us(fn: Callable[[], object], before: Callable[[], object] | None, repeats: int) -> float:
    samples = []
    for _ in range(repeats):
        if before is not None:
            before()
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return float(np.median(samples)) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kernels", type=int, default=30)
    parser.add_argument("--repeats", type=int, default=300)
    args = parser.parse_args()
    k = _kernels(args.kernels)
    a = np.ones(50)
    buffer = np.ones(64 * 1024 * 1024 // 8)
    modes: dict[str, Callable[[], object] | None] = {
        "warm": None,
        "cold": lambda: float(buffer.sum()),
        "sleep": lambda: time.sleep(0.009),
    }
    print(f"{'':>22s}" + "".join(f"{m:>12s}" for m in modes))
    for label, name in ((f"{args.kernels} calls", "sequence"), ("1 fused call", "fused")):
        kernel = k[name]

        def call(kernel: Any = kernel) -> object:
            return kernel(a, 1.0, 2.0)

        row = [_median_us(call, before, args.repeats) for before in modes.values()]
        print(f"{label:>22s}" + "".join(f"{v:10.1f} µs" for v in row))


if __name__ == "__main__":
    main()
