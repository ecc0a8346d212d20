"""The depth-map validation scenes: ray-traced 9×9 light fields with exact per-pixel α.

Four indoor scenes in the HCI 4D layout (9×9 views, 512×512 px, α about −2.5 … 2.5, zero
disparity at depth 5) — a textured back wall at depth 11 and a **glossy floor** in each, and:

``slanted``
    planes slanted about a vertical and a horizontal axis (α varying linearly across them), a
    small near card with fine texture (occlusion boundaries on every side).
``curved``
    spheres of different radii and textures, one occluding another, and two thin poles (11 px
    and 5 px wide) in front of them.
``weak``
    weak texture everywhere (albedo std 3–5 %): a box (three faces), a sphere, a slanted panel, a
    near-mirror floor (reflect 0.45) — and one finely textured poster on the wall.
``bust``
    the layout of HCI's antinous: a marble head and shoulders (spheres, weak fine texture) in
    front of a plaster wall with their cast shadow, a far sphere, a glossy floor.

The truth is geometric (:func:`lfgraph_plugins.synthetic_scene.raytrace.centre_alpha`: each
centre-view pixel centre's first hit, ``α = f·b·(1/Z0 − 1/Z)``), not an estimate.
:func:`validation_scene` builds a scene at a smaller size with the same field of view and the
same α range (``f`` scaled by ``size/512``, the baseline by its inverse), for fast tests.
"""

from __future__ import annotations

from lfgraph_plugins.synthetic_scene.raytrace import ArrayCamera, Material, Quad, RayScene, Sphere

SCENE_NAMES = ("slanted", "curved", "weak", "bust")
FULL_SIZE = 512

_WALL = Quad((-7.0, -6.0, 11.0), (14.0, 0.0, 0.0), (0.0, 7.2, 0.0), "wall")
_FLOOR = Quad((-7.0, 1.2, 1.5), (14.0, 0.0, 0.0), (0.0, 0.0, 9.5), "floor")


def _floor(reflect: float, texture: float) -> Material:
    return Material((0.5, 0.45, 0.4), texture, (0.02, 0.4), reflect=reflect, specular=0.2, shininess=40.0)


def _slanted() -> tuple[tuple[Quad, ...], tuple[Sphere, ...], dict[str, Material]]:
    quads = (
        _WALL, _FLOOR,
        Quad((-2.4, -1.5, 4.0), (1.6, 0.0, 3.0), (0.0, 2.7, 0.0), "paper"),  # turned about the vertical
        Quad((0.3, -1.9, 8.0), (2.0, 0.0, 0.0), (0.0, 2.6, -2.6), "fabric"),  # tilted about the horizontal
        Quad((0.6, -0.7, 3.6), (0.5, 0.0, 0.0), (0.0, 0.9, 0.0), "card"),  # near, fronto-parallel
    )
    mats = {
        "wall": Material((0.75, 0.7, 0.6), 0.35, (0.05, 0.6)),
        "floor": _floor(0.3, 0.25),
        "paper": Material((0.8, 0.78, 0.7), 0.4, (0.02, 0.3)),
        "fabric": Material((0.35, 0.45, 0.7), 0.3, (0.03, 0.2)),
        "card": Material((0.9, 0.5, 0.3), 0.5, (0.015, 0.12)),
    }
    return quads, (), mats


def _curved() -> tuple[tuple[Quad, ...], tuple[Sphere, ...], dict[str, Material]]:
    quads = (
        _WALL, _FLOOR,
        Quad((-0.25, -3.0, 4.6), (0.07, 0.0, 0.0), (0.0, 4.2, 0.0), "pole"),
        Quad((1.1, -3.0, 4.2), (0.03, 0.0, 0.0), (0.0, 4.2, 0.0), "pole"),
    )
    spheres = (
        Sphere((-1.0, 0.0, 5.5), 0.9, "marble"),
        Sphere((0.9, 0.4, 7.5), 0.8, "orange"),
        Sphere((0.3, 0.6, 3.9), 0.35, "green"),
    )
    mats = {
        "wall": Material((0.7, 0.72, 0.75), 0.3, (0.05, 0.8)),
        "floor": _floor(0.25, 0.3),
        "pole": Material((0.6, 0.5, 0.4), 0.4, (0.015, 0.1)),
        "marble": Material((0.85, 0.82, 0.78), 0.12, (0.02, 0.3)),
        "orange": Material((0.9, 0.55, 0.2), 0.35, (0.03, 0.3)),
        "green": Material((0.3, 0.7, 0.35), 0.4, (0.015, 0.2)),
    }
    return quads, spheres, mats


