"""Command-line entry point ``nestdesign``.

Each sub-command lives in its own module in :mod:`nestdesign.commands` and defines ``NAME``,
``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``; they are discovered here.  This is
the only place that configures logging, warnings display and the matplotlib backend.  User errors
(:class:`~nestdesign.errors.NestDesignError`, missing files) print one line
``error: <what>`` and exit with status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import sys
import warnings
from typing import Sequence

from nestdesign import commands
from nestdesign._version import __version__
from nestdesign.errors import NestDesignError

__all__ = ["main", "build_parser"]

USER_ERROR = 2
#: an unexpected exception (a bug): reported in one line, never as a traceback
INTERNAL_ERROR = 3


def _command_modules(only: str | None = None) -> list:
    """The sub-command modules; with ``only`` (a command name such as ``fit-matrix``) just
    that one when a module of that name exists (importing every command costs ~1 s CPU)."""
    names = sorted(info.name for info in pkgutil.iter_modules(commands.__path__)
                   if not info.name.startswith("_"))
    if only is not None and only.replace("-", "_") in names:
        names = [only.replace("-", "_")]
    mods = []
    for name in names:
        mod = importlib.import_module(f"{commands.__name__}.{name}")
        if hasattr(mod, "NAME") and hasattr(mod, "run"):
            mods.append(mod)
    order = getattr(commands, "ORDER", [])
    mods.sort(key=lambda m: (order.index(m.NAME) if m.NAME in order else len(order), m.NAME))
    return mods


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse usage errors: one line, status 2
        self.print_usage(sys.stderr)
        sys.stderr.write(f"error: {message}\n")
        raise SystemExit(USER_ERROR)


def _command_word(argv: Sequence[str]) -> str | None:
    """The sub-command named in ``argv`` (its first word that is not an option), if any."""
    return next((a for a in argv if not a.startswith("-")), None)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Build the top-level parser with every discovered sub-command (with ``only``, just that
    one if it exists, else every one: see :func:`_command_modules`)."""
    parser = _Parser(
        prog="nestdesign",
        description="Fit, tune, export and verify nested precision-pointing control loops.",
    )
    parser.add_argument("--version", action="version", version=f"nestdesign {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for mod in _command_modules(only):
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=getattr(mod, "DESCRIPTION", mod.HELP))
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    sys.stderr.write(f"warning: {message}\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the process exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    word = _command_word(argv)
    if word is None and "--version" in argv and "-h" not in argv and "--help" not in argv:
        sys.stdout.write(f"nestdesign {__version__}\n")  # without importing every command (~1 s)
        return 0
    parser = build_parser(word)
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2), format="%(levelname)s: %(message)s"
    )
    warnings.showwarning = _show_warning
    try:
        import matplotlib  # deferred: import cost

        matplotlib.use("Agg")
    except ImportError:  # pragma: no cover - matplotlib is a dependency
        pass
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0
    try:
        return int(args._run(args) or 0)
    except NestDesignError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return USER_ERROR
    except FileNotFoundError as exc:
        sys.stderr.write(f"error: {exc.filename or exc}: file not found\n")
        return USER_ERROR
    except IsADirectoryError as exc:
        sys.stderr.write(f"error: {exc.filename or exc}: is a directory, expected a file\n")
        return USER_ERROR
    except PermissionError as exc:
        sys.stderr.write(f"error: {exc.filename or exc}: permission denied\n")
        return USER_ERROR
    except OSError as exc:  # FIFOs, full disks, read-only folders: one line, a user-side problem
        sys.stderr.write(f"error: {exc.filename or ''}{': ' if exc.filename else ''}{exc.strerror or exc}\n")
        return USER_ERROR
    except KeyboardInterrupt:
        sys.stderr.write("error: interrupted\n")
        return 130
    except Exception as exc:  # a bug: one line, never a traceback; status 3 so tests catch it
        sys.stderr.write(f"internal error: {type(exc).__name__}: {exc} (please report; -v for details)\n")
        if args.verbose:
            import traceback  # deferred: only on -v after an internal error

            traceback.print_exc()
        return INTERNAL_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
