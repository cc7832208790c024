"""Benchmarks: accuracy (error against run time), stress (robustness), throughput (CUDA speed)."""
