"""The ``nestdesign`` entry point itself (the sub-commands have their own test files)."""

from __future__ import annotations

import subprocess
import sys

from nestdesign import __version__


def test_version_is_printed_without_importing_the_commands():
    code = ("import sys; from nestdesign.cli import main; rc = main(['--version']); "
            "print(rc, any(m.startswith('nestdesign.commands.') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["nestdesign", __version__, "0", "False"]
    # -h still lists every command (the full parser)
    helptext = subprocess.run([sys.executable, "-m", "nestdesign", "-h"], capture_output=True, text=True).stdout
    assert helptext.startswith("usage: nestdesign") and "montecarlo" in helptext and "tune" in helptext
