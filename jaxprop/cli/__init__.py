"""The `jaxprop` command: a thin face over the library (every number it prints comes from a library call).

The CLI, unlike the library, turns on float64 (`jax_enable_x64`) before it computes anything.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence

from . import _batch, _distributed, _interrupt
from ._commands import _bseries, _check, _data_check, _data_list, _data_show, _grid, _plot, _report
from ._fit import _fit, add_config_arguments, add_force_argument, number, whole_number

__all__ = [
    "SOURCE_HELP",
    "add_config_arguments",
    "build_parser",
    "configure_jax",
    "main",
]


def configure_jax() -> None:
    """float64, and JAX's persistent compilation cache (a second run of a command skips most compilation).

    The CLI calls this before it computes anything (the library itself never changes JAX's settings); scripts that
    want the CLI's behaviour call it too. The cache lives in $JAXPROP_CACHE_DIR, default ~/.cache/jaxprop/jax;
    JAXPROP_CACHE_DIR="" switches it off.
    """
    import os

    import jax

    from .._core import set_program_cache

    jax.config.update("jax_enable_x64", True)
    cache = os.environ.get("JAXPROP_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "jaxprop", "jax"))
    if cache and not _writable_folder(cache):
        # A missing or read-only home: run without the cache (JAX would warn on every compilation, ~100 lines).
        cache = ""
    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        # Every compilation, however small: a first fit compiles ~27 functions, most of them in well under 0.2 s.
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
        # The fit's programs, exported (traced and lowered once): a later run only loads them.
        set_program_cache(os.path.join(cache, "jaxprop-programs"))


def _writable_folder(path: str) -> bool:
    """True if `path` is (or can be made) a folder this process can write into."""
    import os

    try:
        os.makedirs(path, exist_ok=True)
    except OSError:
        return False
    return os.path.isdir(path) and os.access(path, os.W_OK | os.X_OK)


SOURCE_HELP = (
    "paper; a bundled name (jaxprop data list), optionally NAME:corrected, NAME:H or NAME:openwater; "
    "ka4-70-19a-pd<P/D>; bseries-<Z>-<AE/A0>-pd<P/D>; a fit result .json; a data .csv (docs/data-formats.md)"
)


class _Parser(argparse.ArgumentParser):
    """argparse with the command line's one rule for bad input: one line naming the flag, exit status 2 (no usage
    block: `--help` shows it)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())[:MAX_MESSAGE]}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="jaxprop",
        description="Four-quadrant propeller models in JAX.",
        epilog="Exit codes: 0 success; 1 a fit failed or a check said no; 2 bad input; 130 interrupted (SIGINT); "
        "143 terminated (SIGTERM).",
    )
    parser.add_argument("--version", action="version", version=f"jaxprop {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    report = sub.add_parser("report", help="open-water table and four-quadrant thrust/torque of the paper's L-model")
    report.add_argument("--diameter", type=number, default=0.1, help="propeller diameter D in m (default 0.1)")
    report.add_argument("--rho", type=number, default=1025.0, help="water density in kg/m^3 (default 1025)")
    report.add_argument("--handedness", choices=["right", "left"], default="right")
    report.set_defaults(func=_report)

    fit = sub.add_parser(
        "fit",
        help="fit an L-, H- or harmonic model to a bundled set or a data file",
        description="Fit the L-model (or the H-model, or the harmonic lift/drag model of order K = 1..8, "
        "harmonic-K) by constrained least squares. The pitch angle is fixed (from the "
        "data's P/D by eq. 6, or --pitch-ratio/--pitch-angle): the L-model depends on it only through phi - o_L and "
        "phi - o_D, so it can be fitted only with one offset fixed (--fit-pitch-angle --fix o_d=0).",
    )
    fit.add_argument("source", help=SOURCE_HELP)
    add_config_arguments(fit)
    fit.add_argument("--out", help="write the result JSON here (atomically)")
    fit.add_argument(
        "--plot",
        help="write the fit figure (data against model, residuals, margins) to this .png/.svg/.pdf file, "
        "or into this existing directory as SOURCE-fit.png",
    )
    fit.add_argument(
        "--bollard-speed", type=number, metavar="N", help="Remark 1: maximum shaft speed in rev/s at bollard pull"
    )
    fit.add_argument("--bollard-thrust", type=number, metavar="T", help="Remark 1: bollard thrust in N at N")
    fit.add_argument("--bollard-torque", type=number, metavar="Q", help="Remark 1: bollard torque in N m at N")
    fit.add_argument("--diameter", type=number, help="propeller diameter in m (for the bollard correction)")
    fit.add_argument("--rho", type=number, help="water density in kg/m^3 (for the bollard correction; default 1025)")
    fit.add_argument("--prior", choices=["wageningen"], help="fit harmonic-4 with the four-quadrant Wageningen prior")
    fit.add_argument("--blades", type=whole_number, help="with --prior: blade number Z (default: the data's metadata)")
    fit.add_argument("--area-ratio", type=number, help="with --prior: A_E/A_0 (default: the data's metadata)")
    add_force_argument(fit)
    fit.set_defaults(func=_fit)

    batch = sub.add_parser(
        "batch",
        help="fit one model kind to many sources in one batched solve (optionally over several devices)",
        description="Fit the L-model (or --model H or harmonic-K) to every SOURCE in one vmapped solve "
        "(jaxprop.fit_batch): each result is what 'jaxprop fit SOURCE' with the same settings gives, to the solver's "
        "tolerance. Prints one line per source (window errors, whole-circle error, bollard thrust ahead and astern) "
        "and writes the successful results into --out-dir.",
        epilog="Exit status: 0 if every fit succeeded, 1 if one failed (the others are still reported and written), "
        "2 for bad input (an unknown source, two sources with the same result name, a bad setting).",
    )
    _batch.add_arguments(batch, SOURCE_HELP)
    add_force_argument(batch)
    batch.set_defaults(func=_batch.run)

    chk = sub.add_parser(
        "check",
        help="monotonicity, passivity, efficiency and C^0/C^1/C^2 of a model (exit status 1 if a required check "
        "says no)",
        description="Check a coefficient model: thrust and torque monotone in n (exact criterion and an n-v_a grid), "
        "passive (c_D >= 0), peak open-water efficiency below 1, and C^0, C^1, C^2 over the envelope "
        "|n| <= N_MAX, |v_a| <= V_MAX.",
        epilog="Exit status: 0 if every required check passes, 1 if one says no (the failing ones are listed), 2 for "
        "bad input (an unknown source, a non-finite or out-of-range option). Every check is required except C^2 at "
        "the origin, which is reported (no H-, L- or Fourier model has it without --smooth) and required only with "
        "--require-origin-c2.",
    )
    chk.add_argument("source", help="bundled name (O), NAME:H, NAME:openwater, paper, a fit JSON, a Fourier CSV")
    chk.add_argument("--json", help="write the report as strict JSON here (atomically; null for undefined numbers)")
    chk.add_argument("--diameter", type=number, default=0.1, help="propeller diameter in m, > 0 (default 0.1)")
    chk.add_argument("--rho", type=number, default=1025.0, help="water density in kg/m^3, > 0 (default 1025)")
    chk.add_argument("--n-max", type=number, default=30.0, help="envelope |n| <= N_MAX rev/s, > 0 (default 30)")
    chk.add_argument("--v-max", type=number, default=2.0, help="envelope |v_a| <= V_MAX m/s, > 0 (default 2)")
    chk.add_argument("--points", type=whole_number, default=41, help="grid points per axis, odd, 5..401 (default 41)")
    chk.add_argument("--smooth", type=number, default=0.0, help="origin smoothing radius in m/s, >= 0 (default 0: off)")
    chk.add_argument(
        "--require-origin-c2",
        action="store_true",
        help="require C^2 at the origin too (by default it is reported, not required)",
    )
    add_force_argument(chk)
    chk.set_defaults(func=_check)

    grd = sub.add_parser(
        "grid",
        help="evaluate T, Q, power, efficiency (and derivatives) on an n-v_a grid into a .npz or .csv file",
        description="Evaluate a propeller on the n-v_a grid LO..HI x LO..HI (COUNT points each, ends included), "
        "chunk by chunk, streamed to the output file, which appears atomically when complete. The sizes are "
        "estimated first: a grid beyond --max-points, or whose working memory cannot be kept below --max-memory, "
        "is refused before anything is computed. A progress bar is shown on stderr if it is a terminal.",
        epilog="Exit status: 0 on success, 2 for bad input (non-finite bounds, LO >= HI, a COUNT that is not a whole "
        "number >= 1, a grid too big, an unknown source or quantity, an output that is not .npz or .csv).",
    )
    grd.add_argument("source", help="bundled name (O), NAME:H, NAME:openwater, paper, a fit JSON, a Fourier CSV")
    grd.add_argument(
        "--n",
        type=number,
        nargs=3,
        metavar=("LO", "HI", "COUNT"),
        default=[-30, 30, 61],
        help="shaft speeds in rev/s (default -30 30 61)",
    )
    grd.add_argument(
        "--va",
        type=number,
        nargs=3,
        metavar=("LO", "HI", "COUNT"),
        default=[-2, 2, 41],
        help="advance speeds in m/s (default -2 2 41)",
    )
    grd.add_argument("--quantities", default="thrust,torque", help="comma-separated: thrust,torque,power,efficiency")
    grd.add_argument(
        "--derivatives", type=whole_number, choices=[0, 1, 2], default=0, help="0, 1 (gradients), 2 (Hessians)"
    )
    grd.add_argument("--diameter", type=number, default=0.1, help="propeller diameter in m (default 0.1)")
    grd.add_argument("--rho", type=number, default=1025.0, help="water density in kg/m^3 (default 1025)")
    grd.add_argument("--handedness", choices=["right", "left"], default="right")
    grd.add_argument("--smooth", type=number, default=0.0, help="origin smoothing radius in m/s")
    grd.add_argument(
        "--max-points", type=whole_number, default=10**8, help="refuse grids with more points (default 10^8)"
    )
    grd.add_argument(
        "--max-memory",
        type=number,
        default=2048.0,
        metavar="MIB",
        help="working memory limit in MiB; the chunk is sized to fit (default 2048)",
    )
    grd.add_argument(
        "--devices",
        choices=["all", "local"],
        default=None,
        help="split each chunk over all devices or this process's (docs/scale-out.md)",
    )
    grd.add_argument(
        "--out",
        required=True,
        help="output file, .npz or .csv (streamed, appears atomically); with {process} in the name, "
        "each process writes its own block of the grid there (.npz)",
    )
    _distributed.add_arguments(grd)
    add_force_argument(grd)
    grd.set_defaults(func=_grid)

    plot = sub.add_parser("plot", help="the seed paper's Figs. 2-6 for a data set, Healey's model and an L-model fit")
    plot.add_argument("source", help="a bundled name or a Fourier CSV (the O-model)")
    plot.add_argument("--fit", help="an L-model fit result JSON (default: fit now with default settings)")
    plot.add_argument("--out", required=True, help="output folder")
    plot.add_argument("--format", choices=["png", "svg", "pdf"], default="png")
    plot.add_argument("--diameter", type=number, default=0.076, help="Fig. 2 thruster diameter in m (0.076)")
    plot.add_argument("--n-max", type=number, default=50.0, help="Fig. 2 shaft speed range in rev/s (50)")
    add_force_argument(plot)
    plot.set_defaults(func=_plot)

    data = sub.add_parser("data", help="bundled and user data: list, show, check")
    data_sub = data.add_subparsers(dest="data_command", required=True)
    data_sub.add_parser(
        "list", help="list the bundled sources: four-quadrant sets, their corrected variants, ka4-70-19a-pd1.4"
    ).set_defaults(func=_data_list)
    for name, func, text in (
        ("show", _data_show, "metadata and open-water facts of a bundled set or a data file"),
        ("check", _data_check, "validate a bundled set or a data file (exit status 1 if there are findings)"),
    ):
        cmd = data_sub.add_parser(name, help=text)
        cmd.add_argument("source", help="a bundled name (see 'jaxprop data list'), any source, or a CSV file")
        cmd.add_argument(
            "--scaling",
            choices=["plain", "published"],
            default=None,
            help="for Fourier CSV files: 'published' means the tables' 100 C_T* and -1000 C_Q*",
        )
        cmd.set_defaults(func=func)

    bs = sub.add_parser(
        "bseries",
        help="the L-model of any B-series propeller from the bundled atlas, and its quality against the polynomial",
    )
    bs.add_argument("propeller", help="B<Z>-<100 A_E/A_0>, e.g. B4-70 (Z = 2..7, A_E/A_0 = 0.30-1.05)")
    bs.add_argument("--pitch-ratio", type=number, required=True, help="P/D (0.5-1.4)")
    bs.add_argument(
        "--four-quadrant",
        action="store_true",
        help="the four-quadrant model instead: the Wageningen prior's mean for this design (harmonic-4 curves) "
        "with +-1 sigma bands (docs/prior-validation.md says how far to trust it)",
    )
    bs.add_argument(
        "--out",
        help="with --four-quadrant: write the prior-mean model as a Fourier table (.csv), a SOURCE for every command",
    )
    add_force_argument(bs)
    bs.set_defaults(func=_bseries)

    from . import _export as export_cli

    exp = sub.add_parser(
        "export",
        help="write a model as a beta table, open-water table, Fourier table, thrust map, C code or an FMU "
        "(docs/export.md)",
    )
    export_cli.add_arguments(exp)
    exp.set_defaults(func=export_cli.run)
    return parser


def _version() -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version("jaxprop")
    except importlib.metadata.PackageNotFoundError:
        from .. import __version__

        return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the `jaxprop` command. Exit codes: 0 success; 1 a fit failed or a check said no; 2 bad input (one line
    on stderr naming the file, field or argument); 130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM), with
    one line on stderr and no output written or replaced after the signal (jaxprop.cli._interrupt)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), "")[:20]
    with _interrupt.interrupts(command):
        return _run(argv)


