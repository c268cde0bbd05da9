"""The research workflows over :class:`~jaximplode.params.Params`: batched sweeps, fits of
parameters to a measured sensor trace, and constrained design optimisation.

Each workflow is one module with its Python function and, beside it, its command-line
subcommand (``*_cli.py``, registered in :mod:`jaximplode.cli`).
"""
