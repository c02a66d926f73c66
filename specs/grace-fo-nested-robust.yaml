# Robust tuning example: grace-fo-nested-tune.yaml tuned so that every hard goal holds on 16 plant
# draws from the fits' covariances (and the matrices' fitted sigma), verified by the Monte-Carlo
# yield on 200 fresh draws.  `nestdesign tune specs/grace-fo-nested-robust.yaml -o OUT` writes the
# robust design and OUT/robust.json with the nominal design's yield beside it.
+inherit: grace-fo-nested-tune.yaml
name: grace-fo-nested-robust
description: grace-fo-nested-tune with scenario constraints over 16 plant draws (tuning.robust)
tuning:
  robust: {samples: 16, yield: 0.95, seed: 1, verify_samples: 200}
