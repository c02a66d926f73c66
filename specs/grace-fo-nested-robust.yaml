# Robust tuning example: grace-fo-nested-tune.yaml tuned so that every hard goal holds on 16 plant
# draws from the fits' covariances (and the matrices' fitted element covariance), verified by the Monte-Carlo
# yield on 200 fresh draws.  `nestdesign tune specs/grace-fo-nested-robust.yaml -o OUT` writes the
# robust design and OUT/robust.json with the nominal design's yield beside it.
# Measured 2026-12-22 (load ~5 on 2 cores, 2 dask workers; see BENCHMARKS.md): nominal yield
# 0.635 [0.564, 0.702], robust 1.000 [0.982, 1.000] on the same 200 fresh draws (seed 2), after
# one back-off round (PM +0.03-0.16 deg, UGF upper limits -0.1 to -0.8 %) sized by the scenarios'
# prediction bound; the robust design met all 16 scenarios and 64/64 augmentation draws.
+inherit: grace-fo-nested-tune.yaml
name: grace-fo-nested-robust
description: grace-fo-nested-tune with scenario constraints over 16 plant draws (tuning.robust)
tuning:
  robust: {samples: 16, yield: 0.95, seed: 1, verify_samples: 200}
