"""The deposition model: planar flux footprint and its transfer onto a surface point.

Footprint ([Balkan-Arikan] in docs/REFERENCES.md). On the plane perpendicular to the spray axis at
``standoff_mm`` from the nozzle, paint arrives at a rate ``f_p(r)`` (µm/s) that depends only on the
distance ``r`` from the axis: beta ``peak·(1 - r²/R²)^(β-1)`` or truncated Gaussian
``peak·exp(-r²/2σ²)``, zero for ``r > R``.

Transfer ([Conner] in docs/REFERENCES.md). For nozzle ``g = p - h·d``, surface point ``q`` with unit
normal ``n``: ``v = q - g``, distance ``s = |v|``, ``u = v/s``, ``cos β = u·d`` (off-axis angle),
``cos γ = -u·n`` (incidence). ``q`` projects along its ray onto the standoff plane at radius
``r = h·tan β``, and flux conservation through the ray's solid angle gives

    f_s(q) = f_p(r) · (h/s)² · cos γ / cos³ β,

zero when ``cos γ ≤ 0`` (back face), ``r > R`` (outside the cone), the axial depth ``s·cos β``
exceeds ``h + reach_mm``, or the segment nozzle→q is blocked (see :mod:`paintnet.sim.visibility`).
"""

from __future__ import annotations

import math

import numpy as np

from paintnet.sim.params import SprayParams


def planar_rate_um_s(r_mm: np.ndarray, params: SprayParams) -> np.ndarray:
    """Footprint flux ``f_p(r)`` on the standoff plane, µm/s; zero outside the radius."""
    r = np.asarray(r_mm, dtype=np.float64)
    R = params.footprint_radius_mm
    inside = r <= R
    if params.profile == "beta":
        base = np.clip(1.0 - (r / R) ** 2, 0.0, 1.0)
        f = base ** (params.beta - 1.0)
    else:
        f = np.exp(-0.5 * (r / params.gaussian_sigma_mm) ** 2)
    return np.where(inside, params.peak_rate_um_s * f, 0.0)


def emitted_rate_um_mm2_s(params: SprayParams) -> float:
    """Paint volume leaving the gun per second, as ∫ f_p over the footprint (µm·mm²/s)."""
    R = params.footprint_radius_mm
    if params.profile == "beta":
        integral = math.pi * R**2 / params.beta
    else:
        s2 = params.gaussian_sigma_mm**2
        integral = 2 * math.pi * s2 * (1 - math.exp(-(R**2) / (2 * s2)))
    return params.peak_rate_um_s * integral


def max_depth_mm(params: SprayParams) -> float:
    """Largest axial distance from the nozzle at which paint still lands."""
    return params.standoff_mm + params.reach_mm


def cull_ball(params: SprayParams) -> tuple[float, float]:
    """Smallest ball that holds the truncated spray cone: (centre distance from nozzle, radius).

    The cone runs from the nozzle (apex) to axial depth ``H = h + reach`` where its radius is
    ``H·tan α``; every point that can receive paint lies inside this ball, so culling with it
    loses nothing.
    """
    H = max_depth_mm(params)
    rim = H * params.footprint_radius_mm / params.standoff_mm
    c = min(H, (H**2 + rim**2) / (2 * H))
    radius = max(c, math.hypot(H - c, rim))
    return c, radius * (1 + 1e-9) + 1e-6


def transfer_rate_um_s(
    points: np.ndarray,
    normals: np.ndarray,
    nozzles: np.ndarray,
    directions: np.ndarray,
    params: SprayParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Film growth rate at surface points from guns, pairwise (all arrays ``(M, 3)``).

    Occlusion is *not* applied here. Returns ``(rate_um_s (M,), ray_dir (M, 3), dist_mm (M,))``
    so the caller can ray-cast the pairs with a non-zero rate.
    """
    v = points - nozzles
    dist = np.sqrt(np.einsum("ij,ij->i", v, v))
    safe = np.where(dist > 0, dist, 1.0)
    u = v / safe[:, None]
    axial = np.einsum("ij,ij->i", v, directions)
    cos_b = np.clip(axial / safe, 0.0, 1.0)
    cos_g = -np.einsum("ij,ij->i", u, normals)
    if params.two_sided:
        cos_g = np.abs(cos_g)
    ok = (dist > 0) & (axial > 0) & (axial <= max_depth_mm(params)) & (cos_g > 0)
    h = params.standoff_mm
    # tan β from the perpendicular component, robust near the axis
    perp = np.sqrt(np.maximum(dist**2 - axial**2, 0.0))
    r_plane = h * perp / np.where(axial > 0, axial, 1.0)
    ok &= r_plane <= params.footprint_radius_mm
    cb = np.where(ok, cos_b, 1.0)
    rate = planar_rate_um_s(np.where(ok, r_plane, 0.0), params) * (h / safe) ** 2 * cos_g / cb**3
    return np.where(ok, rate, 0.0), u, dist
