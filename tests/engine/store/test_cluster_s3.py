"""A cluster whose machines share no disk: a real ``dask scheduler`` and two ``dask worker`` processes,
each in its own empty working directory and ``TMPDIR``, with the inputs and the workdir only on S3
(moto's server on 127.0.0.1 and a free port, the standard AWS_* environment).

Truths from outside the code under test: the same pipeline run locally (threads, a local workdir,
its stores read with plain ``xarray.open_zarr``), the objects the S3 server lists (boto3), the
worker processes' own pids. Every wait is on a ``distributed.Event`` or a process exit; the
deadlines only bound a hang, they never decide an outcome.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import distributed  # noqa: F401 - a required dependency: imported plainly, never skipped
import s3fs  # noqa: F401  (s3fs and moto[server] are in the test extra: never skipped)

from lfgraph.cli import main
from lfgraph.store.integrity import MARKER

DEADLINE = 900.0  # seconds: bounds a hang only (a loaded 2-core machine is slow)
ROOT = Path(__file__).resolve().parents[3]

#: A test plugin: ``cluster-hold`` passes its input on, and on a dask worker may announce itself
#: (an Event and its pid in a Variable) and wait for a release Event; ``cluster-gather`` is a group
#: stage stacking its members' focal stacks.
HOLD_PLUGIN = textwrap.dedent('''
    import os

    import numpy as np
    import xarray as xr

    from lfgraph import Params, Stage, hookimpl


    class HoldParams(Params):
        started: str = ""   # set this distributed Event (and Variable with the pid) on starting
        release: str = ""   # then wait for this Event


    class Hold(Stage):
        id = "cluster-hold"
        version = "1"
        Params = HoldParams
        inputs = ("lf",)
        metadata_keys = ()

        def run(self, inputs, params, ctx):
            if params.started:
                from distributed import Event, Variable, get_worker

                try:
                    get_worker()
                except ValueError:  # not on a dask worker (the local reference run): nothing to announce
                    return inputs["lf"].copy()
                Variable(params.started).set(os.getpid())
                Event(params.started).set()
                if not Event(params.release).wait(timeout=900):
                    raise TimeoutError(f"{params.release} never set")
            return inputs["lf"].copy()


    class Gather(Stage):
        id = "cluster-gather"
        version = "1"
        inputs = ("stack",)
        metadata_keys = ()
        group_stage = True
        min_members = 2

        def run(self, inputs, params, ctx):
            members = list(ctx.members)
            stacks = [inputs["stack"][m]["focal_stack"].values for m in members]
            return xr.Dataset({"stacks": (("member", "alpha", "y", "x", "channel"), np.stack(stacks)),
                               "total": ("member", np.array([float(s.sum()) for s in stacks]))},
                              coords={"member": members})


    @hookimpl
    def lfgraph_register_stages(register):
        register(Hold)
        register(Gather)
''')

#: The plugins these pipelines do not use, skipped by every process (faster start-up).
DISABLED = ",".join(["synthetic_scene", "views", "alpha_search", "quality", "export", "lytro", "lenslet", "decode",
                     "decode_check", "synthetic_camera", "aberration", "baselines", "report", "recipes",
                     "calibration", "depth", "viewer", "panorama"])
DISABLE_ENV = "LFGRAPH_DISABLE_PLUGINS"

H, W, N = 12, 16, 3
CAPTURES = ("cap-a", "cap-b", "cap-c")
MULTI_NODES = ("source", "hold", "stack")
MULTI_CATALOG = "sources:\n" + "".join(
    f"  {c}: {{driver: view-folder, args: {{path: 's3://BUCKET/in/{c}', pattern: 'v_{{row}}_{{col}}.png'}}}}\n"
    for c in CAPTURES)


def multi_pipeline(per_source: str = "") -> str:
    return textwrap.dedent(f"""\
        catalog: multi-catalog.yaml
        workdir: work
        groups:
          all: {{sources: [{', '.join(CAPTURES)}]}}
        stages:
          hold:
            plugin: cluster-hold
            inputs: {{lf: source}}
            {per_source}
          stack: {{plugin: focal-stack, inputs: {{lf: hold}}, params: {{alpha: {{start: -1, stop: 1, step: 0.5}}}}}}
          gather: {{plugin: cluster-gather, group: all, inputs: {{stack: stack}}}}
        """)


def _wait_for(predicate, what: str):
    deadline = time.monotonic() + DEADLINE
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


class S3Server:
    """moto's standalone server on one loopback port that a test may stop and start again (its
    objects live in this process: a restart keeps them, like a real endpoint coming back)."""

    def __init__(self):
        self.port = _free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.server = None

    def start(self):
        import moto.server as moto_server

        self.server = moto_server.ThreadedMotoServer(ip_address="127.0.0.1", port=self.port, verbose=False)
        self.server.start()

    def stop(self):
        self.server.stop()


class Cluster:
    """A ``dask scheduler`` and ``dask worker`` processes, each worker in its own empty folder and TMPDIR."""

    def __init__(self, root, env):
        self.root, self.env, self.workers, self.count = root, env, [], 0
        sched_file = root / "scheduler.json"
        self.scheduler = subprocess.Popen(
            [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
             "--scheduler-file", str(sched_file)], cwd=self._folder("scheduler"), env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _wait_for(lambda: sched_file.is_file() and sched_file.stat().st_size > 0, "the scheduler file")
        self.address = json.loads(sched_file.read_text())["address"]
        self.sched_file = sched_file

    def _folder(self, name):
        folder = self.root / name
        (folder / "tmp").mkdir(parents=True)
        return folder

    def add_worker(self):
        folder = self._folder(f"worker-{self.count}")
        env = {**self.env, "TMPDIR": str(folder / "tmp")}
        proc = subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", "--scheduler-file", str(self.sched_file), "--nthreads", "1",
             "--no-nanny", "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{self.count}",
             "--local-directory", str(folder / "tmp")], cwd=folder, env=env,
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.count += 1
        self.workers.append(proc)
        return proc

    def live(self):
        return [w for w in self.workers if w.poll() is None]

    def wait_for_workers(self, n: int):
        with distributed.Client(self.address, timeout=DEADLINE, set_as_default=False) as client:
            client.wait_for_workers(n, timeout=DEADLINE)

    def close(self):
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


@pytest.fixture(autouse=True)
def _dask_scheduler_setting_is_left_as_found():
    """Every test here leaves dask's global scheduler setting as it found it (a leaked
    'dask.distributed' fails every later test that computes with dask)."""
    import dask

    before = dask.config.get("scheduler", None)
    yield
    assert dask.config.get("scheduler", None) == before


@pytest.fixture(scope="module")
def s3_server():
    server = S3Server()
    server.start()
    yield server
    server.stop()


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The test plugin as an installed distribution (found through its entry point, by every process)."""
    root = tmp_path_factory.mktemp("site")
    (root / "clusterplug.py").write_text(HOLD_PLUGIN)
    (root / "clusterplug-0.1.dist-info").mkdir()
    (root / "clusterplug-0.1.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: clusterplug\nVersion: 0.1\n")
    (root / "clusterplug-0.1.dist-info" / "entry_points.txt").write_text("[lfgraph]\ncluster = clusterplug\n")
    return root


