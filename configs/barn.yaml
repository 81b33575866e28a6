# The paper's training setup on a SLURM cluster: 75 BARN training worlds, one actor per world
# generating two episodes per policy version, a learner with TD3 at the paper's settings (on
# CUDA where the node has a GPU, else the CPU: learner.device auto), ending after max_updates.
# Runs anywhere: `adp local --config configs/barn.yaml --actors 1` on a laptop.
# Set slurm.partition / account / env_setup for your cluster, e.g.
#   adp config show configs/barn.yaml slurm.partition=gpu slurm.env_setup='source ~/adp/.venv/bin/activate'
run:
  name: barn
  split: train

env:
  planner: dwa
  action_mode: decremental
  max_speed: 2.0
  decision_period: 0.25
  planner_rate: 20.0
  # Episodes end by the BARN rules (goal, collision, 100 s timeout): no decision cap.

actors:
  count: 75                  # one per training world (round robin)
  episodes_per_policy: 2
  noise_start: 0.15
  noise_end: 0.05
  noise_decay_updates: 500_000
  world_assignment: round_robin

learner:
  device: auto
  threads: 4
  batch_size: 128
  actor_lr: 1.0e-5
  critic_lr: 2.0e-5
  gamma: 0.95
  n_step: 6
  tau: 0.005
  policy_noise: 0.2
  noise_clip: 0.5
  policy_delay: 2
  replay_size: 200_000
  warmup_transitions: 1024
  updates_per_transition: 1.0   # held both ways: the actors wait while the learner catches up
  max_updates: 1_000_000        # the stop criterion
  critic_warmup_updates: 2048
  checkpoint_every: 10_000      # archived copies for the learning curves
  keep_checkpoints: 10
  critic_hidden: [512, 256]

slurm:
  time: "2-00:00:00"
  cpus_per_task: 2
  mem: 4G
  learner_cpus: 8
  learner_mem: 32G
  learner_gres: gpu:1
  requeue: true
  signal: USR1
  signal_seconds: 300

eval:
  split: test
  runs: 20
  trim: 5
  max_speeds: [1.0, 1.5, 2.0]
  workers: 8
