"""ftsmc application layer: the ``ftsmc`` command line, the paper's figures and the sweep.

Pure numerics live in :mod:`core`; this package only arranges, plots and writes them.
"""
