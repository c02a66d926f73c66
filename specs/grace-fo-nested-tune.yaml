# Tuning example: the GRACE-FO-like nested loops of grace-fo-nested.yaml with tunable
# compensators and the issue's goals.  `nestdesign tune specs/grace-fo-nested-tune.yaml -o OUT`
# then `nestdesign analyze OUT/tuned.yaml` confirms every goal.
#
# Goals: DWS-FSM UGF 100-115 Hz, PM >= 45 deg, GM >= 6 dB; SAA-AOCS UGF 55-70 mHz, PM >= 45 deg.
# The pointing ASD <= 100 nrad/rtHz x NSF(f) is reachable on 2-100 mHz (the DWS sensor noise
# followed by T_dws sets the floor at ~3 nrad/rtHz x sqrt(1 + (20 mHz/f)^2), below the mask
# there); it is checked as a hard requirement on that band (requirements.pointing.goal).
+inherit: grace-fo-nested.yaml
name: grace-fo-nested-tune
description: tunable DWS (integrator + PI zero + roll-off) and AOCS (integrator + lead/lag) compensators
axes:
  h:
    dws:
      compensator:
        - {type: gain, k: {value: 600.0, min: 100.0, max: 3000.0}}
        - {type: integrator}
        - {type: pi, f_zero_hz: {value: 2.0, min: 0.1, max: 20.0}}
        - {type: lowpass, f_hz: {value: 2000.0, min: 400.0, max: 8000.0}}
      goals: {ugf_hz: [100.0, 115.0], pm_min_deg: 45, gm_min_db: 6}
    aocs:
      compensator:
        - {type: gain, k: {value: 0.4, min: 0.05, max: 2.0}}
        - {type: integrator}
        - {type: lead_lag, f_zero_hz: {value: 0.1, min: 0.01, max: 1.0}, f_pole_hz: {value: 0.3, min: 0.02, max: 1.1}}
      goals: {ugf_hz: [0.055, 0.070], pm_min_deg: 45, gm_min_db: 6}
  v:
    dws:
      compensator:
        - {type: gain, k: {value: 600.0, min: 100.0, max: 3000.0}}
        - {type: integrator}
        - {type: pi, f_zero_hz: {value: 2.0, min: 0.1, max: 20.0}}
        - {type: lowpass, f_hz: {value: 2000.0, min: 400.0, max: 8000.0}}
      goals: {ugf_hz: [100.0, 115.0], pm_min_deg: 45, gm_min_db: 6}
    aocs:
      compensator:
        - {type: gain, k: {value: 0.4, min: 0.05, max: 2.0}}
        - {type: integrator}
        - {type: lead_lag, f_zero_hz: {value: 0.1, min: 0.01, max: 1.0}, f_pole_hz: {value: 0.3, min: 0.02, max: 1.1}}
      goals: {ugf_hz: [0.055, 0.070], pm_min_deg: 45, gm_min_db: 6}
requirements:
  pointing:
    goal: true
tuning:
  objective: {type: max_low_freq_gain}
  starts: 4
  seed: 0
