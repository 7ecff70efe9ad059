"""The one compiled part of vtlab: the original engine's contacts (game/original_contacts/src).

Everything else is in pyproject.toml. No fast-math and no FMA contraction: the C code must round
every expression exactly as the reference arithmetic does.
"""

from setuptools import Extension, setup

SOURCES = ["module.c", "engine.c", "bbtree.c", "collide.c"]

setup(
    ext_modules=[
        Extension(
            "game.original_contacts._native",
            sources=[f"game/original_contacts/src/{name}" for name in SOURCES],
            depends=[f"game/original_contacts/src/{name}" for name in ("chipmunk_abi.h", "original.h", "engine.h")],
            extra_compile_args=["-std=c11", "-O3", "-ffp-contract=off", "-fno-fast-math"],
        )
    ]
)
