"""Containers: open bins and tubs with sloped walls, rounded corners and ribbed or wavy walls.

Plan shape: a rounded rectangle (half-lengths ``a``, ``b``, corner radius ``rc``; a stadium or
a circle at the extremes), open at the top. The solid is one lofted sweep of rings of the same
parametrisation: outer bottom, rounded bottom edge, outer wall sloping outwards by ``alpha``,
flat rim, inner wall, rounded inner edge, floor. Every ring is the base outline offset along its
own 2-D normal by ``e`` (so offsets of a rounded rectangle stay rounded rectangles) plus a wall
pattern: corrugations (on both faces, constant thickness), vertical ribs or horizontal rib bands
(outer face). Parts are z-up with the bottom at z=0.

Expert strokes (4 + loops, 11–21 in all, the paper's 16 ± 5): a spiral on the floor, one loop
per height station on the inner walls (gun leaning down into the bin), one around the rim, one
loop per station on the outer walls, one around the rounded bottom edge and a raster under the
bottom. Loops follow the wall
pattern with the gun on the nominal wall normal, as a programmer would not chase every rib.

Every pose is one a real gun can be at (:mod:`paintnet.robot.tool`: the straight 300 mm
gun, the arm's last link and its forearm in line clear of the part): an inner-wall loop pose
leans down by at least the drawn 10–30°, and further where the arm would otherwise meet the
opposite wall or rim, by the least angle that gets it out over the rim
(:mod:`paintnet.robot.aim`, at most 70° from the normal); the floor spiral's outer rounds lean
in from the walls. Poses that would need more than 70° are left out.
"""

from __future__ import annotations

import numpy as np

from paintnet.conventions import PASS_SPACING_MM
from paintnet.geometry.poses import unit_rows
from paintnet.robot.aim import clear_tilts, densify, tilted_dirs
from paintnet.robot.tool import ToolClearance
from paintnet.synth.meshes import loft_rings
from paintnet.synth.part import SynthPart, spacing, uniform
from paintnet.synth.paths import Waypoints, pass_offsets, tilted

STROKE_RANGE = (11, 21)
PATTERNS = ("plain", "wavy", "ribs", "bands")
RAMP_MM = 50.0
RAMP_RINGS = 2
EZ = np.array([0.0, 0.0, 1.0])


