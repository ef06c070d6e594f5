"""What is built on the simulator: the benchmark suite and its scenarios (``bench``),
sweeps (``sweep``) and the work units both run on, locally or on Ray (``workers``), the
performance table (``perf``) and the paper's figures (``figures``)."""
