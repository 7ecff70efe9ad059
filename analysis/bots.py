"""Simulated participants: the SSR model playing an experiment through the real participant HTTP API.

A bot does what the browser does (docs/api.md): create a session with recruiter-like parameters, consent,
read the instructions, then on every level -- practice included -- let the model choose placements from the
level the server sent, learn from the server's authoritative reward (``ModelState.observe_real``), and stop
when solved or after ``max_attempts``; it then moves on, waiting out the level's time when the server says
``too_early`` (the two-minute rule: use an experiment with a short time limit for quick runs). At the end it
has the completion code. Bots are ``test`` sessions by default, so they do not count in balancing.
"""

from __future__ import annotations

import secrets
import time
import uuid
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import httpx
import numpy as np

from analysis.model.agent import ModelState
from analysis.model.params import DEFAULT_PARAMS, ModelParams
from game.level import parse_level

Log = Callable[[str], None]
MAX_WAIT_S = 3600.0  # never sleep longer than an experiment's longest possible level


class BotError(RuntimeError):
    """The server refused a bot's request in a way a participant could not recover from."""


@dataclass
class BotResult:
    """What one bot did."""

    index: int
    session_id: str | None = None
    completion_code: str | None = None
    attempts: int = 0
    solved: int = 0
    levels: int = 0
    illegal: int = 0
    seconds: float = 0.0
    error: str | None = None
    per_level: list[dict[str, Any]] = field(default_factory=list)


class _Api:
    """The participant endpoints of one session."""

    def __init__(self, client: httpx.Client):
        self.client = client
        self.token = ""

    def call(self, method: str, path: str, body: Any = None) -> httpx.Response:
        for _ in range(20):
            r = self.client.request(method, path, json=body)
            if r.status_code == 429:  # the server's rate limit: wait as told
                time.sleep(r.json()["error"]["detail"].get("retry_after_ms", 500) / 1000)
                continue
            return r
        raise BotError(f"{method} {path}: still rate limited after 20 tries")

    def ok(self, method: str, path: str, body: Any = None) -> Any:
        r = self.call(method, path, body)
        if r.status_code >= 400:
            raise BotError(f"{method} {path}: HTTP {r.status_code}: {r.text[:300]}")
        return r.json()

    def session(self, path: str = "") -> str:
        return f"/api/sessions/{self.token}{path}"


def play_level(
    api: _Api, trial: dict[str, Any], variant: str, params: ModelParams, rng: np.random.Generator, res: BotResult
) -> None:
    """Play the current level until solved, out of attempts, or out of time."""
    level_public = dict(trial["level"])
    level_public.pop("content_hash", None)
    level = parse_level(level_public, f"<server level {trial['level_id']}>")
    state = ModelState(level, variant, params)
    start = time.monotonic()
    made = solved = 0
    while made < params.max_attempts and not solved:
        choice = state.choose(rng)
        action = choice.action
        tool, x, y = state.tools[int(action[0])], float(action[1]), float(action[2])
        body = {
            "trial_index": trial["index"],
            "level_id": trial["level_id"],
            "tool": tool,
            "x": x,
            "y": y,
            "client_time_ms": (time.monotonic() - start) * 1000,
            "attempt_id": uuid.uuid4().hex,
        }
        r = api.call("POST", api.session("/placements"), body)
        if r.status_code == 422 and r.json()["error"]["code"] == "illegal_placement":
            res.illegal += 1  # the model thought it legal; the server is the judge. Try another.
            if res.illegal > 10 * params.max_attempts:
                raise BotError("the server refuses nearly every placement as illegal")
            continue
        if r.status_code == 409 and r.json()["error"]["code"] in ("time_up", "already_solved"):
            break
        if r.status_code >= 400:
            raise BotError(f"placement: HTTP {r.status_code}: {r.text[:300]}")
        out = r.json()
        reward = out["result"].get("reward")
        solved = out["attempt"]["outcome"] == "solved"
        state.observe_real(
            tool, x, y, float(reward) if reward is not None else None, solved=solved, imagined=choice.imagined_reward
        )
        made += 1
    res.attempts += made
    res.solved += int(solved)
    res.levels += 1
    res.per_level.append({"level_id": trial["level_id"], "attempts": made, "solved": solved})


