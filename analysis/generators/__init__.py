"""Random level generators: templates over vtlab's own levels, checked solvable by a strategy search.

template = get_template("Basic")
levels, report = generate(template, template.load_bases("levels"), n=100, seed=0, out="gen/Basic")
"""

from __future__ import annotations

from analysis.generators.generate import GenerationReport, generate, iter_levels
from analysis.generators.templates import TEMPLATES, Template, get_template

__all__ = ["TEMPLATES", "GenerationReport", "Template", "generate", "get_template", "iter_levels"]
