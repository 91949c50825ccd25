from wavecouple import __version__  # noqa: F401  (one version, the package's)

# One BLAS thread per service process: the far field's GMRES works on vectors of ~10⁴ points, too small
# to share, and a second BLAS thread spins against the SPH's on the same cores (a far-field step over
# the bar at dx 0.025 m: 0.13 s with one, 2.8 s with two while an SPH zone ran beside it).
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
