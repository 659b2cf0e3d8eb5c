"""The progress bar: drawn on a terminal only, ends its line when done; fit_batch reports finished fits."""

import io
import itertools

import jaxprop as jp
from jaxprop.analysis import text_progress


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_bar_on_a_terminal_and_silence_elsewhere():
    assert text_progress(io.StringIO()) is None  # a pipe or a log: no bar at all
    out = _Terminal()
    show = text_progress(out, width=10, unit="fits")
    assert show is not None
    show(0, 4)
    show(4, 4)
    text = out.getvalue()
    assert text.endswith("[##########] 100.0 % of 4 fits\n") and text.startswith("\r[")


def test_fit_batch_reports_progress_per_stage():
    # Two sets: after the last stage both are finished (2 of 2); the counts never decrease.
    calls = []
    jp.fit_batch(
        [jp.resolve("b4-70-pd1.0"), jp.resolve("b4-70-pd1.4")], progress=lambda done, total: calls.append((done, total))
    )
    assert calls and calls[-1] == (2, 2)
    assert all(a[0] <= b[0] for a, b in itertools.pairwise(calls))
