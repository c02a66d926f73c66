"""The exported C header + reference DF2T routine, compiled with cc, against scipy's sosfilt."""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import scipy.signal as sg

from nestdesign.export import module_name, write_coefficients

DESIGN_PATH = Path(__file__).parent / "data" / "design_example.json"
CC = shutil.which("cc")

MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include "coefficients.h"
#include "nestdesign_df2t.c"

int main(int argc, char **argv)
{
    size_t n = (size_t)atol(argv[1]);
    double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y);
    if (fread(x, sizeof *x, n, stdin) != n) return 3;
%s
    return 0;
}
"""

ONE = r"""
    {
        double st[%(id)s_N_SECTIONS][2] = {{0}};
        nd_sos_df2t(%(id)s_SOS, %(id)s_N_SECTIONS, st, x, y, n / 2);
        nd_sos_df2t(%(id)s_SOS, %(id)s_N_SECTIONS, st, x + n / 2, y + n / 2, n - n / 2);
        fwrite(y, sizeof *y, n, stdout);
    }
"""


@pytest.mark.skipif(CC is None, reason="no C compiler (cc) on PATH")
def test_compiled_reference_filter_matches_sosfilt(tmp_path):
    res = write_coefficients(DESIGN_PATH, tmp_path, ["c"])
    loops = res.coefficients.loops
    body = "".join(ONE % {"id": module_name(n)} for n in loops)
    (tmp_path / "main.c").write_text(MAIN % body)
    exe = tmp_path / "filt"
    subprocess.run([CC, "-std=c99", "-O2", "-ffp-contract=off", "-Wall", "-Werror", "-o", str(exe),
                    str(tmp_path / "main.c")], check=True, cwd=tmp_path, capture_output=True)
    n = 3001
    rng = np.random.default_rng(8)
    # noise plus a slow drift for the integrators
    x = rng.standard_normal(n) + np.sin(np.arange(n) * 0.01)
    run = subprocess.run([str(exe), str(n)], input=x.astype("<f8").tobytes(), capture_output=True,
                         check=True)
    y = np.frombuffer(run.stdout, dtype="<f8").reshape(len(loops), n)
    for row, (name, lc) in zip(y, loops.items()):
        ref = sg.sosfilt(lc.sos, x)  # the state carried across the two calls must not matter
        scale = np.max(np.abs(ref))
        assert scale > 0
        assert np.max(np.abs(row - ref)) <= 1e-12 * scale, name
