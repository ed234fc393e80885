# The one recommended configuration of the robot (issue 17 item 3), chosen on the generated tune range
# (world seeds 10000-10099, config/worldgen.yaml) and the open worlds, never on the test range.
# `run_experiments --recommended` runs it (explicit --pipeline / --policy-preset / --confirm win); the
# robot's launch files take the same values (README "Experiments and results"). The other presets and
# pipelines stay documented experiments (docs/RESULTS.md "Experiments: tune range" presets table).
recommended:
  pipeline: recommended          # perception pipeline (config/perception.yaml): the same default the robot runs (its entry says how it was chosen)
  policy_preset: social_confirm_auto  # config/policy.yaml preset
  confirmation: {}               # overrides of config/policy.yaml `confirmation` (empty: that block as it is, walker rule included)
