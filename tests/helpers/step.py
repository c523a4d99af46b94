"""A box and a cylinder as STEP files (ISO 10303-21, AP214), written by hand so the tests need
no CAD tool.

Each B-rep is a MANIFOLD_SOLID_BREP of ADVANCED_FACEs with outward normals, in the length unit the
file declares: the box has six planar faces bounded by straight edges; the cylinder a
CYLINDRICAL_SURFACE (bounded by its two circles and a seam line) and two planar caps.
"""

from __future__ import annotations

import itertools


def box_step(size: tuple[float, float, float], unit: str = "mm") -> str:
    """The text of a STEP file holding an axis-aligned box of ``size`` (in ``unit``) at the origin."""
    sx, sy, sz = size
    lines = []

    def add(s):
        lines.append(s)
        return len(lines)

    # corner index bits: x,y,z
    corners = [(x * sx, y * sy, z * sz) for x, y, z in itertools.product((0, 1), repeat=3)]
    vid = {}
    for i, c in enumerate(corners):
        p = add(f"CARTESIAN_POINT('',({c[0]:.6f},{c[1]:.6f},{c[2]:.6f}))")
        vid[i] = add(f"VERTEX_POINT('',#{p})")

    def ci(x, y, z):
        return x * 4 + y * 2 + z

    # faces: (outward normal, loop of corner indices counter-clockwise seen from outside)
    faces = [
        ((0, 0, -1), [ci(0, 0, 0), ci(0, 1, 0), ci(1, 1, 0), ci(1, 0, 0)]),
        ((0, 0, 1), [ci(0, 0, 1), ci(1, 0, 1), ci(1, 1, 1), ci(0, 1, 1)]),
        ((0, -1, 0), [ci(0, 0, 0), ci(1, 0, 0), ci(1, 0, 1), ci(0, 0, 1)]),
        ((0, 1, 0), [ci(0, 1, 0), ci(0, 1, 1), ci(1, 1, 1), ci(1, 1, 0)]),
        ((-1, 0, 0), [ci(0, 0, 0), ci(0, 0, 1), ci(0, 1, 1), ci(0, 1, 0)]),
        ((1, 0, 0), [ci(1, 0, 0), ci(1, 1, 0), ci(1, 1, 1), ci(1, 0, 1)]),
    ]
    edges = {}

    def edge(a, b):
        key = (min(a, b), max(a, b))
        if key not in edges:
            pa, pb = corners[key[0]], corners[key[1]]
            d = tuple(q - p for p, q in zip(pa, pb))
            n = max(abs(x) for x in d)
            dr = add(f"DIRECTION('',({d[0] / n:.1f},{d[1] / n:.1f},{d[2] / n:.1f}))")
            vec = add(f"VECTOR('',#{dr},{n:.6f})")
            p0 = add(f"CARTESIAN_POINT('',({pa[0]:.6f},{pa[1]:.6f},{pa[2]:.6f}))")
            line = add(f"LINE('',#{p0},#{vec})")
            edges[key] = add(f"EDGE_CURVE('',#{vid[key[0]]},#{vid[key[1]]},#{line},.T.)")
        sense = ".T." if (a, b) == (min(a, b), max(a, b)) else ".F."
        return add(f"ORIENTED_EDGE('',*,*,#{edges[key]},{sense})")

    face_ids = []
    for normal, loop in faces:
        oes = [edge(loop[k], loop[(k + 1) % 4]) for k in range(4)]
        el = add("EDGE_LOOP('',(" + ",".join(f"#{o}" for o in oes) + "))")
        fb = add(f"FACE_OUTER_BOUND('',#{el},.T.)")
        o = corners[loop[0]]
        po = add(f"CARTESIAN_POINT('',({o[0]:.6f},{o[1]:.6f},{o[2]:.6f}))")
        dn = add(f"DIRECTION('',({normal[0]:.1f},{normal[1]:.1f},{normal[2]:.1f}))")
        ref = (1.0, 0.0, 0.0) if normal[0] == 0 else (0.0, 1.0, 0.0)
        dx = add(f"DIRECTION('',({ref[0]:.1f},{ref[1]:.1f},{ref[2]:.1f}))")
        ax = add(f"AXIS2_PLACEMENT_3D('',#{po},#{dn},#{dx})")
        pl = add(f"PLANE('',#{ax})")
        face_ids.append(add(f"ADVANCED_FACE('',(#{fb}),#{pl},.T.)"))
    shell = add("CLOSED_SHELL('',(" + ",".join(f"#{f}" for f in face_ids) + "))")
    brep = add(f"MANIFOLD_SOLID_BREP('box',#{shell})")
    p0 = add("CARTESIAN_POINT('',(0.,0.,0.))")
    dz = add("DIRECTION('',(0.,0.,1.))")
    dx = add("DIRECTION('',(1.,0.,0.))")
    origin = add(f"AXIS2_PLACEMENT_3D('',#{p0},#{dz},#{dx})")
    prefix = {"mm": ".MILLI.", "m": "$", "cm": ".CENTI."}[unit]
    lu = add(f"( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT({prefix},.METRE.) )")
    au = add("( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) )")
    su = add("( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() )")
    unc = add(
        f"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#{lu},'distance_accuracy_value','')"
    )
    ctx = add(
        f"( GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{unc})) "
        f"GLOBAL_UNIT_ASSIGNED_CONTEXT((#{lu},#{au},#{su})) REPRESENTATION_CONTEXT('',''))"
    )
    rep = add(f"ADVANCED_BREP_SHAPE_REPRESENTATION('',(#{origin},#{brep}),#{ctx})")
    appctx = add("APPLICATION_CONTEXT('automotive design')")
    add(
        f"APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#{appctx})"
    )
    pctx = add(f"PRODUCT_CONTEXT('',#{appctx},'mechanical')")
    prod = add(f"PRODUCT('box','box','',(#{pctx}))")
    pdf = add(f"PRODUCT_DEFINITION_FORMATION('','',#{prod})")
    pdctx = add(f"PRODUCT_DEFINITION_CONTEXT('part definition',#{appctx},'design')")
    pd = add(f"PRODUCT_DEFINITION('design','',#{pdf},#{pdctx})")
    pds = add(f"PRODUCT_DEFINITION_SHAPE('','',#{pd})")
    add(f"SHAPE_DEFINITION_REPRESENTATION(#{pds},#{rep})")
    body = "\n".join(f"#{i}={s};" for i, s in enumerate(lines, 1))
    return (
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('box'),'2;1');\n"
        "FILE_NAME('box.step','2026-01-01T00:00:00',(''),(''),'','','');\n"
        "FILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n"
        + body
        + "\nENDSEC;\nEND-ISO-10303-21;\n"
    )


