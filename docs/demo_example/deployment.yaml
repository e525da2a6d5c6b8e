devices:
  kind: sim
  camera: null
  robot:
    key: cmd_vel
    msg_type: Twist
    zenoh:
      mode: peer
      connect:
      - tcp/127.0.0.1:7447
      listen: []
      multicast_scouting: false
      config_file: null
    repeat_hz: 10.0
    watchdog_s: 0.5
    max_v_mps: 0.7
    max_omega_radps: 3.0
sim:
  room: office_1
  robot: turtlebot2
  seed: 0
  clock: lockstep
  camera:
    width_px: 640
    height_px: 480
    fps: 10.0
    hfov_deg: 60.0
    eye_m: null
    target_m: null
    distortion_k1: 0.0
    noise_std_dn: 0.0
    jpeg_quality: null
  motion:
    max_v_mps: 0.7
    max_omega_radps: 3.0
    max_accel_mps2: 1.0
    max_alpha_radps2: 6.0
    lag_tau_s: 0.12
    latency_s: 0.08
    slip_std: 0.03
    substep_s: 0.008333333333333333
  actors: true
  lighting_drift: true
  start_xy_m: null
  start_yaw_deg: null
spin:
  places: 5
  turns: 3
  omega_radps: 1.5
  drive_v_mps: 0.4
  settle_s: 0.6
  operator_noise_px: 2.0
  interpolation: motion
detector:
  model: yolov8n.yaml
  crop_px: 160
  crops_per_frame: 1
  background_crops: 0.15
  frame_stride: 2
  val_spins: 1
  epochs: 20
  batch: 16
  patience: 100
  seed: 0
  infer_imgsz: 640
  window_px: 224
  window_sure_score: 0.6
  conf: 0.25
  iou: 0.5
wander:
  minutes: 6.0
  v_mps: 0.25
  min_turn_deg: 90.0
  max_turn_deg: 270.0
  blind_timeout_s: 0.5
  boundary_margin: 0.5
  grace_s: 2.0
  motion_window_s: 1.0
  min_motion_px: 6.0
  stall_s: 1.6
  stall_box_widths: 0.05
  seed: 0
orient_labels:
  interval_s: 1.0
  min_move_px: 8.0
  turn_pad_s: 0.4
  max_size_ratio: null
orient:
  net:
    backbone: efficientnet_lite0
    pretrained: true
    pooling: avg
    fc_layers: 1
    head: bins
    n_bins: 100
    hidden: 256
    crop_px: 96
    margin: 0.15
  alpha: 1.0
  epochs: 6
  min_steps: 450
  batch: 32
  lr: 0.001
  weight_decay: 0.0001
  workers: 2
  seed: 0
  test_minutes: 1.0
  val_share: 0.1
  scarce_minutes: null
  mirror: true
  box_jitter: 0.0
  erase_p: 0.0
follow:
  v_mps: 0.2
  k_cross: 4.0
  k_heading: 1.5
  k_cross_d: 0.3
  k_cross_i: 1.0
  max_i_omega_radps: 0.4
  slow_heading_rad: 0.7853981633974483
  max_omega_radps: 1.2
  turn_omega_radps: 0.8
  k_turn: 2.0
  min_turn_omega_radps: 0.15
  aligned_rad: 0.03490658503988659
  corner_reach_sizes: 0.0
  approach_sizes: 1.0
  compensate_projection: true
  size_smoothing: 0.2
  point: centre
  heading_filter:
    enabled: false
    network_sigma_deg: 4.0
    min_network_confidence: 0.5
    flip_gate_deg: 60.0
    drift_deg_per_sqrt_s: 3.0
    bias_sigma_deg: 10.0
    max_bias_deg: 25.0
    bias_drift_deg_per_sqrt_s: 3.0
    bias_deg_per_turn_rad: 6.0
    turn_rate_error: 0.2
    track_window_s: 0.8
    track_min_sizes: 0.15
    track_max_turn_radps: 0.4
    track_jitter_px: 0.5
    sigma_ok_deg: 15.0
safety:
  frame_timeout_s: 0.5
  lost_timeout_s: 0.5
  min_heading_confidence: 0.5
  unsure_timeout_s: 0.3
  unsure_turn_after_s: 1.0
  unsure_turn_omega_radps: 0.3
  corridor_sizes: 2.5
  stall_travel_m: 0.4
  stall_box_widths: 0.05
  give_up_s: 10.0
  recovered_after_s: 2.0
  max_accel_mps2: 1.0
  max_alpha_radps2: 4.0
gui:
  teleop_max_v_mps: 0.3
  teleop_max_omega_radps: 1.0
  deadman_s: 0.3
  view_fps: 30.0
  jpeg_quality: 80
  control_idle_s: 30.0
  max_points: 200
