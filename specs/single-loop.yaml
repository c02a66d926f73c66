# A small single-loop example: the horizontal DWS-FSM loop on an analytic plant.
# Plant: the compact ASS-FSM closed-loop fit of the physics sheet §1.4 (838 Hz, zeta 0.52,
# 274 us effective delay) seen through a normalised DWS (1 rad/rad) with the phasemeter delay
# minus one controller sample (the sampled-data view adds ZOH + half a sample of computation).
schema: nestdesign-spec
schema_version: 1
name: single-loop
description: DWS-FSM loop (h) on the compact analytic FSM model, pure integrator + roll-off
axes:
  h:
    dws:
      fs_hz: 19531.25            # 80 MHz / 2^12
      computation_delay_samples: 0.5
      plant:
        - type: zpk
          poles_hz: [{f_hz: 838.0, q: 0.9615}]   # Q = 1/(2 zeta), zeta = 0.52
          k: 27723600.0                          # (2 pi 838)^2: unit DC gain
          delay_s: 3.478e-4                      # 274 us + 125 us - 51.2 us
      compensator:
        - {type: gain, k: {value: 700.0, min: 50.0, max: 5000.0}}
        - {type: integrator}
        - {type: lowpass, f_hz: {value: 3000.0, min: 500.0, max: 9000.0}}
      goals:
        ugf_hz: [90.0, 115.0]
        pm_min_deg: 45
        gm_min_db: 6
        modulus_margin_min: 0.5
        s_bounds:
          - {f_hz: 1.0, max_db: -30}