@pytest.fixture(scope="module")
def cluster(s3_server, site, tmp_path_factory):
    """Scheduler + two workers sharing no folder with each other or the client (module-wide)."""
    aws = {"AWS_ENDPOINT_URL": s3_server.url, "AWS_ACCESS_KEY_ID": "testing", "AWS_SECRET_ACCESS_KEY": "testing",
           "AWS_DEFAULT_REGION": "us-east-1", "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "3",
           # a stopped endpoint fails after 2 attempts, and the rerun takes over its dead leases after
           # 5 s instead of the default 60 s (the lease rules themselves are tested in test_s3_leases.py)
           "LFGRAPH_S3_MAX_ATTEMPTS": "2", "LFGRAPH_LEASE_SECONDS": "5"}
    env = {**os.environ, **aws, "PYTHONPATH": os.pathsep.join([str(site), *sys.path]), DISABLE_ENV: DISABLED}
    cl = Cluster(tmp_path_factory.mktemp("cluster"), env)
    try:
        cl.add_worker()
        cl.add_worker()
        cl.wait_for_workers(2)
        cl.aws = aws
        yield cl
    finally:
        cl.close()


@pytest.fixture
def project(cluster, site, tmp_path, monkeypatch):
    """The client's folder (pipelines and catalogs only), a fresh bucket holding the inputs, the
    AWS_* environment of the cluster."""
    import boto3
    import cv2

    from lfgraph.plugins.loading import default_plugins

    for name, value in {**cluster.aws, DISABLE_ENV: DISABLED}.items():
        monkeypatch.setenv(name, value)
    monkeypatch.syspath_prepend(str(site))
    default_plugins.cache_clear()
    client = boto3.client("s3")
    bucket = f"lfgraph-{np.random.default_rng().integers(1 << 40):x}"
    client.create_bucket(Bucket=bucket)
    rng = np.random.default_rng(7)
    for capture in CAPTURES:
        for r in range(1, N + 1):
            for c in range(1, N + 1):
                png = cv2.imencode(".png", rng.integers(0, 255, (H, W, 3), dtype=np.uint8))[1].tobytes()
                client.put_object(Bucket=bucket, Key=f"in/{capture}/v_{r}_{c}.png", Body=png)
    (tmp_path / "multi-catalog.yaml").write_text(MULTI_CATALOG.replace("BUCKET", bucket))
    monkeypatch.chdir(tmp_path)
    yield tmp_path, client, bucket
    default_plugins.cache_clear()


