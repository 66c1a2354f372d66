"""Independent references and benchmarks of the numba closed-loop kernel (not part of the package)."""
