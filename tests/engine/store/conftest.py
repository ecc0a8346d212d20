"""A real S3 API server for the object-storage tests: moto's standalone server on loopback."""

from __future__ import annotations

import socket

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

    for name, value in {"AWS_ENDPOINT_URL": s3_endpoint, "AWS_ACCESS_KEY_ID": "testing",
                        "AWS_SECRET_ACCESS_KEY": "testing", "AWS_DEFAULT_REGION": "us-east-1"}.items():
        monkeypatch.setenv(name, value)
    client = boto3.client("s3")
    bucket = f"lfgraph-{np.random.default_rng().integers(1 << 40):x}"
    client.create_bucket(Bucket=bucket)
    return client, bucket
