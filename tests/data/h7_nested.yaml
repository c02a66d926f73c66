# Test spec for the report/plot tests (helper H7): one axis, DWS-FSM inside SAA-AOCS, analytic plants
# from the physics sheet (sections 1.4, 1.5 and 3.2), with a pointing requirement so that the budget
# figure and the FSM-only comparison have something to show.
schema: nestdesign-spec
schema_version: 1
name: h7-nested
description: h axis, DWS-FSM (19.5 kHz) inside SAA-AOCS (2.38 Hz), pure integrators
axes:
  h:
    dws:
      fs_hz: 19531.25
      computation_delay_samples: 0.5
      plant:
        - type: zpk
          poles_hz: [{f_hz: 838.0, q: 0.9615}]
          k: 27723600.0
          delay_s: 3.478e-4
      compensator:
        - {type: gain, k: {value: 703.5, min: 50.0, max: 5000.0}}
        - {type: integrator}
      goals:
        ugf_hz: [90.0, 115.0]
        pm_min_deg: 45
        gm_min_db: 6
        s_bounds:
          - {f_hz: 1.0, max_db: -30}
    aocs:
      fs_hz: 2.384185791015625
      plant:
        - {type: closed_loop, loop: dws}
        - {type: decimator, kind: cic, order: 4, fs_hz: 2.384185791015625}
        - {type: delay, delay_s: 0.1}
        - {type: lowpass, f_hz: 0.2056}
      compensator:
        - {type: gain, k: {value: 0.4456, min: 0.01, max: 5.0}}
        - {type: integrator}
      goals:
        ugf_hz: [0.055, 0.070]
        pm_min_deg: 40
        s_bounds:
          - {band_hz: [1.0e-4, 4.5e-4], max_db: -40}
requirements:
  pointing:
    mask: {level_rad_rthz: 1.0e-7, f_c_hz: 3.0e-3, band_hz: [1.0e-3, 1.0]}
    rms_band_hz: [3.0e-3, 0.1]
    sources:
      jitter: {asd: {model: grace_fo_jitter, a0: 1.0e-2}, through: [S.dws, S.aocs]}
      dws_noise: {asd: {model: dws_noise, level: 5.0e-9, f_corner_hz: 1.0e-2}, through: [T.dws]}
