"""Synthetic PaintNet: procedural parts of the four categories (and ``mixed`` CAD-like parts)
with expert-like spray programs.

``generate_sample(category, seed, index) -> (mesh, program, name)`` builds one sample in memory;
``generate_dataset(out_root, category, num_samples, seed)`` writes the PaintNet layout. One module
per category holds its part design and its expert (``cuboids``, ``windows``, ``shelves``,
``containers``, ``mixed``); ``meshes`` builds watertight solids, ``paths`` taught strokes and their timing.
"""

from paintnet.synth.generate import (
    CATEGORY_CODES,
    PAPER_COUNTS,
    CategoryStats,
    generate_dataset,
    generate_sample,
    sample_rng,
)

__all__ = [
    "CATEGORY_CODES",
    "PAPER_COUNTS",
    "CategoryStats",
    "generate_dataset",
    "generate_sample",
    "sample_rng",
]
