# rl-zoo3 hyperparameters (sac) for the DLR/HIT Hand II tasks: the same env kwargs, normalisation, step
# budget, policy and hyperparameters as `dlrhit-gym train --algo sac`.
# GENERATED from agents/configs/*.toml by `python -m dlrhit_gym.rl.zoo`: edit those, then rerun it.
#
#   python -m rl_zoo3.train --algo sac --env DLRHit/FingerReach-v0 --gym-packages dlrhit_gym \
#       -conf agents/rl_zoo3/sac.yml --num-threads 1 --eval-freq 5000 --eval-episodes 20 -f logs

"DLRHit/FingerReach-v0":
  n_timesteps: 150000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: fixed, target_mode: absolute}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.001
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.95
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/FingerPress-v0":
  n_timesteps: 80000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable_kp}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.001
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.97
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/FingerSlide-v0":
  n_timesteps: 50000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 128
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/HandReach-v0":
  n_timesteps: 60000
  policy: MultiInputPolicy
  env_kwargs: {impedance_mode: fixed, target_mode: absolute}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  gamma: 0.95
  tau: 0.05
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [256, 256]}
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: future}

"DLRHit/HandGrasp-v0":
  n_timesteps: 50000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable_kp}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 128
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/HandTurn-v0":
  n_timesteps: 60000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable_kp}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.001
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 128
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: {net_arch: [128, 128]}
