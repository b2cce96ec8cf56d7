"""The default progress display of ``beaver_mc.run``: one line rewritten in place
(``\\r``), which terminals and notebook output areas both render as a bar."""

from __future__ import annotations

import sys
import time


class Bar:
    """Callable ``(done, total, failed)``: draws at most 5 times a second, and the last
    state when the run count is reached or :meth:`close` is called."""

    def __init__(self, stream=None, width: int = 30) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.start = time.monotonic()
        self.last = 0.0
        self.state = (0, 0, 0)
        self.drawn = False

    def __call__(self, done: int, total: int, failed: int = 0) -> None:
        changed = (done, total, failed) != self.state
        self.state = (done, total, failed)
        now = time.monotonic()
        if changed and (now - self.last >= 0.2 or (total and done >= total)):
            self.last = now
            self._draw()

    def _draw(self) -> None:
        done, total, failed = self.state
        frac = done / total if total else 1.0
        full = int(round(frac * self.width))
        rate = done / max(time.monotonic() - self.start, 1e-9)
        eta = (total - done) / rate if rate > 0 else float("inf")
        eta_text = f"{eta:.0f} s" if eta != float("inf") else "-"
        text = (
            f"\r[{'#' * full}{'.' * (self.width - full)}] {done}/{total} runs"
            f"  {rate:.1f} runs/s  ETA {eta_text}"
        )
        if failed:
            text += f"  {failed} not completed"
        self.stream.write(text)
        self.stream.flush()
        self.drawn = True

    def close(self) -> None:
        if self.drawn:
            self._draw()
            self.stream.write("\n")
            self.stream.flush()
