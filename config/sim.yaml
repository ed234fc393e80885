# Defaults of the 2D simulator (src/social_active_perception/sim/). SI units, radians.
# Loaded by social_active_perception.sim.simulator.load_sim_config(); every key is optional and
# unknown keys are an error. The same values are the dataclass defaults in code (named presets
# LISTING_5_1 in sim/lidar.py, TIAGO in sim/robot.py, PEDSIM in sim/pedestrians.py).

simulation:
  dt: 0.05                  # physics step (s); pedsim_simulator also steps at 0.05 s
  collide_with_people: true # robot footprint vs legs counts as a collision
  people_avoid_robot: true  # walkers are repelled by the robot in the social force (see robot_social_force)
  # how: pedsim (the thesis' libpedsim ROBOT agent, Moussaid 2009 form, position difference / 5, no radius)
  # or power_law (Karamouzas, Skinner & Guy 2014 time-to-collision force with the robot's radius and
  # velocity; social_force/robot_ttc_*). Passing distances: benchmarks/bench_sim.py bench_avoidance.
  robot_social_force: pedsim
  # Collision events (Simulator.collision_events): a contact with a person is robot-driven (cause
  # robot_person) when the robot's velocity component towards the contact point exceeds this, else it
  # is person_robot (a person walked into a stopped / slow robot). m/s
  robot_driven_speed: 0.1
  collision_release_distance: 0.1 # m, a contact ends (and may count again) when the footprint is this clear

