"""Experiments end to end: experiment files, the runner and the results store (Section 5)."""

from grasspixel.experiment.config import ExperimentConfig, load_experiment, parse_experiment

__all__ = ["ExperimentConfig", "load_experiment", "parse_experiment"]
