"""`jaxprop batch`: one model kind fitted to many sources in one vmapped solve, optionally split over devices."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from . import _distributed
from ._fit import _fit_config, add_config_arguments, check_outputs

MAX_SOURCES = 10_000  # a batch beyond this is a typo or a runaway glob; fit_batch itself has no limit


def add_arguments(parser: argparse.ArgumentParser, source_help: str) -> None:
    parser.add_argument("sources", nargs="+", metavar="SOURCE", help=source_help)
    add_config_arguments(parser)
    parser.add_argument(
        "--out-dir",
        help="write each successful fit's result JSON (atomically) into this existing folder, as SOURCE.json",
    )
    parser.add_argument(
        "--devices",
        choices=["all", "local"],
        default=None,
        help="split the batch over all devices or this process's (docs/scale-out.md)",
    )
    _distributed.add_arguments(parser)


def _stem(source: str) -> str:
    """The result file's name for a source, as `jaxprop fit --plot DIR` names figures: the file name without its
    suffix, or the bundled name, with ':' as '-'."""
    stem = Path(source).name
    stem = stem.rsplit(".", 1)[0] if stem.lower().endswith((".csv", ".json")) else stem
    return stem.replace(":", "-")


def _pct(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:+.1f} %"


def _num(x: float, digits: int) -> str:
    return "-" if not math.isfinite(x) else f"{x:.{digits}f}"


def run(args: argparse.Namespace) -> int:
    from .. import fitting

    # Everything cheap is checked before any data are read, anything is compiled or a group is joined.
    group = _distributed.requested(args)
    config = _fit_config(args)
    if len(args.sources) > MAX_SOURCES:
        raise ValueError(f"{len(args.sources)} sources: at most {MAX_SOURCES} in one batch")
    seen: dict[str, str] = {}
    for source in args.sources:
        stem = _stem(source)
        if stem in seen:
            what = "is given twice" if seen[stem] == source else f"and {seen[stem]!r} both give {stem}.json"
            raise ValueError(f"source {source!r} {what}")
        seen[stem] = source
    out_dir = None
    if args.out_dir is not None:
        out_dir = Path(args.out_dir)
        if not out_dir.is_dir():
            raise ValueError(f"--out-dir {args.out_dir}: not an existing folder")
        check_outputs(args.force, *(str(out_dir / f"{stem}.json") for stem in seen))
    if not group:
        resolved = [fitting.resolve(s, scaling=args.scaling) for s in args.sources]
        return _run(args, config, resolved, out_dir, args.devices)
    # Several processes (joined before JAX makes its first array): each solves its block of the batch; every process
    # has all the results, process 0 reports and writes them.
    _distributed.initialize(args)
    try:
        resolved = [fitting.resolve(s, scaling=args.scaling) for s in args.sources]
        return _run(args, config, resolved, out_dir, args.devices or "all")
    finally:
        import jax

        jax.distributed.shutdown()


def _run(args: argparse.Namespace, config, resolved: list, out_dir: Path | None, devices: str | None) -> int:
    from .. import fitting
    from .._core import text_progress

    mesh = None
    if devices is not None:
        from ..analysis import device_mesh

        mesh = device_mesh(devices)
    results = fitting.fit_batch(
        resolved, config, accept_poor=args.accept_poor, mesh=mesh, progress=text_progress(sys.stderr, unit="fits")
    )
    failed = [(s, r) for s, r in zip(args.sources, results, strict=True) if not r.success]
    if not _distributed.is_writer():
        return 1 if failed else 0

    width = max(len("source"), *(len(s) for s in args.sources))
    print(
        f"{config.model}-model fits to {len(results)} sources in one batch"
        + (f" over {mesh.size} device(s)" if mesh is not None else "")
        + ":"
    )
    print(
        f"  {'source':<{width}}  {'result':<7} {'rms C_T':>8} {'rms C_Q':>8} {'circle C_T':>10} "
        f"{'T(0 deg)':>9} {'T(180 deg)':>10}"
    )
    for source, r in zip(args.sources, results, strict=True):
        four = r.metrics.four_quadrant
        circle = four.full_circle.rms_ct if four is not None else math.nan
        ahead = four.bollard_ahead_thrust_pct if four is not None else math.nan
        astern = four.bollard_astern_thrust_pct if four is not None else math.nan
        print(
            f"  {source:<{width}}  {'ok' if r.success else 'FAILED':<7} {_num(r.metrics.rms_ct, 4):>8} "
            f"{_num(r.metrics.rms_cq, 5):>8} {_num(circle, 4):>10} {_pct(ahead):>9} {_pct(astern):>10}"
        )
    print(
        "  rms C_T, rms C_Q: over the fit window; circle C_T: rms over the whole circle where the data reach;\n"
        "  T(0 deg), T(180 deg): bollard thrust ahead and astern, (model - data) / data"
    )
    for source, r in failed:
        print(f"  {source}: " + "; ".join(r.failures or ("failed",)))
    for source, r in zip(args.sources, results, strict=True):
        for warning in r.warnings:
            print(f"  {source}: warning: {warning}")
    if out_dir is not None:
        for source, r in zip(args.sources, results, strict=True):
            if r.success:
                print(f"wrote {fitting.write_fit(r, out_dir / f'{_stem(source)}.json')}")
    print(f"{len(results) - len(failed)} of {len(results)} fits succeeded")
    return 1 if failed else 0
