# nestdesign fitted plant model
schema: nestdesign-plant
schema_version: 1
name: dws_fsm_v
gain: 95.55627545531485
delay_s: 0.0003001783130056247
gain_sigma: 1.3152618506611935
delay_sigma_s: 5.915484238351989e-07
zeros:
- {f_hz: 1299.628087373169, q: 34.714982143163994, re_rad_s: -117.6121028912728, im_rad_s: 8164.957075701471,
  pair: true, sigma_re_rad_s: 1.3029935869818259, sigma_im_rad_s: 1.308705445530382}
- {f_hz: 4305.306898471235, q: 1.977517983456231, re_rad_s: -6839.644765226001, im_rad_s: 26172.085916720433,
  pair: true, sigma_re_rad_s: 95.26866031867041, sigma_im_rad_s: 187.7589129446645}
poles:
- {f_hz: 205.95668324675714, q: 0.5, re_rad_s: -1294.0640060914645, im_rad_s: 0.0, sigma_re_rad_s: 0.7372534444495445,
  sigma_im_rad_s: 0.0}
- {f_hz: 1167.4143126489214, q: 1.3288675416733595, re_rad_s: -2759.8990217603828, im_rad_s: 6796.054936128413,
  pair: true, sigma_re_rad_s: 3.7458904093856966, sigma_im_rad_s: 4.949749242878142}
- {f_hz: 1302.3211194024602, q: 17.987948417448802, re_rad_s: -227.45019978825775, im_rad_s: 8179.563164773804,
  pair: true, sigma_re_rad_s: 2.185793180677655, sigma_im_rad_s: 2.177329902774902}
band_hz: [1.0, 2866.0676]
stats:
  n_points: 173
  n_params: 11
  chi2: 127.095332691984
  dof: 335
  chi2_dof: 0.37938905281189256
  weights: estimated
  absolute_weights: false
  reached_noise_floor: true
  whiteness_z: -6.843457218442657
  rms_rel_error: 0.006626359270605828
  max_rel_error: 0.06852245523850732
  orders_tried:
  - {nz: 0, np: 0, chi2_dof: 18177.192173, whiteness_z: -13.031, bic: 3403.228, passes: false}
  - {nz: 0, np: 1, chi2_dof: 1485.269755, whiteness_z: -12.661, bic: 2541.486, passes: false}
  - {nz: 0, np: 2, chi2_dof: 960.465456, whiteness_z: -12.51, bic: 2395.489, passes: false}
  - {nz: 1, np: 2, chi2_dof: 963.468692, whiteness_z: -12.51, bic: 2401.403, passes: false}
  - {nz: 0, np: 3, chi2_dof: 792.485838, whiteness_z: -12.465, bic: 2333.806, passes: false}
  - {nz: 1, np: 3, chi2_dof: 60.48335, whiteness_z: -11.649, bic: 1448.445, passes: false}
  - {nz: 2, np: 3, chi2_dof: 53.384678, whiteness_z: -11.129, bic: 1410.077, passes: false}
  - {nz: 1, np: 4, chi2_dof: 716.549608, whiteness_z: -12.465, bic: 2308.612, passes: false}
  - {nz: 3, np: 3, chi2_dof: 53.530294, whiteness_z: -11.129, bic: 1415.843, passes: false}
  - {nz: 2, np: 4, chi2_dof: 55.069504, whiteness_z: -8.53, bic: 1425.652, passes: false}
  - {nz: 3, np: 4, chi2_dof: 52.843673, whiteness_z: -12.037, bic: 1416.198, passes: false}
  - {nz: 4, np: 4, chi2_dof: 53.487529, whiteness_z: -12.021, bic: 1425.206, passes: false}
  - {nz: 3, np: 5, chi2_dof: 52.99443, whiteness_z: -12.037, bic: 1422.002, passes: false}
  - {nz: 4, np: 5, chi2_dof: 0.379389, whiteness_z: -6.843, bic: -282.209, passes: true}
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-16T13:59:35+00:00'
  source: {path: plants/dws_fsm_v.txt, sha256: 70f902caa9fe1d51d96f24cd86758e6ee7a489e5acaa1c358779dd970d317432}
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
