"""Mesh files built in the tests: scan-like and messy meshes, and the issue-25 corpus.

``scan_blob`` / ``damaged_scan`` (a noisy blob damaged like a scan) and ``messy_box`` (a box with
every kind of CAD-export damage) are shared by ``tests/io/test_scan_meshes.py``,
``tests/io/test_mesh_repair.py`` and ``tests/io/test_mesh_corpus.py``. ``CORPUS`` lists the
corpus files: each is written by its ``write`` into a folder and carries what ``paintnet
inspect`` (and, for some, ``paintnet plan``) must make of it: load it, in which unit, how large,
with which problems, or refuse it with which one-line error.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from tests.helpers.step import box_step, cylinder_step

MESSY_BOX_EXTENTS_MM = np.array([600.0, 400.0, 300.0])


def scan_blob(subdivisions: int, radius_mm: float, seed: int) -> trimesh.Trimesh:
    """A bumpy, noisy sphere (a bunny-sized scan body), wound outward."""
    ico = trimesh.creation.icosphere(subdivisions)
    v = np.asarray(ico.vertices)
    rng = np.random.default_rng(seed)
    bumps = 0.15 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1]) + 0.1 * v[:, 2] ** 2
    r = radius_mm * (1 + bumps + 0.003 * rng.standard_normal(len(v)))
    return trimesh.Trimesh(v * r[:, None], ico.faces, process=False)


def damaged_scan(subdivisions: int = 5, seed: int = 0) -> tuple[trimesh.Trimesh, dict]:
    """The blob damaged like a scan; returns the mesh and what was done to it.

    Holes punched, four patches wound the wrong way, a fin on one edge (non-manifold), two lone
    triangles and a strip, and a second closed body wound inside out."""
    blob = scan_blob(subdivisions, 80.0, seed)
    v, f = np.asarray(blob.vertices), np.asarray(blob.faces).copy()
    rng = np.random.default_rng(seed)
    centres = v[f].mean(axis=1)
    # holes: drop the faces near three surface points (the base a scanner never sees, ...)
    holes = np.zeros(len(f), dtype=bool)
    for p in v[rng.choice(len(v), 3, replace=False)]:
        holes |= np.linalg.norm(centres - p, axis=1) < 15.0
    # patches wound the wrong way: every face within 20 mm of four other surface points
    flipped = np.zeros(len(f), dtype=bool)
    for p in v[rng.choice(len(v), 4, replace=False)]:
        flipped |= np.linalg.norm(centres - p, axis=1) < 20.0
    flipped &= ~holes
    f[flipped] = f[flipped][:, ::-1]
    f = f[~holes]
    # a fin on one edge: three faces share it (non-manifold)
    a, b = f[0, 0], f[0, 1]
    fin_tip = 0.5 * (v[a] + v[b]) * 1.3
    # loose scan fragments: two lone triangles (one-face bodies) and a small strip
    lone = np.array([[200.0, 0, 0], [205.0, 0, 0], [200.0, 5, 0], [0, 200.0, 0], [0, 205.0, 3],
                     [5, 200.0, 0]])  # fmt: skip
    strip = np.array([[0, 0, 200.0], [10, 0, 200], [0, 10, 200], [10, 10, 201]])
    # a second, closed body wound inside out
    body = trimesh.creation.icosphere(3, radius=30.0)
    bv = np.asarray(body.vertices) + [250.0, 250.0, 0.0]
    n = len(v)
    faces = np.vstack([
        f,
        [[a, b, n]],
        [[n + 1, n + 2, n + 3], [n + 4, n + 5, n + 6]],
        [[n + 7, n + 8, n + 9], [n + 9, n + 8, n + 10]],
        np.asarray(body.faces)[:, ::-1] + n + 11,
    ])  # fmt: skip
    verts = np.vstack([v, fin_tip, lone, strip, bv])
    info = {"blob_faces": len(f), "flipped": int(flipped.sum()), "body_faces": len(body.faces)}
    return trimesh.Trimesh(verts, faces, process=False), info


def messy_box(seed: int = 0) -> trimesh.Trimesh:
    """A 600 x 400 x 300 mm box with every kind of damage a scan or a CAD export brings (five
    faces wound the wrong way, two duplicate and two zero-area faces, a second box standing
    apart wound inside out), vertices untouched."""
    box = trimesh.creation.box(extents=MESSY_BOX_EXTENTS_MM)
    v, f = np.asarray(box.vertices), np.asarray(box.faces).copy()
    rng = np.random.default_rng(seed)
    flipped = rng.choice(len(f), 5, replace=False)
    f[flipped] = f[flipped][:, ::-1]  # inconsistent winding
    dup = f[[0, 3]][:, [1, 2, 0]]  # duplicate faces (rotated indices)
    degenerate = np.array([[0, 0, 1], [2, 3, 3]])  # zero-area triangles
    # a second body: a small box standing apart, wound inside out
    small = trimesh.creation.box(extents=[100.0, 100.0, 100.0])
    sv = np.asarray(small.vertices) + [800.0, 0.0, 0.0]
    sf = np.asarray(small.faces)[:, ::-1] + len(v)
    return trimesh.Trimesh(np.vstack([v, sv]), np.vstack([f, dup, degenerate, sf]), process=False)


# ---- writers ----------------------------------------------------------------------------------


def box(extents, offset=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """An axis-aligned box of ``extents`` centred at ``offset``, wound outward."""
    b = trimesh.creation.box(extents=np.asarray(extents, dtype=float))
    return trimesh.Trimesh(np.asarray(b.vertices) + offset, b.faces, process=False)


def join(*meshes: trimesh.Trimesh) -> trimesh.Trimesh:
    """The meshes as one, each keeping its own vertices (bodies are not welded)."""
    vs, fs, n = [], [], 0
    for m in meshes:
        vs.append(np.asarray(m.vertices))
        fs.append(np.asarray(m.faces) + n)
        n += len(m.vertices)
    return trimesh.Trimesh(np.vstack(vs), np.vstack(fs), process=False)


def obj_text(vertices, faces, fmt: str = "{:.6f}") -> str:
    """A Wavefront OBJ of ``vertices`` (rows of any width) and ``faces`` (0-based, any arity)."""
    lines = ["# paintnet test corpus"]
    lines += ["v " + " ".join(fmt.format(x) for x in row) for row in np.asarray(vertices)]
    lines += ["f " + " ".join(str(int(i) + 1) for i in row) for row in faces]
    return "\n".join(lines) + "\n"


def write_obj(mesh: trimesh.Trimesh) -> Callable[[Path], None]:
    return lambda p: p.write_text(obj_text(mesh.vertices, mesh.faces))


def write_ply(mesh: trimesh.Trimesh, encoding: str = "binary") -> Callable[[Path], None]:
    return lambda p: p.write_bytes(trimesh.exchange.ply.export_ply(mesh, encoding=encoding))


def write_stl(mesh: trimesh.Trimesh, ascii: bool = False) -> Callable[[Path], None]:
    def write(p: Path) -> None:
        if ascii:
            p.write_text(trimesh.exchange.stl.export_stl_ascii(mesh))
        else:
            p.write_bytes(trimesh.exchange.stl.export_stl(mesh))

    return write


def write_bytes(data: bytes) -> Callable[[Path], None]:
    return lambda p: p.write_bytes(data)


def write_text(text: str) -> Callable[[Path], None]:
    return lambda p: p.write_text(text)


def _flat_sheet() -> trimesh.Trimesh:
    """A 500 x 300 mm sheet of zero thickness in the z = 0 plane, 10 x 6 cells."""
    x, y = np.meshgrid(np.linspace(0, 500, 11), np.linspace(0, 300, 7), indexing="ij")
    v = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
    idx = np.arange(x.size).reshape(x.shape)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    f = np.vstack([np.column_stack([a.ravel(), b.ravel(), c.ravel()]),
                   np.column_stack([a.ravel(), c.ravel(), d.ravel()])])  # fmt: skip
    return trimesh.Trimesh(v, f, process=False)


def _open_box() -> trimesh.Trimesh:
    """A 300 x 200 x 100 mm box with its top and one side missing (holes: an open tray)."""
    b = box([300.0, 200.0, 100.0])
    n = np.asarray(b.face_normals)
    keep = ~((n[:, 2] > 0.5) | (n[:, 0] > 0.5))
    return trimesh.Trimesh(b.vertices, np.asarray(b.faces)[keep], process=False)


def _flipped_patches() -> trimesh.Trimesh:
    """A 300 mm sphere with two patches of faces wound the wrong way."""
    s = trimesh.creation.icosphere(3, radius=150.0)
    f = np.asarray(s.faces).copy()
    c = np.asarray(s.triangles_center)
    bad = (np.linalg.norm(c - [150.0, 0, 0], axis=1) < 60) | (c[:, 2] < -120)
    f[bad] = f[bad][:, ::-1]
    return trimesh.Trimesh(s.vertices, f, process=False)


def _fin() -> trimesh.Trimesh:
    """A 300 x 200 x 100 mm box with a fin glued on one edge (three faces share it)."""
    b = box([300.0, 200.0, 100.0])
    v, f = np.asarray(b.vertices), np.asarray(b.faces)
    edge = f[0][:2]
    tip = v[edge].mean(axis=0) + [0.0, 0.0, 150.0]
    return trimesh.Trimesh(np.vstack([v, tip]), np.vstack([f, [[edge[0], edge[1], len(v)]]]),
                           process=False)  # fmt: skip


def _degenerate() -> trimesh.Trimesh:
    """A box plus three zero-area faces: a repeated corner, collinear corners, a sliver."""
    b = box([300.0, 200.0, 100.0])
    v = np.vstack([b.vertices, [[0.0, 0, 0], [50, 0, 0], [100, 0, 0]]])
    n = len(b.vertices)
    f = np.vstack([b.faces, [[0, 0, 1], [n, n + 1, n + 2], [1, 1, 1]]])
    return trimesh.Trimesh(v, f, process=False)


def _soup(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Every face's corners stored apart (duplicate vertices), as a naive exporter writes."""
    tri = np.asarray(mesh.vertices)[np.asarray(mesh.faces)].reshape(-1, 3)
    return tri, np.arange(len(tri)).reshape(-1, 3)