def run(pipeline: str, workdir: str, *extra: str, scheduler: str | None = None) -> tuple[int, dict | None]:
    """``lfgraph run`` in this process; the exit code and the JSON summary."""
    import io
    from contextlib import redirect_stdout

    out = io.StringIO()
    with redirect_stdout(out):
        code = main(["run", pipeline, "--no-progress", "--json", "--workdir", workdir,
                     *(["--scheduler", scheduler] if scheduler else []), *extra])
    text = out.getvalue()
    try:
        return code, json.loads(text)
    except json.JSONDecodeError:
        return code, {"text": text}


def assert_same_arrays(local_root, bucket: str, prefix: str, stores) -> None:
    from zarr.storage import FsspecStore

    for capture, node in stores:
        # chunks=None: plain lazy arrays, read here without any dask scheduler (a run's Client may be gone)
        local = xr.open_zarr(local_root / capture / f"{node}.zarr", chunks=None)
        remote = xr.open_zarr(FsspecStore.from_url(f"s3://{bucket}/{prefix}/{capture}/{node}.zarr", read_only=True),
                              chunks=None)
        assert set(remote.variables) == set(local.variables), (capture, node)
        for var in local.variables:
            np.testing.assert_array_equal(remote[var].values, local[var].values, err_msg=f"{capture}/{node}/{var}")


MULTI_STORES = [(c, n) for c in CAPTURES for n in MULTI_NODES] + [("_groups/all", "gather")]


