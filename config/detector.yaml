# DR-SPAAM / DROW3 person detector (src/social_active_perception/perception/dr_spaam/).
# Loaded by Detector.from_config(path, **overrides); a `preset` (below) is merged first.
# Published values: Jia, Hermans, Leibe, "DR-SPAAM", IROS 2020, and
# VisualComputingInstitute/2D_lidar_person_detection base_dr_spaam_drow_cfg.yaml.

model: dr_spaam            # dr_spaam (spatial-attention memory) | drow3 (no memory)
checkpoint: ""             # .safetensors written by save_checkpoint (models/README.md); relative to the package root; "" = untrained (the pipeline, config/perception.yaml, names the shipped one)
device: cpu                # torch device
stride: null               # run the network on every k-th beam; null = the checkpoint's own (else 1)
nms_radius: 0.5            # m, published NMS distance between detections
min_confidence: 0.0        # votes below this are dropped before NMS (0 = published: keep all)
fuse_batchnorm: true       # fold BN into the convs for inference (same outputs, faster)
seed: 0                    # initialisation seed of an untrained network (no checkpoint)
max_beams: 4096            # a scan with more beams is skipped: empty detections + a throttled warning (bounded work per scan)
max_window_samples: 2048   # cap of one area-mode cutout window's samples (work linear in the beams; a TIAGo scan needs <= 560)

network:                   # ignored when a checkpoint is given (it stores its own)
  width: 1.0               # channel multiplier: 1.0 published (64/128/256/512), 0.5, 0.25
  dropout: 0.5
  num_points: 56
  alpha: 0.5               # auto-regressive memory update rate
  window_size: 11          # spatial-attention neighbourhood in cutouts (11 DROW, 17 JRDB)
  embedding_length: 128    # attention embedding at width 1 (scaled by width)
  panoramic: false         # wrap the attention window (360 deg scanners)

cutout:                    # metric window around every centre beam (ignored with a checkpoint)
  num_points: 56
  window_width: 1.0        # m
  window_depth: 0.5        # m, clip +- and normalise
  padding: 29.99           # m, out-of-FoV samples and 'no return' beams
  area_mode: true

presets:                   # per-scan times: docs/BENCHMARKS.md "## Detector" (one core, 626 beams)
  published:               # the published network, ~0.3 s per scan
    network: {width: 1.0}
    stride: 1
  fast:                    # meets the 10x-headroom goal (<= 6.67 ms per scan): ~5.3 ms
    model: dr_spaam
    network: {width: 0.125}
    stride: 4
  fast_drow3:              # same goal without memory: ~4.5 ms
    model: drow3
    network: {width: 0.125}
    stride: 4
  balanced:                # >= 30 scans/s (issue minimum): ~16 ms, 60 scans/s
    model: dr_spaam
    network: {width: 0.25}
    stride: 2
