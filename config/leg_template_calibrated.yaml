# Leg template calibrated by calibrate_template (thesis Alg 6, 8).
# Load into a node's ~classifier namespace (like config/leg_classifier.yaml).
classifier:
  template:
    mu_r: 0.069849
    sigma_r: 0.024992
calibration:
  command: 'scripts/calibrate_template '
  grouping: adaptive
  circle_fit: circumcircle
  min_points: 3
  source: simulator:crowded_people_only
  seeds: 40
  laser_noise: 0.0
  per_leg: true
  sim_leg_radius_draw: 'N(0.0666, 0.0541) clipped to [0.04, 0.1]: mean 0.0686, std
    0.0253'
  people_drawn_mean_std:
  - 0.06966
  - 0.02504
  radii_used: 1743