def advance(api: _Api, trial_index: int) -> dict[str, Any]:
    """Leave the level; while unsolved with time left the server answers too_early: wait that long."""
    waited = 0.0
    while True:
        r = api.call("POST", api.session("/next"), {"trial_index": trial_index})
        if r.status_code == 409 and r.json()["error"]["code"] == "too_early":
            wait = r.json()["error"]["detail"]["remaining_ms"] / 1000 + 0.05
            waited += wait
            if waited > MAX_WAIT_S:
                raise BotError("the server keeps answering too_early")
            time.sleep(wait)
            continue
        if r.status_code >= 400:
            raise BotError(f"next: HTTP {r.status_code}: {r.text[:300]}")
        state: dict[str, Any] = r.json()
        return state


def run_bot(
    url: str,
    index: int,
    *,
    variant: str = "full",
    seed: int = 0,
    params: ModelParams = DEFAULT_PARAMS,
    count_in_balancing: bool = False,
    experiment_id: str | None = None,
    timeout: float = 60.0,
) -> BotResult:
    """One simulated participant from the study link to the completion code."""
    res = BotResult(index)
    t0 = time.monotonic()
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    try:
        with httpx.Client(base_url=url, timeout=timeout) as client:
            api = _Api(client)
            exp = api.ok("GET", "/api/experiment")
            if experiment_id is not None and exp["id"] != experiment_id:
                raise BotError(f"the server at {url} runs experiment {exp['id']!r}, not {experiment_id!r}")
            params_q = {
                "PROLIFIC_PID": f"vtlab-bot-{index}-{secrets.token_hex(6)}",
                "STUDY_ID": "vtlab-bots",
                "SESSION_ID": secrets.token_hex(8),
            }
            created = api.ok(
                "POST",
                "/api/sessions",
                {
                    "params": params_q,
                    "client": {"user_agent": f"vtlab-bot/{variant}"},
                    "kind": "live" if count_in_balancing else "test",
                },
            )
            api.token = created["token"]
            res.session_id = created["state"]["session_id"]
            api.ok("POST", api.session("/consent"), {"agree": True})
            state = api.ok("POST", api.session("/instructions"), {})
            while state["phase"] in ("practice", "trials"):
                trial = state["trial"]
                play_level(api, trial, variant, params, rng, res)
                state = advance(api, trial["index"])
            if state["phase"] != "done" or not state.get("completion"):
                raise BotError(f"the session ended in phase {state['phase']!r} without a completion code")
            res.completion_code = state["completion"]["code"]
    except (BotError, httpx.HTTPError, ValueError, KeyError) as exc:
        res.error = f"{type(exc).__name__}: {exc}"
    res.seconds = time.monotonic() - t0
    return res


def run_bots(
    url: str,
    n: int,
    *,
    variant: str = "full",
    seed: int = 0,
    params: ModelParams = DEFAULT_PARAMS,
    count_in_balancing: bool = False,
    experiment_id: str | None = None,
    log: Log | None = None,
) -> list[BotResult]:
    """``n`` bots at once (one thread each: they wait on the network and on each level's clock)."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    from analysis.parallel import single_thread

    single_thread()  # n bots' GP fits in one process: one BLAS thread each is faster than oversubscription
    with ThreadPoolExecutor(max_workers=n) as pool:
        futures = [
            pool.submit(
                run_bot,
                url,
                i,
                variant=variant,
                seed=seed,
                params=params,
                count_in_balancing=count_in_balancing,
                experiment_id=experiment_id,
            )
            for i in range(n)
        ]
        results = []
        for f in futures:
            r = f.result()
            if log:
                log(
                    f"bot {r.index}: "
                    + (
                        f"error: {r.error}"
                        if r.error
                        else f"completion code {r.completion_code} ({r.solved}/{r.levels} levels solved, "
                        f"{r.attempts} attempts, {r.seconds:.1f} s)"
                    )
                )
            results.append(r)
    return results