laser:
  # Thesis Listing 5.1 (the TIAGo base laser, frame base_laser_link):
  # angle_min/max = -/+1.80437970161 rad, angle_increment 0.00577401509508 rad -> 626 beams,
  # range_min 0.0500000007451 m, range_max 25.0 m. The increment is derived as
  # (angle_max - angle_min) / (n_beams - 1) so any beam count keeps the same field of view.
  n_beams: 626
  angle_min: -1.80437970161
  angle_max: 1.80437970161
  range_min: 0.0500000007451
  range_max: 25.0
  # PAL's PMB-2 / TIAGo model (pmb2_description base_sensors.urdf.xacro, laser_model sick-571):
  # base_laser_link at x = 0.202 m, y = 0, z = -0.004 m in base_footprint, update_rate 10 Hz.
  # Note: PAL's Gazebo model itself uses +-110 deg and range_max 10 m; Listing 5.1 (what the
  # thesis recorded) is the default here.
  rate_hz: 10.0
  mount_x: 0.202
  mount_y: 0.0
  mount_yaw: 0.0
  # PAL's sick_tim571_laser.gazebo.xacro sets <gaussianNoise>0.06</gaussianNoise> in the
  # gazebo_ros_laser plugin: additive N(0, 0.06 m) per beam. (The SICK TiM571 data sheet gives
  # a systematic error of +-60 mm, which is where the 0.06 comes from.)
  noise_sigma: 0.06
  dropout_prob: 0.0         # probability that a return is lost (-> inf); with dropout_run_lengths: that a run of lost beams starts
  # Real-scanner options of sim/lidar.py (all off here = PAL's Gazebo model, bit for bit). The
  # noise sigma is (noise_sigma + noise_sigma_per_m * r) * (1 + noise_incidence_gain * tan psi), psi
  # the incidence angle computed from the true ranges of the neighbouring beams (tan capped at 80 deg).
  noise_sigma_per_m: 0.0    # m of sigma per m of true range
  noise_incidence_gain: 0.0 # sigma factor 1 + gain * tan(incidence)
  dropout_per_m: 0.0        # added to dropout_prob per m of true range (far returns are lost more often)
  dropout_run_lengths: []   # shares of dropout runs of 1, 2, 3, ... beams ([] = single beams)
  edge_min_jump: 0.3        # m; a depth edge: true ranges of neighbouring beams differ by more
  edge_beams: 1             # beams on each side of a depth edge that can be mixed / lost
  mixed_pixel_prob: 0.0     # chance that such a beam reads a mixed pixel between foreground and background
  edge_dropout_prob: 0.0    # chance that such a beam is lost
  mixed_pixel_beta: [1.0, 1.0] # Beta(a, b) of the mixed pixel's position t = (r - r_near) / (r_far - r_near)
  range_step: 0.0           # m; ranges rounded to multiples of it (0 = continuous)
  no_return: inf            # what a beam without return reads: inf (TIAGo, thesis 4.2), nan, zero or range_max
  # Named noise presets (noise keys only, applied over the keys above when selected):
  # noise_model: gazebo = the keys above; the fitted_* presets are the real scanners of the
  # leg_tracker training bags (scripts/fit_laser_model; docs/RESULTS.md '## Sensor realism').
  # perception/dr_spaam/sim_scans.sim_config(layout, noise_model=...) selects one for training data.
  noise_model: gazebo
  noise_models:
    gazebo: {}              # PAL's sick_tim571_laser.gazebo.xacro: N(0, 0.06 m), nothing else
  # fitted-noise-models:start
  # Written by `scripts/fit_laser_model --write-config` (fit on the training bags only; see
  # docs/RESULTS.md '## Sensor realism'). Do not edit by hand: rerun the command.
    fitted_leg_tracker: {noise_sigma: 0.00087, noise_sigma_per_m: 0.000504, noise_incidence_gain: 2.609, dropout_prob: 0.0, dropout_per_m: 0.004489, dropout_run_lengths: [0.0712, 0.2741, 0.2681, 0.1351, 0.093, 0.1585], edge_min_jump: 0.3, edge_beams: 2, mixed_pixel_prob: 0.04, edge_dropout_prob: 0.07, mixed_pixel_beta: [0.7, 2.0], range_step: 0.001, no_return: inf}  # fitted to negative_2 (leg_tracker layout), keys as above
    fitted_hokuyo_180: {noise_sigma: 0.00137, noise_sigma_per_m: 0.0, noise_incidence_gain: 17.846, dropout_prob: 0.0, dropout_per_m: 0.001948, dropout_run_lengths: [0.4355, 0.091, 0.0463, 0.1847, 0.0877, 0.1549], edge_min_jump: 0.3, edge_beams: 1, mixed_pixel_prob: 0.0, edge_dropout_prob: 0.04, mixed_pixel_beta: [1.0, 1.0], range_step: 0.001, no_return: inf}  # fitted to demo (hokuyo_180 layout), keys as above
  # fitted-noise-models:end

robot:
  # TIAGo base (PMB-2) mobile_base_controller limits.
  v_min: -0.2               # m/s
  v_max: 1.0                # m/s
  w_max: 2.0943951023931953 # rad/s = 120 deg/s
  a_max: 1.0                # m/s^2
  alpha_max: 2.0943951023931953 # rad/s^2 = 120 deg/s^2
  footprint_radius: 0.275   # m
  cmd_timeout: 0.25         # s without cmd_vel -> commanded velocity 0

odometry:
  # Wheel odometry drift (all 0 = exact): relative scale errors and white noise on the velocities.
  v_scale: 0.0
  w_scale: 0.0
  sigma_v: 0.0              # m/s
  sigma_w: 0.0              # rad/s

localization:
  # map -> odom: exact when both sigmas are 0, else the estimated pose = true pose (+) a
  # Gauss-Markov error with these stationary sigmas and correlation time.
  sigma_xy: 0.0             # m
  sigma_yaw: 0.0            # rad
  correlation_time: 5.0     # s

