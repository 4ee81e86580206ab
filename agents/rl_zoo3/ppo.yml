# rl-zoo3 hyperparameters (ppo) for the DLR/HIT Hand II tasks: the same env kwargs, normalisation, step
# budget, policy and hyperparameters as `dlrhit-gym train --algo ppo`.
# GENERATED from agents/configs/*.toml by `python -m dlrhit_gym.rl.zoo`: edit those, then rerun it.
#
#   python -m rl_zoo3.train --algo ppo --env DLRHit/FingerReach-v0 --gym-packages dlrhit_gym \
#       -conf agents/rl_zoo3/ppo.yml --num-threads 1 --eval-freq 5000 --eval-episodes 20 -f logs

"DLRHit/FingerReach-v0":
  n_timesteps: 150000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: fixed, target_mode: absolute}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.0003
  n_steps: 1000
  batch_size: 125
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/FingerPress-v0":
  n_timesteps: 80000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable_kp}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.0003
  n_steps: 1000
  batch_size: 125
  n_epochs: 10
  gamma: 0.97
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/FingerSlide-v0":
  n_timesteps: 50000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.0003
  n_steps: 1000
  batch_size: 125
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/HandReach-v0":
  n_timesteps: 60000
  policy: MultiInputPolicy
  env_kwargs: {impedance_mode: fixed, target_mode: absolute}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.0003
  n_steps: 1000
  batch_size: 250
  n_epochs: 10
  gamma: 0.95
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [256, 256]}

"DLRHit/HandGrasp-v0":
  n_timesteps: 50000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable_kp}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.0003
  n_steps: 1000
  batch_size: 125
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [128, 128]}

"DLRHit/HandTurn-v0":
  n_timesteps: 60000
  policy: MlpPolicy
  env_kwargs: {impedance_mode: variable_kp}
  normalize: {norm_obs: true, norm_reward: false}
  learning_rate: 0.0003
  n_steps: 1000
  batch_size: 125
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  policy_kwargs: {net_arch: [128, 128]}
