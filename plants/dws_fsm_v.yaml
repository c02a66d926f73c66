# nestdesign fitted plant model
schema: nestdesign-plant
schema_version: 1
name: dws_fsm_v
gain: 95.55627545528938
delay_s: 0.0003001783130056114
gain_sigma: 1.3152618505837428
delay_sigma_s: 5.915484237829413e-07
zeros:
- {f_hz: 1299.6280873731682, q: 34.71498214316445, re_rad_s: -117.61210289127119, im_rad_s: 8164.957075701467,
  pair: true, sigma_re_rad_s: 1.302993586984932, sigma_im_rad_s: 1.3087054455314606}
- {f_hz: 4305.306898471776, q: 1.9775179834570218, re_rad_s: -6839.644765224126, im_rad_s: 26172.085916724434,
  pair: true, sigma_re_rad_s: 95.2686603138294, sigma_im_rad_s: 187.7589129306089}
poles:
- {f_hz: 205.9566832467568, q: 0.5, re_rad_s: -1294.0640060914623, im_rad_s: 0.0, sigma_re_rad_s: 0.7372534444519162,
  sigma_im_rad_s: 0.0}
- {f_hz: 1167.414312648914, q: 1.3288675416733453, re_rad_s: -2759.899021760394, im_rad_s: 6796.054936128357,
  pair: true, sigma_re_rad_s: 3.745890409393373, sigma_im_rad_s: 4.949749242807657}
- {f_hz: 1302.3211194024595, q: 17.987948417449193, re_rad_s: -227.45019978825272, im_rad_s: 8179.5631647738,
  pair: true, sigma_re_rad_s: 2.185793180683069, sigma_im_rad_s: 2.1773299027761706}
band_hz: [1.0, 2866.0676]
stats:
  n_points: 173
  n_params: 11
  chi2: 127.09533269198042
  dof: 335
  chi2_dof: 0.37938905281188184
  weights: estimated
  absolute_weights: false
  reached_noise_floor: true
  whiteness_z: -6.843457218442657
  rms_rel_error: 0.006626359270604828
  max_rel_error: 0.0685224552384853
  orders_tried:
  - {nz: 0, np: 0, chi2_dof: 18177.192173, whiteness_z: -13.031, bic: 3403.228, passes: false}
  - {nz: 0, np: 1, chi2_dof: 1485.269755, whiteness_z: -12.661, bic: 2541.486, passes: false}
  - {nz: 0, np: 2, chi2_dof: 960.465456, whiteness_z: -12.51, bic: 2395.489, passes: false}
  - {nz: 1, np: 2, chi2_dof: 963.468692, whiteness_z: -12.51, bic: 2401.403, passes: false}
  - {nz: 0, np: 3, chi2_dof: 792.485842, whiteness_z: -12.465, bic: 2333.806, passes: false}
  - {nz: 1, np: 3, chi2_dof: 60.48335, whiteness_z: -11.649, bic: 1448.445, passes: false}
  - {nz: 2, np: 3, chi2_dof: 53.384678, whiteness_z: -11.129, bic: 1410.077, passes: false}
  - {nz: 1, np: 4, chi2_dof: 716.686454, whiteness_z: -12.465, bic: 2308.678, passes: false}
  - {nz: 3, np: 3, chi2_dof: 53.530294, whiteness_z: -11.129, bic: 1415.843, passes: false}
  - {nz: 2, np: 4, chi2_dof: 55.069504, whiteness_z: -8.53, bic: 1425.652, passes: false}
  - {nz: 3, np: 4, chi2_dof: 52.843673, whiteness_z: -12.037, bic: 1416.198, passes: false}
  - {nz: 4, np: 4, chi2_dof: 53.487527, whiteness_z: -12.021, bic: 1425.206, passes: false}
  - {nz: 3, np: 5, chi2_dof: 52.99443, whiteness_z: -12.037, bic: 1422.002, passes: false}
  - {nz: 4, np: 5, chi2_dof: 0.379389, whiteness_z: -6.843, bic: -282.209, passes: true}
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-14T01:21:02+00:00'
  source: {path: plants/dws_fsm_v.txt, sha256: 20e233ea289197204ad75fe826e8c8d5dd6dee7d994151e7163389a3182dc441}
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
