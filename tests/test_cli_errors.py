"""Every command over a table of bad arguments: exit 0/1/2, one-line errors, never a traceback,
and never a user's file lost.

The commands run in-process (``nestdesign.cli.main``); an unexpected exception would give status 3
("internal error"), which fails here like a traceback would.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from nestdesign.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "single-loop.yaml"
NESTED = ROOT / "specs" / "grace-fo-nested.yaml"
MEAS = ROOT / "tests" / "data" / "srm_dbdeg.txt"


@pytest.fixture
def files(tmp_path):
    """A playground: a user's folder, a plain file, junk, a JSON list, a FIFO, a coefficients file."""
    user = tmp_path / "thesis"
    user.mkdir()
    (user / "thesis.tex").write_text("\\documentclass{article}")
    afile = tmp_path / "afile"
    afile.write_text("keep me")
    junk = tmp_path / "junk.bin"
    junk.write_bytes(bytes(range(256)) * 4)
    lst = tmp_path / "list.json"
    lst.write_text("[1, 2, 3]")
    fifo = tmp_path / "fifo.txt"
    os.mkfifo(fifo)
    coeffs = tmp_path / "coefficients.json"
    coeffs.write_text(json.dumps({"schema": "nestdesign-coefficients", "schema_version": 1,
                                  "loops": {"h.dws": {"fs_hz": 19531.25, "sos": [[1, 0, 0, 1, 0, 0]]}}}))
    return {"tmp": tmp_path, "user": user, "afile": afile, "junk": junk, "list": lst, "fifo": fifo,
            "coeffs": coeffs}


def _run(argv, capsys) -> tuple[int, str]:
    try:
        rc = main([str(a) for a in argv])
    except SystemExit as exc:  # argparse usage errors
        rc = int(exc.code)
    err = capsys.readouterr().err
    return rc, err


# (name, argv builder, expected status, text the error must contain)
CASES = [
    ("inspect --plot out.txt", lambda f: ["inspect", MEAS, "--plot", f["tmp"] / "out.txt"], 2, ".png"),
    ("inspect /dev/zero", lambda f: ["inspect", "/dev/zero"], 2, "device"),
    ("inspect FIFO", lambda f: ["inspect", f["fifo"]], 2, "FIFO"),
    ("inspect junk", lambda f: ["inspect", f["junk"]], 2, "junk.bin"),
    ("analyze --export-responses FILE", lambda f: ["analyze", SPEC, "--export-responses", f["afile"]], 2,
     "not a folder"),
    ("analyze --plot FILE", lambda f: ["analyze", SPEC, "--plot", f["afile"]], 2, "not a folder"),
    ("analyze --plot user folder", lambda f: ["analyze", SPEC, "--plot", f["user"]], 2, "thesis.tex"),
    ("analyze --json folder", lambda f: ["analyze", SPEC, "--json", f["user"]], 2, "is a folder"),
    ("tune --seed -1", lambda f: ["tune", SPEC, "--seed", "-1", "-o", f["tmp"] / "o"], 2, "integer >= 0"),
    ("tune --starts 0", lambda f: ["tune", SPEC, "--starts", "0", "-o", f["tmp"] / "o"], 2, "integer >= 1"),
    ("tune --starts 1e9", lambda f: ["tune", SPEC, "--starts", "1000000000", "-o", f["tmp"] / "o"], 2, "<= 1000"),
    ("tune -o user folder", lambda f: ["tune", SPEC, "-o", f["user"]], 2, "thesis.tex"),
    ("tune -o FILE", lambda f: ["tune", SPEC, "-o", f["afile"]], 2, "not a folder"),
    ("export list.json", lambda f: ["export", f["list"], "-o", f["tmp"] / "e"], 2, "JSON list"),
    ("export junk.bin", lambda f: ["export", f["junk"], "-o", f["tmp"] / "e"], 2, "not UTF-8"),
    ("export missing", lambda f: ["export", f["tmp"] / "nope.json", "-o", f["tmp"] / "e"], 2, "not found"),
    ("export -o user folder", lambda f: ["export", f["list"], "-o", f["user"]], 2, "thesis.tex"),
    ("simulate --duration 1e12s", lambda f: ["simulate", SPEC, "--duration", "1e12s", "-o", f["tmp"] / "s"], 2,
     "864000 s"),
    ("simulate --duration junk", lambda f: ["simulate", SPEC, "--duration", "soon", "-o", f["tmp"] / "s"], 2,
     "duration"),
    ("simulate -o FILE", lambda f: ["simulate", SPEC, "-o", f["afile"]], 2, "not a folder"),
    ("simulate --coefficients without method", lambda f: ["simulate", NESTED, "--coefficients", f["coeffs"],
                                                          "--duration", "60s", "-o", f["tmp"] / "s"], 2, "coefficients"),
    ("run -o user folder", lambda f: ["run", SPEC, "-o", f["user"], "--quiet"], 2, "thesis"),
    ("report -o user folder", lambda f: ["report", SPEC, "-o", f["user"]], 2, "thesis"),
    ("fit --plot out.txt", lambda f: ["fit", MEAS, "--plot", f["tmp"] / "p.txt"], 2, ".png"),
    ("unknown command", lambda f: ["frobnicate"], 2, "invalid choice"),
    ("spec missing", lambda f: ["analyze", f["tmp"] / "missing.yaml"], 2, "missing.yaml"),
    ("spec is junk", lambda f: ["analyze", f["junk"]], 2, "junk.bin"),
]


