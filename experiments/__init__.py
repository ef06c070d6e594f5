"""Experiments: config, runtime, the coupled simulation, the command line."""

__version__ = "0.1.0"