#: The longest error line (characters): a message never echoes unbounded input.
MAX_MESSAGE = 400


def _run(argv: list[str]) -> int:
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as done:  # --help, --version, or a bad flag (one line already printed)
        return done.code if isinstance(done.code, int) else 2
    from .._core import exclusive_outputs

    stdout = sys.stdout
    sys.stdout = _Stdout(stdout)
    try:
        with warnings.catch_warnings():
            # numpy's overflow/invalid warnings are not messages for the user: a result is checked instead.
            warnings.simplefilter("ignore", RuntimeWarning)
            configure_jax()
            # The one rule for outputs, applied where each file is committed: without --force nothing is replaced,
            # not even a file that another writer committed while this command worked.
            with exclusive_outputs(getattr(args, "force", False)):
                code = args.func(args)
        sys.stdout.flush()
        return code
    except KeyboardInterrupt:
        # Every writer renames a complete temporary into place, so an interrupt leaves no partial file.
        print(f"jaxprop {args.command}: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print(f"jaxprop {args.command}: error: out of memory (the input or the request is too large)", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"jaxprop {args.command}: error: input nested too deeply", file=sys.stderr)
        return 2
    except (ValueError, KeyError, OSError, TypeError, OverflowError) as error:
        # Bad input: one clear line naming what is wrong, no traceback, at most MAX_MESSAGE characters.
        message = str(error.args[0] if isinstance(error, KeyError) and error.args else error)
        message = " ".join(message.split())
        if len(message) > MAX_MESSAGE:
            message = message[: MAX_MESSAGE - 30] + f" ... ({len(message):,} characters)"
        print(f"jaxprop {args.command}: error: {message}", file=sys.stderr)
        return 2
    finally:
        sys.stdout = stdout


class _Stdout:
    """stdout that a reader closing early (`| head`, `| true`) or a closed descriptor (`>&-`) cannot stop: the
    command goes on, writes its files and returns its own exit status; what it prints after that is discarded."""

    def __init__(self, stream):
        import os

        self._stream = stream
        self._closed = stream is None
        if stream is None:
            # A closed descriptor 1 would be reused by the next file opened, and anything written to "stdout" (by
            # XLA, say) would land in it: hold it with /dev/null.
            try:
                os.fstat(1)
            except OSError:
                fd = os.open(os.devnull, os.O_WRONLY)
                if fd != 1:
                    os.dup2(fd, 1)
                    os.close(fd)

    def _discard(self) -> None:
        import os

        self._closed = True
        try:  # no second error when Python flushes stdout at exit
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text: str) -> int:
        if not self._closed:
            try:
                return self._stream.write(text)
            except (OSError, ValueError):
                self._discard()
        return len(text)

    def flush(self) -> None:
        if not self._closed:
            try:
                self._stream.flush()
            except (OSError, ValueError):
                self._discard()

    def isatty(self) -> bool:
        return not self._closed and self._stream.isatty()

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


if __name__ == "__main__":
    sys.exit(main())
