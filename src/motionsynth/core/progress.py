"""Progress that shows in a terminal and in a log: a tqdm bar when the stream is a terminal,
otherwise a plain line about every 5 % with the time elapsed and an estimate of what remains."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator

from tqdm import tqdm


class PlainProgress:
    """A line about every 5 % of a count or a time budget, whichever comes first, with the
    elapsed time and an estimate of what remains."""

    def __init__(self, label: str, total: int, seconds: float = 0.0, stream=None, unit: str = "iteration") -> None:
        self.label, self.total, self.seconds, self.stream, self.unit = label, max(total, 1), seconds, stream, unit
        self.shown = -1

    def update(self, step: int, elapsed: float, last: bool = False) -> None:
        fraction = max(step / self.total, elapsed / self.seconds if self.seconds else 0.0)
        tick = int(min(fraction, 1.0) * 20)
        if tick <= self.shown and not last:
            return
        self.shown = tick
        remaining = elapsed * (1 - fraction) / fraction if 0 < fraction < 1 and not last else 0.0
        print(f"{self.label}: {min(fraction, 1.0):4.0%} ({self.unit} {step}), {elapsed:.0f} s elapsed, "
              f"about {remaining:.0f} s to go", file=self.stream, flush=True)  # fmt: skip


class Bar:
    """``update(n)`` and ``close()``, shown as a tqdm bar on a terminal and as plain lines in a
    log or a pipe (on stderr, as tqdm); nothing when ``enabled`` is false. Plain lines start
    once ``min_seconds`` have passed, so quick steps (and one-line errors) stay quiet."""

    def __init__(
        self, total: int, desc: str, unit: str, enabled: bool = True, stream=None, min_seconds: float = 2.0
    ) -> None:
        self.min_seconds = min_seconds
        stream = stream or sys.stderr
        terminal = enabled and hasattr(stream, "isatty") and stream.isatty()
        self.bar = tqdm(total=total, desc=desc, unit=unit, leave=False, file=stream) if terminal else None
        self.plain = PlainProgress(desc, total, stream=stream, unit=unit) if enabled and not terminal else None
        self.count, self.started = 0, time.perf_counter()

    def update(self, n: int = 1) -> None:
        self.count += n
        if self.bar is not None:
            self.bar.update(n)
        elif self.plain is not None:
            elapsed = time.perf_counter() - self.started
            if elapsed >= self.min_seconds:
                self.plain.update(self.count, elapsed, self.count >= self.plain.total)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def track(items: Iterable, desc: str, unit: str, enabled: bool = True, total: int | None = None) -> Iterator:
    """``items`` with a :class:`Bar` counting them."""
    items = list(items) if total is None and not hasattr(items, "__len__") else items
    bar = Bar(total if total is not None else len(items), desc, unit, enabled)
    try:
        for item in items:
            yield item
            bar.update()
    finally:
        bar.close()
