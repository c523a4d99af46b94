"""paintnet: learned spray-painting path planning (PaintNet, IROS 2023) and what surrounds it.

Importing the package is cheap; heavy modules (torch, trimesh, matplotlib) load on first use.
See :mod:`paintnet.conventions` for units, pose layout and batching.
"""

__version__ = "0.1.0"
