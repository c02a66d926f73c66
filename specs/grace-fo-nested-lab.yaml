# The paper's lab as a measurement chain: grace-fo-nested.yaml plus the out-of-loop QPR2 read-out,
# the in-air / thermally uncontrolled environment, the imperfect jitter hexapod (HXP2), the
# SAA-dependent DWS offset and the lab bench's TTL factors, calibrated so that `nestdesign simulate`
# shows what the paper states.
#
# Every number below is an ESTIMATE [E] fitted to one paper statement [P] (Wei et al.); nothing
# here was measured.  docs/usage/simulate.md lists which outputs are calibrated and which are
# predictions.
#   environment 60 nrad/rtHz x sqrt(1 + (3 mHz/f)^2)  [E] <- [P] "pointing stability ... below
#       100 nrad/rtHz except 2-3 mHz", "limited by thermal fluctuations below 3 mHz", in air
#   qpr2_noise 5 nrad/rtHz white, gain error 1 %      [E] <- [P] "out-of-loop DWS signals from QPR2";
#       QPR1/QPR2 "nearly identical"
#   dws_offset_coupling h 1.49e-3 / v 1.10e-3          [E] <- [P] nested gain 6.9 dB (h) / 4.9 dB (v)
#       over 3 mHz..UGF (solved on the analysis budget, which agrees with the simulation to ~3 %;
#       24 h, seeds 0-4: 6.92 / 4.90 dB median)
#   hexapod (HXP1, the AOCS) 5 urad steps, 20 urad backlash  [E] <- [P] "attitude angles ...
#       suppressed by SAA-AOCS loops within a range of +-40 urad, constrained by the hexapod's
#       motion precision"; it also sets the TTL crossover ([P] "increase in TTL coupling above 30 mHz")
#   jitter_hexapod: 1 urad steps                       [E] <- [P] HXP2 "limited by the hexapod's
#       motion precision" (same model as the AOCS hexapod)
#   ttl a1 0.15 um/rad, b1 -0.09 um/rad                [E] <- [P] "TTL coupling was suppressed to
#       below 10 pm/rtHz" (nested); the sheet's ratio b1/a1 = -0.6 kept.  The paper takes its
#       factors from Yang et al. 2022 (not readable here); its TTL is LPS(measured attitude), the
#       attitude being Matrix2 x the FSM angles (requirements.ttl.attitude: measured)
#   ttl a2 2e-4 m/rad^2, b2 1.5e-4 m/rad^2 (lever ~0.4 mm) [E] <- [P] "pivot point of HXP1 aligned
#       with the mirror image of the aperture center", TTL crossover ~30 mHz and the suppression
#       ">= 10x below 6 mHz, >= 100x below 0.45 mHz" (the sheet's 0.3 / 0.2 m/rad^2, a 0.5 m lever,
#       put the crossover at ~80 mHz and the suppression at ~40x / ~400x)
+inherit: grace-fo-nested.yaml
name: grace-fo-nested-lab
description: the paper's lab chain (QPR2, environment, HXP1/HXP2 imperfections, bench TTL), calibrated estimates
requirements:
  ttl: {a1_m_per_rad: 1.5e-7, a2_m_per_rad2: 2.0e-4, b1_m_per_rad: -9.0e-8, b2_m_per_rad2: 1.5e-4, attitude: measured}
  pointing:
    # Every source the simulation draws, with its path to the QPR2 reading (issue 15.7), so that
    # `analyze` and `simulate` tell the same story.  The simulation reads the jitter, DWS and ASS
    # noise from the first source of each ASD model (jitter, dws_noise, ass_noise); `model:
    # simulation` parts read simulation.jitter / simulation.readout, and the path factors
    # dws_offset (simulation.dws_offset_coupling of the axis) and qpr2_gain (1 + qpr2_gain_error)
    # the same numbers the simulation uses.  Pointing error eps = (S.dws - k T.dws) alpha - T.dws n
    # + ..., alpha the bench attitude (S.aocs x jitter nested, the jitter FSM-only), read by QPR2.
    sources:
      jitter: {through: [S.dws, S.aocs, qpr2_gain]}
      dws_offset: {through: [S.aocs, T.dws, dws_offset, qpr2_gain]}  # the SAA-dependent DWS offset
      thrusters: {through: [S.dws, S.aocs, qpr2_gain]}                # Poisson thruster events
      thrusters_offset: {through: [S.aocs, T.dws, dws_offset, qpr2_gain]}
      orbital_lines:    # discrete lines: their power in the rms band (none of n f_orb <= 1.8 mHz is in it)
        asd: {model: simulation, part: orbital_lines}
        through: [S.dws, S.aocs, qpr2_gain]
      orbital_lines_offset:
        asd: {model: simulation, part: orbital_lines}
        through: [S.aocs, T.dws, dws_offset, qpr2_gain]
      dws_noise: {through: [T.dws, qpr2_gain]}
      environment:      # air / thermal angle noise at the in-loop DWS sensor
        asd: {model: simulation, part: environment}
        through: [T.dws, qpr2_gain]
      ass_noise: {through: [S.dws, T.aocs, 2.0, qpr2_gain]}
      ass_noise_offset: # ASS noise moves the bench (AOCS), the offset follows the attitude
        asd: {model: ass_noise, level: 3.0e-9, f_corner_hz: 1.0}
        through: [T.aocs, 2.0, T.dws, dws_offset, qpr2_gain]
      qpr2_noise:       # the out-of-loop read-out itself
        asd: {model: simulation, part: qpr2_noise}
        through: []
simulation:
  dws_offset_coupling: {h: 1.49e-3, v: 1.10e-3}
  hexapod: {quantum_rad: 5.0e-6, backlash_rad: 2.0e-5, rate_limit_rad_s: 1.0e-2}
  jitter_hexapod: {quantum_rad: 1.0e-6, backlash_rad: 2.0e-6, rate_limit_rad_s: 1.0e-2, enabled: true}
  readout:
    environment: {model: power_law, level: 6.0e-8, f_corner_hz: 3.0e-3, alpha: 2}
    qpr2_noise: {model: white, level: 5.0e-9}
    qpr2_gain_error: 0.01
