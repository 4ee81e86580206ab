"""Baseline agents of dlrhit-gym: per-task hyperparameters, trained policies and their learning curves
(shipped inside the wheel as ``dlrhit_gym.agents``)."""
