# Resolved configuration of this run; config hash 56ffde78feb3452c6f8143675dd4bb58344fad40fecb2ea500b322cb363683d5.
# Written when the run was created (only RESUMABLE_KEYS change on resume).
# Every process of the run reads it.
run:
  name: adp-cs10
  seed: 0
  root: runs
  worlds: default
  split: train
  world_ids: []
  extra_worlds: ''
  extra_world_ids: []
env:
  planner: ddp
  action_mode: decremental
  max_speed: 2.0
  decision_period: 0.25
  planner_rate: 20.0
  physics_rate: 60.0
  plant: barn
  compute_time: model
  compute_scale: 10.0
  planner_acc_v: 20.0
  planner_acc_w: 25.0
  max_decisions: 0
  timeout: 100.0
  laser_clip: 3.0
  perturb_start: true
  reward:
    success: 50.0
    collision: -100.0
    time: -0.5
    progress: 10.0
    obstacle: 1.0
    obstacle_distance: 0.05
    obstacle_beams: 10
actions:
  schedule:
    p: [1.0, 2.4]
    T: [1.6, 2.2]
    N: [15, 22]
    alpha: [0.0, 0.6]
    initial:
      p: 1.7
      T: 2.0
      N: 20
      alpha: 0.0
  unconstrained:
    steps: 20
    dt: [0.02, 0.18]
    max_total: 2.0
  fixed:
    horizon: 2.0
    dt: [0.05, 0.2]
    checks_per_step: [1, 4]
    initial_dt: 0.1
    initial_checks_per_step: 1
transport:
  foxglove: false
  compression: lz4
  notify: true
sharedfs:
  read_attempts: 6
  read_backoff: 0.05
  read_max_delay: 2.0
  read_timeout: 10.0
  episode_attempts: 5
  visibility_delay: 60.0
  clock_skew: 30.0
actors:
  count: 1
  episodes_per_policy: 2
  noise_start: 0.15
  noise_end: 0.05
  noise_decay_updates: 50000
  max_speeds: [1.0, 1.5, 2.0]
  world_assignment: round_robin
  poll_interval: 1.0
  poll_backoff: 1.5
  poll_max_interval: 30.0
  heartbeat_interval: 5.0
  threads: 1
  max_episodes: 0
learner:
  device: auto
  threads: 2
  batch_size: 128
  actor_lr: 1.0e-05
  critic_lr: 2.0e-05
  gamma: 0.95
  n_step: 6
  tau: 0.005
  policy_noise: 0.2
  noise_clip: 0.5
  policy_delay: 2
  replay_size: 200000
  warmup_transitions: 1024
  critic_warmup_updates: 2048
  updates_per_transition: 1.0
  publish_slack: 128
  checkpoint_every: 10000
  keep_checkpoints: 5
  state_every: 10240
  max_updates: 420000
  feature_extractor: pool_mlp
  feature_hidden: [256, 256]
  critic_hidden: [512, 256]
  ingest_interval: 1.0
  log_every: 100
slurm:
  partition: null
  account: null
  qos: null
  time: 24:00:00
  cpus_per_task: 1
  mem: 4G
  learner_cpus: 4
  learner_mem: 16G
  learner_gres: gpu:1
  actors_per_task: 1
  array_parallelism: 0
  extra_sbatch_lines: []
  env_setup: ''
  requeue: true
  signal: USR1
  signal_seconds: 120
local:
  budget: 2h
  actors: 1
  status_refresh: 30.0
eval:
  split: test
  runs: 20
  trim: 5
  max_speeds: [1.0, 1.5, 2.0]
  failure_time: 50.0
  workers: 1
