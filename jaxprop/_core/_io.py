"""Writing result files safely, and strict JSON.

Every file jaxprop writes goes through `atomic_write`: a command that writes results never leaves a half-written
file, never follows a symlink planted at a predictable name, and never writes anywhere but the path it was given.

* The temporary file is created by `tempfile.mkstemp` in the target's folder: `O_CREAT | O_EXCL` with an
  unpredictable name, so that a symlink (or any file) planted there makes the creation fail instead of being
  followed.
* It is flushed and fsynced, then committed. Where replacing is allowed (the library's default; a command's
  `--force`), it is renamed over the target (`os.replace` replaces a symlink at the target itself, it does not write
  through it). Where it is not (`exclusive_outputs()`: every command without `--force`), it is hard-linked to the
  target's name, which fails if anything (a file, a symlink) holds that name by then: of two writers of one new
  file exactly one wins, and the other says so (`OutputExistsError`) instead of reporting a success.
* Its permissions are those of the file it replaces, or of a newly created file under the process's umask (mkstemp
  would give 0600).
* A target that is an existing directory is refused with a clear message instead of being replaced.
* Every temporary (file or folder) is registered while it exists (`pending_temporaries`), and created and renamed
  into place under `COMMIT_LOCK`: a handler that takes the lock and never gives it back (the CLI's interrupt handler,
  jaxprop.cli) can remove them all and exit, and no output appears or is replaced after it.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import IO, Any

__all__ = [
    "COMMIT_LOCK",
    "OutputExistsError",
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "discard_folder",
    "dumps_strict",
    "exclusive_outputs",
    "pending_temporaries",
    "read_json",
    "remove_temporaries",
    "run_child",
    "strict_json_value",
    "temporary_folder",
]

#: Held while a temporary is created and registered, and while one is renamed into place.
COMMIT_LOCK = threading.Lock()
_PENDING: set[Path] = set()
_CHILDREN: set[subprocess.Popen[str]] = set()
#: Whether a commit may replace an existing file (see `exclusive_outputs`).
_MAY_REPLACE: ContextVar[bool] = ContextVar("jaxprop_may_replace", default=True)


class OutputExistsError(FileExistsError):
    """An output's name was taken (by another writer, or before the command began) and replacing is not allowed."""


@contextmanager
def exclusive_outputs(force: bool = False) -> Iterator[None]:
    """Inside the block every write commits exclusively (a taken name is an `OutputExistsError`, never replaced),
    unless `force`: the one rule of the command line's `--force`, applied where the file is committed."""
    token = _MAY_REPLACE.set(bool(force))
    try:
        yield
    finally:
        _MAY_REPLACE.reset(token)


def _commit(tmp: str, path: Path, replace: bool | None) -> None:
    if _MAY_REPLACE.get() if replace is None else replace:
        os.replace(tmp, path)
        return
    try:
        os.link(tmp, path)  # atomic and exclusive: fails if the name is taken, a symlink included
    except FileExistsError:
        message = f"{path}: exists (written meanwhile, or there before); give --force to replace it"
        raise OutputExistsError(message) from None
    os.unlink(tmp)


def pending_temporaries() -> tuple[Path, ...]:
    """The temporary files and folders of writes in progress (to be removed if the process stops now)."""
    return tuple(_PENDING)


def run_child(cmd: list[str]) -> subprocess.CompletedProcess[str]:
    """Run `cmd` (a compiler, say) to completion with its output captured, registered while it runs: an interrupt
    of the command (`remove_temporaries`) or an error here ends it too, so that no child outlives jaxprop."""
    with COMMIT_LOCK:
        child = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _CHILDREN.add(child)
    try:
        out, err = child.communicate()
    except BaseException:
        child.kill()
        child.wait()
        raise
    finally:
        _CHILDREN.discard(child)
    return subprocess.CompletedProcess(cmd, child.returncode, out, err)


def remove_temporaries() -> None:
    """End every registered child process and remove every pending temporary (call it holding `COMMIT_LOCK`, so that
    none is created or renamed meanwhile)."""
    for child in tuple(_CHILDREN):
        with contextlib.suppress(OSError):
            child.kill()
            child.wait(timeout=5.0)
    for path in tuple(_PENDING):
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
        _PENDING.discard(path)


