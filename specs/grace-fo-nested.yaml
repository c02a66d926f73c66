# GRACE-FO-like nested pointing control (the lab set-up of Wei et al., "Nested active pointing
# control for interspacecraft laser interferometry"), both axes, all loops, on the plants in
# plants/ (synthetic SR785 measurements and the models fitted from them; see plants/README.md).
#
# Loops per axis (innermost first):
#   ass  - the FSM's own strain-gauge position loop (vendor, PI E-727 style). It is inside the
#          measured FSM response (plants/dws_fsm_*.txt) and so needs no entry of its own here.
#   dws  - DWS -> FSM setpoint, at 80 MHz / 2^12 = 19.53 kHz; pure integrator K_o/s.
#   aocs - FSM angle -> hexapod attitude, at 80 MHz / 2^25 = 2.384 Hz; pure integrator K_i/s.
# The compensators reproduce the paper's measured loops (physics sheet §1.5, §3.2):
#   DWS-FSM  112.77 Hz / 65.77 deg (h), 98.04 Hz / 49.13 deg (v)
#   SAA-AOCS  67 mHz / 44.25 deg (h),   62 mHz / 54.84 deg (v)
# Delay split: the phasemeter's 125 us (2.5 samples) = 73.8 us inside the measured plant + the
# ZOH half sample + half a sample of computation (computation_delay_samples) added by the loop's
# sampled-data view.
# Uncertainty (nestdesign montecarlo, robust tuning): every fitted plant is drawn from its fit's
# parameter covariance, every matrix from its fitted element covariance (`uncertainty: fit`).
schema: nestdesign-spec
schema_version: 1
name: grace-fo-nested
description: GRACE-FO-like DWS-FSM loops nested in SAA-AOCS loops, both axes (paper reproduction)

matrices:
  m_dws:      # FSM frame -> QPR (DWS) frame, rad DWS per rad FSM, fitted from the 2x2 sweep (5-30 Hz)
    path: ../plants/matrix1_dws.yaml
    uncertainty: fit   # Monte-Carlo: elements ~ N(fit, covariance); the decoupling (inverse) stays nominal
  matrix2:    # hexapod (bench attitude) -> FSM deflection, fitted from the 2x2 sweep (1-300 mHz)
    path: ../plants/matrix2_fsm_from_hex.yaml
    uncertainty: fit

axes:
  h:
    dws: &dws_h
      fs_hz: 19531.25
      computation_delay_samples: 0.5
      plant:
        - {type: model, path: ../plants/dws_fsm_h.yaml, measurement: ../plants/dws_fsm_h.txt, uncertainty: fit}
        - {type: matrix, name: m_dws}                 # optics: FSM -> QPR
        - {type: matrix, name: m_dws, inverse: true}  # Matrix1: QPR -> FSM decoupling
      compensator:
        - {type: gain, k: 703.5}
        - {type: integrator}
      goals:
        ugf_hz: {target: 112.77, tolerance: 0.01}
        pm_min_deg: 45
        gm_min_db: 6
        modulus_margin_min: 0.5
    aocs: &aocs_h
      fs_hz: 2.384185791015625
      computation_delay_samples: 0
      plant:
        - {type: matrix, name: matrix2, inverse: true}   # AOCS: FSM angles -> attitude command
        - {type: model, path: ../plants/hexapod_h.yaml, measurement: ../plants/hexapod_h.txt, uncertainty: fit}
        - {type: matrix, name: matrix2}                  # attitude -> FSM deflection ...
        - {type: closed_loop, loop: dws}                 # ... through the closed DWS loop
        - {type: decimator, kind: cic, order: 4, fs_hz: 2.384185791015625}   # FSM angle to AOCS rate
      compensator:
        - {type: gain, k: 0.4456}
        - {type: integrator}
      goals:
        ugf_hz: {target: 0.067, tolerance: 0.01}
        pm_min_deg: 40
        gm_min_db: 6
  v:
    dws:
      <<: *dws_h
      plant:
        - {type: model, path: ../plants/dws_fsm_v.yaml, measurement: ../plants/dws_fsm_v.txt, uncertainty: fit}
        - {type: matrix, name: m_dws}
        - {type: matrix, name: m_dws, inverse: true}
      compensator:
        - {type: gain, k: 678.5}
        - {type: integrator}
      goals:
        ugf_hz: {target: 98.04, tolerance: 0.01}
        pm_min_deg: 45
        gm_min_db: 6
        modulus_margin_min: 0.4
    aocs:
      <<: *aocs_h
      plant:
        - {type: matrix, name: matrix2, inverse: true}
        - {type: model, path: ../plants/hexapod_v.yaml, measurement: ../plants/hexapod_v.txt, uncertainty: fit}
        - {type: matrix, name: matrix2}
        - {type: closed_loop, loop: dws}
        - {type: decimator, kind: cic, order: 4, fs_hz: 2.384185791015625}
      compensator:
        - {type: gain, k: 0.3972}
        - {type: integrator}
      goals:
        ugf_hz: {target: 0.062, tolerance: 0.01}
        pm_min_deg: 45
        gm_min_db: 6