def _duplicate_faces() -> trimesh.Trimesh:
    b = box([300.0, 200.0, 100.0])
    f = np.asarray(b.faces)
    return trimesh.Trimesh(b.vertices, np.vstack([f, f[:3], f[5:6, ::-1]]), process=False)


def _quads_obj() -> str:
    """A 300 x 200 x 100 mm box written as six quads (OBJ polygons), wound outward."""
    v = np.array([[x, y, z] for x in (0, 300) for y in (0, 200) for z in (0, 100)], dtype=float)
    quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return obj_text(v, quads)


TEXTURED_OBJ = """mtllib part.mtl
o panel
v 0 0 0
v 300 0 0
v 0 200 0
v 300 200 0
vt 0 0
vt 1 0
vt 0 1
vt 1 1
vn 0 0 1
usemtl red
g top
f 1/1/1 2/2/1 4/4/1
f 1/1/1 4/4/1 3/3/1
"""
"""A 300 x 200 mm panel with texture coordinates, normals, groups and a material library that
is not there (what an exporter writes next to a lost ``.mtl``)."""


def _coloured_box() -> trimesh.Trimesh:
    b = box(BOX)
    b.visual.vertex_colors = [200, 30, 30, 255]
    return b


def _binary_stl_solid_header(mesh: trimesh.Trimesh) -> bytes:
    """A binary STL whose 80-byte header starts with ``solid`` (SolidWorks and others do)."""
    raw = trimesh.exchange.stl.export_stl(mesh)
    return b"solid exported by a CAD tool".ljust(80, b" ") + raw[80:]


