"""wormfield: a soft braided-mesh worm robot driven by the continuum Wilson-Cowan neural
field of Boxerbaum et al. (IROS 2011), on Taichi kernels.

The public API (imported lazily, so that ``import wormfield`` never starts Taichi)::

    import wormfield
    wormfield.init(arch="cpu", precision="f64")     # once per process
    cfg = wormfield.load_config(overrides=["simulation.duration=2"])
    sim = wormfield.Simulation(cfg, batch=2)
    sim.set_descending(1, turn=0.5)                  # worm 1 turns left from now on
    sim.advance(100)                                 # 100 control steps
    obs = sim.observe()                              # host arrays of the whole batch

Subpackages: ``wormfield.fields`` (the controller), ``wormfield.mechanics`` (the body and
terrain), ``wormfield.sensors``, ``wormfield.logs`` (MCAP and rerun) and
``wormfield.experiments`` (the benchmark suite, sweeps, perf, figures).
"""

__version__ = "0.1.0"

# name -> (module, attribute): what ``from wormfield import NAME`` gives
_API = {
    "init": ("runtime", "init"),
    "Config": ("config", "Config"),
    "ConfigError": ("config", "ConfigError"),
    "load_config": ("config", "load"),
    "config_from_dict": ("config", "from_dict"),
    "Simulation": ("simulation", "Simulation"),
    "Observation": ("simulation", "Observation"),
    "Metrics": ("metrics", "Metrics"),
    "Recording": ("run", "Recording"),
    "simulate": ("run", "simulate"),
    "simulate_batch": ("run", "simulate_batch"),
    "RunResult": ("run", "RunResult"),
    "BatchResult": ("run", "BatchResult"),
    "InputError": ("errors", "InputError"),
}

__all__ = ["__version__", *_API]


def __getattr__(name):
    if name in _API:
        import importlib

        module, attr = _API[name]
        return getattr(importlib.import_module(f"{__name__}.{module}"), attr)
    raise AttributeError(f"module 'wormfield' has no attribute {name!r}")
