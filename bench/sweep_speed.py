"""Wall time of the default sweep (the paper's figures 3 and 4: sliding and adaptive against
passive, 13 powers from 1e-4 to 1, 3 seeds, 10 s each, paper preset) on a local Dask cluster of
one worker per core, against the same sweep on one worker: whole processes, as a user runs them,
so start-up, the cluster's start and stop and the figures count. The numbers of both are the same.

Each is timed --repeat times, alternating, and the best is kept (as timeit does): a noisy machine
only ever adds time, and the two sweeps are compared under the same conditions."""

import argparse
import filecmp
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed_sweep(out, *where):
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "suspension_sil", "sweep", "--out", str(out), "--force", *where], check=True,
                   stdout=subprocess.DEVNULL)  # its progress bar shows; its table is the same each time
    return time.perf_counter() - start


def main():
    parser = argparse.ArgumentParser(description="wall time of the default sweep on every core and on one worker")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each sweep; the best counts (default 3)")
    args = parser.parse_args()
    one, every = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            one.append(timed_sweep(Path(tmp) / "one", "--workers", "1"))
            every.append(timed_sweep(Path(tmp) / "every", "--workers"))
        if not filecmp.cmp(Path(tmp) / "one" / "sweep.csv", Path(tmp) / "every" / "sweep.csv", shallow=False):
            sys.exit("the sweeps on 1 worker and on every core differ")
    print("every run [s]: 1 worker " + " ".join(f"{t:.1f}" for t in one)
          + " | one per core " + " ".join(f"{t:.1f}" for t in every))
    print(f"sweep wall time: {min(every):.1f} s (1 worker: {min(one):.1f} s, ratio {min(one) / min(every):.2f})")


if __name__ == "__main__":
    main()
