"""Experiments of the anomaly mission: paper Figs 3–5 and the study beyond the paper."""