def test_a_multi_capture_pipeline_with_a_group_stage_on_the_cluster_equals_the_local_run(project, cluster):
    tmp_path, client, bucket = project
    (tmp_path / "multi.yaml").write_text(multi_pipeline())
    code, local = run("multi.yaml", str(tmp_path / "local"), scheduler="threads")
    assert code == 0 and local["counts"]["computed"] == 10, local
    code, summary = run("multi.yaml", f"s3://{bucket}/multi", scheduler=cluster.address)
    assert code == 0 and summary["counts"]["computed"] == 10, summary
    keys = {o["Key"] for o in client.list_objects_v2(Bucket=bucket, Prefix="multi/")["Contents"]}
    assert {f"multi/{c}/{n}.zarr/{MARKER}" for c, n in MULTI_STORES} <= keys
    assert_same_arrays(tmp_path / "local", bucket, "multi", MULTI_STORES)
    gathered = xr.open_zarr(tmp_path / "local" / "_groups" / "all" / "gather.zarr", chunks=None)
    assert list(gathered["member"].values) == list(CAPTURES)  # every member, in the group's order
    assert not [p for p in tmp_path.iterdir() if p.name not in ("local", "multi.yaml", "multi-catalog.yaml")]
    for w in cluster.live():  # the workers' folders hold no store, side file or input
        folder = cluster.root / f"worker-{cluster.workers.index(w)}"
        assert not [p for p in folder.rglob("*.zarr")] and not [p for p in folder.rglob("*.png")]
    code, again = run("multi.yaml", f"s3://{bucket}/multi", scheduler=cluster.address)
    assert code == 0 and again["counts"]["computed"] == 0 and again["counts"]["reused"] == 10, again


def _control(cluster, started: str, act) -> threading.Thread:
    """Wait (in a thread) for the held stage to announce itself on the cluster, then ``act(pid)``."""
    errors = []

    def body():
        try:
            # set_as_default=False: a Client made in this thread while the run's own Client is open
            # would otherwise restore dask's global scheduler setting out of order when they close,
            # leaving 'dask.distributed' as the scheduler of every later test in the session
            with distributed.Client(cluster.address, timeout=DEADLINE, set_as_default=False) as client:
                if not distributed.Event(started, client=client).wait(timeout=DEADLINE):
                    raise AssertionError(f"{started} never set")
                act(int(distributed.Variable(started, client=client).get(timeout=DEADLINE)), client)
        except BaseException as exc:  # noqa: BLE001 - re-raised in the test
            errors.append(exc)

    thread = threading.Thread(target=body, daemon=True)
    thread.errors = errors
    thread.start()
    return thread


def test_a_worker_sigkilled_mid_stage_is_retried_and_the_stores_are_identical(project, cluster):
    tmp_path, client, bucket = project
    hold = "per_source: {cap-b: {started: kill-started, release: kill-release}}"
    (tmp_path / "kill.yaml").write_text(multi_pipeline(hold))
    assert run("kill.yaml", str(tmp_path / "local"), scheduler="threads")[0] == 0
    pids = {w.pid for w in cluster.live()}
    killed = []

    def kill(pid, dask_client):
        assert pid in pids, "the stage runs in a worker process"
        os.kill(pid, signal.SIGKILL)  # in the middle of the stage
        killed.append(pid)
        distributed.Event("kill-release", client=dask_client).set()

    thread = _control(cluster, "kill-started", kill)
    code, summary = run("kill.yaml", f"s3://{bucket}/kill", scheduler=cluster.address)
    thread.join(DEADLINE)
    assert not thread.errors, thread.errors
    cluster.add_worker()  # back to two for the next test
    assert killed and code == 0, summary
    assert summary["counts"]["failed"] == 0 and summary["counts"]["computed"] + summary["counts"]["reused"] == 10
    assert_same_arrays(tmp_path / "local", bucket, "kill", MULTI_STORES)
    cluster.wait_for_workers(2)


