"""Benchmark: what memory a process has not used before costs on this machine.

On a virtual machine whose host takes back the guest's free memory (a balloon, free page
reporting), the first write to every page a process gets is slow: the host maps it in again.
A long-lived process that keeps its heap (a notebook, this benchmark's serial loop) does not
pay that; a fresh worker process does, on everything it touches. This runs, in fresh
interpreters, one write of ``--mb`` MiB and a second one at once (the pages just freed are
still mapped), then the first write again after ``--sleep`` seconds of rest.

On the 2-core VM of docs/batch.md the first write of 400 MiB took 0.40-0.59 s and the second
0.05-0.07 s, so fresh memory cost about 10 times reused memory there; on a machine where
both are about equal, a batch worker's per-job time equals the serial loop's.

    python -m benchmarks.fresh_memory            # 400 MiB, 5 s of rest
    python -m benchmarks.fresh_memory --mb 100 --sleep 0
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

CHILD = """
import time, numpy as np
n = {n}
t = time.perf_counter(); a = np.ones(n); first = time.perf_counter() - t
del a
t = time.perf_counter(); a = np.ones(n); second = time.perf_counter() - t
print(first, second)
"""


def _child(mib: int) -> tuple[float, float]:
    code = CHILD.format(n=mib * (1 << 20) // 8)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    first, second = map(float, out.stdout.split())
    return first, second


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--mb", type=int, default=400, help="MiB written by each process")
    ap.add_argument("--sleep", type=float, default=5.0, help="seconds of rest before the last")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    print(f"| run | first write of {a.mb} MiB s | second write s | first / second |")
    print("|---|---:|---:|---:|")
    for k in range(a.repeats):
        time.sleep(a.sleep)  # the memory freed by the previous process rests
        first, second = _child(a.mb)
        print(f"| after {a.sleep:g} s of rest ({k + 1}) | {first:.3f} | {second:.3f} |"
              f" {first / second:.1f} |")  # fmt: skip
    first, second = _child(a.mb)
    print(f"| straight after another | {first:.3f} | {second:.3f} | {first / second:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
