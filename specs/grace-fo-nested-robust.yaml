# Robust tuning example: grace-fo-nested-tune.yaml tuned so that every hard goal holds on 16 plant
# draws from the fits' covariances (and the matrices' fitted sigma), verified by the Monte-Carlo
# yield on 200 fresh draws.  `nestdesign tune specs/grace-fo-nested-robust.yaml -o OUT` writes the
# robust design and OUT/robust.json with the nominal design's yield beside it.
# Measured (issue 16, load ~25 on 2 cores, verify_samples 100): nominal yield 0.66 [0.56, 0.75],
# robust (one back-off round, all 16 scenarios met) 0.93 [0.86, 0.97] -- short of 0.95: the max
# over N scenarios bounds about 1 - 1/(N+1) of the draws per active goal, so with ~4 active goals
# a 0.95 yield needs N of order 80 scenarios.
+inherit: grace-fo-nested-tune.yaml
name: grace-fo-nested-robust
description: grace-fo-nested-tune with scenario constraints over 16 plant draws (tuning.robust)
tuning:
  robust: {samples: 16, yield: 0.95, seed: 1, verify_samples: 200}
