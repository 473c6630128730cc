"""pdmp: periodic Dynamic Movement Primitives for unit-quaternion (orientation) trajectories.

Layers (imports run one way): :mod:`pdmp_cli.cli` (typer commands) -> :mod:`pdmp_cli.io` (files,
formats, figures) -> :mod:`pdmp_cli.core` (numerics, no I/O).
"""

__version__ = "0.1.0"
