"""What a training run says while it runs, on stderr: on a terminal, a labelled progress bar
(``mrta train: 37%|███ | 370/1000 [02:10<03:41, 2.8 episode/s, eval=312.4]``); elsewhere (a
log file, CI, ``nohup``) no ``\\r`` frames but a heartbeat line every ``every_s`` seconds, as
``mrta bench`` prints (:mod:`mrta_opt.bench.progress`):
``mrta train: 370/1000 episodes, 2 min elapsed, ~4 min left (eval 312.4)``."""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, TextIO

#: Seconds between heartbeat lines off a terminal.
EVERY_S = 60.0


def duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


class Progress:
    """``update(count, **metrics)`` after each training step; ``close()`` at the end. Silent
    when ``enabled`` is false. ``unit`` is singular (``episode``, ``step``)."""

    def __init__(
        self,
        total: int,
        initial: int = 0,
        *,
        unit: str = "episode",
        label: str = "mrta train",
        enabled: bool = True,
        stream: TextIO | None = None,
        every_s: float = EVERY_S,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.total, self.done, self.initial = total, initial, initial
        self.unit, self.label, self.every_s, self.clock = unit, label, every_s, clock
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled and total > initial
        self.metrics: dict[str, Any] = {}
        self.start = self.last = clock()
        self.bar = None
        if self.enabled and _is_terminal(self.stream):
            from tqdm import tqdm

            self.bar = tqdm(
                total=total,
                initial=initial,
                unit=unit,
                desc=label,
                file=self.stream,
                mininterval=1.0,
                dynamic_ncols=True,
            )

    def update(self, count: int = 1, **metrics: Any) -> None:
        self.done += count
        self.metrics.update({k: v for k, v in metrics.items() if v is not None})
        if not self.enabled:
            return
        if self.bar is not None:
            if self.metrics:
                self.bar.set_postfix({k: _fmt(v) for k, v in self.metrics.items()}, refresh=False)
            self.bar.update(count)
            return
        now = self.clock()
        if now - self.last < self.every_s or self.done >= self.total:
            return
        self.last = now
        print(self.line(now), file=self.stream, flush=True)

    def line(self, now: float | None = None) -> str:
        elapsed = (self.clock() if now is None else now) - self.start
        ran = self.done - self.initial
        left = f", ~{duration(elapsed / ran * (self.total - self.done))} left" if ran > 0 else ""
        extra = ", ".join(f"{k} {_fmt(v)}" for k, v in self.metrics.items())
        return f"{self.label}: {self.done}/{self.total} {self.unit}s, {duration(elapsed)} elapsed{left}" + (
            f" ({extra})" if extra else ""
        )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _is_terminal(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
