"""Interrupts of a command: SIGINT (Ctrl-C) and SIGTERM at any moment exit 130 / 143 with one line on stderr,
and no output is written or replaced after them.

Raising KeyboardInterrupt from a signal handler is not safe under JAX: the handler runs in whatever Python code the
main thread executes, JAX's garbage-collection callback included (where the exception is printed as "Exception
ignored in _xla_gc_callback" and swallowed: the command then finishes and writes its output), and the interpreter's
teardown with XLA threads still running can segfault. So the Python handler only records the signal; the C-level
handler also writes it to a wakeup pipe, which a watcher thread reads (it runs while the main thread is in XLA
compilation or a solve, which release the GIL). The watcher takes `COMMIT_LOCK` (so that no temporary is renamed into
place after the signal, jaxprop._core), removes the pending temporaries, prints the line and ends the process with
`os._exit`, skipping the interpreter's teardown.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import sys
import threading
from collections.abc import Iterator

__all__ = ["EXIT_CODES", "exit_interrupted", "interrupts"]

#: Exit status by signal: 128 + the signal's number.
EXIT_CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
_ONCE = threading.Lock()
_STOP = b"\0"  # written to the pipe to stop the watcher when the command ends


def exit_interrupted(command: str, signum: int = signal.SIGINT) -> None:
    """End the process now: remove pending temporaries, print `jaxprop COMMAND: interrupted` and `os._exit` with
    128 + signum. Safe to call from several threads: the first caller exits, the others wait for it."""
    _ONCE.acquire()  # never released: the process ends here
    # jaxprop's writers, if loaded (importing them now would load JAX: before they are loaded nothing is pending).
    writers = sys.modules.get("jaxprop._core._io")
    try:
        if writers is not None:
            writers.COMMIT_LOCK.acquire()  # waits for a rename in progress; none starts afterwards
            writers.remove_temporaries()
    finally:
        name = "interrupted" if signum == signal.SIGINT else f"terminated ({signal.Signals(signum).name})"
        with contextlib.suppress(Exception):
            sys.stdout.flush()
        with contextlib.suppress(Exception):
            os.write(2, f"jaxprop {command}: {name}\n".encode())
        os._exit(EXIT_CODES.get(signal.Signals(signum), 128 + int(signum)))


@contextlib.contextmanager
def interrupts(command: str) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM end the process as `exit_interrupted` does. Outside the main thread (no
    signal handlers can be set there) the block runs unchanged. The previous handlers are restored afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    read_fd, write_fd = os.pipe()
    os.set_blocking(read_fd, False)
    os.set_blocking(write_fd, False)
    previous = {s: signal.getsignal(s) for s in EXIT_CODES}
    old_fd = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)

    def watch() -> None:
        while True:
            select.select([read_fd], [], [])
            try:
                data = os.read(read_fd, 64)
            except BlockingIOError:
                continue
            for byte in data:
                if byte in EXIT_CODES:
                    exit_interrupted(command, byte)
            if _STOP in data:
                return

    def record(signum, frame) -> None:  # the Python-level handler: nothing may raise here (see the module doc)
        return None

    watcher = threading.Thread(target=watch, name="jaxprop-interrupts", daemon=True)
    watcher.start()
    for s in EXIT_CODES:
        signal.signal(s, record)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        signal.set_wakeup_fd(old_fd)
        os.write(write_fd, _STOP)
        watcher.join(timeout=5.0)
        os.close(read_fd)
        os.close(write_fd)
