"""Compare vtlab's world with the original engine (original_engine.js), sub-step by sub-step.

    python benchmarks/reference/compare.py LEVEL.json TOOL X Y [--settings JSON] [--steps N] [--json]

LEVEL.json is a level in the original game's format (``vtlab levels export`` writes one);
``--settings`` is a JSON object of changes to game.settings.DEFAULT (ORIGINAL_ENGINE), e.g.
'{"original_narrow_phase": false}' for CHIPMUNK7_CONTACTS. Prints the first sub-step at which any body's
position differs by more than 1e-12, 1e-9, 1e-6 and 1e-3, the largest differences at a few
sub-steps, and both success times. Needs node and ``npm ci`` in this folder.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from game.contacts import RunState  # noqa: E402
from game.noise import NO_NOISE  # noqa: E402
from game.original import import_file  # noqa: E402
from game.settings import DEFAULT  # noqa: E402
from game.simulate import frame_stepper  # noqa: E402
from game.world import body_pose, build_world  # noqa: E402

REF = HERE / "original_engine.js"
THRESHOLDS = (1e-12, 1e-9, 1e-6, 1e-3)
CHECKPOINTS = (0, 1, 100, 500, 1000, 2200)


def run_ref(path: str, tool: str, x: float, y: float, steps: int) -> dict[str, Any]:
    out = subprocess.run(["node", str(REF), path, tool, repr(x), repr(y), "--steps", str(steps)],
                         check=True, capture_output=True, text=True, cwd=HERE).stdout
    return json.loads(out)


def run_vtlab(path: str, tool: str, x: float, y: float, settings_changes: dict[str, Any], steps: int) -> dict[str, Any]:
    """The same loop as game.simulate._run (clock before the frame, late contacts settled after it),
    with the poses recorded after every sub-step and no stop on success."""
    level = import_file(path)
    settings = DEFAULT.with_(**settings_changes)
    world = build_world(level, settings, 1.0, tool=(tool, x, y))
    run = RunState(level, world, NO_NOISE, None, late_contacts=settings.late_static_contacts,
                   original_narrow_phase=settings.original_narrow_phase, substep=settings.substep)
    names = list(world.dynamic)
    bodies = [world.bodies[n] for n in names]
    poses = {n: [body_pose(b)] for n, b in zip(names, bodies, strict=True)}
    step = frame_stepper(world.space, settings.substep, 1)  # one sub-step per call
    k = frames = 0
    t = 0.0
    success = None
    while k < steps:
        run.time += settings.frame
        for _ in range(settings.steps_per_frame):
            if k >= steps:
                break
            step()
            k += 1
            for n, b in zip(names, bodies, strict=True):
                poses[n].append(body_pose(b))
        run.check()
        if run.late:
            run.settle_late_contacts()
        t += settings.frame
        frames += 1
        if success is None and run.tracker.met(run.time):
            success = t
    return {"names": names, "poses": poses, "success_time": success}


def compare(ref: dict[str, Any], vt: dict[str, Any]) -> dict[str, Any]:
    names = [n for n in ref["names"] if n in vt["poses"]]
    missing = sorted(set(ref["names"]) ^ set(vt["names"]))
    n_steps = min(len(ref["steps"]), min(len(p) for p in vt["poses"].values()))
    first: dict[float, tuple[Any, ...] | None] = dict.fromkeys(THRESHOLDS)
    worst_at: dict[int, tuple[float, str]] = {}
    max_angle: dict[int, float] = {}
    for i in range(n_steps):
        k = ref["steps"][i]
        worst = (0.0, "")
        worst_a = 0.0
        for n in names:
            rx, ry, ra = ref["poses"][n][i]
            vx, vy, va = vt["poses"][n][k]
            d = max(abs(rx - vx), abs(ry - vy))
            if d > worst[0]:
                worst = (d, n)
            worst_a = max(worst_a, abs(ra - va))
            for th in THRESHOLDS:
                if first[th] is None and d > th:
                    first[th] = (k, n, (rx, ry, ra), (vx, vy, va), d)
        if k in CHECKPOINTS:
            worst_at[k] = worst
            max_angle[k] = worst_a
    return {"first": first, "worst_at": worst_at, "max_angle": max_angle, "missing": missing, "n": n_steps - 1}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("level")
    ap.add_argument("tool")
    ap.add_argument("x", type=float)
    ap.add_argument("y", type=float)
    ap.add_argument("--settings", default="{}")
    ap.add_argument("--steps", type=int, default=2200)
    ap.add_argument("--json", action="store_true", help="one JSON line instead of the report")
    a = ap.parse_args()
    changes = json.loads(a.settings)
    ref = run_ref(a.level, a.tool, a.x, a.y, a.steps)
    vt = run_vtlab(a.level, a.tool, a.x, a.y, changes, a.steps)
    c = compare(ref, vt)
    if a.json:
        print(json.dumps({
            "level": a.level, "tool": a.tool, "x": a.x, "y": a.y, "settings": changes,
            "first": {str(th): (None if v is None else v[0]) for th, v in c["first"].items()},
            "first_body": {str(th): (None if v is None else v[1]) for th, v in c["first"].items()},
            "worst_at": {k: v[0] for k, v in c["worst_at"].items()},
            "ref_success": ref["success_time"], "vt_success": vt["success_time"],
        }))
        return
    print(f"{a.level} {a.tool} ({a.x}, {a.y}) settings={changes}  sub-steps compared: {c['n']}")
    if c["missing"]:
        print(f"  bodies in only one engine: {c['missing']}")
    for th in THRESHOLDS:
        v = c["first"][th]
        if v is None:
            print(f"  > {th:g}: never")
        else:
            k, n, r, w, d = v
            print(f"  > {th:g}: sub-step {k} (frame {math.ceil(k / 11)}), {n}: ref {r!r} vtlab {w!r} (|d| {d:.3g})")
    for k in CHECKPOINTS:
        if k in c["worst_at"]:
            d, n = c["worst_at"][k]
            print(f"  max |d pos| at sub-step {k}: {d:.3g} ({n or '-'}), max |d angle| {c['max_angle'][k]:.3g}")
    print(f"  success time: ref {ref['success_time']}  vtlab {vt['success_time']}")


if __name__ == "__main__":
    main()
