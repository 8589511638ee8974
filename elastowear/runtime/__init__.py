"""Process-level machinery: forked children for plots, and the background precompilation of kernels."""