def _weak() -> tuple[tuple[Quad, ...], tuple[Sphere, ...], dict[str, Material]]:
    quads = (
        _WALL, _FLOOR,
        Quad((-1.6, 0.2, 5.5), (1.2, 0.0, 0.0), (0.0, 1.0, 0.0), "box"),  # front face
        Quad((-1.6, 0.2, 5.5), (1.2, 0.0, 0.0), (0.0, 0.0, 1.2), "box"),  # top
        Quad((-0.4, 0.2, 5.5), (0.0, 0.0, 1.2), (0.0, 1.0, 0.0), "box"),  # right side
        Quad((-3.0, -3.2, 10.98), (2.0, 0.0, 0.0), (0.0, 1.5, 0.0), "poster"),
        Quad((0.8, -2.4, 4.5), (1.2, 0.0, 1.6), (0.0, 1.6, 0.0), "panel"),  # slanted, weak
    )
    spheres = (Sphere((1.3, 0.5, 6.8), 0.7, "ball"),)
    mats = {
        "wall": Material((0.6, 0.6, 0.62), 0.03, (0.1, 1.0)),
        "floor": _floor(0.45, 0.05),
        "box": Material((0.7, 0.6, 0.5), 0.05, (0.05, 0.5)),
        "poster": Material((0.8, 0.3, 0.3), 0.5, (0.04, 0.3)),
        "panel": Material((0.5, 0.6, 0.55), 0.04, (0.03, 0.4)),
        "ball": Material((0.75, 0.75, 0.5), 0.05, (0.03, 0.4)),
    }
    return quads, spheres, mats


def _bust() -> tuple[tuple[Quad, ...], tuple[Sphere, ...], dict[str, Material]]:
    quads = (
        _WALL, _FLOOR,
        Quad((1.4, -1.0, 6.0), (1.0, 0.0, 1.2), (0.0, 2.2, 0.0), "frame"),
    )
    spheres = (
        Sphere((0.0, -0.65, 5.0), 0.55, "marble"),
        Sphere((0.0, 0.95, 5.4), 1.0, "marble"),
        Sphere((-2.3, 0.6, 9.0), 0.6, "orange"),
    )
    mats = {
        "wall": Material((0.55, 0.5, 0.45), 0.08, (0.05, 0.8)),
        "floor": _floor(0.35, 0.2),
        "marble": Material((0.9, 0.88, 0.85), 0.08, (0.015, 0.25)),
        "frame": Material((0.45, 0.3, 0.2), 0.35, (0.02, 0.2)),
        "orange": Material((0.9, 0.55, 0.2), 0.35, (0.03, 0.3)),
    }
    return quads, spheres, mats


_BUILDERS = {"slanted": _slanted, "curved": _curved, "weak": _weak, "bust": _bust}


def validation_scene(name: str, *, size: int = FULL_SIZE, views: int = 9) -> RayScene:
    """Return validation scene ``name`` at ``size × size`` pixels per view.

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`SCENE_NAMES` or ``size``/``views`` are too small.
    """
    if name not in _BUILDERS:
        raise ValueError(f"unknown validation scene {name!r}; choose one of {SCENE_NAMES}")
    if size < 16 or views < 3:
        raise ValueError(f"need size ≥ 16 and views ≥ 3, got size={size}, views={views}")
    quads, spheres, mats = _BUILDERS[name]()
    base = ArrayCamera()
    scale = size / FULL_SIZE  # f·b, hence α per view step, does not change with the size
    camera = ArrayCamera(f=base.f * size / FULL_SIZE, baseline=base.baseline / scale, focus_depth=base.focus_depth,
                         size=(size, size), views=views)
    return RayScene(name=name, quads=quads, spheres=spheres, materials=mats, camera=camera)