people:
  # Leg radius template of thesis 4.2 / 6.2: N(mu_r = 0.0666 m, sigma_r = 0.0541 m), drawn once per
  # person (both legs equal), then limited to a plausible range of human lower legs at laser
  # height: 0.04 m (thin ankle, 8 cm wide) to 0.10 m (trousers / skirt, 20 cm wide).
  # leg_radius_mode: clip (values outside are set to the bound, as the issue asks) or truncate
  # (redrawn until inside, which keeps the shape of the Gaussian inside the range).
  leg_radius_mean: 0.0666
  leg_radius_sigma: 0.0541
  leg_radius_min: 0.04
  leg_radius_max: 0.10
  leg_radius_mode: clip
  # Body model (sim/bodies.py, sources in its docstring): two_circles = the thesis (two circular legs
  # of the radius above, fixed spacing, sinusoidal swing: social_force/stride_amplitude ...);
  # realistic = walking gait (legs cross and occlude each other), standing stance with sway and weight
  # shifts, clothes (tight legs, trousers, skirts, coats) and bags, drawn per person at reset.
  model: two_circles
  # realistic: height of the scan plane above the floor (m). The TIAGo base laser sees people at ankle
  # height (thesis 4.2 note 2). The legs' fore-aft spread shrinks as (hip_height - h) / hip_height, and
  # skirts, coats and bags are seen only where the plane crosses them (their hem / bag heights below).
  scan_height: 0.1
  gait:
    step_length: 0.69         # m at speed_ref: 1.34 m/s at 117 steps/min (Murray et al. 1964 / 1970)
    step_length_sigma: 0.05   # m, between people
    step_length_min: 0.5      # m, clip of the per-person draw
    step_length_max: 0.9      # m
    speed_ref: 1.34           # m/s
    step_length_exponent: 0.42 # step length ~ speed^0.42 (Grieve 1968, Kuo 2001)
    stance_fraction: 0.6      # of the gait cycle on the ground (Perry & Burnfield 2010)
    walking_base: 0.08        # m, lateral distance of the feet (Murray: 8.1 / 7.1 cm)
    walking_base_sigma: 0.02  # m, between people
    walking_base_min: 0.03    # m, clip of the per-person draw
    walking_base_max: 0.16    # m
    foot_angle: 0.12          # rad toe-out of each foot (Murray: 7 / 6 deg)
    hip_height: 0.9           # m, the legs' pivot (0.53 x 1.70 m stature, Winter)
    blend_speed_low: 0.05     # m/s, at or below: standing stance
    blend_speed_high: 0.3     # m/s, at or above: full gait
  stance:
    width: 0.17               # m between the heel centres (McIlroy & Maki 1997)
    width_sigma: 0.04         # m, between people and weight shifts
    width_min: 0.06           # m, clip of the draw
    width_max: 0.4            # m
    stagger_sigma: 0.04       # m, fore-aft offset of the feet
    foot_forward_prob: 0.25   # share standing with one foot 0.08 m .. foot_forward_max forward
    foot_forward_max: 0.25    # m
    rotation_sigma: 0.25      # rad, the leg pair turned from the heading
    foot_angle: 0.12          # rad toe-out of each foot (14 deg between the feet, McIlroy & Maki)
    sway_sigma: 0.004         # m, postural sway of both legs (Ornstein-Uhlenbeck, few mm: Prieto et al. 1996)
    sway_time: 1.0            # s, its correlation time
    shift_rate: 0.05          # weight shifts per second (assumption; cf. Duarte & Zatsiorsky 1999)
    shift_duration: 0.8       # s, both feet step to the newly drawn stance
  appearance:
    # shares of clothing (assumptions, normalised) and sizes at laser height (m; semi-axes)
    tight_share: 0.35         # bare legs, leggings, tight jeans
    trousers_share: 0.4
    skirt_share: 0.15         # skirt / dress: one outline around both legs where the scan plane is above the hem
    coat_share: 0.1           # open coat over trousers: arc around back and sides above its hem
    tight_radius_min: 0.035   # lateral semi-axis of a leg
    tight_radius_max: 0.055   # m
    tight_elongation_max: 1.2 # fore-aft / lateral semi-axis, from 1.0
    trousers_radius_min: 0.05 # a 20 cm flat hem is 40 cm round: r = 0.064
    trousers_radius_max: 0.085 # m
    trousers_elongation_min: 1.05 # fore-aft / lateral semi-axis
    trousers_elongation_max: 1.35
    skirt_fore_aft_min: 0.14  # skirt outline semi-axes (at least; stretched to hold the legs)
    skirt_fore_aft_max: 0.22  # m
    skirt_across_min: 0.17    # m
    skirt_across_max: 0.26    # m
    skirt_hem_min: 0.05       # m above the floor
    skirt_hem_max: 0.6
    coat_radius_min: 0.2      # m, coat outline (at least; stretched to hold the legs)
    coat_radius_max: 0.28     # m
    coat_opening_min: 0.7     # rad, half-angle of the open front
    coat_opening_max: 1.2     # rad
    coat_hem_min: 0.1         # m above the floor
    coat_hem_max: 0.7
    bag_prob: 0.15            # hand-carried bag beside the thigh
    bag_bottom: 0.35          # m above the floor, the bag spans bag_bottom .. bag_top
    bag_top: 0.75
    bag_length: 0.3           # m along the heading
    bag_width: 0.12           # m
    bag_offset: 0.27          # beside the body centre
    bag_swing: 0.3            # fore-aft bag offset per metre of the opposite leg's offset (arm swing)
    suitcase_prob: 0.05       # wheeled suitcase: pulled behind while walking, beside while standing
    suitcase_length: 0.4      # m along the heading
    suitcase_width: 0.23      # m
    suitcase_behind: 0.65     # m behind the body centre while walking
    suitcase_beside: 0.45     # m beside it while standing
    suitcase_top: 0.6         # m above the floor

