"""The numeric stack a model run names: library versions and the BLAS kernels actually loaded."""

from __future__ import annotations

from importlib.metadata import version

import numpy as np
import pymunk
import scipy.linalg

from analysis.model.numerics import numeric_stack


def test_the_stack_names_the_libraries_and_the_blas_kernels() -> None:
    scipy.linalg.cho_factor(np.eye(3))  # the GP memory's algebra: scipy's BLAS is loaded
    stack = numeric_stack()
    assert f"numpy {np.__version__}" in stack and f"pymunk {pymunk.version}" in stack
    assert f"scikit-learn {version('scikit-learn')}" in stack and f"scipy {scipy.__version__}" in stack
    assert "BLAS unknown" not in stack  # the BLAS library loaded, with the kernels it picked for this CPU
