# The paper's lab as a measurement chain: grace-fo-nested.yaml plus the out-of-loop QPR2 read-out,
# the in-air / thermally uncontrolled environment, the imperfect jitter hexapod (HXP2) and the
# SAA-dependent DWS offset, calibrated so that `nestdesign simulate` shows what the paper states.
#
# Every number below is an ESTIMATE [E] fitted to one paper statement [P] (Wei et al.); nothing
# here was measured.  docs/usage/simulate.md lists which outputs are calibrated and which are
# predictions.
#   environment 60 nrad/rtHz x sqrt(1 + (3 mHz/f)^2)  [E] <- [P] "pointing stability ... below
#       100 nrad/rtHz except 2-3 mHz", "limited by thermal fluctuations below 3 mHz", in air
#   qpr2_noise 5 nrad/rtHz white, gain error 1 %      [E] <- [P] "out-of-loop DWS signals from QPR2";
#       QPR1/QPR2 "nearly identical"
#   dws_offset_coupling h / v                          [E] <- [P] nested gain 6.9 dB (h) / 4.9 dB (v)
#       over 3 mHz..UGF, and "two orders of magnitude" of jitter suppression below 20 mHz
#   jitter_hexapod: 1 urad steps                       [E] <- [P] HXP2 "limited by the hexapod's
#       motion precision" (same model as the AOCS hexapod)
+inherit: grace-fo-nested.yaml
name: grace-fo-nested-lab
description: the paper's lab chain (QPR2, environment, HXP2 imperfections), calibrated estimates
simulation:
  dws_offset_coupling: {h: 1.5e-3, v: 1.1e-3}
  jitter_hexapod: {quantum_rad: 1.0e-6, backlash_rad: 2.0e-6, rate_limit_rad_s: 1.0e-2, enabled: true}
  readout:
    environment: {model: power_law, level: 6.0e-8, f_corner_hz: 3.0e-3, alpha: 2}
    qpr2_noise: {model: white, level: 5.0e-9}
    qpr2_gain_error: 0.01
