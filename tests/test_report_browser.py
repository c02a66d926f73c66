"""Render index.html in headless Chromium: every image loads, the summary table is there (marked ``browser``).

Skipped when no ``chromium`` / ``chromium-browser`` binary is on PATH.  The page is opened from a
``file://`` URL with networking disabled; a small script appended to a copy of the page marks each
<img> as loaded or broken once the window's load event fired, and ``--dump-dom`` prints the result.
A screenshot is saved beside the report (``screenshot.png``) for a human to look at.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import pytest

import nestdesign.report as rep
from nestdesign.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SINGLE = ROOT / "specs" / "single-loop.yaml"
EXAMPLE = ROOT / "reports" / "grace-fo-nested" / "index.html"  # the committed example report

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(CHROMIUM is None, reason="no chromium/chromium-browser binary"),
]

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--hide-scrollbars",
]

CHECK_SCRIPT = """
<script>
window.addEventListener("load", function () {
  var imgs = document.getElementsByTagName("img"), broken = 0;
  for (var i = 0; i < imgs.length; i++) {
    var ok = imgs[i].complete && imgs[i].naturalWidth > 0;
    imgs[i].setAttribute("data-loaded", ok ? "yes" : "no");
    if (!ok) broken++;
  }
  var m = document.createElement("div");
  m.id = "img-check";
  m.textContent = "images=" + imgs.length + " broken=" + broken;
  document.body.appendChild(m);
});
</script>
"""


def _chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )


def _probe(html: str, d: Path, name: str) -> subprocess.CompletedProcess:
    """Dump the DOM of a copy of the page with the image-checking script appended."""
    probe = d / f"{name}.html"  # the shipped page has no script; the copy does
    probe.write_text(html.replace("</body>", CHECK_SCRIPT + "</body>"), encoding="utf-8")
    return _chromium(
        ["--virtual-time-budget=10000", "--dump-dom", probe.as_uri()], d / f"profile-{name}"
    )


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    d = tmp_path_factory.mktemp("browser")
    result = rep.write_report(rep.assemble_inputs(load_spec(SINGLE)), d / "report")
    html = result.index_html.read_text(encoding="utf-8")
    dom = _probe(html, d, "fresh")
    shot = result.directory / "screenshot.png"
    _chromium(
        ["--window-size=1280,4000", f"--screenshot={shot}", result.index_html.as_uri()],
        d / "profile-shot",
    )
    return result, html, dom, shot


def _image_check(html: str, dom: subprocess.CompletedProcess) -> int:
    assert dom.returncode == 0, dom.stderr[-2000:]
    n = html.count("<img ")
    m = re.search(r'<div id="img-check">images=(\d+) broken=(\d+)</div>', dom.stdout)
    assert m is not None, dom.stdout[-2000:]
    assert (int(m.group(1)), int(m.group(2))) == (n, 0)
    assert dom.stdout.count('data-loaded="yes"') == n
    return n


def _summary_rows(dom: subprocess.CompletedProcess) -> str:
    table = re.search(r'<table id="summary-table">(.*?)</table>', dom.stdout, re.DOTALL)
    assert table is not None
    return table.group(1)


def test_every_image_loads_in_chromium(rendered):
    _, html, dom, _ = rendered
    assert _image_check(html, dom) == 3  # Bode, Nyquist, S/T of the one loop


def test_summary_table_is_rendered(rendered):
    _, _, dom, _ = rendered
    table = _summary_rows(dom)
    assert (
        len(re.findall(r"<tr[^>]*>", table)) == 1 + 6
    )  # header + stable, UGF, PM, GM, modulus, s_bounds
    assert table.count("✓") == 6


def test_screenshot_is_written(rendered):
    *_, shot = rendered
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000


def test_committed_example_report_renders(tmp_path):
    html = EXAMPLE.read_text(encoding="utf-8")
    dom = _probe(html, tmp_path, "example")
    n = _image_check(html, dom)
    assert n == len(list((EXAMPLE.parent / "figures").glob("*.png")))
    assert (
        "all 20 goals met" in dom.stdout and len(re.findall(r"<tr", _summary_rows(dom))) == 1 + 20
    )
