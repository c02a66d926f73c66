# nestdesign fitted plant model
schema: nestdesign-plant
schema_version: 1
name: dws_fsm_h
gain: 878837.0572029182
delay_s: 0.00019571317256162395
gain_sigma: 78552.53036781876
delay_sigma_s: 1.1319891608528823e-06
zeros:
- {f_hz: 1600.046680642491, q: 33.22283512330843, re_rad_s: -151.3024062711783, im_rad_s: 10052.25118788388,
  pair: true, sigma_re_rad_s: 0.35187032321538536, sigma_im_rad_s: 0.3496062835482203}
- {f_hz: 10102.11413404446, q: -0.6362221865660959, re_rad_s: 49883.08836026834, im_rad_s: 39249.929907967206,
  pair: true, sigma_re_rad_s: 2478.3376996785314, sigma_im_rad_s: 1534.824652370249}
poles:
- {f_hz: 881.0192070118688, q: 0.9290780233915356, re_rad_s: -2979.0861464103045, im_rad_s: 4665.617846701245,
  pair: true, sigma_re_rad_s: 0.8477446153627217, sigma_im_rad_s: 1.561832414462648}
- {f_hz: 1605.141738954981, q: 18.528056362898397, re_rad_s: -272.1657035310567, im_rad_s: 10081.729975723378,
  pair: true, sigma_re_rad_s: 0.4713327193125596, sigma_im_rad_s: 0.46745959826447886}
- {f_hz: 1705.354577963017, q: 0.7379884825590209, re_rad_s: -7259.638247085876, im_rad_s: 7880.998553763341,
  pair: true, sigma_re_rad_s: 11.640498411433397, sigma_im_rad_s: 4.4802618462794515}
band_hz: [1.0, 2866.0676]
stats:
  n_points: 173
  n_params: 12
  chi2: 5.36061889105856
  dof: 334
  chi2_dof: 0.016049757158857963
  weights: estimated
  absolute_weights: false
  reached_noise_floor: true
  whiteness_z: -1.2767653274751511
  rms_rel_error: 0.0007077606420604391
  max_rel_error: 0.005375022313342504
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
  date: '2026-12-16T13:59:33+00:00'
  source: {path: plants/dws_fsm_h.txt, sha256: da7a58e659cddc99cc416890dd2d0c0030454a7177631ae7c1bef5ab71544694}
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
