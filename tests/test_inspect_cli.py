"""``nestdesign inspect``: per-file report, pair de-duplication, error lines, --plot."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from nestdesign.cli import main

from _fixtures import DATA, REALDATA


def _run(capsys, *args):
    rc = main(["inspect", *map(str, args)])
    out, err = capsys.readouterr()
    return rc, out, err


def _blocks(out: str) -> dict[str, str]:
    blocks, cur = {}, None
    for line in out.splitlines():
        if not line.startswith("  "):
            cur = line.rsplit("/", 1)[-1]
            blocks[cur] = ""
        elif cur:
            blocks[cur] += line + "\n"
    return blocks


def test_fixture_report_fields(capsys):
    rc, out, err = _run(capsys, DATA / "tfsent.dat", DATA / "tfsent.par", DATA / "gen_reim.csv")
    assert rc == 0 and err == ""
    b = _blocks(out)
    assert set(b) == {"tfsent.dat", "gen_reim.csv"}  # the pair is reported once
    t = b["tfsent.dat"]
    assert "format:    sr785-tfsr785" in t
    assert "points:    12 (22 rows in file)" in t
    assert "band:      79.4328 Hz - 1 kHz" in t
    assert "dropped:   5 row(s) (data rows 1-5): sentinel" in t
    assert "dropped:   4 row(s) (data rows 6-9): held bins" in t
    assert "dropped:   1 row(s) (data rows 22): wrap row" in t
    g = b["gen_reim.csv"]
    assert re.search(r"coherence: min 0\.9, median 0\.945, max 0\.99", g)
    assert "averages:  12" in g
    assert re.search(r"magnitude: -0\.04321 \.\. 19\.96 dB", g)


def test_errors_are_one_line_each_and_exit_2(capsys):
    rc, out, err = _run(capsys, DATA / "srm_fft.txt", DATA / "ag.par", DATA / "srm_reim.txt")
    assert rc == 2
    lines = err.strip().splitlines()
    assert len(lines) == 2
    assert lines[0].startswith(f"error: {DATA / 'srm_fft.txt'}: ") and '"FFT"' in lines[0]
    assert lines[1].startswith(f"error: {DATA / 'ag.par'}: ") and "Agilent 4395A" in lines[1]
    assert "srm_reim.txt" in out  # the good file is still reported
    assert "Traceback" not in err


def test_missing_file_exit_2_no_traceback():
    p = subprocess.run([sys.executable, "-m", "nestdesign.cli", "inspect", "no/such.txt"],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.strip() == "error: no/such.txt: file not found"


def test_plot_writes_png(tmp_path, capsys):
    out_png = tmp_path / "raw.png"
    rc, out, _ = _run(capsys, DATA / "srm_dbdeg.txt", DATA / "tf5.dat", "--plot", out_png)
    assert rc == 0
    assert out_png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"plot: {out_png}" in out


@pytest.mark.skipif(not (REALDATA / "sr785").is_dir(), reason="../shared/realdata not present")
def test_real_files_glob(capsys):
    files = sorted((REALDATA / "sr785").iterdir())
    rc, out, err = _run(capsys, *files)
    assert rc == 0 and err == ""
    b = _blocks(out)
    assert len(b) == 4  # three .dat/.par pairs reported once each, plus the SRmeasure file
    assert "points:    100 (100 rows in file)" in b["ninoc0_zero_data.txt"]
    assert "points:    100 (101 rows in file)" in b["gautamvenugopalan_labutils_CM_OL.dat"]
    assert "points:    100 (101 rows in file)" in b["gautamvenugopalan_labutils_MCin2_30Apr2014.dat"]
    p = b["gautamvenugopalan_labutils_pdhBoxOLTF.dat"]
    assert "dropped:   97 row(s) (data rows 1-97): sentinel" in p
    assert "dropped:   7 row(s) (data rows 98-104): held bins" in p
    assert "points:    396 (501 rows in file)" in p
