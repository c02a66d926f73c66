# nestdesign fitted plant model
schema: nestdesign-plant
schema_version: 1
name: hexapod_v
gain: 2.318918264436491
delay_s: 0.09944732734736458
gain_sigma: 0.002392847834869936
delay_sigma_s: 0.0002737712096918729
zeros: []
poles:
- {f_hz: 0.36911039395574746, q: 0.5, re_rad_s: -2.3191890040300214, im_rad_s: 0.0, sigma_re_rad_s: 0.002556033354818607,
  sigma_im_rad_s: 0.0}
band_hz: [0.001, 1.0]
stats:
  n_points: 100
  n_params: 3
  chi2: 116.38291233212887
  dof: 197
  chi2_dof: 0.5907762047316186
  weights: estimated
  absolute_weights: false
  reached_noise_floor: true
  whiteness_z: 0.23806681156249798
  rms_rel_error: 0.0038098883992423636
  max_rel_error: 0.010155612343835817
  orders_tried:
  - {nz: 0, np: 0, chi2_dof: 1742.821803, whiteness_z: -9.828, bic: 1501.239, passes: false}
  - {nz: 0, np: 1, chi2_dof: 0.590776, whiteness_z: 0.238, bic: -92.391, passes: true}
fit_covariance:
  w0_rad_s: 0.19869176531592203
  structure: {n_real_zeros: 0, n_pair_zeros: 0, n_real_poles: 1, n_pair_poles: 0, fit_delay: true, stable: true,
    q_max: 57.326873887594914}
  fixed_zeros_rad_s: []
  fixed_poles_rad_s: []
  parameters: ['pole_real[0].log_neg_re', log_abs_gain, delay_normalised]
  x: [2.4572181304186365, 2.4571013846953633, 0.01975936502659824]
  matrix:
  - [1.214676829447351e-06, 1.1048511578951221e-06, 3.79706938777176e-08]
  - [1.104851157895129e-06, 1.0647785203045507e-06, 3.4537552771106136e-08]
  - [3.797069387771759e-08, 3.4537552771105924e-08, 2.958934057490926e-09]
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-16T14:06:11+00:00'
  source: {path: plants/hexapod_v.txt, sha256: 1e0f94312dd4efed155a1cc4b7fa776b2196cc5e23e5c61e9ed3d6a88ee61fc0}
  settings:
    band_hz: null
    order: auto
    delay: auto
    weights: auto
    stable: true
    relative_degree: null
    fixed_poles_rad_s: []
    fixed_zeros_rad_s: []
  seed: 0