def test_the_s3_server_stopped_mid_run_fails_naming_the_url_and_a_rerun_completes(project, cluster, s3_server):
    tmp_path, client, bucket = project
    hold = "per_source: {cap-c: {started: stop-started, release: stop-release}}"
    (tmp_path / "stop.yaml").write_text(multi_pipeline(hold))
    assert run("stop.yaml", str(tmp_path / "local"), scheduler="threads")[0] == 0

    def stop_server(pid, dask_client):
        s3_server.stop()
        distributed.Event("stop-release", client=dask_client).set()

    thread = _control(cluster, "stop-started", stop_server)
    try:
        code, summary = run("stop.yaml", f"s3://{bucket}/stop", scheduler=cluster.address)
        thread.join(DEADLINE)
    finally:
        s3_server.start()  # the endpoint comes back (same port, same objects)
    assert not thread.errors, thread.errors
    assert code != 0, summary
    text = json.dumps(summary)
    assert f"s3://{bucket}/stop/cap-c/hold.zarr" in text, text
    keys = {o["Key"] for o in client.list_objects_v2(Bucket=bucket, Prefix="stop/").get("Contents", [])}
    assert f"stop/cap-c/hold.zarr/{MARKER}" not in keys or json.loads(client.get_object(
        Bucket=bucket, Key=f"stop/cap-c/hold.zarr/{MARKER}")["Body"].read()).get("state") != "complete"
    assert f"stop/_groups/all/gather.zarr/{MARKER}" not in keys
    code, again = run("stop.yaml", f"s3://{bucket}/stop", scheduler=cluster.address)
    assert code == 0 and again["counts"]["failed"] == 0, again
    assert_same_arrays(tmp_path / "local", bucket, "stop", MULTI_STORES)


DEMO_NODES = ("source", "grid", "decode", "views", "stack", "search", "png", "plot", "biqa", "report")


def test_the_demo_pipeline_on_the_cluster_reads_its_capture_from_s3_and_equals_the_local_run(
        project, cluster, monkeypatch):
    """pipelines/demo.yaml's stages on a reduced-size synthetic Illum capture whose LFR and white
    image are objects in the bucket (written by the synthetic camera, uploaded: nothing on a disk
    the workers share)."""
    from lfgraph.plugins.loading import default_plugins
    from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytroParams, resolve_camera

    tmp_path, client, bucket = project
    monkeypatch.delenv(DISABLE_ENV)  # the demo uses most plugins
    default_plugins.cache_clear()
    params = SyntheticLytroParams(size=(30, 40))
    files = write_synthetic_capture(tmp_path / "camera", resolve_camera(params), params.scene, ideal_lf=False)
    for path in (files["lfr"], *sorted(files["white_images"].iterdir())):
        key = f"in/demo/{path.relative_to(tmp_path / 'camera').as_posix()}"
        client.put_object(Bucket=bucket, Key=key, Body=path.read_bytes())
    lfr, whites = files["lfr"].relative_to(tmp_path / "camera"), files["white_images"].relative_to(tmp_path / "camera")
    rois = {name: o["roi"] for name, o in json.loads(files["ground_truth"].read_text())["objects"].items()}
    (tmp_path / "demo-catalog.yaml").write_text(
        f"sources:\n  illum: {{driver: lytro-lfr, args: {{path: 's3://{bucket}/in/demo/{lfr.as_posix()}', "
        f"white_images: 's3://{bucket}/in/demo/{whites.as_posix()}'}}, metadata: {{rois: {json.dumps(rois)}}}}}\n")
    import shutil

    shutil.rmtree(tmp_path / "camera")  # the inputs are only in the bucket now
    demo = (ROOT / "pipelines" / "demo.yaml").read_text()
    demo = demo.replace("catalog: ../data-catalog.yaml", "catalog: demo-catalog.yaml")
    demo = demo.replace("[synthetic-illum]", "[illum]").replace("workdir: ../work/demo", "workdir: work")
    (tmp_path / "demo.yaml").write_text(demo)
    code, local = run("demo.yaml", str(tmp_path / "local"), scheduler="threads")
    assert code == 0 and local["counts"]["computed"] == len(DEMO_NODES), local
    code, summary = run("demo.yaml", f"s3://{bucket}/demo", scheduler=cluster.address)
    assert code == 0 and summary["counts"]["computed"] == len(DEMO_NODES), summary
    assert_same_arrays(tmp_path / "local", bucket, "demo", [("illum", n) for n in DEMO_NODES])
    code, again = run("demo.yaml", f"s3://{bucket}/demo", scheduler=cluster.address)
    assert code == 0 and again["counts"]["computed"] == 0 and again["counts"]["reused"] == len(DEMO_NODES), again
