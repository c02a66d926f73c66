"""Atomic outputs: nothing half-written, normal permissions."""

import pytest


def test_atomic_outputs_have_normal_permissions(tmp_path):
    import os
    import stat

    from nestdesign.atomic import atomic_directory, atomic_write_text

    mask = os.umask(0o022)
    try:
        f = atomic_write_text(tmp_path / "a.txt", "x")
        with atomic_directory(tmp_path / "d") as d:
            (d / "b.txt").write_text("y")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(f.stat().st_mode) == 0o644
    assert stat.S_IMODE((tmp_path / "d").stat().st_mode) == 0o755
    assert (tmp_path / "d" / "b.txt").read_text() == "y"


def test_atomic_directory_leaves_nothing_on_failure(tmp_path):
    from nestdesign.atomic import atomic_directory

    target = tmp_path / "report"
    with pytest.raises(RuntimeError):
        with atomic_directory(target) as d:
            (d / "half.html").write_text("<html>")
            raise RuntimeError("boom")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ outputs never destroy


def test_folder_with_a_users_file_is_refused_and_kept(tmp_path):
    from nestdesign.atomic import atomic_directory
    from nestdesign.errors import OutputError

    target = tmp_path / "out"
    target.mkdir()
    (target / "thesis.tex").write_text("my thesis")
    with pytest.raises(OutputError, match=r"thesis\.tex"):
        with atomic_directory(target) as d:
            (d / "design.json").write_text("{}")
    assert (target / "thesis.tex").read_text() == "my thesis"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary left


def test_a_file_where_the_folder_goes_is_refused(tmp_path):
    from nestdesign.atomic import check_output_folder
    from nestdesign.errors import OutputError

    f = tmp_path / "afile"
    f.write_text("keep")
    with pytest.raises(OutputError, match="not a folder"):
        check_output_folder(f)
    assert f.read_text() == "keep"


def test_own_folder_is_replaced_as_a_whole_without_stale_files(tmp_path):
    import json

    from nestdesign.atomic import MARKER, atomic_directory

    target = tmp_path / "out"
    with atomic_directory(target) as d:
        (d / "a.h").write_text("old design")
        (d / "design.json").write_text("1")
    assert json.loads((target / MARKER).read_text())["entries"] == ["a.h", "design.json"]
    with atomic_directory(target) as d:
        (d / "design.json").write_text("2")
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "design.json"]  # a.h is gone
    assert (target / "design.json").read_text() == "2"


def test_own_folder_with_an_added_user_file_is_refused(tmp_path):
    from nestdesign.atomic import atomic_directory, check_output_folder
    from nestdesign.errors import OutputError

    target = tmp_path / "out"
    with atomic_directory(target) as d:
        (d / "design.json").write_text("1")
    (target / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"notes\.txt"):
        check_output_folder(target)


def test_stale_temporaries_of_dead_processes_are_cleaned(tmp_path):
    import os
    import subprocess
    import sys

    from nestdesign.atomic import atomic_directory

    # a pid that is certainly dead: a finished child
    child = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = int(child.stdout)
    stale = tmp_path / f".out.{dead}.abc123.tmp"
    (stale / "sub").mkdir(parents=True)
    legacy = tmp_path / ".out.k2j3h4.tmp"  # left by an older version (no pid)
    legacy.mkdir()
    live = tmp_path / f".out.{os.getpid()}.zzz.tmp"  # our own, in progress: kept
    live.mkdir()
    other = tmp_path / ".other.123.tmp"  # another target's: not ours to judge
    other.mkdir()
    with atomic_directory(tmp_path / "out") as d:
        (d / "x").write_text("1")
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(["out", live.name, other.name])