def cylinder_step(R: float, H: float, unit: str = "mm") -> str:
    """A cylinder of radius ``R`` and height ``H`` (in ``unit``) standing on the origin, axis z."""
    lines = []

    def add(s):
        lines.append(s)
        return len(lines)

    def pt(x, y, z):
        return add(f"CARTESIAN_POINT('',({x:.6f},{y:.6f},{z:.6f}))")

    def dr(x, y, z):
        return add(f"DIRECTION('',({x:.6f},{y:.6f},{z:.6f}))")

    def ax(o, z, x):
        return add(f"AXIS2_PLACEMENT_3D('',#{pt(*o)},#{dr(*z)},#{dr(*x)})")

    v1 = add(f"VERTEX_POINT('',#{pt(R, 0, 0)})")
    v2 = add(f"VERTEX_POINT('',#{pt(R, 0, H)})")
    c1 = add(f"CIRCLE('',#{ax((0, 0, 0), (0, 0, 1), (1, 0, 0))},{R:.6f})")
    c2 = add(f"CIRCLE('',#{ax((0, 0, H), (0, 0, 1), (1, 0, 0))},{R:.6f})")
    e1 = add(f"EDGE_CURVE('',#{v1},#{v1},#{c1},.T.)")
    e2 = add(f"EDGE_CURVE('',#{v2},#{v2},#{c2},.T.)")
    vec = add(f"VECTOR('',#{dr(0, 0, 1)},{H:.6f})")
    ln = add(f"LINE('',#{pt(R, 0, 0)},#{vec})")
    es = add(f"EDGE_CURVE('',#{v1},#{v2},#{ln},.T.)")

    def oe(e, s):
        return add(f"ORIENTED_EDGE('',*,*,#{e},{s})")

    def face(edges, surf):
        loop = add("EDGE_LOOP('',(" + ",".join(f"#{x}" for x in edges) + "))")
        b = add(f"FACE_OUTER_BOUND('',#{loop},.T.)")
        return add(f"ADVANCED_FACE('',(#{b}),#{surf},.T.)")

    cyl = add(f"CYLINDRICAL_SURFACE('',#{ax((0, 0, 0), (0, 0, 1), (1, 0, 0))},{R:.6f})")
    f1 = face([oe(e1, ".T."), oe(es, ".T."), oe(e2, ".F."), oe(es, ".F.")], cyl)
    f2 = face([oe(e1, ".F.")], add(f"PLANE('',#{ax((0, 0, 0), (0, 0, -1), (1, 0, 0))})"))
    f3 = face([oe(e2, ".T.")], add(f"PLANE('',#{ax((0, 0, H), (0, 0, 1), (1, 0, 0))})"))
    shell = add(f"CLOSED_SHELL('',(#{f1},#{f2},#{f3}))")
    brep = add(f"MANIFOLD_SOLID_BREP('cyl',#{shell})")
    origin = ax((0, 0, 0), (0, 0, 1), (1, 0, 0))
    prefix = {"mm": ".MILLI.", "m": "$"}[unit]
    lu = add(f"( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT({prefix},.METRE.) )")
    au = add("( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) )")
    su = add("( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() )")
    unc = add(
        f"UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),#{lu},'distance_accuracy_value','')"
    )
    ctx = add(
        f"( GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#{unc})) GLOBAL_UNIT_ASSIGNED_CONTEXT((#{lu},#{au},#{su})) REPRESENTATION_CONTEXT('',''))"
    )
    rep = add(f"ADVANCED_BREP_SHAPE_REPRESENTATION('',(#{origin},#{brep}),#{ctx})")
    appctx = add("APPLICATION_CONTEXT('automotive design')")
    add(
        f"APPLICATION_PROTOCOL_DEFINITION('international standard','automotive_design',2000,#{appctx})"
    )
    pctx = add(f"PRODUCT_CONTEXT('',#{appctx},'mechanical')")
    prod = add(f"PRODUCT('cyl','cyl','',(#{pctx}))")
    pdf = add(f"PRODUCT_DEFINITION_FORMATION('','',#{prod})")
    pdctx = add(f"PRODUCT_DEFINITION_CONTEXT('part definition',#{appctx},'design')")
    pd = add(f"PRODUCT_DEFINITION('design','',#{pdf},#{pdctx})")
    pds = add(f"PRODUCT_DEFINITION_SHAPE('','',#{pd})")
    add(f"SHAPE_DEFINITION_REPRESENTATION(#{pds},#{rep})")
    body = "\n".join(f"#{i}={s};" for i, s in enumerate(lines, 1))
    return (
        "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('cyl'),'2;1');\nFILE_NAME('c.step','2026-01-01T00:00:00',(''),(''),'','','');\nFILE_SCHEMA(('AUTOMOTIVE_DESIGN { 1 0 10303 214 1 1 1 1 }'));\nENDSEC;\nDATA;\n"
        + body
        + "\nENDSEC;\nEND-ISO-10303-21;\n"
    )
