"""Runtime settings: where numba caches compiled kernels, and the kernel and FFT thread count."""
