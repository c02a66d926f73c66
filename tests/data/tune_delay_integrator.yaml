# Analytic tuning test: C = k/s on P = exp(-s tau), tau = 1 ms, continuous loop.
# PM = 90 deg - w_c tau, so PM >= 45 deg caps the crossover at w_c = pi/(4 tau) = 785.398 rad/s
# (125 Hz); maximising the low-frequency gain (k) puts it exactly there.  GM there: 6.02 dB.
schema: nestdesign-spec
schema_version: 1
name: delay-integrator
axes:
  h:
    dws:
      f_min_hz: 0.1
      f_max_hz: 100000.0
      plant:
        - {type: delay, delay_s: 0.001}
      compensator:
        - {type: gain, k: {value: 400.0, min: 10.0, max: 5000.0}}
        - {type: integrator}
      goals:
        ugf_hz: [50.0, 200.0]
        pm_min_deg: 45
        gm_min_db: 5