social_force:
  # PedSim (libpedsim Ped::Tagent + pedsim_simulator Config), thesis 3.1.4.
  relaxation_time: 0.5      # s (tau, Eq 2.6)
  agent_radius: 0.35        # m
  force_desired: 1.0
  force_social: 5.1
  force_obstacle: 10.0
  sigma_obstacle: 0.2       # m
  lambda_importance: 2.0    # Moussaid-Helbing 2009
  gamma: 0.35
  n: 2.0
  n_prime: 3.0
  neighbor_range: 10.0      # m
  robot_pos_diff_scaling: 5.0
  force_group_gaze: 3.0
  force_group_coherence: 2.0
  force_group_repulsion: 1.0
  force_random: 0.1
  # robot_social_force: power_law (Karamouzas, Skinner & Guy 2014, PRL 113 238701): energy
  # k tau^-2 exp(-tau / tau0) of the time to collision tau with the robot's footprint
  robot_ttc_k: 1.5          # m^2/s^2 per unit mass (their fit)
  robot_ttc_tau0: 3.0       # s (their fit)
  robot_ttc_person_radius: 0.25 # m, the person's disc for the time to collision (shoulder half-width)
  robot_ttc_max_force: 10.0 # m/s^2, cap for tau -> 0 and, away from the robot, within the radius sum (ours)
  speed_mean: 1.34          # m/s, desired speed ~ N(1.34, 0.26)
  speed_sigma: 0.26
  speed_min: 0.3            # clip of the desired speed draw
  speed_max: 2.0
  max_speed_factor: 1.0     # |v| <= factor * desired speed (pedsim: vmax)
  waypoint_radius: 0.4      # m, a waypoint counts as reached within this distance
  body_radius: 0.2          # m, wall guard: no move may end this close inside a circular obstacle
  stride_amplitude: 0.25    # m, fore-aft leg swing at 1.34 m/s
  gait_frequency: 0.96      # gait cycles per second (~1.9 steps/s)
  leg_half_spacing: 0.10    # m, leg centres +- this across the heading (at least r + 0.02)
