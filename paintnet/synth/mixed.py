"""Mixed: CAD-like parts beyond the paper's four categories, with experts in the same style.

Families (drawn per sample): flat or standing **plates** with rectangular through-holes,
extruded **profiles** (L, U, T) and short **brackets** of the same sections, **trays** (a box
with a pocket open at the top) and **flanged panels** (the same solid open side down),
solid **cylinders** and **tubes**, standing or lying. The largest dimension runs from 100 mm
to 3 m (log-uniform for plates and profiles). Parts are z-up in the part's frame like the
other categories; orientations are multiples of 90° about the x axis (and standing/lying).

Experts follow the conventions of the other categories (:mod:`paintnet.synth.paths`): one
boustrophedon raster per flat face with the gun along the inward normal, passes at most
``PASS_SPACING_MM`` apart and the outermost ``EDGE_PASS_MM`` inside the edges; loops around
rims, outer sides and the inner walls of holes and pockets (the gun swinging round convex
corners, blending into concave ones, tilted into holes and pockets the way
:mod:`paintnet.synth.windows` paints reveals); loops at height stations round cylinders. Every
stroke is taught on the surface; only the rasters of a holed plate cross its holes with the gun
on (a painter does not stop over a hole), so their deposit points there lie on the face's
plane, not on the part. Holes are either wider than 240 mm (their walls get reveal loops) or
narrower than 110 mm (walls a gun cannot face at standoff, so not paintable in the sense of
:mod:`paintnet.synth.coverage`); tube bores likewise (radius ≥ 150 mm with loops, or ≤ 50 mm).

Meshes: rectilinear solids come from :func:`paintnet.synth.meshes.grid_solid` (watertight by
construction); cylinders and tubes are lofts of rings (a tube's rings form a closed cycle,
:func:`loft_cycle`), with a ring at every loop station so that loops lie on the mesh.
"""

from __future__ import annotations

import numpy as np

from paintnet.conventions import PASS_SPACING_MM
from paintnet.synth.cuboids import box_faces
from paintnet.synth.meshes import grid_solid, loft_rings
from paintnet.synth.part import SynthPart, spacing, uniform
from paintnet.synth.paths import Waypoints, pass_offsets, raster_rect
from paintnet.synth.windows import frame_loops, reveal_loop, side_loops

EX, EY, EZ = np.eye(3)
SIZE_RANGE_MM = (100.0, 3000.0)
LARGE_HOLE_MM = 240.0
SMALL_HOLE_MM = (40.0, 110.0)
MIN_POCKET_MM = 300.0
FAMILIES: dict[str, float] = {
    "plate": 0.2,
    "profile": 0.2,
    "bracket": 0.1,
    "tray": 0.15,
    "panel": 0.1,
    "cylinder": 0.1,
    "tube": 0.15,
}
"""Family -> probability."""


def log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def cell_mm(size_mm: float) -> float:
    """Tessellation: ~8 cells across small parts, at most 150 mm (as the cuboids)."""
    return float(np.clip(size_mm / 8.0, 12.0, 150.0))


def rot_x(quarter_turns: int) -> np.ndarray:
    c, s = np.rint(np.cos(quarter_turns * np.pi / 2)), np.rint(np.sin(quarter_turns * np.pi / 2))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


ROT_Y_90 = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def rotated(part: SynthPart, rot: np.ndarray) -> SynthPart:
    """The part and its strokes turned by the proper rotation ``rot`` (a rigid motion keeps
    every pose valid: deposit points stay on the surface, directions keep facing it)."""
    import trimesh

    mesh = trimesh.Trimesh(part.mesh.vertices @ rot.T, part.mesh.faces, process=False)
    strokes = [
        Waypoints([p @ rot.T for p in w.points], [d @ rot.T for d in w.dirs]) for w in part.strokes
    ]
    return SynthPart(mesh, strokes, part.name, part.params)


def strip_raster(
    origin: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    lu: float,
    lv: float,
    normal,
    s: float,
    longer: bool = True,
    margin_mm: float = 0.0,
) -> Waypoints:
    """A face raster, passes along ``u`` (``longer``: along the longer side) running
    ``margin_mm`` short of the face's ends: 0 where the ends are convex edges, more where
    they meet a wall (the nozzle must not graze into it)."""
    if longer and lu < lv:
        u, v, lu, lv = v, u, lv, lu
    pts = raster_rect(np.asarray(origin, float), u, v, lu, lv, s, margin_u_mm=margin_mm)
    if len(pts) == 2:  # a strip narrower than two passes: there and back (cf. :func:`sides`)
        pts = np.concatenate([pts, pts[::-1]])
    return Waypoints.new().add(pts, -np.asarray(normal, float))


