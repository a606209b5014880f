"""Benchmarks: each module prints measured figures and writes them as JSON under bench/out/."""
