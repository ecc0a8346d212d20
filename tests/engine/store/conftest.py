"""Shared fixtures of the store tests: a real S3 API server (moto's standalone server on loopback)
and a project whose stage waits at a gate the test opens (two real runs on one workdir)."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from lfgraph.testing.toyplugins import GATE_PLUGIN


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
def point_aws_at(monkeypatch):
    """A function: the standard AWS_* environment pointing at an endpoint, and a fresh bucket there
    (``(client, name)``)."""
    import boto3
    import s3fs

    def point(endpoint: str):
        s3fs.S3FileSystem.clear_instance_cache()  # an instance of another module's server (another port)
        for name, value in {"AWS_ENDPOINT_URL": endpoint, "AWS_ACCESS_KEY_ID": "testing",
                            "AWS_SECRET_ACCESS_KEY": "testing", "AWS_DEFAULT_REGION": "us-east-1"}.items():
            monkeypatch.setenv(name, value)
        client = boto3.client("s3")
        bucket = f"lfgraph-{np.random.default_rng().integers(1 << 40):x}"
        client.create_bucket(Bucket=bucket)
        return client, bucket

    return point


@pytest.fixture
def s3(s3_endpoint, point_aws_at):
    """The standard AWS_* environment pointing at the server, and a fresh bucket: ``(client, name)``."""
    return point_aws_at(s3_endpoint)


@pytest.fixture
def gate_project(toy_project, install_plugin, toy_only):
    install_plugin("gateplug", {"gate": "gateplug"}, {"gateplug": GATE_PLUGIN})
    events = toy_project / "events"
    events.mkdir()
    (toy_project / "pipeline.yaml").write_text(f"""\
catalog: catalog.yaml
captures: [cap-a]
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