def sides(width: float, height: float, depth: float, s: float) -> Waypoints:
    """Loops round the outer sides (:func:`paintnet.synth.windows.side_loops`); a side band
    narrow enough for a single pass gets two laps, as one pass alone leaves the film of a
    fast (500 mm/s) stroke below the target on small parts."""
    lap = side_loops(width, height, depth, s)
    if len(pass_offsets(depth, s)) > 1:
        return lap
    return Waypoints(lap.points * 2, lap.dirs * 2)


# --- plates -------------------------------------------------------------------------------


def plate(rng: np.random.Generator) -> SynthPart:
    """A plate in the windows frame (x width, y thickness, z height), then stood or laid flat."""
    w = log_uniform(rng, 150.0, SIZE_RANGE_MM[1])
    h = float(np.clip(w * uniform(rng, 0.3, 1.0), 100.0, None))
    t = uniform(rng, 6.0, 40.0) if rng.random() < 0.8 else uniform(rng, 40.0, 120.0)
    t = min(t, 0.3 * min(w, h))
    holes: list[tuple[float, float, float, float]] = []
    n_slots = int(rng.integers(0, 4))
    slot_w = w / max(1, n_slots)
    for k in range(n_slots):
        x_lo, x_hi = k * slot_w + 40.0, (k + 1) * slot_w - 40.0
        z_lo, z_hi = 40.0, h - 40.0
        big = x_hi - x_lo >= LARGE_HOLE_MM + 20 and z_hi - z_lo >= LARGE_HOLE_MM + 20
        if big and rng.random() < 0.6:
            hx = uniform(rng, LARGE_HOLE_MM, x_hi - x_lo)
            hz = uniform(rng, LARGE_HOLE_MM, z_hi - z_lo)
        elif x_hi - x_lo >= SMALL_HOLE_MM[1] and z_hi - z_lo >= SMALL_HOLE_MM[1]:
            hx, hz = (uniform(rng, *SMALL_HOLE_MM) for _ in range(2))
        else:
            continue
        x0 = uniform(rng, x_lo, x_hi - hx)
        z0 = uniform(rng, z_lo, z_hi - hz)
        holes.append((x0, x0 + hx, z0, z0 + hz))
    xs = np.unique([0.0, w, *[o[k] for o in holes for k in (0, 1)]])
    zs = np.unique([0.0, h, *[o[k] for o in holes for k in (2, 3)]])
    xc, zc = 0.5 * (xs[1:] + xs[:-1]), 0.5 * (zs[1:] + zs[:-1])
    occ = np.ones((len(xc), 1, len(zc)), bool)
    for x0, x1, z0, z1 in holes:
        occ[np.ix_((xc > x0) & (xc < x1), [0], (zc > z0) & (zc < z1))] = False
    mesh = grid_solid(xs, np.array([0.0, t]), zs, occ, cell_mm(min(w, h)))

    s = spacing(rng, PASS_SPACING_MM)
    faces = box_faces(w, t, h)  # top, front, right, back, left, bottom
    strokes = [strip_raster(*faces[1], s), sides(w, h, t, s), strip_raster(*faces[3], s)]
    tilt = np.deg2rad(uniform(rng, 25.0, 40.0))
    for o in holes:
        if o[1] - o[0] < LARGE_HOLE_MM:
            continue  # walls no gun can face at standoff
        if t <= 40.0:
            strokes.append(reveal_loop(o, 0.5 * t, +1.0, tilt))
        else:
            strokes.append(reveal_loop(o, 0.4 * t, +1.0, tilt))
            strokes.append(reveal_loop(o, 0.6 * t, -1.0, tilt))
    lying = bool(rng.random() < 0.6)
    part = SynthPart(
        mesh,
        strokes,
        f"plate{len(holes)}h_w{round(w)}_h{round(h)}_t{round(t)}",
        {"family": "plate", "width_mm": w, "height_mm": h, "thickness_mm": t, "holes": holes},
    )
    return rotated(part, rot_x(-1)) if lying else part  # lying: the front face on top


# --- profiles and brackets ----------------------------------------------------------------


