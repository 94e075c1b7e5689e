"""What every ``fahv`` command shares: option types (every value checked when the command
line is parsed), the common options, output directories, gain and parameter loading, and
the exit-code rule (:func:`run_command`, see :mod:`fahv_analysis.cli`).

Only the standard library and :mod:`fahv_analysis.errors` are imported here: ``fahv
--help`` builds every parser without numpy or the analysis modules; the commands import
what they need when they run.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from fahv_analysis.errors import AnalysisFailed, BadInput, NotTrimmable
from fahv_analysis.simulation.engines import DEFAULT_RTOL  # a constant: no numpy

if TYPE_CHECKING:
    from fahv_analysis.params import ParameterSet


class CommandFailed(AnalysisFailed):
    """The command ran but its result is a failure (exit code 1)."""


#: exit codes (module docstring)
EXIT_OK, EXIT_NO, EXIT_BAD_INPUT, EXIT_INTERNAL = 0, 1, 2, 3

#: a negative number given as an option value: -1e6, -.5, -3, -inf, -nan
_NEGATIVE_NUMBER = re.compile(
    r"^-(?:\d[\d_]*(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?$|^-(?:inf|infinity|nan)$", re.IGNORECASE
)

#: the most grid points per command (the reason is part of the error)
MAX_GRID_POINTS = {
    "envelope": (100_000, "every point is trimmed by a batched Newton iteration held in memory"),
    "margins": (40_000, "about 45 ms per trimmable point: hours for a larger grid"),
    "verify": (2_500, "every point solves Lyapunov semidefinite programs (cvxpy)"),
}
#: the most worker processes (one process each)
MAX_WORKERS = 256
#: the most RBF validation samples x centres of the largest network in fahv verify
MAX_RBF_BASIS_VALUES = 200_000_000
#: the most evaluations of a worst-case search (and samples before it)
MAX_EVALS = 10_000
EVALS_REASON = "each evaluation is a simulation or a margin analysis"
#: the largest bound given to fahv verify (--c-alpha, --c-Q, --eta-bounds, --peaks)
MAX_BOUND = 1e100
BOUND_REASON = "the bounds square it; beyond 1e100 that overflows the float range"
#: names of --peaks
PEAK_NAMES = ("z_V", "z_h", "S_gamma")


class Parser(argparse.ArgumentParser):
    """``argparse`` with one-line errors and negative numbers as option values.

    An error prints ``fahv trim: error: argument --V: ... (see 'fahv trim --help')`` and
    exits with code 2 (instead of the usage block); ``--help`` is unchanged.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse treats "-1e6" as an option (its own pattern knows only -1 and -1.5)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        message = " ".join(message.split())
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


# ---------------------------------------------------------------------------------------
# option types: every value is checked when the command line is parsed
# ---------------------------------------------------------------------------------------


def _parse_float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def number_type(
    condition: str = "finite",
    unit: str = "",
    *,
    upper: float | None = None,
    reason: str = "",
) -> Callable[[str], float]:
    """An argparse type: a finite float, ``condition`` one of ``finite``, ``positive``
    (> 0), ``nonnegative`` (>= 0) or ``angle`` (|x| < pi/2); ``upper`` an inclusive bound
    (``reason`` says why)."""
    checks = {
        "finite": (lambda v: True, "a finite number"),
        "positive": (lambda v: v > 0, "a finite number > 0"),
        "nonnegative": (lambda v: v >= 0, "a finite number >= 0"),
        "angle": (lambda v: abs(v) < math.pi / 2, "a finite angle with |x| < pi/2"),
    }
    test, what = checks[condition]
    suffix = f" [{unit}]" if unit else ""

    def parse(text: str) -> float:
        value = _parse_float(text)
        if not math.isfinite(value) or not test(value):
            raise argparse.ArgumentTypeError(f"expected {what}{suffix}, got {text!r}")
        if upper is not None and value > upper:
            why = f" ({reason})" if reason else ""
            raise argparse.ArgumentTypeError(
                f"{text!r} is too large: at most {upper:g}{suffix}{why}"
            )
        return value

    parse.__name__ = condition
    return parse


