"""A progress bar for long runs (grids, batch fits, benchmarks), shown only on a terminal."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import IO

__all__ = ["text_progress"]


def text_progress(
    stream: IO[str] | None = None, width: int = 30, unit: str = "points"
) -> Callable[[int, int], None] | None:
    """A progress callback `show(done, total)` drawing a bar on `stream` (default stderr), or None when the stream
    is not a terminal (no output in pipes, logs and tests). It redraws at most ten times a second and ends its line
    when done; `unit` names what is counted."""
    out: IO[str] = sys.stderr if stream is None else stream
    if not (hasattr(out, "isatty") and out.isatty()):
        return None
    last = [0.0]

    def show(done: int, total: int) -> None:
        now = time.monotonic()
        if done < total and now - last[0] < 0.1:
            return
        last[0] = now
        frac = done / total if total else 1.0
        bar = "#" * round(frac * width)
        out.write(f"\r[{bar:<{width}}] {100 * frac:5.1f} % of {total:,} {unit}")
        if done >= total:
            out.write("\n")
        out.flush()

    return show
