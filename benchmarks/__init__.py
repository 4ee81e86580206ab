"""Benchmarks of dlrhit-gym (shipped as ``dlrhit_gym.benchmarks``; also runnable as scripts)."""
