"""daemon.bench: user-facing benchmarks (`teleopd bench ...`), each printing JSON on stdout."""
