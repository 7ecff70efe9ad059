"""The model of human play and the analyses of attempt data (replay, comparison, plots, fitting)."""
