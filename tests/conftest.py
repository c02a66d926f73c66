"""Test-session set-up.

Two pytest-xdist workers share the machine's two cores; a multi-threaded BLAS in each would
oversubscribe them (fits then run about 2x slower), so BLAS is single-threaded here.  This must
run before numpy is first imported.
"""

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
