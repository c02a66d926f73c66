# nestdesign fitted plant model
schema: nestdesign-plant
schema_version: 1
name: hexapod_h
gain: 1.2909975403602436
delay_s: 0.09963782770869616
gain_sigma: 0.0010265703995469915
delay_sigma_s: 0.00026077983593846503
zeros: []
poles:
- {f_hz: 0.205501493195075, q: 0.5, re_rad_s: -1.2912039626467608, im_rad_s: 0.0, sigma_re_rad_s: 0.0011443391961338332,
  sigma_im_rad_s: 0.0}
band_hz: [0.001, 1.0]
stats:
  n_points: 100
  n_params: 3
  chi2: 167.69168807831812
  dof: 197
  chi2_dof: 0.8512268430371478
  weights: estimated
  absolute_weights: false
  reached_noise_floor: true
  whiteness_z: -0.9138115486202573
  rms_rel_error: 0.004859664219368794
  max_rel_error: 0.013682841625639972
  orders_tried:
  - {nz: 0, np: 0, chi2_dof: 6665.31076, whiteness_z: -9.833, bic: 1769.521, passes: false}
  - {nz: 0, np: 1, chi2_dof: 0.851227, whiteness_z: -0.914, bic: -19.343, passes: true}
fit_covariance:
  w0_rad_s: 0.19869176531592203
  structure: {n_real_zeros: 0, n_pair_zeros: 0, n_real_poles: 1, n_pair_poles: 0, fit_delay: true, stable: true,
    q_max: 57.326873887594914}
  fixed_zeros_rad_s: []
  fixed_poles_rad_s: []
  parameters: ['pole_real[0].log_neg_re', log_abs_gain, delay_normalised]
  x: [1.871575660574905, 1.871415779723843, 0.01979721587968453]
  matrix:
  - [7.85452356592363e-07, 6.549058563874871e-07, 2.092491522165706e-08]
  - [6.549058563874927e-07, 6.323050426918484e-07, 1.7447079263379293e-08]
  - [2.092491522165681e-08, 1.7447079263378902e-08, 2.6847741168185837e-09]
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-16T14:06:11+00:00'
  source: {path: plants/hexapod_h.txt, sha256: f0c6a3ef3c780bb48e3de2059aebb2c5b0df652a134f2f67a3b1501bcd9f99be}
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
