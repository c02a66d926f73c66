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
  date: '2026-12-14T01:29:05+00:00'
  settings: {band_hz: null}
  sources:
    '00': {path: plants/fsm_from_hex_hh.txt, sha256: 25a216b7bc1b40252c2ac60f6d9dc974e34b2db86f3927cf3ad8f679c7741c5f}
    '01': {path: plants/fsm_from_hex_hv.txt, sha256: 1c21205b4ab53338ee25adb53424429e808ee30bba10702b3f76ec8ca3538db6}
    '10': {path: plants/fsm_from_hex_vh.txt, sha256: 37e7044ebf98cb4413c1442903979783f9836d3fe04f5c8d7898752da2daba8e}
    '11': {path: plants/fsm_from_hex_vv.txt, sha256: 0196f6ebb6f0b877c6bf0fd4ea508948aec9272f44d7f1d1397e8c105cd4249c}