def section(rng: np.random.Generator, shape: str, small: bool) -> tuple[list, list]:
    """Cross-section in (y, z): member rectangles ``(y0, y1, z0, z1)`` (disjoint) and the
    outline as a counter-clockwise list of corners (rectilinear)."""
    big = 0.25 if small else 1.0
    t = uniform(rng, 4.0, 15.0) if small else uniform(rng, 6.0, 40.0)
    if shape == "L":
        a, b = (uniform(rng, 60.0, 400.0 * big + 60.0) for _ in range(2))
        members = [(0.0, a, 0.0, t), (0.0, t, t, b)]
        outline = [(0, 0), (a, 0), (a, t), (t, t), (t, b), (0, b)]
    elif shape == "U":
        a = uniform(rng, MIN_POCKET_MM + 2 * t, 300.0 * big + MIN_POCKET_MM + 2 * t)
        h = uniform(rng, 60.0, 300.0 * big + 60.0)
        members = [(0.0, a, 0.0, t), (0.0, t, t, h), (a - t, a, t, h)]
        outline = [(0, 0), (a, 0), (a, h), (a - t, h), (a - t, t), (t, t), (t, h), (0, h)]
    else:  # T: flange on top, web below
        a = uniform(rng, 80.0, 400.0 * big + 80.0)
        h = uniform(rng, 80.0, 400.0 * big + 80.0)
        tw = min(uniform(rng, 4.0, 40.0), a / 3)
        y0, y1 = a / 2 - tw / 2, a / 2 + tw / 2
        members = [(0.0, a, h - t, h), (y0, y1, 0.0, h - t)]
        outline = [
            (y0, 0),
            (y1, 0),
            (y1, h - t),
            (a, h - t),
            (a, h),
            (0, h),
            (0, h - t),
            (y0, h - t),
        ]
    return members, [np.array(c, float) for c in outline]


def profile(rng: np.random.Generator, bracket: bool = False) -> SynthPart:
    """An extrusion along x of an L, U or T section: a raster along the length on every face
    of the section's outline, one raster per member on each end cap."""
    shape = ("L", "U", "T")[int(rng.integers(3))]
    members, outline = section(rng, shape, small=bracket)
    length = uniform(rng, 100.0, 400.0) if bracket else log_uniform(rng, 300.0, SIZE_RANGE_MM[1])
    ys = np.unique([v for m in members for v in m[:2]])
    zs = np.unique([v for m in members for v in m[2:]])
    yc, zc = 0.5 * (ys[1:] + ys[:-1]), 0.5 * (zs[1:] + zs[:-1])
    occ = np.zeros((1, len(yc), len(zc)), bool)
    for y0, y1, z0, z1 in members:
        occ[np.ix_([0], (yc > y0) & (yc < y1), (zc > z0) & (zc < z1))] = True
    size = max(length, float(np.ptp(ys)), float(np.ptp(zs)))
    mesh = grid_solid(np.array([0.0, length]), ys, zs, occ, cell_mm(size))

    s = spacing(rng, PASS_SPACING_MM)
    strokes = []
    n = len(outline)
    for k in range(n):
        a, b = outline[k], outline[(k + 1) % n]
        e = b - a
        lv = float(np.linalg.norm(e))
        v = np.array([0.0, e[0], e[1]]) / lv
        normal = np.array([0.0, e[1], -e[0]]) / lv  # outward for a counter-clockwise outline
        # passes along the length: their ends lie on the convex edges of the end caps, while
        # the strip's sides may be concave edges (inner corners) that passes must stay off
        origin = np.array([0.0, a[0], a[1]])
        strokes.append(strip_raster(origin, EX, v, length, lv, normal, s, longer=False))
    for x, nx in ((0.0, -EX), (length, EX)):
        for y0, y1, z0, z1 in members:
            strokes.append(strip_raster(np.array([x, y0, z0]), EY, EZ, y1 - y0, z1 - z0, nx, s))
    name = f"{'bracket' if bracket else 'profile'}{shape}_l{round(length)}"
    part = SynthPart(
        mesh, strokes, name, {"family": "bracket" if bracket else "profile", "shape": shape}
    )
    part = rotated(part, rot_x(int(rng.integers(4))))
    if not bracket and rng.random() < 0.25:
        part = rotated(part, ROT_Y_90)  # standing
    return part


# --- trays and flanged panels -------------------------------------------------------------


