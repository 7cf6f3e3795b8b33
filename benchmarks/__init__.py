"""Benchmarks of nibble_drake against baselines measured in the same run.

Run ``python -m benchmarks.run [--quick] [--json]`` from the repository root.
"""
