"""Toy plugins for testing plugin discovery and runs: installed as real distributions.

:func:`install_distribution` writes a minimal installed distribution (a ``*.dist-info`` folder with
``entry_points.txt`` and the modules) into a folder, so the plugin is discovered through the
``lfgraph`` entry-point group exactly as a pip-installed one (put the folder on ``sys.path``, and
on ``PYTHONPATH`` for subprocesses). :data:`TOY_PLUGIN` is the source of ``toyplug`` (a seeded
reader ``toy-ramp`` and stages ``toy-scale``, ``toy-mean``, ``toy-note``), :data:`TOY_CATALOG` a
catalog over it, :data:`GATE_PLUGIN` the source of ``gateplug`` (``toy-gate``: a stage a test
holds until it releases it; it needs ``toyplug`` beside it). lfgraph's engine tests and ``benchmarks/audit_stores.py`` use them.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

TOY_PLUGIN = textwrap.dedent('''
    """toyplug: a third-party lfgraph plugin used by the engine tests."""
    import os

    import numpy as np
    import xarray as xr

    from lfgraph import Params, Reader, Stage, hookimpl
    from lfgraph.model import make_light_field

    EVENT_DEADLINE = 120.0  # seconds; only a hang ever reaches it


    class RampParams(Params):
        seed: int = 0
        views: int = 3
        size: list[int] = [8, 10]
        fail: bool = False
        set_event: str = ""  # set this dask.distributed Event on starting
        wait_event: str = ""  # then wait for this one (the deadline only bounds a hang)
        crash: bool = False  # kill the dask.distributed worker process running it


    class Ramp(Reader):
        id = "toy-ramp"
        version = "1"
        description = "a seeded random light field"
        Params = RampParams

        def run(self, inputs, params, ctx):
            if params.fail:
                raise ValueError(f"capture {ctx.capture}: told to fail")
            if params.set_event:
                from distributed import Event

                Event(params.set_event).set()
            if params.wait_event:
                from distributed import Event

                if not Event(params.wait_event).wait(timeout=EVENT_DEADLINE):
                    raise TimeoutError(f"capture {ctx.capture}: event {params.wait_event!r} never set")
            if params.crash:
                from distributed import get_worker

                get_worker()  # raises ValueError outside a worker: never kill the test process
                os._exit(3)
            rng = np.random.default_rng(params.seed)
            n = params.views
            return make_light_field(rng.random((n, n, *params.size, 1)), attrs={"seed": params.seed})


    class ScaleParams(Params):
        factor: float = 2.0


    class ToyStage(Stage):
        """What every toy stage shares: version 1, the light field ``lf`` as input."""

        version = "1"
        inputs = ("lf",)


    class Scale(ToyStage):
        id = "toy-scale"
        description = "multiply the light field"
        Params = ScaleParams

        def run(self, inputs, params, ctx):
            ds = inputs["lf"].copy()
            ds["lf"] = ds["lf"] * np.float32(params.factor)
            return ds


    class Mean(ToyStage):
        id = "toy-mean"
        description = "mean over views, optionally plus a second input"
        optional_inputs = ("other",)

        def run(self, inputs, params, ctx):
            out = inputs["lf"]["lf"].mean(("u", "v"))
            if "other" in inputs:
                out = out + inputs["other"]["lf"].mean(("u", "v"))
            return xr.Dataset({"image": out})

        def summarize(self, ds, ctx):
            return [f"mean {float(ds['image'].mean()):.6f}"]


    class NoteParams(Params):
        text: str = "v1"
        fail: bool = False


    class Note(ToyStage):
        id = "toy-note"
        description = "write a side file, then optionally fail"
        Params = NoteParams

        def run(self, inputs, params, ctx):
            ctx.artifact("note.txt").write_text(params.text)
            if params.fail:
                raise ValueError(f"{ctx.capture}: note told to fail after writing its file")
            return xr.Dataset({"n": ("k", np.array([len(params.text)], dtype=np.int32))})


    @hookimpl
    def lfgraph_register_readers(register):
        register(Ramp)


    @hookimpl
    def lfgraph_register_stages(register):
        register(Scale)
        register(Mean)
        register(Note)
''')


TOY_CATALOG = """\
captures:
  cap-a:
    description: first
    driver: toy-ramp
    args: {seed: 1}
  cap-b:
    driver: toy-ramp
    args: {seed: 2}
  cap-c:
    driver: toy-ramp
    args: {seed: 3}
  cap-d:
    driver: toy-ramp
    args: {seed: 4}
  cap-bad:
    driver: toy-ramp
    args: {seed: 5, fail: true}
"""

GATE_PLUGIN = textwrap.dedent('''
    """gateplug: a stage that waits to be released, for tests of concurrent runs."""
    import os
    import time
    from pathlib import Path

    import numpy as np

    from lfgraph import Params, hookimpl
    from toyplug import ToyStage  # installed beside it


    class GateParams(Params):
        started: str = ""  # file touched when the stage starts
        release: str = ""  # file the stage waits for
        log: str = ""  # file a line "capture pid" is appended to, once per run


    class Gate(ToyStage):
        id = "toy-gate"
        description = "log a run, say it started, wait to be released, double the light field"
        Params = GateParams

        def run(self, inputs, params, ctx):
            if params.log:
                with open(params.log, "a") as f:
                    f.write(f"{ctx.capture} {os.getpid()}\\n")
            if params.started:
                Path(params.started).touch()
            deadline = time.monotonic() + 90  # bounds a hang only
            while params.release and not os.path.exists(params.release):
                if time.monotonic() > deadline:
                    raise TimeoutError("the gate was never released")
                time.sleep(0.01)
            ds = inputs["lf"].copy()
            ds["lf"] = ds["lf"] * np.float32(2.0)
            return ds


    @hookimpl
    def lfgraph_register_stages(register):
        register(Gate)
''')


def install_distribution(root: Path, name: str, entry_points: dict[str, str], modules: dict[str, str]) -> None:
    """Write a minimal installed distribution (dist-info + modules) under ``root``.

    Parameters
    ----------
    root : pathlib.Path
        The folder (created if needed) to put on ``sys.path``.
    name : str
        The distribution's name (version 0.1).
    entry_points : dict
        Entry-point name → module, in the group ``lfgraph``.
    modules : dict
        Module name → its source, written as ``root/{module}.py``.
    """
    info = root / f"{name}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    eps = "\n".join(f"{k} = {v}" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[lfgraph]\n{eps}\n")
    for mod, src in modules.items():
        (root / f"{mod}.py").write_text(src)
