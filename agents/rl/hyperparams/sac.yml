# SAC for the allocenvs robots, in RL Zoo's hyperparameter format (see ppo.yml for the layout).
#
#   python -m rl_zoo3.train --algo sac --env Quadrotor-Alloc-v0 --gym-packages allocenvs \
#       -conf agents/rl/hyperparams/sac.yml --env-kwargs allocator:"'wls'" --num-threads 1
#   python scripts/train.py --algo sac --env Quadrotor-Alloc-v0 --allocator wls --out runs/q_sac
#
# The same tasks as ppo.yml (the env_wrapper entries); off-policy settings sized
# for a small CPU.  Smoke-tested (they build, train, save and load), not tuned:
# the results in docs/rl_results.md are PPO's.

_cpu: &cpu
  policy: MlpPolicy
  n_envs: 4
  normalize: "dict(norm_obs=True, norm_reward=False)"
  learning_rate: !!float 3e-4
  buffer_size: 300000
  learning_starts: 5000
  batch_size: 256
  tau: 0.005
  gamma: 0.99
  # 4 envs x train_freq 8 = 32 transitions, then 16 gradient steps (one per 2): CPU-sized
  train_freq: 8
  gradient_steps: 16
  ent_coef: auto
  policy_kwargs: "dict(net_arch=[128, 128], log_std_init=-1.0)"
  monitor_kwargs: "dict(info_keywords=('tracking_rmse', 'vce_mean', 'vce_max', 'de_mean', 'de_max', 'saturation_rate', 'diverged', 'final_error'))"
  callback: allocenvs.agents.rl.callbacks.AllocationMetricsCallback

default:
  <<: *cpu
  n_timesteps: !!float 3e5
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task

DiffDrive-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 2e5
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task

ROV-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 3e5
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task:
        control_dt: 0.05
        physics_dt: 0.001

Quadrotor-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 3e5
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task:
        control_dt: 0.02
        physics_dt: 0.001

CoopManipulators-Alloc-v0:
  <<: *cpu
  n_timesteps: !!float 2e5
  env_wrapper:
    - allocenvs.agents.rl.envs.rl_task
