# nestdesign fitted plant model
schema: nestdesign-plant
schema_version: 1
name: dws_fsm_h
gain: 878837.0572527986
delay_s: 0.0001957131725609059
gain_sigma: 78552.54413950648
delay_sigma_s: 1.1319893563902415e-06
zeros:
- {f_hz: 1600.046680642499, q: 33.22283512330518, re_rad_s: -151.30240627119383, im_rad_s: 10052.251187883929,
  pair: true, sigma_re_rad_s: 0.3518703232720299, sigma_im_rad_s: 0.34960628637627306}
- {f_hz: 10102.1141337528, q: -0.6362221865677132, re_rad_s: 49883.08835870135, im_rad_s: 39249.92990699518,
  pair: true, sigma_re_rad_s: 2478.3381330337397, sigma_im_rad_s: 1534.8249155863894}
poles:
- {f_hz: 881.0192070118253, q: 0.9290780233914059, re_rad_s: -2979.086146410573, im_rad_s: 4665.617846700749,
  pair: true, sigma_re_rad_s: 0.8477446494932956, sigma_im_rad_s: 1.5618324768076048}
- {f_hz: 1605.1417389549938, q: 18.528056362896773, re_rad_s: -272.1657035310827, im_rad_s: 10081.729975723458,
  pair: true, sigma_re_rad_s: 0.4713327195083488, sigma_im_rad_s: 0.4674596040145965}
- {f_hz: 1705.354577962254, q: 0.7379884825592514, re_rad_s: -7259.638247080361, im_rad_s: 7880.998553761904,
  pair: true, sigma_re_rad_s: 11.640499466042074, sigma_im_rad_s: 4.480262047396341}
band_hz: [1.0, 2866.0676]
stats:
  n_points: 173
  n_params: 12
  chi2: 5.360618891058488
  dof: 334
  chi2_dof: 0.016049757158857748
  weights: estimated
  absolute_weights: false
  reached_noise_floor: true
  whiteness_z: -1.2767653274751511
  rms_rel_error: 0.0007077606420602971
  max_rel_error: 0.005375022313326055
  orders_tried:
  - {nz: 0, np: 0, chi2_dof: 53281.861139, whiteness_z: -12.961, bic: 3775.327, passes: false}
  - {nz: 0, np: 1, chi2_dof: 5207.32742, whiteness_z: -12.849, bic: 2975.533, passes: false}
  - {nz: 0, np: 2, chi2_dof: 545.505534, whiteness_z: -12.596, bic: 2199.755, passes: false}
  - {nz: 1, np: 2, chi2_dof: 547.250736, whiteness_z: -12.596, bic: 2205.694, passes: false}
  - {nz: 0, np: 3, chi2_dof: 90.873024, whiteness_z: -12.189, bic: 1584.47, passes: false}
  - {nz: 2, np: 2, chi2_dof: 72.828733, whiteness_z: -11.839, bic: 1512.712, passes: false}
  - {nz: 1, np: 3, chi2_dof: 91.243572, whiteness_z: -12.196, bic: 1590.708, passes: false}
  - {nz: 2, np: 3, chi2_dof: 61.397783, whiteness_z: -11.768, bic: 1458.465, passes: false}
  - {nz: 1, np: 4, chi2_dof: 68.625459, whiteness_z: -12.147, bic: 1496.971, passes: false}
  - {nz: 3, np: 3, chi2_dof: 61.531877, whiteness_z: -11.634, bic: 1464.044, passes: false}
  - {nz: 1, np: 5, chi2_dof: 63.272094, whiteness_z: -11.782, bic: 1473.693, passes: false}
  - {nz: 3, np: 4, chi2_dof: 61.591871, whiteness_z: -11.971, bic: 1469.202, passes: false}
  - {nz: 4, np: 4, chi2_dof: 10.818765, whiteness_z: -11.057, bic: 872.241, passes: false}
  - {nz: 3, np: 5, chi2_dof: 61.772388, whiteness_z: -11.971, bic: 1475.033, passes: false}
  - {nz: 4, np: 5, chi2_dof: 3.354546, whiteness_z: -11.555, bic: 471.902, passes: false}
  - {nz: 4, np: 6, chi2_dof: 0.01605, whiteness_z: -1.277, bic: -1371.749, passes: true}
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-14T01:21:01+00:00'
  source: {path: plants/dws_fsm_h.txt, sha256: c4811c7e789a9e8b903f3fadac0b4b664f7c7f9f9299931bf4b5fc459587cae8}
  settings:
    band_hz: [1.0, 3000.0]
    order: auto
    delay: auto
    weights: auto
    stable: true
    relative_degree: null
    fixed_poles_rad_s: []
    fixed_zeros_rad_s: []
  seed: 0
