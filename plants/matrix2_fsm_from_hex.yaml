# nestdesign coupling matrix
schema: nestdesign-matrix
schema_version: 1
name: matrix2_fsm_from_hex
matrix:
- [-0.4996735760416937, -0.018034054143720064]
- [0.01887437958325547, -0.55713116414641]
sigma:
- [6.811658826825145e-05, 5.7988853737920604e-05]
- [6.369045814297398e-05, 5.485005966509787e-05]
band_hz: [0.001, 0.3]
rotation_deg: 177.99978345426854
gain: 0.5279432760218109
gain_mismatch: 0.05434184537488209
reflection: false
inverse:
- [-1.9988625266211035, 0.06470216952621417]
- [-0.06771707003680977, -1.7927174980827862]
flatness:
- [0.0024843377135987227, 0.0022196537577575857]
- [0.0020363311947291557, 0.001888145711800468]
chi2_dof: null
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-16T13:59:35+00:00'
  settings: {band_hz: null}
  sources:
    '00': {path: plants/fsm_from_hex_hh.txt, sha256: 1eb343b62258ccc3acebcbf96b90086ff1d33e07fd7180fa765e45db54075fa6}
    '01': {path: plants/fsm_from_hex_hv.txt, sha256: e63d4a2166c20ea8787c0b54ac4cc8929c80a005343673f6de21e48c6d8f1565}
    '10': {path: plants/fsm_from_hex_vh.txt, sha256: 72870b8aacaf87509a59c2ff0540d28a1a9ad9f61edb9e2403ef62e3fe4a37ba}
    '11': {path: plants/fsm_from_hex_vv.txt, sha256: 5d0797ac3f72d416297b5d7fc8d25b898a8f74f6e54f4538380a3501075e3235}
