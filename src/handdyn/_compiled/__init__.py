"""Private: Numba kernels, grouped by concept."""
