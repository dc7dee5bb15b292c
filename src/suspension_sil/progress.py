"""A progress bar on stderr for long work (sweeps), redrawn at most five times a second."""

import sys
import time


class Progress:
    """`Progress(total, label)`; call `advance(n)`; `close()` prints the elapsed time."""

    def __init__(self, total, label, stream=None, width=30):
        self.total = max(1, int(total))
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.done = 0
        self.start = time.perf_counter()
        self._last = -1.0
        self._draw(force=True)

    def advance(self, n=1):
        self.done = min(self.total, self.done + n)
        self._draw()

    def _draw(self, force=False):
        now = time.perf_counter()
        if not force and now - self._last < 0.2 and self.done < self.total:
            return
        self._last = now
        frac = self.done / self.total
        bar = "#" * int(round(frac * self.width))
        elapsed = now - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        self.stream.write(f"\r{self.label} [{bar:<{self.width}}] {100 * frac:5.1f}% "
                          f"{elapsed:6.1f} s elapsed, {eta:6.1f} s left")
        self.stream.flush()

    def close(self):
        self.done = self.total
        self._draw(force=True)
        self.stream.write("\n")
        self.stream.flush()
