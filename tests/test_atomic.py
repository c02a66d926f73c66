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
