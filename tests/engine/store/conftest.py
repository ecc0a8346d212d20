"""Shared fixtures of the store tests: a real S3 API server (moto's standalone server on loopback)
and a project whose stage waits at a gate the test opens (two real runs on one workdir)."""

from __future__ import annotations

import socket
import textwrap

import numpy as np
import pytest


@pytest.fixture(scope="module")
def s3_endpoint():
    """moto's standalone S3 server on 127.0.0.1 and a free port (no internet, no real keys)."""
    import moto.server as moto_server  # moto[server] is in the test extra

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = moto_server.ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    yield f"http://127.0.0.1:{port}"
    server.stop()


@pytest.fixture
def s3(s3_endpoint, monkeypatch):
    """The standard AWS_* environment pointing at the server, and a fresh bucket: ``(client, name)``."""
    import boto3
    import s3fs

    s3fs.S3FileSystem.clear_instance_cache()  # an instance of another module's server (another port)
    for name, value in {"AWS_ENDPOINT_URL": s3_endpoint, "AWS_ACCESS_KEY_ID": "testing",
                        "AWS_SECRET_ACCESS_KEY": "testing", "AWS_DEFAULT_REGION": "us-east-1"}.items():
        monkeypatch.setenv(name, value)
    client = boto3.client("s3")
    bucket = f"lfgraph-{np.random.default_rng().integers(1 << 40):x}"
    client.create_bucket(Bucket=bucket)
    return client, bucket


GATE_PLUGIN = textwrap.dedent('''
    import os
    import time
    from pathlib import Path

    import numpy as np

    from lfgraph import Params, Stage, hookimpl


    class GateParams(Params):
        started: str
        release: str
        log: str


    class Gate(Stage):
        id = "toy-gate"
        version = "1"
        description = "log a run, say it started, wait to be released, double the light field"
        Params = GateParams
        inputs = ("lf",)

        def run(self, inputs, params, ctx):
            with open(params.log, "a") as f:
                f.write(f"{ctx.capture} {os.getpid()}\\n")
            Path(params.started).touch()
            deadline = time.monotonic() + 90  # bounds a hang only
            while not os.path.exists(params.release):
                if time.monotonic() > deadline:
                    raise TimeoutError("the test never released the gate")
                time.sleep(0.01)
            ds = inputs["lf"].copy()
            ds["lf"] = ds["lf"] * np.float32(2.0)
            return ds


    @hookimpl
    def lfgraph_register_stages(register):
        register(Gate)
''')


@pytest.fixture
def gate_project(toy_project, install_plugin, toy_only):
    install_plugin("gateplug", {"gate": "gateplug"}, {"gateplug": GATE_PLUGIN})
    events = toy_project / "events"
    events.mkdir()
    (toy_project / "pipeline.yaml").write_text(f"""\
catalog: catalog.yaml
sources: [cap-a]
workdir: work
stages:
  gate:
    plugin: toy-gate
    inputs: {{lf: source}}
    params: {{started: '{events / "started"}', release: '{events / "release"}', log: '{events / "log"}'}}
  mean:
    plugin: toy-mean
    inputs: {{lf: gate}}
""")
    return toy_project
