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
  date: '2026-12-16T13:59:35+00:00'
  settings:
    band_hz: [1.0, 10.0]
  sources:
    '00': {path: plants/dws_coupling_hh.txt, sha256: 326eb0c639d7c39be396529356e8b2f9a8b45e912d0ac6b984fddad94ecf5efb}
    '01': {path: plants/dws_coupling_hv.txt, sha256: 506a32638197716e6a3e1b005a7bff1db1099732a693fdffc84534bfa08aa3f3}
    '10': {path: plants/dws_coupling_vh.txt, sha256: b1f96d88f2ed9bcca07569426b1092bcccc53460bcf54ee3e6a1bf229f88583f}
    '11': {path: plants/dws_coupling_vv.txt, sha256: c9f6ff004a8c729d93b9fa406a82e4aebac7eee2162e39351bf086462da63eec}
