"""``qcm`` — the qcmotion command line (contract: DESIGN.md §6; reference: docs/cli.md).

This module only builds the parser from the command modules of :mod:`qcmotion.commands`
and dispatches. Exit codes: 0 success, 2 bad input (one line on stderr naming the option
and its allowed range: :class:`qcmotion.core.system.InputError` and argparse errors
alike), 1 internal error (``QCM_DEBUG=1`` for the traceback), 130 interrupted (SIGINT /
Ctrl-C: one line; outputs are written atomically, so what was there stays). Heavy modules
are imported inside the commands, so ``qcm --help`` stays fast.

Example:
    >>> build_parser().parse_args(["cycle", "matsuoka"]).command
    'cycle'
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Sequence

__all__ = ["main", "build_parser"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line on stderr and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        text = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {text} (see {self.prog} --help)\n")


def _version() -> str:
    from qcmotion import __version__

    return __version__


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``qcm`` (one sub-parser per module of ``commands``)."""
    from qcmotion.commands import MODULES

    ap = _Parser(prog="qcm",
                 description="qcmotion: adaptive motion synthesis with Qualitative Control "
                             "Theory — hybrid dynamical systems, neural oscillators, limit "
                             "cycles, basins.")
    ap.add_argument("--version", action="version", version=f"qcmotion {_version()}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    for name in MODULES:
        mod = importlib.import_module(f"qcmotion.commands.{name}")
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return ap


def _interrupted(command: str | None) -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C must not print a trace
    print(f"qcm{' ' + command if command else ''}: interrupted", file=sys.stderr)
    return 130


def _caused_by_interrupt(exc: BaseException) -> bool:
    """True when ``exc`` wraps a KeyboardInterrupt (e.g. a SystemError out of compiled code)."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def _silence_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's final flush of a closed pipe
    raises nothing more (Python's advice for SIGPIPE, docs "Note on SIGPIPE")."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def _dispatch(args: argparse.Namespace) -> int:
    from qcmotion.core.system import InputError

    try:
        return args._run(args)
    except InputError as exc:
        print(f"qcm {args.command}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader went away (`qcm ... | head`): stop quietly
        _silence_stdout()
        return 141
    except Exception as exc:
        if _caused_by_interrupt(exc):
            raise KeyboardInterrupt from None
        if os.environ.get("QCM_DEBUG"):
            raise
        print(f"qcm {args.command}: internal error: {type(exc).__name__}: "
              f"{' '.join(str(exc).split())} (set QCM_DEBUG=1 for a traceback)",
              file=sys.stderr)
        return 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``qcm``; returns the exit code."""
    command = None
    try:
        ap = build_parser()
        try:
            args = ap.parse_args(argv)
        except SystemExit as exc:  # --help, --version, or a one-line argparse error
            return exc.code if isinstance(exc.code, int) else 2
        if not args.command:
            ap.print_help()
            return 0
        command = args.command
        return _dispatch(args)
    except KeyboardInterrupt:
        return _interrupted(command)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
