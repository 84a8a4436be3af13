"""Defaults of ``ftnav train drnn``, in a module light enough for the CLI's help to import."""

DEFAULT_N_WORLDS = 40
"""Random worlds of the phase-1 data set."""
DEFAULT_EPOCHS = 40
"""Phase-1 training epochs."""
DEFAULT_ONLINE_WORLDS = 30
"""Phase-2 training worlds of the packaged weights (``ftnav train drnn --online-worlds``)."""
DEFAULT_WEIGHTS_OUT = "drnn_weights.npz"
"""Where ``ftnav train drnn`` writes without ``--out``: the current folder, never the package."""
