env: visual
env_id: robot_envs/VisualServo-v0
env_kwargs:
  residual_mode: relative
  residual_scale: 0.9
  residual_gate: 0.0
  step_cost: 1.0
  progress_weight: 1.0
  error_scale: 1000.0
  focal_error: 0.1
  extrinsic_rotation_error: 2.0
  controller: ibvs_mean
controller: ibvs_mean
residual: true
algo: sac
timesteps: 60000
seed: 0
n_envs: 1
train_env_seeds:
- 1000
eval_seeds:
- 100
- 101
- 102
- 103
- 104
- 105
- 106
- 107
- 108
- 109
config_source:
- agents/configs/sac.yaml
config_version:
- 8
hyperparams:
  env_kwargs:
    residual_mode: relative
    residual_scale: 0.9
    residual_gate: 0.0
    step_cost: 1.0
    progress_weight: 1.0
    error_scale: 1000.0
  policy_kwargs:
    net_arch:
    - 64
    - 64
  algo_kwargs:
    learning_rate: 0.0003
    buffer_size: 100000
    batch_size: 256
    gamma: 0.9
    tau: 0.005
    train_freq: 4
    gradient_steps: 1
  normalize:
    norm_obs: true
    norm_reward: true
    gamma: 0.9
  residual:
    learning_starts: 100
    log_std_init: -3.0
    policy_warmup: true
    actor_warmup_steps: 2500
    target_entropy: initial
  scratch:
    learning_starts: 1000
  eval:
    freq: 5000
    episodes: 10
  checkpoint_freq: 10000
versions:
  python: 3.11.7
  torch: 2.13.0+cpu
  stable_baselines3: 2.9.2
  gymnasium: 1.4.0
  numpy: 2.4.6
  pybullet: 3.2.7
  pin: 4.1.0
  robot_envs: 0.1.0
  git_commit: be917e0ddfe08bd7b0463f07c4230fff3a66184d
  git_dirty: true
