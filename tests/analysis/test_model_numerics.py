"""The numeric stack a model run names: library versions and the BLAS kernels actually loaded."""

from __future__ import annotations

import os
import subprocess
import sys
from importlib.metadata import version

import numpy as np
import pymunk
import scipy.linalg

from analysis.model.numerics import numeric_stack, numpy_simd


def test_the_stack_names_the_libraries_and_the_blas_kernels() -> None:
    scipy.linalg.cho_factor(np.eye(3))  # the GP memory's algebra: scipy's BLAS is loaded
    stack = numeric_stack()
    assert f"numpy {np.__version__}" in stack and f"pymunk {pymunk.version}" in stack
    assert f"scikit-learn {version('scikit-learn')}" in stack and f"scipy {scipy.__version__}" in stack
    assert "BLAS unknown" not in stack  # the BLAS library loaded, with the kernels it picked for this CPU


def test_the_stack_names_numpys_simd_targets_and_follows_what_the_environment_turns_off() -> None:
    # numpy's AVX-512 loops round differently from its AVX2 ones (a model run can go another way), so
    # the stack says which are in use; NPY_DISABLE_CPU_FEATURES turns them off, as docs/model.md's runs need
    assert f"numpy {np.__version__} (SIMD {numpy_simd()})," in numeric_stack()
    code = "from analysis.model.numerics import numpy_simd; print(numpy_simd())"
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
    narrowed = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    targets = narrowed.stdout.split()
    assert targets and not {"X86_V4", "AVX512_ICL", "AVX512_SPR"} & set(targets)
    assert set(targets) <= set(numpy_simd().split()) | {"baseline"}
