# nestdesign fitted plant model
schema: nestdesign-plant
schema_version: 1
name: dws_fsm_h
gain: 3640046064530236.5
delay_s: 0.0002219716354445174
gain_sigma: 2891909585327.6646
delay_sigma_s: 3.3831405860799e-08
zeros:
- {f_hz: 1599.8684689322624, q: 33.54889832257501, re_rad_s: -149.81520347943783, im_rad_s: 10051.153601055474,
  pair: true, sigma_re_rad_s: 0.47254775089672857, sigma_im_rad_s: 0.4710733346412739}
poles:
- {f_hz: 882.5332796412255, q: 0.9333105494240063, re_rad_s: -2970.672590790353, im_rad_s: 4682.249638592798,
  pair: true, sigma_re_rad_s: 0.9240689688676712, sigma_im_rad_s: 1.6383199057473337}
- {f_hz: 1604.815356494603, q: 18.679682476273747, re_rad_s: -269.9015971355661, im_rad_s: 10079.739386602025,
  pair: true, sigma_re_rad_s: 0.6269298927886454, sigma_im_rad_s: 0.6176775097678989}
- {f_hz: 1726.21049446796, q: 0.7297743715916436, re_rad_s: -7431.132715913869, im_rad_s: 7900.389913867213,
  pair: true, sigma_re_rad_s: 7.468400685361618, sigma_im_rad_s: 5.537775165487696}
band_hz: [1.0, 2866.0676]
stats:
  n_points: 173
  n_params: 10
  chi2: 10.437861680653008
  dof: 336
  chi2_dof: 0.031065064525753
  weights: estimated
  absolute_weights: false
  reached_noise_floor: true
  whiteness_z: -3.9343067499885924
  rms_rel_error: 0.0009684613833398033
  max_rel_error: 0.005872738420726949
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
  - {nz: 2, np: 6, chi2_dof: 0.031065, whiteness_z: -3.934, bic: -1152.881, passes: true}
provenance:
  tool: nestdesign
  version: 0.1.0
  date: '2026-12-14T01:27:40+00:00'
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
