"""Residual reinforcement-learning agents on Stable-Baselines3 (later issues)."""
