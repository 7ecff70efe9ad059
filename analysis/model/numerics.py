"""What a model run's numbers depend on besides the code, the parameters and the seed.

A run is reproducible from its seed on one machine with one set of libraries. Across machines it is
not bit for bit: OpenBLAS picks its kernels for the CPU it finds, the GP memory's linear algebra then
differs in the last bits, and a run whose decision is nearly tied (two proposals of almost the same
Expected Improvement, say) goes another way from there. Measured: Falling_B, 40 full-model runs at
seed 1, gave a first-placement log-likelihood of -619.5 with the Haswell kernels and -618.1 with
``OPENBLAS_CORETYPE=Sandybridge``; the fit's objective over the 20 original levels moved by up to
70 nats between two machines. So the fit's provenance and docs/model.md name the stack they ran on.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from threadpoolctl import threadpool_info

LIBRARIES = ("numpy", "scipy", "scikit-learn", "pymunk")


def numeric_stack() -> str:
    """The numeric libraries' versions and the BLAS kernels in use, e.g. ``numpy 2.4.6, ..., openblas 0.3.31 (Haswell)``."""
    parts = []
    for name in LIBRARIES:
        try:
            parts.append(f"{name} {version(name)}")
        except PackageNotFoundError:  # pragma: no cover - every one of them is a dependency
            parts.append(f"{name} (not installed)")
    blas = sorted(
        {
            f"{info.get('internal_api', '?')} {info.get('version') or '?'} ({info.get('architecture') or '?'})"
            for info in threadpool_info()
            if info.get("user_api") == "blas"
        }
    )
    return ", ".join(parts + (blas or ["BLAS unknown"]))
