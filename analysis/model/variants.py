"""The full model and its ablations, as in the published table (Allen et al., CogSci 2019).

| name  | prior   | simulation | memory |
| ----- | ------- | ---------- | ------ |
| full  | object  | yes        | GP     |
| ps    | object  | yes        | none   |  P+S: proposals always fresh from the prior
| pm    | object  | none       | GP     |  P+M: acts on proposals; learns only from real outcomes
| sm    | uniform | yes        | GP     |  S+M: no object prior
| prior | object  | none       | none   |  acts on prior samples
| guess | uniform | none       | none   |  random placements
| ssup  | object  | yes        | policy |  the later SSUP form: a policy learned by REINFORCE
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal


@dataclass(frozen=True)
class Variant:
    """Which parts of Sample-Simulate-Remember a model configuration has."""

    name: str
    prior: Literal["object", "uniform"]
    simulate: bool
    memory: bool
    label: str
    description: str
    policy: bool = False  # the memory is SSUP's policy instead of the GP


VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant("full", "object", True, True, "Full", "object prior, noisy simulation, GP memory"),
        Variant("ps", "object", True, False, "P+S", "object prior and simulation; no memory"),
        Variant("pm", "object", False, True, "P+M", "object prior and memory of real outcomes; no simulation"),
        Variant("sm", "uniform", True, True, "S+M", "uniform prior over the scene, simulation and memory"),
        Variant("prior", "object", False, False, "Prior", "acts on object-prior samples"),
        Variant("guess", "uniform", False, False, "Guess", "uniformly random legal placements"),
        Variant("ssup", "object", True, True, "SSUP", "object prior, simulation, policy-gradient memory", True),
    )
}


def get_variant(name: str | Variant) -> Variant:
    """The variant called ``name``; ValueError listing the known names otherwise."""
    if isinstance(name, Variant):
        return name
    try:
        return VARIANTS[name]
    except KeyError:
        raise ValueError(f"unknown model variant {name!r}; choose one of {', '.join(VARIANTS)}") from None
