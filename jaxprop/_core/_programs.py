"""Compiled programs that outlive the process: `ExportedProgram`, a jitted function whose lowered form is kept on disk
with `jax.export`, so that a later process neither traces nor lowers it.

JAX's persistent compilation cache skips XLA compilation in a new process, but not the Python tracing and lowering
that come before it (for a fit, most of its start-up). An `ExportedProgram` looks its serialised program up by a key
of everything that changes it, loads it (its compilation then found in the persistent cache), and traces only on a
miss. Nothing here is on unless asked: `set_program_cache(folder)` (the CLI's `configure_jax` does it); the library
alone never writes to disk.

An entry is trusted only if it is whole and the program it holds is the one asked for: the file carries a SHA-256 of
its payload, and the deserialised program's input shapes, dtypes and platform must match the call. A corrupt,
truncated or stale entry is rebuilt (and rewritten atomically), never used.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jaxlib
import numpy as np

from ._io import atomic_write_bytes

__all__ = ["ExportedProgram", "program_cache", "program_key", "set_program_cache"]

#: The largest cache entry read back (a fit's programs are a few hundred kB of serialised StableHLO).
MAX_PROGRAM_BYTES = 64 * 2**20
_MAGIC = b"jaxprop-exported-program 1\n"
_state: dict[str, Any] = {"folder": None}
_source_digest: list[str] = []
_lock = threading.Lock()


def set_program_cache(folder: str | os.PathLike | None) -> None:
    """Keep exported programs in `folder` (created when first written), or nowhere (None, the default)."""
    _state["folder"] = None if folder is None else Path(folder)


def program_cache() -> Path | None:
    """The folder of exported programs, or None if they are not kept."""
    return _state["folder"]


def _library_digest() -> str:
    # The library's own code changes its programs without changing any version number: hash its sources (read once
    # per process, ~2 MB).
    if not _source_digest:
        root = Path(__file__).resolve().parent.parent
        h = hashlib.sha256()
        for path in sorted(root.rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
        _source_digest.append(h.hexdigest())
    return _source_digest[0]


def program_key(name: str, treedef: Any, leaves: list[Any]) -> str | None:
    """The cache key of program `name` called with these flattened arguments: jax and jaxlib versions, the library's
    sources, platform, float64 mode, the argument structure (static fields included) and every leaf's shape and
    dtype. None if the structure has no stable text (an object printed by its address), which is never cached."""
    structure = str(treedef)
    if " at 0x" in structure:
        return None
    doc = {
        "name": name,
        "jax": jax.__version__,
        "jaxlib": getattr(jaxlib, "__version__", ""),
        "library": _library_digest(),
        "platform": jax.default_backend(),
        "x64": bool(jax.config.read("jax_enable_x64")),
        "structure": structure,
        "leaves": [[list(np.shape(x)), str(x.dtype)] for x in leaves],
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _is_array_leaf(x: Any) -> bool:
    return isinstance(x, (jax.Array, np.ndarray, np.generic))


class ExportedProgram:
    """`fn` (a pure function of pytrees of arrays, returning a pytree of arrays) compiled once per argument structure,
    and, while `set_program_cache` names a folder and float64 is on, exported there and loaded by later processes.

    `fn` is called as `fn(*args)`. Without a cache folder, with float64 off, or for arguments that are not all arrays,
    it is plain `jax.jit` of the flattened function (the same numbers). `loads`, `builds` and `rejected` count what
    this process did (for tests and benchmarks).
    """

    def __init__(self, name: str, fn: Callable[..., Any]):
        self.name = name
        self.fn = fn
        self._jitted: dict[Any, Callable[..., Any]] = {}
        self._loaded: dict[str, Any] = {}
        self.loads = 0
        self.builds = 0
        self.rejected = 0

    def _flat(self, treedef) -> Callable[..., Any]:
        def flat(*xs):
            return self.fn(*jax.tree.unflatten(treedef, xs))

        flat.__name__ = flat.__qualname__ = "program_" + self.name.replace("-", "_")  # named in JAX's logs
        return flat

    def _plain(self, treedef, leaves):
        jitted = self._jitted.get(treedef)
        if jitted is None:
            jitted = jax.jit(self._flat(treedef))
            self._jitted[treedef] = jitted
        return jitted(*leaves)

    def __call__(self, *args: Any) -> Any:
        leaves, treedef = jax.tree.flatten(args)
        folder = program_cache()
        if folder is None or not jax.config.read("jax_enable_x64") or not all(map(_is_array_leaf, leaves)):
            return self._plain(treedef, leaves)
        key = program_key(self.name, treedef, leaves)
        if key is None:
            return self._plain(treedef, leaves)
        exported = self._loaded.get(key)
        if exported is None:
            specs = [jax.ShapeDtypeStruct(np.shape(x), x.dtype) for x in leaves]
            path = folder / f"{self.name}-{key[:32]}.jaxexport"
            exported = self._load(path, specs)
            if exported is None:
                exported = self._build(path, treedef, specs)
            exported = jax.jit(exported.call)  # one dispatch per call, traced once
            self._loaded[key] = exported
        return exported(*leaves)

    def _load(self, path: Path, specs: list[jax.ShapeDtypeStruct]):
        try:
            # Sized before it is read: an entry far larger than any program (a sparse 64 GB file, say) is rebuilt,
            # never read into memory.
            if path.stat().st_size > MAX_PROGRAM_BYTES:
                self.rejected += 1
                return None
            blob = path.read_bytes()
        except OSError:
            return None
        try:
            if not blob.startswith(_MAGIC):
                raise ValueError("not an exported program")
            digest, payload = blob[len(_MAGIC) : len(_MAGIC) + 64], blob[len(_MAGIC) + 64 :]
            if hashlib.sha256(payload).hexdigest().encode() != digest:
                raise ValueError("checksum mismatch (truncated or corrupt)")
            exported = jax.export.deserialize(bytearray(payload))
            avals = [(tuple(a.shape), str(a.dtype)) for a in exported.in_avals]
            if avals != [(tuple(s.shape), str(s.dtype)) for s in specs]:
                raise ValueError("its inputs are not this call's")
            if jax.default_backend() not in exported.platforms:
                raise ValueError(f"exported for {exported.platforms}")
        except Exception:  # any defect: rebuild, never trust
            self.rejected += 1
            return None
        self.loads += 1
        return exported

    def _build(self, path: Path, treedef, specs: list[jax.ShapeDtypeStruct]):
        exported = jax.export.export(jax.jit(self._flat(treedef)))(*specs)
        self.builds += 1
        payload = bytes(exported.serialize())
        try:
            with _lock:
                path.parent.mkdir(parents=True, exist_ok=True)
                # A cache entry, not an output: a damaged one is replaced whatever the command's --force.
                atomic_write_bytes(path, _MAGIC + hashlib.sha256(payload).hexdigest().encode() + payload, replace=True)
        except OSError:
            pass  # an unwritable cache costs the next process a trace, nothing else
        return exported
