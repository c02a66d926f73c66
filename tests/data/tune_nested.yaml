# Test spec for the tuner: two nested loops per axis (DWS-FSM inside SAA-AOCS), analytic plants
# from the physics sheet (FSM closed-loop fit; hexapod + AOCS chain with CIC4, ZOH, 0.1 s delay).
schema: nestdesign-spec
schema_version: 1
name: tune-nested
axes:
  h:
    dws:
      fs_hz: 19531.25
      computation_delay_samples: 0.5
      plant:
        - {type: zpk, poles_hz: [{f_hz: 838.0, q: 0.9615}], k: 27723600.0, delay_s: 3.478e-4}
      compensator:
        - {type: gain, k: {value: 700.0, min: 50.0, max: 5000.0}}
        - {type: integrator}
        - {type: lowpass, f_hz: {value: 3000.0, min: 500.0, max: 9000.0}}
      goals: {ugf_hz: [100.0, 115.0], pm_min_deg: 45, gm_min_db: 6}
    aocs:
      fs_hz: 2.384186
      plant:
        - {type: decimator, kind: cic, order: 4, fs_hz: 2.384186}
        - {type: delay, delay_s: 0.1}
        - {type: lowpass, f_hz: 0.2056}
        - {type: closed_loop, loop: dws, function: T}
      compensator:
        - {type: gain, k: {value: 0.4, min: 0.01, max: 10.0}}
        - {type: integrator}
        - {type: lead_lag, f_zero_hz: {value: 0.05, min: 0.005, max: 0.5}, f_pole_hz: {value: 0.2, min: 0.02, max: 1.0}}
      goals: {ugf_hz: [0.055, 0.070], pm_min_deg: 45, gm_min_db: 6}
  v:
    dws:
      fs_hz: 19531.25
      computation_delay_samples: 0.5
      plant:
        - {type: zpk, poles_hz: [{f_hz: 905.0, q: 1.1}], k: 32334000.0, delay_s: 3.478e-4}
      compensator:
        - {type: gain, k: {value: 700.0, min: 50.0, max: 5000.0}}
        - {type: integrator}
        - {type: lowpass, f_hz: {value: 3000.0, min: 500.0, max: 9000.0}}
      goals: {ugf_hz: [100.0, 115.0], pm_min_deg: 45, gm_min_db: 6}
    aocs:
      fs_hz: 2.384186
      plant:
        - {type: decimator, kind: cic, order: 4, fs_hz: 2.384186}
        - {type: delay, delay_s: 0.1}
        - {type: lowpass, f_hz: 0.3693}
        - {type: closed_loop, loop: dws, function: T}
      compensator:
        - {type: gain, k: {value: 0.4, min: 0.01, max: 10.0}}
        - {type: integrator}
        - {type: lead_lag, f_zero_hz: {value: 0.05, min: 0.005, max: 0.5}, f_pole_hz: {value: 0.2, min: 0.02, max: 1.0}}
      goals: {ugf_hz: [0.055, 0.070], pm_min_deg: 45, gm_min_db: 6}
