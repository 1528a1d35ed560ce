"""Gain tuning: per-controller search spaces, multi-objective Optuna studies evaluated on the
campaign engine, Pareto fronts, knee points and the tuned-vs-tuned comparison."""
