"""Command-line entry points: ``mecanum-train``, ``mecanum-eval`` and ``mecanum-paper``."""
