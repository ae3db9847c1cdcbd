"""Experiment grids: the paper's study as cells run on a local pool or a Ray cluster, and its report."""