def tray(rng: np.random.Generator, panel: bool = False) -> SynthPart:
    """A box with a pocket, built in the windows frame (pocket open at y=0), then turned so the
    opening faces up (tray) or down (flanged panel). Expert: loops on the pocket walls at depth
    stations (gun tilted into the pocket, blending into its corners), a raster of the pocket
    floor, loops along the rim, loops round the outer sides and a raster of the back."""
    if panel:
        wall = uniform(rng, 5.0, 20.0)
        pd = uniform(rng, 30.0, 150.0)
        floor = uniform(rng, 3.0, 15.0)
        w = uniform(rng, 600.0, SIZE_RANGE_MM[1])
        h = uniform(rng, 400.0, min(w, 2000.0))
    else:
        wall = uniform(rng, 8.0, 40.0) if rng.random() < 0.7 else uniform(rng, 40.0, 200.0)
        pd = uniform(rng, 40.0, 400.0)
        floor = uniform(rng, 6.0, 60.0)
        lo = MIN_POCKET_MM + 2 * wall
        w = uniform(rng, lo, max(lo + 100.0, 1800.0))
        h = uniform(rng, lo, max(lo + 100.0, min(w, 1500.0)))
    depth = pd + floor
    xs = np.array([0.0, wall, w - wall, w])
    zs = np.array([0.0, wall, h - wall, h])
    ys = np.array([0.0, pd, depth])
    occ = np.ones((3, 2, 3), bool)
    occ[1, 0, 1] = False
    mesh = grid_solid(xs, ys, zs, occ, cell_mm(min(w, h)))

    s = spacing(rng, PASS_SPACING_MM)
    tilt = np.deg2rad(uniform(rng, 15.0, 30.0))
    box = (wall, w - wall, wall, h - wall)
    walls = Waypoints.new()
    for y in pass_offsets(pd, s):
        lp = reveal_loop(box, float(y), +1.0, tilt)
        walls.points += lp.points
        walls.dirs += lp.dirs
    pocket_floor = strip_raster(
        np.array([wall, pd, wall]), EX, EZ, w - 2 * wall, h - 2 * wall, -EY, s, margin_mm=30.0
    )
    rim = frame_loops(
        dict.fromkeys(("left", "right", "bottom", "top"), wall), 0.0, w, h, 0.0, EY, s
    )
    faces = box_faces(w, depth, h)
    strokes = [walls, pocket_floor, rim, sides(w, h, depth, s), strip_raster(*faces[3], s)]
    fam = "panel" if panel else "tray"
    part = SynthPart(
        mesh,
        strokes,
        f"{fam}_w{round(w)}_h{round(h)}_d{round(depth)}",
        {"family": fam, "width_mm": w, "height_mm": h, "depth_mm": depth, "wall_mm": wall},
    )
    return rotated(part, rot_x(+1) if panel else rot_x(-1))


# --- cylinders and tubes ------------------------------------------------------------------


def loft_cycle(rings: np.ndarray):  # -> trimesh.Trimesh
    """A closed surface through a *cycle* of rings ``(K, M, 3)`` (ring K-1 joins ring 0): a
    tube's outer wall, end faces and bore. Faces are flipped if needed to face outwards."""
    import trimesh

    k, m, _ = rings.shape
    idx = np.arange(k * m).reshape(k, m)
    j, jn = np.arange(m), (np.arange(m) + 1) % m
    a, b = idx[:, j], idx[:, jn]
    c, d = np.roll(idx, -1, axis=0)[:, jn], np.roll(idx, -1, axis=0)[:, j]
    faces = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    verts = rings.reshape(-1, 3)
    mesh = trimesh.Trimesh(verts, faces, process=False)
    if mesh.volume < 0:
        mesh = trimesh.Trimesh(verts, faces[:, ::-1], process=False)
    return mesh


def circle(r: float, z: float, m: int) -> np.ndarray:
    th = 2 * np.pi * np.arange(m) / m
    return np.stack([r * np.cos(th), r * np.sin(th), np.full(m, z)], axis=1)


def heights(h: float, stations: np.ndarray, max_step: float) -> list[float]:
    """Ring heights on a wall of height ``h``: the loop stations plus enough to keep quads
    shorter than ``max_step``."""
    n = max(1, int(np.ceil(h / max_step)))
    return sorted({*np.linspace(0.0, h, n + 1).tolist(), *stations.tolist()})


def ring_loops(radii, zs, m: int, dirs: np.ndarray) -> Waypoints:
    """Closed loops along the mesh rings ``(radii[k], zs[k])`` joined into one stroke, each
    overlapping its seam by 1/12 turn; loop k+1 starts where loop k ended and the gun moves
    between them along a column of ring vertices, so every deposit point is on the mesh.
    ``dirs`` ``(m, 3)``: the spray direction at each ring point."""
    over = m // 12
    wp = Waypoints.new()
    for k, (r, z) in enumerate(zip(radii, zs, strict=True)):
        idx = (k * over + np.arange(m + over + 1)) % m
        wp.add(circle(float(r), float(z), m)[idx], dirs[idx])
    return wp


