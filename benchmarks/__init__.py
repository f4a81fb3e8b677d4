"""Speed benchmarks of MecanumTrack; ``mecanum-benchmarks`` prints every figure."""
