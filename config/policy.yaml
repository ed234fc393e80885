# Deterministic active-perception policy (thesis 5.5-5.6). Loaded by
# social_active_perception.policy.config.load_policy_config(); every key is a PolicyConfig field.
# Units SI (metres). Points, detections and goals are in the global frame (map).

# Named preset: its keys (under presets:) are applied over the shared keys of this file.
preset: thesis_examples
presets:
  thesis_examples:            # worked examples of 5.6.3
    approach_distance: 1.2    # goal distance from the group mean (footnote 11)
    scan_distance: 0.5        # SCANNING random step (footnote 12)
    feasible_goals: false
  table_5_23:                 # the experiments' parameters (Table 5.23)
    approach_distance: 3.6    # distance_robot_group
    scan_distance: 1.0        # distance_random_step
    feasible_goals: false
  social:                     # Table 5.23 + map-aware goals (future work 7.2)
    approach_distance: 3.6
    scan_distance: 1.0
    feasible_goals: true
  social_saturating:          # social + saturating group utility (not thesis: priorities can matter)
    approach_distance: 3.6
    scan_distance: 1.0
    feasible_goals: true
    utility_form: saturating
  social_confirm_view:        # social + a short hop that re-sees most unconfirmed people (both scenarios)
    approach_distance: 3.6
    scan_distance: 1.0
    feasible_goals: true
    people_first: true
    people_first_scenarios: DANGER,DISCOVER
    people_first_mode: view
  social_confirm:             # social + DANGER approaches unconfirmed people first (people_first)
    approach_distance: 3.6
    scan_distance: 1.0
    feasible_goals: true
    people_first: true
  social_confirm_auto:        # social_confirm with few people, social_confirm_view in a crowd (crowd_size)
    approach_distance: 3.6
    scan_distance: 1.0
    feasible_goals: true
    people_first: true
    people_first_scenarios: DANGER,DISCOVER
    people_first_mode: crowd

# DANGER (find people in the least time) or DISCOVER (find as many as possible), 5.6.1.
scenario: DISCOVER

# Action priorities a_P = [GO LIKELY, GO UNDEFINED, SCANNING], Eq 5.8.
priorities:
  DANGER: [1.0, 0.5, 0.1]
  DISCOVER: [0.5, 1.0, 0.1]

# Reward weight matrices (Eq 5.22): row 1 [dp, common, new] when dp > 0,
# row 2 [dp, common, lost] when dp <= 0. DISCOVER Eq 5.23, DANGER Eq 5.24, UNWEIGHTED Eq 5.19.
reward_weights:
  DISCOVER: [[1.0, 0.5, 2.0], [1.0, 0.5, -0.5]]
  DANGER: [[1.0, 1.0, 2.0], [1.0, 1.0, -2.0]]
  UNWEIGHTED: [[1.0, 1.0, 1.0], [1.0, 1.0, -1.0]]

# Group utility: "joined" = Eq 5.12 e^x/d^2 + ln(x + eps) (the thesis' final choice),
# "piecewise" = Eq 5.11 with the threshold of footnote 10, "saturating" (not thesis) =
# e^xs (1 - e^(-x/xs)) / d^2 + ln(x + eps): beyond ~xs points a group is not more urgent.
utility_form: joined
epsilon: 1.0e-15            # footnote 9
piecewise_threshold: 0.5    # footnote 10 (eps < t < 1)
saturation_points: 8.0      # xs of the saturating form (about one leg's points at 3 m)
# Not in the thesis: d is clamped to at least this (the laser range_min) so that a group on
# the robot gives a finite utility instead of e^x / 0.
min_group_distance: 0.05

# Ward agglomerative clustering (5.5); groups are not merged at >= 2.4 m (2 x Hall 1.2 m).
distance_threshold: 2.4     # Table 5.23 distance_clustering
clustering_backend: sklearn # sklearn (thesis) | scipy (same partition, faster)