def temporary_folder(path: Path) -> Path:
    """A fresh hidden folder beside `path` for the parts of a file being assembled (registered as pending; remove it
    with `discard_folder`)."""
    with COMMIT_LOCK:
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".parts", dir=path.parent))
        _PENDING.add(tmp)
    return tmp


def discard_folder(tmp: Path) -> None:
    """Remove a folder of `temporary_folder` and forget it."""
    shutil.rmtree(tmp, ignore_errors=True)
    _PENDING.discard(tmp)


def _umask() -> int:
    # os.umask can only be read by setting it; set it straight back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], object], *, replace: bool | None = None) -> Path:
    """Call `write(f)` on a fresh temporary binary file beside `path`, then commit it as `path`.

    An error or an interrupt before the commit leaves `path` as it was (absent or the old file) and removes the
    temporary. Missing parent folders are created. Returns `path`. `replace`: whether an existing file may be
    replaced; None (every output) follows `exclusive_outputs`, True is for the library's own caches, which a later
    run rewrites whatever the command's --force.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a directory; give a file name")
    if path.name in ("", ".", ".."):
        raise ValueError(f"{path}: not a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    with COMMIT_LOCK:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        _PENDING.add(Path(tmp))
    try:
        try:  # a replaced file keeps its permissions (a 0600 result stays private, a 0444 one read-only)
            mode = path.stat().st_mode & 0o7777
        except OSError:
            mode = 0o666 & ~_umask()
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        with COMMIT_LOCK:
            _commit(tmp, path, replace)
            _PENDING.discard(Path(tmp))
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        _PENDING.discard(Path(tmp))
        raise
    return path


def atomic_write_bytes(path: str | Path, data: bytes, *, replace: bool | None = None) -> Path:
    """Write `data` to `path` atomically (see `atomic_write`)."""
    return atomic_write(path, lambda f: f.write(data), replace=replace)


def atomic_write_text(path: str | Path, text: str, *, replace: bool | None = None) -> Path:
    """`atomic_write_bytes` for text (UTF-8)."""
    return atomic_write_bytes(path, text.encode("utf-8"), replace=replace)


def strict_json_value(value: Any) -> Any:
    """`value` with every non-finite float replaced by None (JSON's null), recursively through dicts, lists and
    tuples: NaN and inf are not JSON, and most parsers reject them."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json_value(v) for v in value]
    return value


def dumps_strict(doc: Any, indent: int | None = 2) -> str:
    """JSON text of `doc` with non-finite floats as null (never the bare NaN of Python's json), newline-terminated."""
    return json.dumps(strict_json_value(doc), indent=indent, allow_nan=False) + "\n"


def read_json(path: str | Path, max_bytes: int, what: str) -> Any:
    """Strict JSON from a regular file of at most `max_bytes`: NaN/Infinity tokens, a key repeated in one object
    (`"success": false, "success": true`), invalid UTF-8, deep nesting and oversized or special files (a FIFO,
    /dev/zero) are refused with a ValueError naming the file and `what` was expected."""
    path = Path(path)
    try:
        if not path.is_file():
            raise ValueError(f"{path}: no such file" if not path.exists() else f"{path}: not a regular file")
        with path.open("rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as error:
        raise ValueError(f"{path}: cannot read ({error.strerror})") from None
    if len(raw) > max_bytes:
        raise ValueError(f"{path}: larger than {max_bytes // 2**20} MiB, not {what}")

    def reject(token):
        raise ValueError(f"{path}: not strict JSON ({token} is not a JSON number; write null)")

    def unique(pairs):
        doc = {}
        for key, value in pairs:
            if key in doc:
                raise ValueError(f"{path}: not {what} (the key {key[:40]!r} appears twice in one object)")
            doc[key] = value
        return doc

    try:
        return json.loads(raw.decode("utf-8"), parse_constant=reject, object_pairs_hook=unique)
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not {what} (invalid JSON: {error})") from None
    except RecursionError:
        raise ValueError(f"{path}: not {what} (JSON nested too deeply)") from None