def outline(a: float, b: float, rc: float, step_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Closed rounded-rectangle outline ``(M, 2)`` (counter-clockwise, no repeated end point)
    and its unit outward normals ``(M, 2)``; ``rc`` may be 0 (sharp corners)."""
    pts, nrm = [], []
    centres = [(a - rc, b - rc), (-(a - rc), b - rc), (-(a - rc), -(b - rc)), (a - rc, -(b - rc))]
    for q, (cx, cy) in enumerate(centres):
        n_arc = max(1, int(np.ceil(rc * np.pi / 2 / step_mm))) if rc > 0 else 1
        th = q * np.pi / 2 + np.linspace(0.0, np.pi / 2, n_arc + 1)
        side_n = np.array([np.cos(th[0]), np.sin(th[0])])
        arc_n = np.stack([np.cos(th), np.sin(th)], axis=1)
        arc_n[0] = side_n  # the arc's first point ends the preceding straight side
        if rc <= 0:
            arc_n = np.stack([side_n, np.array([np.cos(th[-1]), np.sin(th[-1])])])
        arc_p = np.array([cx, cy]) + rc * np.stack([np.cos(th), np.sin(th)], axis=1)
        if rc <= 0:
            arc_p = np.array([[cx, cy], [cx, cy]])
        pts.append(arc_p)
        nrm.append(arc_n)
        nx, ny = centres[(q + 1) % 4]
        end = arc_p[-1]
        nxt = np.array([nx, ny]) + rc * np.array([np.cos(th[-1]), np.sin(th[-1])])
        length = float(np.linalg.norm(nxt - end))
        n_s = int(np.ceil(length / step_mm))
        if n_s > 1:
            t = np.linspace(0.0, 1.0, n_s + 1)[1:-1, None]
            pts.append(end + t * (nxt - end))
            nrm.append(np.repeat(arc_n[-1:], n_s - 1, 0))
    p, n = np.concatenate(pts), np.concatenate(nrm)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9])
    return p[keep], n[keep] / np.linalg.norm(n[keep], axis=1, keepdims=True)


class Bin:
    """Design of one container and its surface function ``(e_offset, z) -> ring``."""

    def __init__(self, rng: np.random.Generator) -> None:
        self.a = uniform(rng, 420.0, 900.0)
        self.b = uniform(rng, 260.0, self.a)
        self.t = uniform(rng, 8.0, 22.0)  # wall thickness
        self.tf = uniform(rng, 10.0, 30.0)  # floor thickness
        self.alpha = np.deg2rad(uniform(rng, 0.0, 12.0))
        self.r_out = uniform(rng, 15.0, 60.0)  # bottom edge fillet
        self.r_in = uniform(rng, 10.0, 40.0)  # floor-wall fillet
        th = self.t / np.cos(self.alpha)
        rc_min = th + self.r_in + 25.0
        self.rc = self.b if rng.random() < 0.25 else uniform(rng, min(rc_min, self.b), self.b)
        self.pattern = PATTERNS[int(rng.integers(len(PATTERNS)))]
        base_step = 60.0
        self.k = 0
        if self.pattern in ("wavy", "ribs"):
            perim = 4 * (self.a + self.b) - (8 - 2 * np.pi) * self.rc
            period = uniform(rng, 130.0, 260.0)
            self.k = max(6, round(perim / period))
            self.amp = (
                uniform(rng, 6.0, 14.0) if self.pattern == "wavy" else uniform(rng, 10.0, 22.0)
            )
            base_step = min(base_step, perim / self.k / 6)
        self.bands: list[tuple[float, float]] = []  # horizontal rib bands: (z centre, height)
        self.base_p, self.base_n = outline(self.a, self.b, self.rc, base_step)
        seg = np.linalg.norm(np.diff(np.vstack([self.base_p, self.base_p[:1]]), axis=0), axis=1)
        self.s = np.concatenate([[0.0], np.cumsum(seg)[:-1]]) / seg.sum()  # arclength fraction
        self.height = 0.0
        self.th = th

    # Offsets along the ring normal, as functions of z (the wall pattern comes on top).
    def e_out(self, z: np.ndarray | float) -> np.ndarray:
        return np.asarray(z) * np.tan(self.alpha)

    def e_in(self, z: np.ndarray | float) -> np.ndarray:
        return np.asarray(z) * np.tan(self.alpha) - self.th

    def pattern_u(self) -> np.ndarray:
        """Pattern offset around the ring, ``(M,)`` mm, before the height window."""
        if self.pattern == "wavy":
            return self.amp * np.sin(2 * np.pi * self.k * self.s)
        if self.pattern == "ribs":
            c = np.cos(2 * np.pi * self.k * self.s)
            return self.amp * np.clip((c - 0.6) / 0.4, 0.0, 1.0)
        return np.zeros_like(self.s)

    def band_offset(self, z: np.ndarray | float) -> np.ndarray:
        z = np.asarray(z, dtype=np.float64)
        out = np.zeros_like(z)
        for zc, h in self.bands:
            out = np.maximum(out, h * np.clip(1.0 - np.abs(z - zc) / 25.0, 0.0, 1.0) * 1.6)
        return np.minimum(out, max((h for _, h in self.bands), default=0.0))

    def ring(self, e: float, z: float, pattern_w: float = 0.0) -> np.ndarray:
        e_u = e + pattern_w * self.pattern_u()
        xy = self.base_p + e_u[:, None] * self.base_n
        return np.concatenate([xy, np.full((len(xy), 1), z)], axis=1)

    def window(self, z: float, z0: float) -> float:
        return float(np.clip((z - z0) / RAMP_MM, 0.0, 1.0))

    def fillet(self, corner_e: float, corner_z: float, r: float) -> tuple[np.ndarray, np.ndarray]:
        """Fillet of radius ``r`` between the horizontal plane and the wall line through the corner
        (wall sloping by alpha, solid/cavity towards smaller e); ``(e, z)`` from floor to wall."""
        ec = corner_e - r * (1 - np.sin(self.alpha)) / np.cos(self.alpha)
        phi = np.linspace(-np.pi / 2, -self.alpha, 5)
        return ec + r * np.cos(phi), corner_z + r + r * np.sin(phi)


def build_mesh(bn: Bin, z_out: np.ndarray, z_in: np.ndarray):
    """The bin's mesh; ``z_out``/``z_in`` are extra ring heights on the outer/inner wall (the
    loop stations: a loop along a ring of the mesh lies exactly on the surface even where the
    sloped wall's quads are slightly twisted)."""
    rings: list[np.ndarray] = []
    h = bn.height
    outer_wall_w = 1.0 if bn.pattern in ("wavy", "ribs") else 0.0
    inner_wall_w = 1.0 if bn.pattern == "wavy" else 0.0
    fe, fz = bn.fillet(0.0, 0.0, bn.r_out)
    bottom = bn.ring(fe[0], 0.0)
    rings += [lam * bottom for lam in (1 / 3, 2 / 3)]
    rings += [bn.ring(e, z) for e, z in zip(fe, fz, strict=True)]
    ramp = list(fz[-1] + RAMP_MM * np.linspace(0.0, 1.0, RAMP_RINGS + 1)[1:])
    z_wall = [*ramp, *[v for zc, _ in bn.bands for v in (zc - 25.0, zc, zc + 25.0)], *z_out, h]
    for z in sorted(set(z_wall)):
        ring = bn.ring(
            float(bn.e_out(z)) + float(bn.band_offset(z)), z, outer_wall_w * bn.window(z, fz[-1])
        )
        rings.append(ring)
    ie, iz = bn.fillet(float(bn.e_in(bn.tf)), bn.tf, bn.r_in)
    z_inner = sorted(
        {*(iz[-1] + RAMP_MM * np.linspace(1.0, 0.0, RAMP_RINGS + 1)[:-1]), *z_in, h}, reverse=True
    )
    for z in z_inner:
        rings.append(bn.ring(float(bn.e_in(z)), z, inner_wall_w * bn.window(z, iz[-1])))
    rings += [bn.ring(e, z) for e, z in zip(ie[::-1], iz[::-1], strict=True)]
    floor = bn.ring(ie[0], bn.tf)
    rings += [lam * floor + (1 - lam) * np.array([0, 0, bn.tf]) for lam in (2 / 3, 1 / 3)]
    return loft_rings(np.stack(rings), np.zeros(3), np.array([0.0, 0.0, bn.tf]))


def wall_range(bn: Bin, inner: bool) -> tuple[float, float]:
    """Lowest height of the straight wall (above its fillet) and the pattern weight on it."""
    if inner:
        _, iz = bn.fillet(float(bn.e_in(bn.tf)), bn.tf, bn.r_in)
        return float(iz[-1]), 1.0 if bn.pattern == "wavy" else 0.0
    _, fz = bn.fillet(0.0, 0.0, bn.r_out)
    return float(fz[-1]), 1.0 if bn.pattern in ("wavy", "ribs") else 0.0


def stations(bn: Bin, inner: bool, s: float) -> np.ndarray:
    """Loop heights on a wall: passes across its slant height (:func:`pass_offsets`)."""
    z_lo, _ = wall_range(bn, inner)
    slant = (bn.height - z_lo) / np.cos(bn.alpha)
    return z_lo + pass_offsets(slant, s) * np.cos(bn.alpha)


def aimed(ring: np.ndarray, n_out: np.ndarray, tilt: float, clearance: ToolClearance) -> Waypoints:
    """An inner-wall loop through ``ring`` with each pose leaning down from the wall's normal
    ``n_out`` by the least angle >= ``tilt`` that gets the gun out over the rim (in a narrow
    deep bin up to 70° near the floor); poses no such angle clears are left out."""
    p, into = densify(ring, n_out)
    down = unit_rows(-EZ - np.sum(-EZ * into, axis=1, keepdims=True) * into)
    t = clear_tilts(clearance, p, into, down, tilt)
    keep = np.isfinite(t)
    return Waypoints.new().add(p[keep], tilted_dirs(into[keep], down[keep], t[keep]))


def loops(
    bn: Bin, inner: bool, s: float, tilt: float, clearance: ToolClearance | None = None
) -> list[Waypoints]:
    """One closed loop per height station on the inner (top down) or outer wall. The inner
    ones lean down by ``tilt``; with a ``clearance``, by as much more as the gun needs
    (:func:`aimed`)."""
    z_lo, w_pat = wall_range(bn, inner)
    ca, sa = np.cos(bn.alpha), np.sin(bn.alpha)
    # Nominal outward normal of the wall (the outer wall leans out: its normal points down a bit).
    n_out = np.concatenate([ca * bn.base_n, np.full((len(bn.base_n), 1), -sa)], axis=1)
    out = []
    zs = stations(bn, inner, s)
    for z in zs[::-1] if inner else zs:
        if inner:
            ring = bn.ring(float(bn.e_in(z)), z, w_pat * bn.window(z, z_lo))
            dirs = tilted(n_out, -EZ, tilt)  # into the inner wall is along +n_out, leaning down
        else:
            ring = bn.ring(
                float(bn.e_out(z)) + float(bn.band_offset(z)), z, w_pat * bn.window(z, z_lo)
            )
            dirs = -n_out
        m = len(ring) // 12
        idx = np.concatenate([np.arange(len(ring)), np.arange(m + 1)])  # close, overlap the seam
        if inner and clearance is not None:
            out.append(aimed(ring[idx], n_out[idx], tilt, clearance))
            continue
        out.append(Waypoints.new().add(ring[idx], dirs[idx]))
    return out


def floor_spiral(bn: Bin, s: float, clearance: ToolClearance | None = None) -> Waypoints:
    """Concentric offsets of the floor outline, joined into one inward spiral, gun straight
    down; with a ``clearance``, leaning in from the walls where the gun would touch them (the
    outer rounds of a narrow bin)."""
    ie, _ = bn.fillet(float(bn.e_in(bn.tf)), bn.tf, bn.r_in)
    e = ie[0] - s / 2
    pts, out = [], []
    while min(bn.a, bn.b) + e > s / 2:
        p, n = outline(bn.a + e, bn.b + e, max(bn.rc + e, 0.0), 80.0)
        pts.append(np.concatenate([np.vstack([p, p[:1]]), np.full((len(p) + 1, 1), bn.tf)], 1))
        out.append(np.concatenate([np.vstack([n, n[:1]]), np.zeros((len(n) + 1, 1))], 1))
        e -= s
    half = max(bn.a - bn.b, 0.0)
    pts.append(np.array([[half, 0.0, bn.tf], [-half, 0.0, bn.tf]]))
    out.append(np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]))
    if clearance is None:
        return Waypoints.new().add(np.concatenate(pts), -EZ)
    p, toward = densify(np.concatenate(pts), np.concatenate(out))  # toward: outwards
    tilt = clear_tilts(clearance, p, np.broadcast_to(-EZ, p.shape), toward, 0.0)
    keep = np.isfinite(tilt)
    return Waypoints.new().add(p[keep], tilted_dirs(-EZ, toward[keep], tilt[keep]))


