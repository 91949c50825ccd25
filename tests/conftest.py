"""Suite-wide settings, applied before any test module imports numpy."""
import os

from wavecouple.services import BLAS_THREADS

# the services' own setting (services.BLAS_THREADS): the in-process far fields of the tests share the
# cores with the service processes they start; the user's setting wins
for _k in BLAS_THREADS:
    os.environ.setdefault(_k, "1")
