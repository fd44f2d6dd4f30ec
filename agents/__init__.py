"""Controllers that drive allocenvs tasks: classical controllers and RL helpers.

Every controller implements Stable-Baselines3's policy interface,
``predict(obs, state=None, episode_start=None, deterministic=True)``, so one
evaluation scores a classical controller and a trained policy alike.
This package uses only the public API of :mod:`allocenvs`.
"""