def disc_raster(r: float, z: float, up: bool, s: float) -> Waypoints:
    """A raster of the disc of radius ``r`` at height ``z`` (passes along x, ends on the disc)."""
    pts = []
    for k, y in enumerate(pass_offsets(2 * r, s) - r):
        x = np.sqrt(max(r * r - y * y, 0.0))
        xs = (x, -x) if k % 2 == 0 else (-x, x)
        pts += [[xs[0], y, z], [xs[1], y, z]]
    return Waypoints.new().add(np.array(pts), EZ if up else -EZ)


def cap(r: float, z: float, up: bool, s: float, m: int) -> Waypoints:
    """A cylinder's end: a loop along its rim edge (the mesh ring there) with the gun square
    to the edge, halfway between the wall's and the end's normals (a band both the side loops
    and the end raster leave thin), then a raster of the disc (any chord of the flat end
    lies on it)."""
    d = EZ if up else -EZ
    radial = circle(1.0, 0.0, m)
    edge = ring_loops([r], [z], m, (radial * -1.0 + d[None]) / np.sqrt(2.0))
    lines = disc_raster(r - min(10.0, 0.2 * r), z, up, s)
    return Waypoints(edge.points + lines.points, edge.dirs + lines.dirs)


def revolved(rng: np.random.Generator, tube: bool) -> SynthPart:
    """A cylinder or tube about z, standing or lying: loops at height stations (joined into one
    stroke per wall), rasters of a cylinder's caps, concentric loops on a tube's end faces."""
    ro = log_uniform(rng, 50.0, 700.0)
    h = float(np.clip(ro * log_uniform(rng, 0.3, 8.0), 100.0, SIZE_RANGE_MM[1]))
    m = int(np.clip(np.ceil(2 * np.pi * ro / 50.0), 24, 128))
    s = spacing(rng, PASS_SPACING_MM)
    side = pass_offsets(h, s)
    radial = circle(1.0, 0.0, m)
    strokes = [ring_loops(np.full(len(side), ro), side, m, -radial)]
    ri = 0.0
    if tube:
        bore = ro - uniform(rng, 5.0, min(60.0, 0.5 * ro))
        ri = bore if bore >= 150.0 else min(bore, uniform(rng, 15.0, 50.0))
        annulus = ri + pass_offsets(ro - ri, s)
        inner = pass_offsets(h, s) if ri >= 150.0 else np.zeros(0)
        rings = [circle(ro, z, m) for z in heights(h, side, 150.0)]
        rings += [circle(r, h, m) for r in annulus[::-1]]
        rings += [circle(ri, z, m) for z in heights(h, inner, 150.0)[::-1]]
        rings += [circle(r, 0.0, m) for r in annulus]
        mesh = loft_cycle(np.stack(rings))
        if len(inner):
            strokes.append(ring_loops(np.full(len(inner), ri), inner[::-1], m, radial))
        top, bottom = np.full(len(annulus), h), np.zeros(len(annulus))
        strokes.append(ring_loops(annulus, top, m, np.tile(-EZ, (m, 1))))
        strokes.append(ring_loops(annulus, bottom, m, np.tile(EZ, (m, 1))))
    else:
        cap_radii = [f * ro for f in (1 / 3, 2 / 3)]
        rings = [circle(r, 0.0, m) for r in cap_radii]
        rings += [circle(ro, z, m) for z in heights(h, side, 150.0)]
        rings += [circle(r, h, m) for r in cap_radii[::-1]]
        mesh = loft_rings(np.stack(rings), np.zeros(3), np.array([0.0, 0.0, h]))
        strokes.append(cap(ro, h, False, s, m))
        strokes.append(cap(ro, 0.0, True, s, m))
    fam = "tube" if tube else "cylinder"
    part = SynthPart(
        mesh,
        strokes,
        f"{fam}_r{round(ro)}_h{round(h)}",
        {"family": fam, "radius_mm": ro, "bore_mm": ri, "height_mm": h},
    )
    return rotated(part, rot_x(1)) if rng.random() < 0.4 else part


def build(rng: np.random.Generator) -> SynthPart:
    names = list(FAMILIES)
    fam = names[int(rng.choice(len(names), p=np.array(list(FAMILIES.values()))))]
    if fam == "plate":
        part = plate(rng)
    elif fam in ("profile", "bracket"):
        part = profile(rng, bracket=fam == "bracket")
    elif fam in ("tray", "panel"):
        part = tray(rng, panel=fam == "panel")
    else:
        part = revolved(rng, tube=fam == "tube")
    return part
