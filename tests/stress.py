"""The tests that use processes, signals, sockets or timing (marker
``concurrency``), run many times in a row with a CPU hog on every core
beside them: a flaky one shows here, not in CI. ``make test-stress``
(``STRESS_RUNS``, default 20); extra arguments go to pytest, e.g.
``python tests/stress.py --runs 5 -- tests/test_interrupt.py``.

It stops at the first failing round and says which; the hogs are stopped
however it ends.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import subprocess
import sys
import time


def _hog() -> None:  # pragma: no cover - runs in the hog processes
    while True:
        pass


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="tests/stress.py", description=__doc__)
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--hogs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("pytest_args", nargs="*", help="after --: pytest's")
    args = parser.parse_args(argv)
    command = [sys.executable, "-m", "pytest", "-q", "-x", "-m", "concurrency"]
    command += args.pytest_args
    hogs = [multiprocessing.Process(target=_hog, daemon=True) for _ in range(args.hogs)]
    for hog in hogs:
        hog.start()
    start = time.perf_counter()
    try:
        for run in range(1, args.runs + 1):
            done = subprocess.run(command, capture_output=True, text=True)
            tail = (done.stdout.strip().splitlines() or [""])[-1]
            print(f"round {run} of {args.runs}: {tail}", flush=True)
            if done.returncode != 0:
                print(done.stdout[-4000:], done.stderr[-4000:], sep="\n")
                print(f"stress: round {run} failed ({run - 1} passed before it)")
                return 1
    finally:
        for hog in hogs:
            hog.terminate()
        for hog in hogs:
            hog.join()
    print(
        f"stress: {args.runs} of {args.runs} rounds passed beside {args.hogs} CPU "
        f"hog(s), {time.perf_counter() - start:.0f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
