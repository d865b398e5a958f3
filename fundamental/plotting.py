"""Figures are drawn headless (matplotlib's Agg backend) and written to files the user named."""


def pyplot():
    """matplotlib.pyplot on the Agg backend, imported on first use (a CLI run without figures
    does not pay for matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt
