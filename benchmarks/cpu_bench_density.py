"""``cpu_bench.py tune`` with the tuner's dense GM band set to N points per decade (like-for-like).

The pre-move tree (c53b058) sampled the decade above the UGF range at 120 points per decade; issue
13 raised it to 400 (``nestdesign.tuning.problem.TUNE_DENSE_POINTS_PER_DECADE``).  Running the new
tree at the old density separates what the move costs from what the denser problem costs::

    (cd $REPO && OPENBLAS_NUM_THREADS=1 PYTHONPATH=$REPO python benchmarks/cpu_bench_density.py 120)
"""
import runpy
import sys
from pathlib import Path

import nestdesign.tuning.problem as problem

problem.TUNE_DENSE_POINTS_PER_DECADE = int(sys.argv[1])
bench = str(Path(__file__).with_name("cpu_bench.py"))
sys.argv = [bench, "tune"]
runpy.run_path(bench, run_name="__main__")