def _truncated_stl() -> bytes:
    """A binary STL cut off after 5 of its 12 triangles (an interrupted download)."""
    raw = trimesh.exchange.stl.export_stl(box([300.0, 200.0, 100.0]))
    assert struct.unpack("<I", raw[80:84])[0] == 12
    return raw[: 84 + 5 * 50 + 20]


def _truncated_ply() -> bytes:
    raw = trimesh.exchange.ply.export_ply(box([300.0, 200.0, 100.0]), encoding="binary")
    return raw[: len(raw) * 2 // 3]


def _nan_ply() -> bytes:
    """A binary PLY of a box with one vertex at NaN (a failed scan point)."""
    v = np.asarray(box([300.0, 200.0, 100.0]).vertices).copy()
    v[3, 1] = np.nan
    m = trimesh.Trimesh(v, box([1.0, 1.0, 1.0]).faces, process=False)
    return trimesh.exchange.ply.export_ply(m, encoding="binary")


def _points_only_ply() -> bytes:
    """A PLY of 500 points and no faces (a scanner's raw cloud saved as a mesh)."""
    pts = np.random.default_rng(0).uniform(0, 300, (500, 3))
    return trimesh.exchange.ply.export_ply(trimesh.PointCloud(pts), encoding="binary")


def _bad_index_obj() -> str:
    b = box([300.0, 200.0, 100.0])
    faces = np.vstack([b.faces, [[0, 1, 41]]])  # vertex 42 of 8
    return obj_text(b.vertices, faces)


def _touching_boxes() -> trimesh.Trimesh:
    """Two 200 mm cubes sharing a face (same corners), as two bodies of an assembly."""
    return join(box([200.0] * 3), box([200.0] * 3, offset=(200.0, 0.0, 0.0)))


def _overlapping_boxes() -> trimesh.Trimesh:
    """Two boxes passing through each other (a weld of two CAD solids, not booleaned)."""
    return join(box([400.0, 200.0, 100.0]), box([100.0, 300.0, 250.0], offset=(50.0, 0.0, 0.0)))


def _five_bodies() -> trimesh.Trimesh:
    return join(*(box([80.0, 60.0, 40.0 + 10 * i], offset=(150.0 * i, 0.0, 0.0)) for i in range(5)))


def _scan_100k() -> trimesh.Trimesh:
    mesh, _ = damaged_scan(subdivisions=7, seed=3)
    return mesh


# ---- the corpus -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One corpus file and what paintnet must make of it."""

    name: str
    write: Callable[[Path], None]
    units: str | None = None
    """``--units`` given on the command line (None: the default, auto)."""
    # a file that loads:
    read_in: str | None = None
    """``read_in_units`` that inspect reports; None: the file must be refused."""
    largest_side_mm: float = 0.0
    faces: int | None = None
    problems: tuple[str, ...] = ()
    """Substrings of ``mesh_problems`` (empty: it must report none)."""
    watertight: bool | None = None
    warns: tuple[str, ...] = ()
    """Substrings of the WARNING lines it must log, one line each (empty: no warning at all)."""
    plan: bool = False
    """Also ``paintnet plan --no-sketch`` it (a cheap subset: small parts)."""
    # a file that is refused:
    error: str = ""
    """Substring of the one-line refusal."""
    needs: str | None = None
    """An optional module the case needs (cascadio for STEP)."""

    @property
    def loads(self) -> bool:
        return self.read_in is not None


BOX = (300.0, 200.0, 100.0)
"""The plain part, in millimetres."""


def _box_in(unit_mm: float, size=BOX) -> trimesh.Trimesh:
    return box([s / unit_mm for s in size])


CORPUS: tuple[Case, ...] = (
    # every format, every unit: --units auto decides by size, or the unit is given
    Case("box_mm.obj", write_obj(box(BOX)), read_in="mm", largest_side_mm=300, faces=12,
         watertight=True, plan=True),
    Case("box_m_ascii.ply", write_ply(_box_in(1000), "ascii"), read_in="m", largest_side_mm=300,
         faces=12, watertight=True, warns=("--units auto reads it in metres (300 mm)",)),
    Case("box_in_binary.ply", write_ply(_box_in(25.4)), read_in="in", largest_side_mm=300,
         faces=12, watertight=True, warns=("--units auto reads it in inches (300 mm)",)),
    Case("box_mm_ascii.stl", write_stl(box(BOX), ascii=True), read_in="mm", largest_side_mm=300,
         faces=12, watertight=True),
    Case("box_m_binary.stl", write_stl(_box_in(1000)), read_in="m", largest_side_mm=300,
         faces=12, watertight=True, warns=("--units auto reads it in metres (300 mm)",),
         plan=True),
    Case("box_cm_binary.stl", write_stl(_box_in(10)), units="cm", read_in="cm",
         largest_side_mm=300, faces=12),
    Case("box_cm_auto.obj", write_obj(_box_in(10)), read_in="mm", largest_side_mm=30, faces=12),
    Case("panel_in.obj", write_obj(box([24.0, 16.0, 0.5])), units="in", read_in="in",
         largest_side_mm=609.6, faces=12),
    Case("wall_4m.ply", write_ply(box([4.0, 2.5, 0.05])), units="m", read_in="m",
         largest_side_mm=4000, faces=12),
    Case("box_mm.step", write_text(box_step((800.0, 400.0, 300.0), "mm")), read_in="step",
         largest_side_mm=800, faces=12, watertight=True, needs="cascadio"),
    Case("box_m.stp", write_text(box_step((0.8, 0.4, 0.3), "m")), read_in="step",
         largest_side_mm=800, faces=12, watertight=True, needs="cascadio"),
    Case("box_cm_units_in.step", write_text(box_step((80.0, 40.0, 30.0), "cm")), units="in",
         read_in="step", largest_side_mm=800, faces=12, watertight=True,
         warns=("STEP files carry their own unit; --units in is ignored",), needs="cascadio"),
    Case("cylinder_m.step", write_text(cylinder_step(0.1, 0.2, "m")), read_in="step",
         largest_side_mm=200, watertight=True, needs="cascadio"),
    # messy but usable
    Case("open_tray_holes.obj", write_obj(_open_box()), read_in="mm", largest_side_mm=300,
         faces=8, watertight=False),
    Case("flipped_patches.ply", write_ply(_flipped_patches()), read_in="mm", largest_side_mm=300,
         faces=1280, problems=("54 edge(s) between faces of opposite winding",), watertight=True,
         warns=("non-manifold mesh",)),
    Case("fin_nonmanifold.stl", write_stl(_fin()), read_in="mm", largest_side_mm=300, faces=13,
         problems=("1 edge(s) shared by more than two faces",), warns=("non-manifold mesh",),
         plan=True),
    Case("messy_box_soup.stl", write_stl(messy_box()), read_in="mm", largest_side_mm=1150,
         faces=24, problems=("2 duplicate face(s)", "2 zero-area face(s)", "opposite winding"),
         watertight=True, warns=("non-manifold mesh",)),
    Case("touching_boxes.stl", write_stl(_touching_boxes()), read_in="mm", largest_side_mm=400,
         faces=24, problems=("4 edge(s) shared by more than two faces",), watertight=False,
         warns=("non-manifold mesh",)),
    Case("touching_boxes.obj", write_obj(_touching_boxes()), read_in="mm", largest_side_mm=400,
         faces=24, watertight=True),
    Case("overlapping_boxes.ply", write_ply(_overlapping_boxes(), "ascii"), read_in="mm",
         largest_side_mm=400, faces=24, watertight=True),
    Case("five_bodies.obj", write_obj(_five_bodies()), read_in="mm", largest_side_mm=680,
         faces=60, watertight=True),
    Case("degenerate_faces.obj", write_obj(_degenerate()), read_in="mm", largest_side_mm=300,
         faces=12, problems=("3 zero-area face(s)",), watertight=True,
         warns=("mesh with bad faces: 3 zero-area face(s)",)),
    Case("duplicate_vertices.obj", write_text(obj_text(*_soup(box(BOX)))), read_in="mm",
         largest_side_mm=300, faces=12, watertight=True),
    Case("duplicate_faces.ply", write_ply(_duplicate_faces(), "ascii"), read_in="mm",
         largest_side_mm=300, faces=12, problems=("4 duplicate face(s)",), watertight=True,
         warns=("mesh with bad faces: 4 duplicate face(s)",)),
    Case("quads.obj", write_text(_quads_obj()), read_in="mm", largest_side_mm=300, faces=12,
         watertight=True),
    Case("solid_header_binary.stl", write_bytes(_binary_stl_solid_header(box(BOX))),
         read_in="mm", largest_side_mm=300, faces=12, watertight=True),
    Case("textured_missing_mtl.obj", write_text(TEXTURED_OBJ), read_in="mm",
         largest_side_mm=300, faces=2, watertight=False),
    Case("colours_binary.ply", write_ply(_coloured_box()), read_in="mm", largest_side_mm=300,
         faces=12, watertight=True),
    Case("world_offset.stl", write_stl(box(BOX, offset=(5.0e6, 4.0e6, 300.0))), read_in="mm",
         largest_side_mm=300, faces=12, watertight=True),
    Case("flat_sheet.obj", write_obj(_flat_sheet()), read_in="mm", largest_side_mm=500,
         faces=120, watertight=False, plan=True),
    Case("tiny_1mm.stl", write_stl(box([1.0, 0.8, 0.5])), units="mm", read_in="mm",
         largest_side_mm=1, faces=12, watertight=True,
         warns=("largest extent is 1 mm; paintnet expects millimetres",), plan=True),
    Case("huge_20m.obj", write_obj(box([20000.0, 3000.0, 2000.0])), read_in="mm",
         largest_side_mm=20000, faces=12, watertight=True),
    Case("huge_20m_in_m.stl", write_stl(box([20.0, 3.0, 2.0])), units="m", read_in="m",
         largest_side_mm=20000, faces=12, watertight=True),
    Case("scan_300k.ply", lambda p: write_ply(_scan_100k())(p), read_in="mm",
         largest_side_mm=361.735, faces=320932, watertight=False,
         problems=("1 edge(s) shared by more than two faces", "opposite winding"),
         warns=("non-manifold mesh",)),
    # refused, in one line
    Case("empty.obj", write_bytes(b""), error="empty file (0 bytes)"),
    Case("empty.stl", write_bytes(b""), error="empty file (0 bytes)"),
    Case("points_only.ply", write_bytes(_points_only_ply()),
         error="file holds 500 points and no faces"),
    Case("nan_vertex.obj", write_text(obj_text(box(BOX).vertices, box(BOX).faces).replace(
        "v -150.000000", "v nan", 1)), error="NaN", plan=True),
    Case("nan_vertex.ply", write_bytes(_nan_ply()), error="NaN"),
    Case("truncated.stl", write_bytes(_truncated_stl()),
         error="binary STL is truncated or corrupt: its header promises 12 triangles", plan=True),
    Case("truncated.ply", write_bytes(_truncated_ply()), error="cannot read mesh (ValueError"),
    Case("garbage.ply", write_bytes(np.random.default_rng(1).bytes(4096)),
         error="cannot read mesh"),
    Case("garbage.obj", write_text("this is\nnot a mesh\n# at all\n"),
         error="the file holds no vertices or faces"),
    Case("bad_index.obj", write_text(_bad_index_obj()), error="index 41 is out of bounds"),
    Case("flat_2d.obj", write_text(obj_text(_flat_sheet().vertices[:, :2], _flat_sheet().faces)),
         error="vertices have 2 coordinate(s) each"),
    Case("all_degenerate.obj", write_text(obj_text([[0.0, 0, 0], [100, 0, 0], [200, 0, 0]],
                                                   [[0, 1, 2]])), error="zero surface area"),
    Case("part.3mf", write_bytes(b"PK\x03\x04"), error="not a mesh, point cloud or trajectory"),
    Case("garbage.step", write_text("ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=FOO();\nENDSEC;\n"
                                    "END-ISO-10303-21;\n"),
         error="cannot read STEP file (OpenCASCADE: Error: Failed to transfer STEP data)",
         needs="cascadio"),
)  # fmt: skip
