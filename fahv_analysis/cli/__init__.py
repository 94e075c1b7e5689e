"""The ``fahv`` command.

Conventions shared by every sub-command:

- ``--params FILE``: a parameter set (TOML, see ``fahv_analysis/params``); default the
  shipped ``parker2007-representative``.
- ``--out DIR``: where results are written; default ``reports/out/<command>``.
- ``--json``: print the result as JSON instead of text (commands that print results).
- Output streams: results on stdout; progress bars, notes and details on stderr
  (:mod:`fahv_analysis.console`). ``-q/--quiet`` silences progress and notes,
  ``-v/--verbose`` adds details (output directory, wall time); both may be given before
  or after the command name. ``NO_COLOR`` (set, not empty) turns colour off; progress
  bars are drawn only when stderr is a terminal.
- ``fahv --version`` prints the package version.
- ``--style paper`` (commands that draw: envelope, simulate, errata, margins, verify,
  montecarlo, and diagram's TikZ): figures for a paper, vector PDF and PGF with LaTeX
  fonts at the width of one column or, with ``--columns 2``, of the text
  (:mod:`fahv_analysis.figures.style`); the diagram in the compact, legend-free TikZ
  style with signal names as math, plus its picture-only file to ``\\input``.
- ``--formats png,svg,pdf,pgf`` (the same commands, and ``report``): the figure files
  written, each figure drawn once and saved once per format; default PNG (the report
  style) or PDF and PGF (``--style paper``); ``fahv report --paper`` adds SVG and PDF.
- Numbers: option values may be negative (``--h -1e6`` as well as ``--h=-1e6``); every
  number is checked (finite, sign, upper bounds on sizes with the reason) when the
  command line is parsed.

Exit codes (the same rule for every command):

- **0**: success; the analysis gives an answer (points that do not trim, runs that
  depart, margins that are small are results, with their reasons, as long as the
  analysis as a whole has an answer).
- **1**: the input is valid, the analysis ran, and its answer is "no": the point does not
  trim (``trim``; the nominal Table-2 point in ``simulate``, ``errata``, ``verify``,
  ``montecarlo``), no grid point trims (``envelope``) or can be analysed (``margins``), a
  certificate is not obtained or does not hold (``verify``), no run of a campaign
  produced metrics (``montecarlo``). One line on stderr with the reason.
- **2**: bad input: an option, a file (parameter, gain, certificate file) or a key of a
  file is wrong. One line on stderr that names the option, file or key and the value;
  nothing is computed and nothing is written (``--out`` is not even created), because
  every argument of the command is checked first. ``--help`` prints the full usage.
- **3**: an internal error (a bug: the traceback is printed, then one line saying so) or
  a system error while running (an ``OSError`` such as a full disk: one line naming the
  file). The traceback goes to stderr rather than to a file: nothing is written where
  the user did not ask, and the user has it at hand for a bug report.
- 130: interrupted (Ctrl-C); finished results are kept.

Bad input is signalled by :class:`fahv_analysis.errors.BadInput` (``ParameterFileError``
is one), a negative answer by :class:`fahv_analysis.errors.AnalysisFailed`
(:class:`CommandFailed` here); any other exception is an internal error, not bad input.

Layout: :mod:`fahv_analysis.cli.common` holds the shared option types, the output
directory handling and the exit-code rule; one module per command (``trim``,
``envelope``, ``diagram``, ``designs``, ``simulate``, ``feasibility``, ``errata``, ``margins``,
``verify``,
``montecarlo``, ``report``) holds its parser (``register``) and its ``cmd_*`` function,
which imports the analysis modules it needs when it runs (``fahv --help`` stays fast).

Units: ft, slug, s, lbf, rad (SPEC 2).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from fahv_analysis import __version__
from fahv_analysis.cli import (
    designs,
    diagram,
    envelope,
    errata,
    feasibility,
    margins,
    montecarlo,
    report,
    simulate,
    trim,
    verify,
)
from fahv_analysis.cli.common import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_NO,
    EXIT_OK,
    CommandFailed,
    Parser,
    add_formats_arg,
    add_style_args,
    check_output_dir,
    run_command,
)
from fahv_analysis.console import NORMAL, QUIET, VERBOSE, set_verbosity

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_INTERNAL",
    "EXIT_NO",
    "EXIT_OK",
    "CommandFailed",
    "build_parser",
    "check_output_dir",
    "main",
]

#: the sub-commands in the order of ``fahv --help``
COMMANDS = (
    trim,
    envelope,
    diagram,
    designs,
    simulate,
    feasibility,
    errata,
    margins,
    verify,
    montecarlo,
    report,
)
#: the commands that write matplotlib figures (``--style paper`` for papers)
FIGURE_COMMANDS = (
    "envelope",
    "simulate",
    "feasibility",
    "errata",
    "margins",
    "verify",
    "montecarlo",
)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fahv`` (all sub-commands)."""
    parser = Parser(
        prog="fahv",
        description="Analysis and verification of the FAHV robust adaptive DSC controller "
        "(units: ft, slug, s, lbf, rad).",
    )
    parser.add_argument("--version", action="version", version=f"fahv-analysis {__version__}")
    _add_verbosity(parser, argparse.SUPPRESS)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.register(sub)
    for p in sub.choices.values():  # also after the command name: fahv report -q ...
        _add_verbosity(p, argparse.SUPPRESS)
    for name in FIGURE_COMMANDS:
        add_style_args(sub.choices[name])
        add_formats_arg(sub.choices[name], "png; pdf,pgf with --style paper")
    add_style_args(sub.choices["diagram"], what="the TikZ output")
    return parser


def _add_verbosity(parser: argparse.ArgumentParser, default: object) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=default,
        help="no progress bars or notes on stderr (results and errors are still printed)",
    )
    group.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=default,
        help="details on stderr as well (output directory, wall time)",
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fahv`` console script; returns the exit code (module docstring).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after ``fahv`` (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 ok, 1 the analysis answers no, 2 bad input, 3 internal or system error,
        130 interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help / --version (0) or a one-line usage error (2)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    quiet, verbose = getattr(args, "quiet", False), getattr(args, "verbose", False)
    if quiet and verbose:
        print(
            f"fahv {args.command}: error: -q/--quiet and -v/--verbose exclude each other",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    set_verbosity(QUIET if quiet else VERBOSE if verbose else NORMAL)
    return run_command(args)
