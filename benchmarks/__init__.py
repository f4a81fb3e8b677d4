"""Speed benchmarks of MecanumTrack; ``python -m benchmarks.run_all`` prints every figure."""