# ID assignment / memory list (5.6.1). Not given by the thesis: a point keeps a known ID when
# it is found within this radius (Hall intimate radius 0.45 m, the assumption of Eq 5.9).
association_radius: 0.45
update_positions: true        # known IDs follow their last matched position
first_id: 0                   # the first integer assigned
# The chosen group's points enter the memory list when the action ends; also when the
# navigation failed (true), so that an unreachable group is not chosen for ever.
mark_visited_on_failure: true

# Reward (5.6.4): detections of consecutive steps within this radius are the same person
# (one-to-one Hungarian matching). Not given by the thesis.
match_radius: 0.5

# Action execution (5.6.2-5.6.3); approach_distance and scan_distance come from the preset.
scan_mode: circle           # circle: exactly scan_distance away; box: uniform in [-d, d] per axis

# Beyond the thesis (7.2): goals on rings around the group / random scan poses are kept only
# when free on the map (inflated by the robot radius), reachable from the robot (flood fill)
# and outside everyone's personal space (feasible_goals, from the preset). Needs a map
# (DeterministicPolicy.set_map); without one only the personal space is checked.
personal_space_radius: 1.2          # Hall personal space
personal_space_includes_group: true # the chosen group's points count as people too
robot_radius: 0.35                  # m, inflation for reachable goals = the planner's (config/navigation.yaml)
goal_clearance: 0.45                # m from the goal to the nearest map obstacle (>= robot_radius + the nav stop_distance 0.15; 0 = only the inflation)
unknown_is_occupied: true           # unknown map cells (-1) are not goal candidates
n_angles: 36                        # candidates per ring (every 10 degrees)
ring_step: 0.5                      # rings at approach_distance + k * ring_step ...
n_rings: 4                          # ... for k = 0..n_rings-1
scan_samples: 32                    # random scanning candidates tried

# Beyond the thesis: in the listed scenarios, a detected person that the tracked rule
# (confirmation below) has not confirmed yet is approached first, most confident first, instead of the
# Eq 5.18 argmax (thesis 6.2: DANGER expects "a more direct movement towards people detected,
# before moving around the environment"). Off in the thesis presets; on in social_confirm.
people_first: false                 # set by the preset
people_first_scenarios: DANGER      # comma-separated scenarios it applies to
people_approach_distance: 1.5       # m, goal ring around the person (>= personal space 1.2 m)
people_first_attempts: 2            # approaches per person before it is left to the thesis choice
people_first_min_confidence: 0.7    # only detections this confident now (= confirmation median) are approached
people_view_change: 0.785398163397  # rad (45 deg): preferred change of viewing direction for the approach
people_pass_clearance: 0.0          # m, >0: the approach's goal must be reachable without passing a detected person this close (off: measured worse)
people_need_sight: true             # re-viewing goals must see the person past the map's walls (line of sight on the map; off: the rings' nearest pose, even in the next room)
people_first_mode: single           # single: approach one person; view: hop view_step to see most of them again; crowd: below
crowd_size: 6                       # mode crowd: view with >= this many unconfirmed people detected, else ...
single_scenarios: DANGER            # ... single in these scenarios (comma separated), the thesis' choice in the others
view_step: 1.0                      # m, hop length of people_first_mode view (>= the tracked rule's 0.5 m baseline)
view_range: 6.0                     # m, people farther than this from a candidate pose do not count as seen
view_half_fov: 1.75                 # rad, half field of view counted (TIAGo laser: +-1.80 rad)

# Seed of the numpy Generator used for SCANNING (when no Generator is passed).
seed: 0

