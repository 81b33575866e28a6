# A few minutes on a two-core machine: one actor, a small replay buffer and a short warm-up, so
# that the first checkpoint is published within about two minutes of the start.
#   adp config show configs/debug.yaml --comments     # every key, with its description
run:
  name: debug
  # Four training worlds instead of all 75: the least challenging four of the train split
  # (the last train ids in "hardest_first" of adp/data/splits.json, the split's difficulty
  # order, 0 = hardest: at 141-146 of 300).  Training never uses test worlds
  # (tests/test_quickstart.py).
  world_ids: [24, 73, 176, 277]

env:
  planner: mppi               # method MPPI-ADP (the MPPI planner, decremental schedule)
  action_mode: decremental
  max_speed: 2.0

actors:
  count: 1
  episodes_per_policy: 2
  noise_decay_updates: 2000
  poll_interval: 0.5
  poll_max_interval: 5.0
  heartbeat_interval: 2.0
  threads: 1

learner:
  device: cpu
  threads: 1
  batch_size: 64
  replay_size: 20_000
  warmup_transitions: 256
  checkpoint_every: 200
  keep_checkpoints: 3
  state_every: 1000
  feature_hidden: [256]
  critic_hidden: [256, 128]
  ingest_interval: 0.5
  log_every: 50

slurm:
  time: "0:20:00"
  cpus_per_task: 1
  mem: 2G
  learner_cpus: 1
  learner_mem: 4G
  signal_seconds: 60

local:
  budget: 6m
  actors: 1
  status_refresh: 5.0

eval:
  runs: 4
  trim: 1
  max_speeds: [2.0]
  workers: 1
