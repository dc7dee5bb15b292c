"""Wall time of the default sweep (the paper's figures 3 and 4): sliding and adaptive against
passive, 13 powers from 1e-4 to 1, 3 seeds, 10 s each, on the paper preset."""

import subprocess
import sys
import tempfile
import time


def main():
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "suspension_sil", "sweep", "--out", out], check=True)
        wall = time.perf_counter() - start
    print(f"sweep wall time: {wall:.1f} s")


if __name__ == "__main__":
    main()