def bottom_edge_loop(bn: Bin) -> Waypoints:
    """A loop around the rounded bottom edge, the gun square to the fillet's middle (45° when
    the wall is vertical): the band where the bottom raster and the wall loops both thin out."""
    fe, fz = bn.fillet(0.0, 0.0, bn.r_out)
    ring = bn.ring(float(fe[2]), float(fz[2]))  # a ring of the mesh (fillet rings are)
    phi = 0.5 * (-np.pi / 2 - bn.alpha)  # the middle of the fillet arc
    normal = np.concatenate(
        [np.cos(phi) * bn.base_n, np.full((len(bn.base_n), 1), np.sin(phi))], axis=1
    )
    idx = np.concatenate([np.arange(len(ring)), np.arange(len(ring) // 12 + 1)])
    return Waypoints.new().add(ring[idx], -normal[idx])


def bottom_raster(bn: Bin, s: float) -> Waypoints:
    """Raster under the flat bottom, passes along x, gun pointing up."""
    fe, _ = bn.fillet(0.0, 0.0, bn.r_out)
    a, b, rc = bn.a + fe[0] - 10.0, bn.b + fe[0] - 10.0, max(bn.rc + fe[0] - 10.0, 0.0)
    pts = []
    for k, y in enumerate(pass_offsets(2 * b, s) - b):
        dy = abs(y) - (b - rc)
        x = a if dy <= 0 else (a - rc) + np.sqrt(max(rc * rc - dy * dy, 0.0))
        xs = (x, -x) if k % 2 == 0 else (-x, x)
        pts += [[xs[0], y, 0.0], [xs[1], y, 0.0]]
    return Waypoints.new().add(np.array(pts), EZ)


def build(rng: np.random.Generator) -> SynthPart:
    bn = Bin(rng)
    s = spacing(rng, PASS_SPACING_MM)
    tilt = np.deg2rad(uniform(rng, 10.0, 30.0))
    for _ in range(100):
        bn.height = uniform(rng, 350.0, 900.0)
        if bn.pattern == "bands":
            n_b = int(rng.integers(1, 4))
            zs = np.linspace(0.3, 0.85, n_b) * bn.height
            bn.bands = [(float(z), uniform(rng, 10.0, 20.0)) for z in zs]
        inner, outer = loops(bn, True, s, tilt), loops(bn, False, s, tilt)
        if STROKE_RANGE[0] <= 4 + len(inner) + len(outer) <= STROKE_RANGE[1]:
            break
    mesh = build_mesh(bn, stations(bn, False, s), stations(bn, True, s))
    clearance = ToolClearance(mesh)
    inner = loops(bn, True, s, tilt, clearance)
    strokes = [floor_spiral(bn, s, clearance), *inner]
    rim = bn.ring(
        float(bn.e_out(bn.height) + bn.e_in(bn.height)) / 2,
        bn.height,
        1.0 if bn.pattern == "wavy" else 0.0,
    )
    if bn.pattern == "ribs":  # midway between the ribbed outer and the plain inner rim edge
        rim = 0.5 * (
            bn.ring(float(bn.e_out(bn.height)), bn.height, 1.0)
            + bn.ring(float(bn.e_in(bn.height)), bn.height)
        )
    strokes.append(Waypoints.new().add(np.vstack([rim, rim[: len(rim) // 12 + 1]]), -EZ))
    strokes += [*outer, bottom_edge_loop(bn), bottom_raster(bn, s)]
    name = f"bin_{bn.pattern}_a{round(2 * bn.a)}_b{round(2 * bn.b)}_h{round(bn.height)}"
    params = {
        "pattern": bn.pattern,
        "length_mm": 2 * bn.a,
        "width_mm": 2 * bn.b,
        "height_mm": bn.height,
        "corner_mm": bn.rc,
        "slope_deg": float(np.rad2deg(bn.alpha)),
        "spacing_mm": s,
    }
    return SynthPart(mesh, strokes, name, params)
