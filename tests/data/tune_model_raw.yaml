# Tuner test: the DWS-FSM loop on a fitted model that also names its raw measurement, so the
# verification checks every goal on both (goals on the raw data are reported as <goal>@raw).
schema: nestdesign-spec
schema_version: 1
name: tune-model-raw
axes:
  h:
    dws:
      fs_hz: 19531.25
      computation_delay_samples: 0.5
      plant:
        - {type: model, path: ../../plants/dws_fsm_h.yaml, measurement: ../../plants/dws_fsm_h.txt}
      compensator:
        - {type: gain, k: {value: 600.0, min: 100.0, max: 3000.0}}
        - {type: integrator}
        - {type: lowpass, f_hz: {value: 3000.0, min: 500.0, max: 9000.0}}
      goals: {ugf_hz: [100.0, 115.0], pm_min_deg: 45, gm_min_db: 6}
