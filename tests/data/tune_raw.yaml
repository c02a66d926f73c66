# Tuner test on raw FRD: the DWS-FSM loop with the plant given only as a (synthetic) SR785 file.
schema: nestdesign-spec
schema_version: 1
name: tune-raw
axes:
  h:
    dws:
      fs_hz: 19531.25
      computation_delay_samples: 0.5
      plant:
        - {type: measurement, path: ../../plants/dws_fsm_h.txt}
      compensator:
        - {type: gain, k: {value: 500.0, min: 50.0, max: 5000.0}}
        - {type: integrator}
        - {type: lowpass, f_hz: {value: 3000.0, min: 500.0, max: 9000.0}}
      goals:
        ugf_hz: [90.0, 140.0]
        pm_min_deg: 45
        gm_min_db: 6
