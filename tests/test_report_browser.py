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

import pytest  # noqa: E402

from nestdesign import report as rep  # noqa: E402
from nestdesign.spec import load_spec  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NESTED = ROOT / "tests" / "data" / "h7_nested.yaml"

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

pytestmark = [pytest.mark.browser,
              pytest.mark.skipif(CHROMIUM is None, reason="no chromium/chromium-browser binary")]

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars"]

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
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args], capture_output=True,
                          text=True, timeout=180)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    d = tmp_path_factory.mktemp("browser")
    result = rep.write_report(rep.assemble_inputs(load_spec(NESTED)), d / "report")
    html = result.index_html.read_text(encoding="utf-8")
    probe = d / "probe.html"  # a copy with the checking script; the shipped page has no script
    probe.write_text(html.replace("</body>", CHECK_SCRIPT + "</body>"), encoding="utf-8")
    dom = _chromium(["--virtual-time-budget=10000", "--dump-dom", probe.as_uri()], d / "profile1")
    shot = result.directory / "screenshot.png"
    _chromium(["--window-size=1280,4000", f"--screenshot={shot}", result.index_html.as_uri()], d / "profile2")
    return result, html, dom, shot


def test_every_image_loads_in_chromium(rendered):
    _, html, dom, _ = rendered
    assert dom.returncode == 0, dom.stderr[-2000:]
    n = html.count("<img ")
    assert n == 7
    m = re.search(r'<div id="img-check">images=(\d+) broken=(\d+)</div>', dom.stdout)
    assert m is not None, dom.stdout[-2000:]
    assert (int(m.group(1)), int(m.group(2))) == (n, 0)
    assert dom.stdout.count('data-loaded="yes"') == n


def test_summary_table_is_rendered(rendered):
    _, _, dom, _ = rendered
    table = re.search(r'<table id="summary-table">(.*?)</table>', dom.stdout, re.S)
    assert table is not None
    rows = re.findall(r"<tr[^>]*>", table.group(1))
    assert len(rows) == 1 + 10  # header + 9 loop goals + the pointing mask
    assert "✓" in table.group(1)


def test_screenshot_is_written(rendered):
    *_, shot = rendered
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 50_000
