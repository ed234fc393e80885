# The one recommended configuration of the robot (issue 17 item 3), chosen on the generated tune range
# (world seeds 10000-10099, config/worldgen.yaml) and the open worlds, never on the test range.
# `run_experiments --recommended` runs it (explicit --pipeline / --policy-preset / --confirm win); the
# robot's launch files take the same values (README "Experiments and results"). The other presets and
# pipelines stay documented experiments (docs/RESULTS.md "Experiments: tune range" presets table).
recommended:
  pipeline: drow3_fused          # perception pipeline (config/perception.yaml): the network + tracker + map prior at 0.75, chosen on the tune range in the closed loop (docs/RESULTS.md "Experiments: tune range" vs "... pipeline recommended"): it confirmed more people with fewer false ones than `recommended` (geometric fusion, 0.80), whose per-scan choice was made on the detection tune sets
  policy_preset: social_confirm_auto  # config/policy.yaml preset
  confirmation: {}               # overrides of config/policy.yaml `confirmation` (empty: that block as it is, walker rule included)
