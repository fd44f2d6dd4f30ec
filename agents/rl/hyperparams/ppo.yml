# PPO for the allocenvs robots, in RL Zoo's hyperparameter format.
#
#   python -m rl_zoo3.train --algo ppo --env Quadrotor-Alloc-v0 --gym-packages allocenvs \
#       -conf agents/rl/hyperparams/ppo.yml --env-kwargs allocator:"'wls'" --num-threads 1
#   python scripts/train.py --env Quadrotor-Alloc-v0 --allocator wls --out runs/q
#
# RL Zoo reads the entry of the env id it trains (or `default`); it does not
# merge entries, so the shared settings are the anchor `_cpu`, merged into each.
# The task lives in the env wrapper (allocenvs.agents.rl.envs.rl_task): training on the
# random tasks, and the control period for the 1 kHz robots.  RL Zoo replaces
# a file's env_kwargs with --env-kwargs, so nothing the task needs is there.
#
# CPU settings (2 cores): 8 envs x 512 steps per update, minibatches of 512,
# 10 epochs (80 gradient steps per 4096 samples), one torch thread per run.

_cpu: &cpu
  policy: MlpPolicy
  n_envs: 8
  normalize: true
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  # initial action std e^-1 = 0.37 of the half range: std 1 flips the quadrotor
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[64, 64], vf=[64, 64]))"
  monitor_kwargs: "dict(info_keywords=('tracking_rmse', 'vce_mean', 'vce_max', 'de_mean', 'de_max', 'saturation_rate', 'diverged', 'final_error'))"
  callback: allocenvs.agents.rl.callbacks.AllocationMetricsCallback

default:
  <<: *cpu
  n_timesteps: !!float 1e6
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task

DiffDrive-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 4e5
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task

ROV-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 1e6
  # no damping in the plant: the horizon is 10 s (200 steps of 0.05 s)
  gamma: 0.995
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task:
        control_dt: 0.05
        physics_dt: 0.001
    - allocenvs.agents.rl.envs.BodyFrameErrors

Quadrotor-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 1e6
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task:
        control_dt: 0.02
        physics_dt: 0.001

CoopManipulators-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 2e5
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task
