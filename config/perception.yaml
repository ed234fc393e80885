# One perception pipeline (src/social_active_perception/perception/pipeline.py):
#   leg classifier -> person detector -> late fusion -> static scene -> map prior -> tracker -> threshold
# The same object runs in dr_spaam_node (~pipeline), run_experiments, the learning task env,
# detect_bag and evaluate_detector (--pipeline NAME), so what is measured is what runs on the robot.
# A pipeline = `defaults` below, then the keys of its entry under `pipelines` (nested keys merge).
# Besides these names, `hybrid_<preset>`, `gated_<preset>`, `veto_<preset>` and `template_<preset>` are
# built for any leg classifier preset (thesis | adaptive | denoised | approach), see pipeline.py.
default: recommended         # the pipeline the nodes, the experiments and the offline commands use when none is named (chosen on the tune sets, see its entry)
defaults:
  classifier: denoised       # leg classifier preset (leg_classifier.PRESETS): LIKELY / UNDEFINED points, fusion, hybrid input
  conf_thresh: 0.35          # thesis: published people need this confidence
  output: detections         # detections (per scan) | tracks (tracker output) | fused (per-scan detections, confidence averaged with their track's); the last two need tracker/enabled
  detector:
    kind: dr_spaam           # dr_spaam (network checkpoint, DR-SPAAM or DROW3) | geometric | template (LIKELY groups) | leg_pairs (paired LIKELY legs) | none
    checkpoint: models/dr_spaam_w0125_s4.safetensors   # relative to the package root (kind dr_spaam)
    input: raw               # raw scan | likely (the classifier's scan_likely: the thesis' hybrid)
    stride: null             # network on every k-th beam; null = the checkpoint's own
    nms_radius: 0.5          # m, NMS distance between detections (kind dr_spaam)
    geometric: {}            # kind geometric: perception/geometric.GeometricParams overrides (defaults = the issue's floor)
  fusion:
    kind: none               # none | gate (keep detections with a LIKELY / UNDEFINED beam near) | veto (drop detections on long groups) | geometric (union with the geometric floor, confidences weighted)
    radius: 0.3              # m, beams (gate, veto) or geometric detections (geometric) this close to a detection decide
    extent: 1.0              # m, veto: a group longer than this is no person's legs
    weight: 0.5              # geometric: the floor's share of a fused confidence (perception/fusion.fuse_with_geometric)
  static_scene:
    enabled: false           # confidences * (1 - share of static scene) (perception/static_scene.py; needs the laser pose in a fixed frame); off: a person standing still for min_age s becomes scene too
    resolution: 0.1          # m, grid cell
    size: 40.0               # m, side of the square grid, re-centred on the laser near its border
    min_age: 2.0             # s, a cell occupied this long without being seen free is static scene (also: the grid starts again after a gap this long)
    free_margin: 0.3         # m, rays clear cells only up to this distance before their end point
    max_free_range: 8.0      # m, rays clear cells up to this range (cost: range / resolution cells per beam)
    support_radius: 0.35     # m, scan points this close to a detection decide its static share
  map_prior:
    enabled: false           # confidences * (1 - weight * occupied share) on the robot's map (needs the map and the laser pose in map)
    radius: 0.15             # m, disc around a detection whose map cells are looked at
    weight: 1.0              # 1 = a detection on fully occupied cells gets confidence 0
  tracker:
    enabled: false           # multi-person tracker in the fixed frame (perception/tracker.py)
pipelines:
  recommended:                # THE one default (robot, experiments, offline tools): network + tracker + map prior, chosen on the tune sets by the rule of docs/RESULTS.md "Experiments: tune range, configurations compared"
    detector: {checkpoint: models/drow3_real_w0125_s4_ft2k.safetensors}   # DROW3 x0.125 s4, real composites + generated rooms, 5000 + 2000 steps (models/README.md)
    tracker: {enabled: true}  # tracker in the fixed frame (people_tracked, moving flags, track ids for the policy's window)
    map_prior: {enabled: true}  # detections on the map's occupied cells lose confidence (no map / no localisation: off)
    output: fused             # per-scan detections, confidence = mean of the detector's and the track's
    conf_thresh: 0.75         # chosen by tools/choose_threshold.py on the tune sets (docs/RESULTS.md "Threshold choice")
  drow3_geofused:             # recommended + union with the geometric floor: best on the real tune composites, but 0.28 false people per run in the closed loop on the tune range (goal 0.1)
    detector: {checkpoint: models/drow3_real_w0125_s4_ft2k.safetensors}
    fusion: {kind: geometric, weight: 0.3}  # weight chosen on the real tune composites, near and far
    tracker: {enabled: true}
    map_prior: {enabled: true}
    output: fused
    conf_thresh: 0.75
  drow3_fused:                # recommended with the network before the 2000 more steps (drow3_real_w0125_s4): the experiments' pipeline before the one default
    detector: {checkpoint: models/drow3_real_w0125_s4.safetensors}
    tracker: {enabled: true}
    map_prior: {enabled: true}
    output: fused
    conf_thresh: 0.75
  drow3_real:                 # the same network per scan, no tracker (the ablation's "no temporal evidence")
    detector: {checkpoint: models/drow3_real_w0125_s4_ft2k.safetensors}
  dr_spaam: {}               # "DR-SPAAM only": the network on the raw scan (thesis 4.4; the simulator-trained checkpoint)
  drow3:                     # the same with the DROW3 checkpoint (no memory)
    detector: {checkpoint: models/drow3_w0125_s4.safetensors}
  thesis:                    # the thesis' "pre-processing + DR-SPAAM": the network on scan_likely of the thesis classifier
    classifier: thesis
    detector: {input: likely}
  leg_pairs:                 # no network: paired LIKELY legs of the classifier (the experiments' cheap `--detection template`)
    detector: {kind: leg_pairs}
  geometric:                 # the floor: jump segmentation, leg width / point count, leg pairing (no learning)
    detector: {kind: geometric}
