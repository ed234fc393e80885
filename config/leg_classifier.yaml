# Template leg classifier (thesis chapter 4). Loaded into the node's ~classifier namespace.
# preset "thesis" = the constants of Alg 6 / Alg 13 and section 6.2; "adaptive" = range-adaptive
# grouping split at invalid beams + exact circumcircle (see leg_classifier.py). Keys below override the preset.
classifier:
  preset: thesis
  template:
    mu_r: 0.0666          # m, mean leg radius (section 6.2; simulation value 0.066639, Fig 4.4)
    sigma_r: 0.0541       # m, standard deviation (section 6.2; simulation value 0.054146)
    norm_factor: 0.1      # NORM_FACTOR of Eq 4.5
    likely_sigmas: 0.5    # |r - mu| <= 0.5 sigma -> LIKELY
    undefined_sigmas: 1.0 # |r - mu| <= 1.0 sigma -> UNDEFINED, else rejected
  grouping:
    mode: fixed           # fixed (thesis) | adaptive: threshold = max(min_distance, base + factor * r * dtheta)
    min_distance: 0.01    # m, MINIMUM_DISTANCE_OBJECTS
    min_points: 2         # MINIMUM_NUMBER_OF_POINTS
    adaptive_base: 0.03   # m (adaptive mode only)
    adaptive_factor: 3.0  # beam spacings (adaptive mode only)
    split_on_invalid: false  # thesis drops invalid beams before grouping
  circle_fit: thesis      # thesis (Eq 4.1-4.4) | circumcircle | least_squares
