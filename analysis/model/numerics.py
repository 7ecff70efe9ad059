"""What a model run's numbers depend on besides the code, the parameters and the seed.

A run is reproducible from its seed on one machine with one set of libraries. Across machines it is
not bit for bit: OpenBLAS picks its kernels for the CPU it finds, the GP memory's linear algebra then
differs in the last bits, and a run whose decision is nearly tied (two proposals of almost the same
Expected Improvement, say) goes another way from there. Measured: Falling_B, 40 full-model runs at
seed 1, gave a first-placement log-likelihood of -619.5 with the Haswell kernels and -618.1 with
``OPENBLAS_CORETYPE=Sandybridge``; the fit's objective over the 20 original levels moved by up to
70 nats between two machines. numpy does the same: it dispatches its loops (exp, sums, ...) to the
widest SIMD instructions the CPU has, and its AVX-512 loops (``X86_V4``) round differently from the
AVX2 ones (``X86_V3``). Measured: the full model's run 0 on Basic at seed 1 places its fourth tool at
(44.3, 579.2) on an AVX-512 CPU and at (62.2, 589.1) with ``NPY_DISABLE_CPU_FEATURES="X86_V4"`` there,
as on the AVX2 machine that made docs/model.md's runs. So the fit's provenance and docs/model.md name
the stack they ran on, numpy's SIMD targets included, and the environment variables
``NPY_DISABLE_CPU_FEATURES`` and ``OPENBLAS_CORETYPE`` bring another machine to that stack.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

from threadpoolctl import threadpool_info

LIBRARIES = ("numpy", "scipy", "scikit-learn", "pymunk")


def numpy_simd() -> str:
    """numpy's SIMD dispatch targets in use on this CPU, e.g. ``X86_V3`` or ``X86_V3 X86_V4 AVX512_ICL``.

    The targets numpy was built to dispatch to, less those this CPU lacks or ``NPY_DISABLE_CPU_FEATURES``
    turned off (numpy's own ``__cpu_dispatch__`` and ``__cpu_features__``); ``baseline`` when none is.
    """
    umath = importlib.import_module("numpy._core._multiarray_umath")  # numpy's own report, not in its stubs
    features = getattr(umath, "__cpu_features__", {})
    used = [t for t in getattr(umath, "__cpu_dispatch__", []) if features.get(t)]
    return " ".join(used) or "baseline"


def numeric_stack() -> str:
    """The numeric libraries' versions, numpy's SIMD targets and the BLAS kernels in use, e.g.
    ``numpy 2.4.6 (SIMD X86_V3), ..., openblas 0.3.31 (Haswell)``."""
    parts = []
    for name in LIBRARIES:
        try:
            parts.append(f"{name} {version(name)}" + (f" (SIMD {numpy_simd()})" if name == "numpy" else ""))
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
