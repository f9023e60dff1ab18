"""Runs and studies built on everything else: scenarios, comparisons, benchmarks."""