@pytest.mark.parametrize("name, build, status, text", CASES, ids=[c[0] for c in CASES])
def test_bad_arguments_exit_cleanly(files, capsys, name, build, status, text):
    before = {p: p.read_bytes() for p in (files["user"] / "thesis.tex", files["afile"])}
    rc, err = _run(build(files), capsys)
    assert "Traceback" not in err and "internal error" not in err, err
    assert rc == status, (rc, err)
    assert text in err, err
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert lines, err
    for p, data in before.items():  # nothing of the user's is touched
        assert p.read_bytes() == data
    assert sorted(q.name for q in files["user"].iterdir()) == ["thesis.tex"]
    assert not [q for q in files["tmp"].iterdir() if q.name.endswith(".tmp")]


def test_tune_export_analyze_simulate_into_own_folder_replace_it(files, capsys, tmp_path):
    # export twice into the same folder with different formats: the second run leaves no stale files
    design = ROOT / "tests" / "data" / "design_example.json"
    out = tmp_path / "coeffs"
    rc, err = _run(["export", design, "-o", out, "--format", "all"], capsys)
    assert rc == 0, err
    many = sorted(p.name for p in out.iterdir())
    rc, err = _run(["export", design, "-o", out], capsys)
    assert rc == 0, err
    few = sorted(p.name for p in out.iterdir())
    assert set(few) < set(many) and ".nestdesign-output" in few
    assert not any(n.endswith((".h", ".csv", ".foton", ".txt")) for n in few)
    # a user's file dropped into it makes it foreign: refused, the file kept
    (out / "my-notes.txt").write_text("mine")
    rc, err = _run(["export", design, "-o", out], capsys)
    assert rc == 2 and "my-notes.txt" in err
    assert (out / "my-notes.txt").read_text() == "mine"
    shutil.rmtree(out)


def test_run_exits_1_when_a_goal_fails(tmp_path, capsys):
    # the single loop with an unreachable UGF goal: the run completes, the verdict fails -> status 1
    rc, err = _run(["run", SPEC, "-o", tmp_path / "r", "--quiet", "--no-tune",
                    "--set", "axes.h.dws.goals.ugf_hz=[900, 1000]"], capsys)
    assert "Traceback" not in err
    assert rc == 1, err
    assert (tmp_path / "r" / "index.html").exists()


def test_montecarlo_refuses_a_users_folder(files, capsys):
    rc, err = _run(["montecarlo", SPEC, "-n", "2", "-o", files["user"]], capsys)
    assert rc == 2 and "thesis.tex" in err and "Traceback" not in err
    assert sorted(q.name for q in files["user"].iterdir()) == ["thesis.tex"]
