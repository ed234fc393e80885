# Template leg classifier (thesis chapter 4). Loaded into the node's ~classifier namespace.
# preset (leg_classifier.PRESETS; perception.launch's `preset` arg sets it):
#   thesis   = the constants of Alg 6 / Alg 13 and section 6.2 (template below; grouping
#              MINIMUM_DISTANCE_OBJECTS 0.01 m, MINIMUM_NUMBER_OF_POINTS 2; circle Eq 4.1-4.4)
#   adaptive = range-adaptive grouping split at invalid beams + exact circumcircle
#   denoised = adaptive + range-adaptive median smoothing + grouping base 0.1 m + geometric circle
#   approach = denoised + LIKELY only from 8 points on (thesis 6.3: far people UNDEFINED, LIKELY
#              as the robot approaches; the demo's preset; docs/RESULTS.md "Approach")
# A key set here overrides the preset's value, so only the template, which all presets share,
# is listed (replace it with config/leg_template_calibrated.yaml's to use a calibrated one).
# Further keys: template/likely_min_points, grouping/{mode, min_distance, min_points,
# adaptive_base, adaptive_factor, split_on_invalid}, smoothing/{mode, extent, max_half_window},
# circle_fit (thesis | circumcircle | least_squares | geometric).
max_beams: 4096           # node: a scan with more beams is skipped (empty scan_likely / scan_undefined + a throttled warning)
classifier:
  preset: thesis          # thesis | adaptive | denoised | approach
  template:
    mu_r: 0.0666          # m, mean leg radius (section 6.2; simulation value 0.066639, Fig 4.4)
    sigma_r: 0.0541       # m, standard deviation (section 6.2; simulation value 0.054146)
    norm_factor: 0.1      # NORM_FACTOR of Eq 4.5
    likely_sigmas: 0.5    # |r - mu| <= 0.5 sigma -> LIKELY
    undefined_sigmas: 1.0 # |r - mu| <= 1.0 sigma -> UNDEFINED, else rejected