# When a detected person counts as confirmed (policy/confirmation.py; read by run_experiments,
# which scores every run with the thesis rule "any" and with the "tracked" rule below).
confirmation:
  rule: tracked               # any = thesis (Alg 13 / Eq 6.2: one detection >= 0.35) | tracked
  gate: 0.35                  # m, a window's person joins a track this close (one-to-one, Hungarian)
  max_speed: 0.0              # m/s, the gate grows by this x the time since the track was seen
  min_snapshots: 2            # perception windows the track was detected in
  min_baseline: 0.5           # m, spread of the robot positions of those detections (other viewpoints)
  min_median_confidence: 0.7  # median detection confidence of the track
  min_hit_ratio: 0.5          # detected in this share of the windows it was in the field of view
  half_fov: 1.80437970161     # rad, laser half field of view (Listing 5.1) for the hit ratio
  view_range: 8.0             # m, farther positions do not count as in view
  occlusion_margin: 0.3       # m, a window whose median-scan beam towards the track returned this much nearer did not see it (0: occlusion ignored)
  laser_x: 0.202              # m, laser ahead of base_footprint
  position: mean              # a track's position: mean of its detections | last (walking people)
  # Beyond the thesis: cones, bins and box corners that the detector keeps (policy/confirmation.py,
  # perception/footprint.py). 0 / 0 switch the footprint veto off (the default); fov_margin 0 switches that check off.
  fov_margin: 0.25            # rad, the confirming detection lies this far inside the field of view's edge
  min_footprint_share: 0.0    # share of the track's measured outlines that must look like two legs (0: veto off; 0.34 = the veto chosen on scratch lab runs for the earlier detector: with the recommended pipeline it rejected real people on the tune range and no false one there or in the open lab worlds, docs/RESULTS.md "Experiments: tune range")
  min_footprint_rms: 0.03     # m, two legs: circle-fit RMS of the outline in the median scan >= this ...
  max_footprint_rms: 0.045    # m, ... and <= this (box corners are above)
  min_pair_radius: 0.09       # m, ... over a fitted circle at least this big (two legs span ~0.3 m; 0: not checked)
  # A round outline (RMS < min_footprint_rms) also looks like a person when its fitted circle has one
  # leg's radius (the other leg hidden behind it): Kasa fits of the median scan, biased low by the noise,
  # give 0.044-0.059 m for a 0.067 m leg, 0.074-0.099 for a cone, <= 0.04 for a pole. 0 / 0: off.
  min_leg_radius: 0.04        # m, fitted radius of one leg >= this ...
  max_leg_radius: 0.06        # m, ... and <= this
  min_footprint_views: 0      # measured outlines a still track needs (0: unmeasured tracks are not vetoed)
  moving_spread: 0.5          # m, a track whose detections spread farther moved: no footprint veto
  # Beyond the thesis: walkers (policy/confirmation.py). A track flagged moving by the perception tracker
  # (DetectedPeople.moving; pipelines with +track) in this many windows is confirmed once its median
  # confidence reaches min_median_confidence, without the viewpoint baseline, hit ratio and footprint veto
  # (0: off; without a tracker nothing changes). 2 chosen on the generated tune range (docs/RESULTS.md
  # "Experiments: tune range", walkers table: 1 confirms more corridor walkers but adds false people there).
  min_moving_windows: 2
  moving_speed: 1.5           # m/s, a moving detection joins a track moving when last seen within gate + this x dt

# How a perception window's detections become its people (perception/window.py WindowConfig; read by
# run_experiments for the in-process runs and by policy_node, which merges by DetectedPeople.track_ids).
# Beyond the thesis; chosen on the generated tune range (docs/RESULTS.md "Experiments: tune range", variants and
# attribution tables): the radius merge cuts a walker (~1.3 m per 1 s window) into two or three people, and the
# mean of a walker's detections lies behind it - most false people of the tracked rule were these.
window:
  merge: track                # radius = thesis (greedy within merge_radius, DR-SPAAM's NMS radius) | track: one entry per pipeline track id first, then that merge (without a tracker: radius)
  merge_radius: 0.5           # m
  moving_position: last       # a track that moved in the window: mean of its detections | last (its latest detection)
  moving_spread: 0.2          # m, a track whose detections spread over more than this moved (besides the tracker's moving flag)
  flag_spread: .inf           # m, such a track also carries the moving flag (walker path) beyond this spread (.inf: the tracker's flag only; 0.3-0.5 measured: more walkers, more false people)
  chain_radius: 0.7           # m, a track that ended within this of where a later track of the window began is the same person (the tracker lost a walker; 0: off; 0.3-1.0 measured, 0.7 fewest false people)