requirements:
  pointing:
    # the paper's 100 nrad/rtHz x NSF(f) with f_c = 3 mHz, on the GRACE-FO measurement band
    mask: {level_rad_rthz: 1.0e-7, f_c_hz: 3.0e-3, band_hz: [2.0e-3, 0.1]}
    rms_band_hz: {h: [3.0e-3, 0.067], v: [3.0e-3, 0.062]}   # paper eq. (3), 3 mHz ... each axis' AOCS UGF
    sources:
      jitter:      # GRACE-FO-like attitude jitter (physics sheet §4.2), suppressed by both loops
        asd: {model: grace_fo_jitter, a0: 5.0e-5, f0_hz: 1.0e-3, f_lo_hz: 5.0e-5, f2_hz: 2.0e-2}
        through: [S.dws, S.aocs]
      dws_noise:   # DWS sensor noise (§8), followed by the DWS loop
        asd: {model: dws_noise, level: 3.0e-9, f_corner_hz: 2.0e-2}
        through: [T.dws]
      dws_offset:  # SAA-dependent DWS offset: simulation.dws_offset_coupling x attitude (S.aocs x jitter)
        asd: {model: grace_fo_jitter, a0: 5.0e-5, f0_hz: 1.0e-3, f_lo_hz: 5.0e-5, f2_hz: 2.0e-2}
        through: [S.aocs, T.dws, dws_offset]
      thrusters:   # the simulation's Poisson thruster events (simulation.jitter; Campbell's theorem)
        asd: {model: simulation, part: thrusters}
        through: [S.dws, S.aocs]
      thrusters_offset:  # ... and the offset they cause through the attitude
        asd: {model: simulation, part: thrusters}
        through: [S.aocs, T.dws, dws_offset]
      ass_noise:   # ASS (strain gauge) noise read by the AOCS through Matrix2^-1 (x ~2), §8
        asd: {model: ass_noise, level: 3.0e-9, f_corner_hz: 1.0}
        through: [S.dws, T.aocs, 2.0]
  ttl: {a1_m_per_rad: 5.0e-5, a2_m_per_rad2: 0.3, b1_m_per_rad: -3.0e-5, b2_m_per_rad2: 0.2}

simulation:
  duration_s: 86400
  seed: 0
  # The paper: "the DWS offset ... varies with the SAA"; the AOCS loop suppresses that variation.
  # 1e-4 rad of pointing error per rad of attitude is our estimate [E], not a measured value: with
  # it the simulated pointing-stability gain of nesting over 3 mHz..UGF is ~6 dB per axis (the
  # paper: 6.9 dB h, 4.9 dB v); with 0 the gain is ~1.6-1.9 dB (loop suppression alone).
  dws_offset_coupling: 1.0e-4
  hexapod: {quantum_rad: 2.5e-6, backlash_rad: 1.0e-5, rate_limit_rad_s: 1.0e-2}
