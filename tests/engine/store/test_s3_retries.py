"""Network errors and throttling on S3: retried with backoff (botocore's standard mode), then one
clear error naming the URL; nothing marked complete; after the endpoint is back a rerun completes.

The server is moto's S3 app behind a fault-injecting WSGI layer in the same werkzeug server
(what a load balancer in front of a busy or dead backend does): ``503 SlowDown`` to some PUTs,
connections reset (the socket shut) for some requests, or — from the Nth chunk PUT on — ``503
ServiceUnavailable`` to every request. Truths from outside the code under test: the fault
layer's own counts and the objects the S3 server holds (boto3, once the faults are off).
"""

from __future__ import annotations

import json
import socket
import threading

import pytest

from lfgraph.cli import main
from lfgraph.store.integrity import MARKER
from lfgraph.store.objectfs import RemoteLocation
from lfgraph.store.remote import check_remote_store

import s3fs  # noqa: F401  (in the test extra: never skipped)

SLOW_DOWN = (b'<?xml version="1.0" encoding="UTF-8"?><Error><Code>SlowDown</Code>'
             b'<Message>Please reduce your request rate.</Message><RequestId>fault</RequestId></Error>')
UNAVAILABLE = (b'<?xml version="1.0" encoding="UTF-8"?><Error><Code>ServiceUnavailable</Code>'
               b'<Message>The server is down.</Message><RequestId>fault</RequestId></Error>')


class Faults:
    """A WSGI layer over moto's app that injects the faults asked for and counts them."""

    def __init__(self, app):
        self.app, self.lock = app, threading.Lock()
        self.throttle = self.reset = 0  # how many more PUTs get 503 SlowDown / requests a reset
        self.down_after: int | None = None  # chunk PUTs let through before every request gets 503
        self.throttled = self.resets = self.refused = self.chunk_puts = 0

    def __call__(self, environ, start_response):
        put = environ["REQUEST_METHOD"] == "PUT"
        with self.lock:
            chunk = put and "/c/" in environ.get("PATH_INFO", "")
            self.chunk_puts += chunk
            if self.down_after is not None and self.chunk_puts > self.down_after:
                self.refused += 1
                return self._error(start_response, "503 Service Unavailable", UNAVAILABLE)
            if put and self.throttle > 0:
                self.throttle, self.throttled = self.throttle - 1, self.throttled + 1
                return self._error(start_response, "503 Slow Down", SLOW_DOWN)
            if self.reset > 0:
                self.reset, self.resets = self.reset - 1, self.resets + 1
                environ["werkzeug.socket"].shutdown(socket.SHUT_RDWR)  # the connection reset
                return self._error(start_response, "500 Internal Server Error", b"")
        return self.app(environ, start_response)

    @staticmethod
    def _error(start_response, status, body):
        environ_body = body or b""
        start_response(status, [("Content-Type", "application/xml"), ("Content-Length", str(len(environ_body))),
                                ("Connection", "close")])
        return [environ_body]


@pytest.fixture(scope="module")
def faulty_server():
    from moto.moto_server.werkzeug_app import DomainDispatcherApplication, create_backend_app
    from werkzeug.serving import make_server

    faults = Faults(DomainDispatcherApplication(create_backend_app))
    server = make_server("127.0.0.1", 0, faults, threaded=True)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.port}", faults
    server.shutdown()


@pytest.fixture
def faulty(faulty_server, point_aws_at):
    """The AWS_* environment on the faulty server, a fresh bucket, no faults: ``(client, bucket, faults)``."""
    endpoint, faults = faulty_server
    faults.throttle = faults.reset = 0
    faults.down_after = None
    faults.throttled = faults.resets = faults.refused = faults.chunk_puts = 0
    return (*point_aws_at(endpoint), faults)


def run(toy_project, workdir, *extra) -> int:
    return main(["run", str(toy_project / "pipeline.yaml"), "--workdir", workdir, "--no-progress",
                 "--sources", "cap-a", *extra])  # one capture: 3 nodes


def markers(client, bucket) -> dict[str, dict]:
    """Every store marker the server holds: ``{store prefix: marker}``."""
    pages = client.get_paginator("list_objects_v2").paginate(Bucket=bucket)
    keys = [o["Key"] for page in pages for o in page.get("Contents", []) if o["Key"].endswith(".zarr/" + MARKER)]
    return {k[: -len(MARKER) - 1]: json.loads(client.get_object(Bucket=bucket, Key=k)["Body"].read()) for k in keys}


def test_throttling_and_connection_resets_are_retried_and_the_run_completes(toy_project, faulty, monkeypatch,
                                                                             capsys):
    client, bucket, faults = faulty
    monkeypatch.chdir(toy_project)
    faults.throttle, faults.reset = 3, 2
    assert run(toy_project, f"s3://{bucket}/demo", "--json") == 0, capsys.readouterr().err
    assert faults.throttled == 3 and faults.resets == 2  # the faults did happen
    assert json.loads(capsys.readouterr().out)["counts"]["computed"] == 3
    found = markers(client, bucket)
    assert len(found) == 3 and all(m["state"] == "complete" for m in found.values())
    for prefix in found:
        check_remote_store(RemoteLocation(f"s3://{bucket}/{prefix}"), chunks=True)


def test_an_endpoint_down_mid_write_fails_naming_the_url_and_a_rerun_completes(toy_project, faulty, monkeypatch,
                                                                               capsys):
    client, bucket, faults = faulty
    monkeypatch.chdir(toy_project)
    monkeypatch.setenv("LFGRAPH_S3_MAX_ATTEMPTS", "2")  # the backoff is botocore's: keep the test short
    monkeypatch.setenv("LFGRAPH_LEASE_SECONDS", "1")  # the dead run's leases are stale after 1 s
    url = f"s3://{bucket}/demo"
    faults.down_after = 1  # the first chunk PUT goes through, then the endpoint is down
    assert run(toy_project, url) != 0
    out = capsys.readouterr()
    text = out.out + out.err
    assert f"{url}/cap-" in text and "object storage failed after retries" in text, text
    assert faults.refused > 0
    faults.down_after = None  # the endpoint is back
    before = markers(client, bucket)
    assert not all(m.get("state") == "complete" for m in before.values()) or len(before) < 3
    for prefix, marker in before.items():  # whatever says complete is complete
        if marker.get("state") == "complete":
            check_remote_store(RemoteLocation(f"s3://{bucket}/{prefix}"), chunks=True)
    assert run(toy_project, url, "--json") == 0
    out = capsys.readouterr()
    assert f"taking over the stale lease of {url}/cap-a/" in out.err  # the failed run's lease, not renewed
    again = json.loads(out.out)["counts"]
    assert again["failed"] == 0 and again["computed"] + again["reused"] == 3
    after = markers(client, bucket)
    assert len(after) == 3
    for prefix in after:
        check_remote_store(RemoteLocation(f"s3://{bucket}/{prefix}"), chunks=True)
