"""Model-human comparison (ssr-model.md §3): attempt tables, per-level statistics, bootstrap
intervals, the ablation table, pictures and a Markdown report.

    from analysis.compare.report import build_report
    build_report(Path("human.csv"), [Path("full.csv")], Path("out"), levels_dir=Path("levels"))
"""
