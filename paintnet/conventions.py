"""The conventions every paintnet module follows, stated once.

Units and frames
    Lengths are millimetres in the frame of the part's mesh file; angles are radians inside the
    code and degrees only at file boundaries (``trajectory.txt``, robot programs); time is in
    seconds. Parameter names carry their unit (``standoff_mm``, ``speed_mm_s``).

Pose layout
    A pose is 6 numbers ``(x, y, z, dx, dy, dz)``: the paint *deposit point* on (or near) the
    surface, in mm, followed by the **unit spray direction**, pointing from the gun towards the
    surface. The nozzle sits ``standoff_mm`` (120 mm) behind the deposit point, at
    ``p - standoff_mm * d``. The conic gun is symmetric about its axis, so roll is not represented.

Vocabulary
    *pose* (one 6-vector), *segment* (``lambda_points`` consecutive poses of one stroke, the
    model's output unit), *stroke* (one continuous gun-on path), *program* (the strokes of one
    part).

Batching of ragged sets
    Ragged sets travel as padded arrays plus explicit lengths, never as sentinel values:

    ==================  ====================  ==========================================
    name                shape                 meaning
    ==================  ====================  ==========================================
    ``points``          ``(B, N, 3)``         normalised input cloud, fixed size
    ``segments``        ``(B, S_max, L, 6)``  normalised GT segments, zero padded
    ``num_segments``    ``(B,)``              true segment count per sample
    ``poses``           ``(B, M_max, 6)``     normalised GT poses, zero padded
    ``num_poses``       ``(B,)``              true pose count per sample
    ==================  ====================  ==========================================

Normalised ("model") space
    Positions are centred on the mesh-vertex mean and divided by a scale in mm; directions are
    multiplied by ``weight_orient`` (0.25). The transform is a
    :class:`paintnet.geometry.normalize.Normalization`, stored with every sample, run and
    prediction so that simulation and export always happen back in millimetres.
"""

from __future__ import annotations

STANDOFF_MM: float = 120.0
"""Distance from nozzle to deposit point along the spray direction (paper §III)."""

WEIGHT_ORIENT: float = 0.25
"""Weight of the unit direction in the normalised 6-D pose space (paper §VI-A)."""

LAMBDA_POINTS: int = 4
"""Poses per predicted segment (paper's λ)."""

OVERLAP: int = 1
"""Poses shared by consecutive segments of one stroke."""

PC_POINTS: int = 5120
"""Points sampled from each part for the encoder."""

SAMPLE_DT_S: float = 0.004
"""Time between consecutive expert poses in PaintNet data (4 ms)."""

POSE_DIM: int = 6

CATEGORIES: tuple[str, ...] = ("cuboids", "windows", "shelves", "containers")
"""The four PaintNet part categories (synthetic names; the real data appends ``-v1``/``-v2``)."""

PAPER_SCALE_FACTORS_MM: dict[str, float] = {
    "cuboids-v1": 888.7967305471634,
    "windows-v1": 1157.9744613449216,
    "shelves-v1": 905.4091900499023,
    "containers-v2": 884.1423249856435,
    "cuboids-v2": 889.6556509728579,
    "windows-v2": 1014.656040950315,
    "shelves-v2": 424.2046732264433,
    "cuboids-v1-windows-v1-shelves-v1-containers-v2": 940.7008946944458,
    "cuboids-v2-windows-v2-shelves-v2-containers-v2": 779.2320060197117,
    "cuboids-v2-windows-v2-shelves-v2": 776.1721217165386,
}
"""Per-dataset normalisation factors of the real PaintNet categories ([PaintNet-code] in
docs/REFERENCES.md), in mm:
the mean over the train split of each mesh's max vertex distance from its vertex mean."""

# Spray gun defaults shared by the simulator, the synthetic expert and the raster planner, so that
# pass spacing and footprint agree everywhere ([spray practice] in docs/REFERENCES.md: HVLP 10–15 cm
# standoff, footprint radius 5–15 cm, ~50 % pass overlap, 0.3–0.5 m/s).
FOOTPRINT_RADIUS_MM: float = 100.0
"""Radius of the spray footprint on the plane at standoff distance."""

GUN_SPEED_MM_S: float = 400.0
"""Default gun travel speed along a stroke."""

AIR_SPEED_MM_S: float = 1000.0
"""Default speed of gun-off (air) moves between strokes, used for cycle-time figures."""

PASS_SPACING_MM: float = 100.0
"""Default distance between neighbouring raster passes (footprint radius: ~50 % overlap)."""