def int_type(lower: int, upper: int | None = None, reason: str = "") -> Callable[[str], int]:
    """An argparse type: a whole number in ``[lower, upper]``; ``reason`` explains ``upper``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < lower:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {lower}, got {text!r}")
        if upper is not None and value > upper:
            why = f" ({reason})" if reason else ""
            raise argparse.ArgumentTypeError(f"{text} is too large: at most {upper}{why}")
        return value

    parse.__name__ = "int"
    return parse


workers_type = int_type(1, MAX_WORKERS, "one process each")


def grid_type(command: str) -> Callable[[str], tuple[int, int]]:
    """An argparse type: ``NVxNH`` with at least 2 x 2 and at most
    :data:`MAX_GRID_POINTS` points."""
    most, reason = MAX_GRID_POINTS[command]

    def parse(text: str) -> tuple[int, int]:
        return parse_grid(text, most, reason)

    parse.__name__ = "grid"
    return parse


def parse_grid(text: str, most: int = 10**6, reason: str = "") -> tuple[int, int]:
    try:
        a, b = text.lower().split("x")
        nV, nh = int(a), int(b)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"grid must look like 40x40 (V points x h points), got {text!r}"
        ) from None
    if nV < 2 or nh < 2:
        raise argparse.ArgumentTypeError(f"grid needs at least 2x2 points, got {text!r}")
    if nV * nh > most:
        why = f" ({reason})" if reason else ""
        raise argparse.ArgumentTypeError(
            f"grid {text!r} has {nV * nh} points, too many: at most {most}{why}"
        )
    return nV, nh


def input_file(text: str) -> Path:
    """An argparse type: an existing, readable regular file."""
    path = Path(text)
    if not path.exists():
        raise argparse.ArgumentTypeError(f"no such file: {text!r}")
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a directory, not a file")
    if not path.is_file():
        raise argparse.ArgumentTypeError(f"{text!r} is not a regular file")
    if not os.access(path, os.R_OK):
        raise argparse.ArgumentTypeError(f"{text!r} is not readable (permission denied)")
    return path


def gains_type(*names: str) -> Callable[[str], str]:
    """An argparse type: one of ``names`` (shipped sets, ``both``) or an existing file."""

    def parse(text: str) -> str:
        if text in names:
            return text
        try:
            input_file(text)
        except argparse.ArgumentTypeError as exc:
            raise argparse.ArgumentTypeError(
                f"expected {', '.join(names)} or a gain file (TOML), got {text!r}: {exc}"
            ) from None
        return text

    parse.__name__ = "gains"
    return parse


def output_dir(text: str) -> Path:
    """An argparse type: a directory that exists or can be created (nothing is created)."""
    check_output_dir(Path(text), "")
    return Path(text)


def check_output_dir(path: Path, option: str = "--out") -> None:
    """Check that ``path`` is a writable directory or can be created, without creating it.

    Parameters
    ----------
    path : Path
        The output directory.
    option : str
        The option (or description) named in the message; empty inside an argparse type.

    Raises
    ------
    argparse.ArgumentTypeError
        Without ``option`` (from an argparse type).
    BadInput
        With ``option`` (its name starts the message).
    """

    def fail(msg: str) -> None:
        if option:
            raise BadInput(f"{option} {str(path)!r}: {msg}")
        raise argparse.ArgumentTypeError(f"{str(path)!r}: {msg}")

    if path.exists() and not path.is_dir():
        fail("is a file, not a directory")
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        fail(f"cannot be created: {str(probe)!r} is a file")
    if not os.access(probe, os.W_OK | os.X_OK):
        fail(f"cannot be written: no permission in {str(probe)!r}")


def add_common_options(
    parser: argparse.ArgumentParser, *, out: bool = True, json_flag: bool = False
) -> None:
    """``--params``, ``--out`` (unless ``out`` is false) and ``--json`` (if ``json_flag``)."""
    parser.add_argument(
        "--params",
        metavar="FILE",
        type=input_file,
        default=None,
        help="parameter set (TOML with per-value provenance); default: the shipped "
        "parker2007-representative set",
    )
    if out:
        parser.add_argument(
            "--out",
            metavar="DIR",
            type=output_dir,
            default=None,
            help="output directory, created if needed after every argument is checked "
            "(default: reports/out/<command>)",
        )
    if json_flag:
        parser.add_argument("--json", action="store_true", help="print the result as JSON")


#: ``--style`` names (fahv_analysis.figures.style.STYLES, kept here so that ``fahv --help``
#: needs no matplotlib)
FIGURE_STYLES = ("report", "paper")
#: ``--formats`` names (fahv_analysis.figures.style.FIGURE_FORMATS, for the same reason)
FIGURE_FORMATS = ("png", "svg", "pdf", "pgf")


def formats_type(text: str) -> tuple[str, ...]:
    """``--formats``: comma-separated figure formats (:data:`FIGURE_FORMATS`), at least one.

    Parameters
    ----------
    text : str
        The option's value, e.g. ``png,svg,pdf``.
    """
    out: list[str] = []
    for part in text.split(","):
        fmt = part.strip().lower()
        if fmt not in FIGURE_FORMATS:
            raise argparse.ArgumentTypeError(
                f"unknown figure format {part.strip()!r} in {text!r}; "
                f"choose from {','.join(FIGURE_FORMATS)}"
            )
        if fmt not in out:
            out.append(fmt)
    return tuple(out)


def add_formats_arg(parser: argparse.ArgumentParser, default_help: str) -> None:
    """``--formats png,svg,pdf,pgf`` for a command that writes matplotlib figures.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    default_help : str
        What the default is, for ``--help``.
    """
    parser.add_argument(
        "--formats",
        type=formats_type,
        default=None,
        metavar="FMT[,FMT..]",
        help="figure file formats, comma-separated, of png, svg, pdf, pgf (each figure is "
        f"drawn once and written once per format; default: {default_help})",
    )


def add_style_args(parser: argparse.ArgumentParser, *, what: str = "figures") -> None:
    """``--style {report,paper}`` and ``--columns {1,2}`` for a command that draws."""
    parser.add_argument(
        "--style",
        choices=FIGURE_STYLES,
        default="report",
        help=f"{what}: 'report' (for screens, the default) or 'paper' (vector PDF and PGF "
        "with LaTeX fonts, sized to a journal column; see --columns)",
    )
    parser.add_argument(
        "--columns",
        type=int,
        choices=(1, 2),
        default=1,
        help="paper style: width of one column (3.5 in, default) or of the text (7.16 in)",
    )


def load_params(args: argparse.Namespace) -> ParameterSet:
    """The parameter set of ``--params`` (default the shipped set)."""
    from fahv_analysis.params import load_parameters

    return load_parameters(args.params)


def out_path(args: argparse.Namespace, command: str) -> Path:
    """The output directory of a command (``--out`` or the default), checked, not created."""
    from fahv_analysis.io import default_out_dir

    if args.out is not None:
        return args.out
    path = default_out_dir(command)
    check_output_dir(path, "the default output directory (give --out DIR)")
    return path


def make_out_dir(args: argparse.Namespace, command: str) -> Path:
    """Create the output directory: call only after every argument has been checked."""
    from fahv_analysis.console import detail
    from fahv_analysis.io import ensure_dir

    path = out_path(args, command)
    detail(f"fahv {args.command}: writing to {path}")
    try:
        return ensure_dir(path)
    except OSError as exc:
        raise BadInput(f"--out {str(path)!r}: cannot be created: {exc.strerror or exc}") from None


def check_nominal_trim(params: ParameterSet) -> None:
    """Raise :class:`NotTrimmable` (exit 1) when the Table-2 point does not trim: the runs
    of ``simulate``, ``errata`` and ``montecarlo`` all start from it."""
    from fahv_analysis.trim import trim_level_flight

    nom = params.nominal
    res = trim_level_flight(nom.V, nom.h, nom.gamma, params)
    if not res.ok:
        raise NotTrimmable(
            f"the nominal Table-2 trim of {params.source_file or params.name} (V = {nom.V:g} "
            f"ft/s, h = {nom.h:g} ft) failed: {res.reason}"
        )


def load_gain_set(args: argparse.Namespace):
    """The gain set of ``--gains`` (a shipped name or a file)."""
    from fahv_analysis.params.gains import load_gains

    return load_gains(args.gains)


def design_type(*extra: str) -> Callable[[str], str]:
    """An argparse type: a registered design, ``file.py:function``, ``module:function``
    (:mod:`fahv_analysis.system.designs`) or one of ``extra`` (e.g. ``all``)."""

    def parse(text: str) -> str:
        if text in extra:
            return text
        from fahv_analysis.system.designs import resolve_design

        try:
            resolve_design(text)
        except BadInput as exc:
            msg = str(exc).removeprefix("--design: ").removeprefix(f"--design {text}: ")
            raise argparse.ArgumentTypeError(msg) from None
        return text

    parse.__name__ = "design"
    return parse


def is_plugin_design(design: str | None) -> bool:
    """Whether ``design`` is a plug-in design (not one of the paper's three)."""
    return design is not None and design not in (
        "constrained",
        "constrained-linear",
        "unconstrained",
        "constrained-ff",
        "all",
    )


def check_design_gains(args: argparse.Namespace, params: ParameterSet, design: str) -> None:
    """Check ``--gains`` for ``design`` before anything is computed: the paper's gain set,
    or a plug-in design built once with its gain argument (which it validates)."""
    if not is_plugin_design(design):
        for name in gain_list(args.gains):
            load_gain_set_named(name)
        return
    from fahv_analysis.simulation.scenarios import plugin_gains
    from fahv_analysis.system.designs import build_design

    if args.gains == "both":
        raise BadInput(f"--gains both: the design {design} takes one gain file of its own")
    build_design(design, params, plugin_gains(args.gains), reference="external")


def load_gain_set_named(name: str):
    """A paper gain set by name or file."""
    from fahv_analysis.params.gains import load_gains

    return load_gains(name)


def add_design_arg(
    parser: argparse.ArgumentParser, default: str | None, *extra: str, help_default: str = ""
) -> None:
    """``--design NAME|FILE.py:FUNC|MODULE:FUNC`` (any registered design, ``fahv designs``)."""
    parser.add_argument(
        "--design",
        type=design_type(*extra),
        default=default,
        metavar="DESIGN",
        help="controller design: a registered name (fahv designs lists them: constrained, "
        "constrained-linear, unconstrained, lqr-baseline, ...), path/to/file.py:function or "
        "package.module:function" + (f"; {help_default}" if help_default else ""),
    )


def gain_list(text: str) -> list[str]:
    """``both`` -> the two shipped gain sets; anything else as given."""
    return ["paper", "retuned"] if text == "both" else [text]


def check_gain_sets(names: Sequence[str]) -> None:
    """Load every gain set once (a gain file is checked before anything runs)."""
    from fahv_analysis.params.gains import load_gains

    for name in names:
        load_gains(name)


#: RunSpec / CampaignSpec field -> the option that sets it (for messages)
_SPEC_OPTIONS = {
    "dt_out": "--dt-out",
    "step": "--step",
    "rtol": "--rtol",
    "atol": "--atol",
    "horizon": "--horizon",
    "sigma0": "--sigma0",
    "runs": "--runs",
    "seed": "--seed",
}


def option_names(message: str) -> str:
    """A message of ``RunSpec.validate`` / ``CampaignSpec`` with fields named as options."""
    pattern = r"(?<![-\w.])(" + "|".join(_SPEC_OPTIONS) + r")(?![-\w.])"
    return re.sub(pattern, lambda m: _SPEC_OPTIONS[m.group(1)], message)


def validate_specs(specs: Sequence[Any], scenarios: dict) -> None:
    """``RunSpec.validate`` for every spec, the message naming the options."""
    for spec in specs:
        try:
            spec.validate(scenarios)
        except BadInput as exc:
            raise BadInput(option_names(str(exc))) from None


def add_run_time_args(parser: argparse.ArgumentParser) -> None:
    """``--horizon``, ``--rtol``, ``--atol``, ``--dt-out`` of the simulation commands, and
    ``--step`` (the fixed-step engine's) in a group of its own, "expert options"."""
    parser.add_argument(
        "--horizon",
        type=number_type("positive", "s"),
        default=None,
        help="simulated time [s] (default: the scenario's, 300)",
    )
    parser.add_argument(
        "--rtol",
        type=number_type("positive"),
        default=DEFAULT_RTOL,
        help="relative local error tolerance of the adaptive engine, dimensionless: a step "
        "is accepted when, for every state x_i, its error estimate is at most ATOL_i + "
        "RTOL * max(|x_i| at the step's start, at its end); RTOL is relative to the state "
        f"itself, in its own unit (default {DEFAULT_RTOL:g}; in [1e-13, 0.1])",
    )
    parser.add_argument(
        "--atol",
        type=number_type("positive"),
        default=None,
        help="absolute local error tolerance of the adaptive engine, dimensionless: a "
        "fraction of each state's typical magnitude s_i as its block declares it, i.e. "
        "ATOL_i = ATOL * s_i in the state's unit (s_i: 1e4 ft/s for V and V_r, 1e5 ft for "
        "h and h_r, 10 ft/s^2 for dV_r/dt, 100 ft/s for dh_r/dt, 0.05 rad for gamma, 0.1 "
        "rad for alpha, 0.1 rad/s for Q, 1 for eta1 and the modal rates, 0.1 for eta2 and "
        "eta3, 1e-3 for the sigma states, 1 for the other controller states); in the "
        "scaled states x_i / s_i, ATOL is absolute and RTOL relative. Default: --rtol",
    )
    parser.add_argument(
        "--dt-out",
        type=number_type("positive", "s"),
        default=0.1,
        help="output interval [s] (default 0.1)",
    )
    expert = parser.add_argument_group(
        "expert options", "the fixed-step engine (--engine fixed-step), the benchmark's baseline"
    )
    expert.add_argument(
        "--step",
        type=number_type("positive", "s"),
        default=2e-3,
        help="step of the fixed-step engine [s] (default 0.002; ignored by the adaptive "
        "and python-control engines)",
    )


def dask_address(text: str) -> str:
    """An argparse type: ``local`` or a scheduler address ``tcp://HOST:PORT`` (checked, not
    connected to; dask.distributed must be installed)."""
    from fahv_analysis.batch.executors import check_dask_address

    try:
        check_dask_address(text)
    except BadInput as exc:
        message = str(exc).removeprefix("--dask").removeprefix(":").strip()
        raise argparse.ArgumentTypeError(message) from None
    return text


def add_executor_args(
    parser: argparse.ArgumentParser,
    *,
    workers_default: int | None = 1,
    workers_help: str = "worker processes (default 1: in this process)",
) -> None:
    """``--workers N`` and ``--dask local|tcp://HOST:PORT``: where the study's tasks run
    (:func:`fahv_analysis.batch.executors.make_executor`)."""
    parser.add_argument(
        "--workers", type=workers_type, default=workers_default, metavar="N", help=workers_help
    )
    parser.add_argument(
        "--dask",
        type=dask_address,
        default=None,
        metavar="local|tcp://HOST:PORT",
        help="run the tasks on dask.distributed: a LocalCluster of --workers workers, or the "
        "scheduler at the address (its workers need fahv-analysis installed)",
    )


def add_gains_arg(parser: argparse.ArgumentParser) -> None:
    """``--gains paper|retuned|FILE``."""
    parser.add_argument(
        "--gains",
        type=gains_type("paper", "retuned"),
        default="paper",
        metavar="SET",
        help="controller gain set: paper (Table 4), retuned, or a TOML file",
    )


def run_command(args: argparse.Namespace) -> int:
    """Run the parsed command ``args.func(args)`` and map its outcome to the exit code.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``args.command`` names the command, ``args.func`` runs it).

    Returns
    -------
    int
        0 ok, 1 the analysis answers no, 2 bad input, 3 internal or system error,
        130 interrupted; the message of 1, 2 and 3 is one line on stderr.
    """
    import time

    from fahv_analysis.console import detail

    prog = f"fahv {args.command}"
    t0 = time.perf_counter()
    try:
        style = getattr(args, "style", "report")
        formats = getattr(args, "formats", None)
        if style == "paper" or formats is not None:
            from fahv_analysis.figures.style import figure_style

            with figure_style(style, getattr(args, "columns", 1), formats):
                code = int(args.func(args) or 0)
        else:
            code = int(args.func(args) or 0)
        detail(f"{prog}: done in {time.perf_counter() - t0:.1f} s")
        return code
    except AnalysisFailed as exc:
        print(f"{prog}: {one_line(exc)}", file=sys.stderr)
        return EXIT_NO
    except BadInput as exc:
        print(f"{prog}: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"{prog}: interrupted (finished results are kept)", file=sys.stderr)
        return 130
    except OSError as exc:
        # the environment, not the input (checked before) nor the code: a full disk, a
        # directory removed or made read-only while the command ran
        print(f"{prog}: system error: {one_line(exc)}", file=sys.stderr)
        return EXIT_INTERNAL
    except Exception as exc:
        traceback.print_exc(file=sys.stderr)
        print(
            f"{prog}: internal error (a bug in fahv-analysis, not bad input): "
            f"{type(exc).__name__}: {one_line(exc)}; please report it with the traceback above",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (its type name when empty)."""
    text = " ".join(str(exc).split())
    return text or type(exc).__name__
