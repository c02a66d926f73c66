# nestdesign coupling matrix
schema: nestdesign-matrix
schema_version: 1
name: matrix1_dws
matrix:
- [19971.924956990235, -969.3845743407254]
- [996.1605895950244, 17513.17198104163]
sigma:
- [1.8115900577760833, 1.8999354109947812]
- [1.833684530721205, 3.5536823835357993]
band_hz: [1.0, 9.5409548]
rotation_deg: 3.001576859885446
gain: 18727.984922926105
gain_mismatch: 0.06550671041941296
reflection: false
inverse:
- [4.993243098305616e-05, 2.7638470293505695e-06]
- [-2.840189084069947e-06, 5.6942669528582936e-05]
flatness:
- [0.028478093482630567, 0.003047289868049908]
- [0.001872155276924161, 0.05602123785020325]
chi2_dof: null
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-14T01:29:05+00:00'
  settings:
    band_hz: [1.0, 10.0]
  sources:
    '00': {path: plants/dws_coupling_hh.txt, sha256: 9a28aa0665301fd2689190c3277b659966a760ea553947fda7e2cae718398e46}
    '01': {path: plants/dws_coupling_hv.txt, sha256: b3053cfb813268bdbfa716ce631faec454c8b55ae82131558dafb559cc4b1b9c}
    '10': {path: plants/dws_coupling_vh.txt, sha256: 1cd9983ead8de9cd22a88d5004fdfcbdde305d886458aac3b19425ff8680c91a}
    '11': {path: plants/dws_coupling_vv.txt, sha256: 6aa70ee24d24eb455b9409c14397fde3ac6545526e39336311525af96dbd91f4}
