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
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-16T13:59:32+00:00'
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
