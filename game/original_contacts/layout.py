"""The guard between the compiled original contacts and pymunk: checked once, at import.

The C code (``src/``) reads and writes Chipmunk's arbiter and contact structs directly and calls
five Chipmunk functions through pymunk's library. pymunk ships no headers, so the C code declares
the structs itself (``src/chipmunk_abi.h``); this module compares each declared field and size with
the layout pymunk's own cffi module was built with, and that pymunk is the version the reference
tests were run against. Any difference raises ``ChipmunkLayoutError`` naming it: a pymunk change
is a deliberate step (update ``PYMUNK_VERSION`` and re-run tests/game/test_original_engine.py),
never a silent one.
"""

from __future__ import annotations

from typing import Any

import pymunk
from pymunk._chipmunk import ffi, lib

PYMUNK_VERSION = "7.4.0"
"""The pymunk whose Chipmunk structs the C code was checked against (pinned in pyproject.toml)."""


class ChipmunkLayoutError(ImportError):
    """pymunk's Chipmunk is not the one the original contacts were built and checked against."""


def differences(native_layout: list[tuple[str, int, dict[str, int]]], version: str = pymunk.version,
                ffi_: Any = ffi) -> list[str]:
    """Every difference between the C code's declared structs and pymunk's, in words (empty: none)."""
    problems = []
    if version != PYMUNK_VERSION:
        problems.append(f"pymunk is {version}, the original contacts were checked against {PYMUNK_VERSION}")
    for struct, size, fields in native_layout:
        name = f"struct {struct}"
        try:
            theirs = ffi_.sizeof(name)
        except (ffi.error, TypeError) as exc:
            problems.append(f"pymunk's cffi module has no complete {name} ({exc})")
            continue
        if theirs != size:
            problems.append(f"sizeof({name}) is {theirs} in pymunk, {size} in the C code")
        for field, offset in fields.items():
            try:
                at = ffi_.offsetof(name, field)
            except (ffi.error, KeyError, TypeError):
                problems.append(f"{name} has no field {field!r} in pymunk")
                continue
            if at != offset:
                problems.append(f"{name}.{field} is at offset {at} in pymunk, {offset} in the C code")
    return problems


def check(native_layout: list[tuple[str, int, dict[str, int]]]) -> None:
    problems = differences(native_layout)
    if problems:
        raise ChipmunkLayoutError(
            "the compiled original contacts (game/original_contacts) do not match the installed pymunk: "
            + "; ".join(problems)
            + ". Install the pinned pymunk (pip install -e .) or, to move to another pymunk deliberately, update "
            "game/original_contacts/src/chipmunk_abi.h and PYMUNK_VERSION and re-run tests/game/test_original_engine.py")


def function_addresses() -> tuple[int, int, int, int, int, int, int]:
    """Arguments of ``_native.bind``: pymunk's Chipmunk functions the C code calls, and two enum values."""
    def address(name: str) -> int:
        return int(ffi.cast("uintptr_t", ffi.addressof(lib, name)))

    return (address("cpBodyGetPosition"), address("cpBodyGetAngle"), address("cpSpaceGetUserData"),
            address("cpSpaceStep"), address("cpPolyShapeSetRadius"), int(lib.CP_ARBITER_STATE_FIRST_COLLISION),
            int(lib.CP_ARBITER_STATE_NORMAL))
