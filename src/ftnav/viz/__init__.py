"""Figures. Every function takes a matplotlib ``Axes`` (or a figure) and data, returns the
artists, and never runs an algorithm. Import :func:`use_agg` first in headless code."""


def use_agg() -> None:
    """Select the non-interactive Agg backend (headless machines, CI)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
