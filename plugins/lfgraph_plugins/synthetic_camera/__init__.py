"""A physically-based synthetic plenoptic camera (Lytro Illum-like) with exact ground truth.

Public kernel API:

* :func:`~.render.render_capture` ``(camera, scene, *, rows=None, seed=0) -> (raw, white, truth)``
* :func:`~.ideal.ideal_light_field` ``(camera, scene) -> (u, v, y, x, RGB)``, :func:`~.ideal.ideal_weight`
* :func:`~.files.write_synthetic_capture` ``(folder, camera, scene) -> {name: path}``
* :class:`~.params.CameraParams`, :class:`~.params.SceneParams`, :func:`~.optics.camera_for_lenslets`,
  :func:`~.optics.optics` (derived geometry, α of a distance)

Reader ``synthetic-lytro`` (:mod:`.reader`). Geometry and the α formula: :mod:`.optics`.
"""

from lfgraph import hookimpl


@hookimpl
def lfgraph_register_readers(register):
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytro

    register(SyntheticLytro)
