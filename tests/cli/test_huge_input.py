"""A huge input is refused at once by its size, before any content is read or hashed for the cache
key (issue: a 100 GiB catalog entry made ``lfgraph run`` hash for minutes with no output).

The files are sparse (``truncate``): 100 GiB long, a few bytes on disk; hashing one would read
100 GiB of zeros, so a test that passes did not hash it.
"""

from lfgraph.cli import main
from lfgraph.plugins.stage import Reader
from lfgraph_plugins.lytro.bounds import MAX_CONTAINER_BYTES

HUGE = 100 * 1024**3
LFP_MAGIC = b"\x89LFP\r\n\x1a\n"


def _sparse(path, head: bytes = b""):
    with open(path, "wb") as f:
        f.write(head)
        f.truncate(HUGE)
    return path


def test_decode_refuses_a_100_gib_container_naming_it_and_the_bound(tmp_path, capsys):
    lfr = _sparse(tmp_path / "IMG_0001.LFR", LFP_MAGIC + b"\0\0\0\1")  # a container by its magic
    out = tmp_path / "out"
    assert main(["decode", str(lfr), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert (f"{lfr}: 100 GiB, larger than the {MAX_CONTAINER_BYTES / 1024**3:g} GiB reader 'lytro-lfr' accepts "
            "(checked before reading or hashing it)") in err, err
    assert "nothing was run." in err and not out.exists()


def test_run_fails_the_capture_at_once_naming_the_file_and_the_readers_bound(tmp_path, capsys):
    dng = _sparse(tmp_path / "huge.dng")
    (tmp_path / "catalog.yaml").write_text("captures:\n  huge:\n    driver: rawpy\n    args: {path: huge.dng}\n")
    (tmp_path / "pipeline.yaml").write_text("catalog: catalog.yaml\nworkdir: work\nstages:\n"
                                            "  grid:\n    plugin: lenslet-grid\n    inputs: {raw: source}\n")
    message = (f"{dng}: 100 GiB, larger than the {Reader.max_file_bytes / 1024**3:g} GiB reader 'rawpy' accepts "
               "(checked before reading or hashing it)")
    assert main(["validate", str(tmp_path / "pipeline.yaml")]) == 0
    assert f"warning: huge/source will fail: InputError: {message}" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "pipeline.yaml"), "--no-progress"]) == 1
    assert f"FAILED huge/source: InputError: {message}" in capsys.readouterr().out


def test_hashing_a_large_input_says_so_on_stderr(tmp_path, monkeypatch, capsys):
    from lfgraph.core import fingerprint

    monkeypatch.setattr(fingerprint, "ANNOUNCE_BYTES", 2 << 20)
    monkeypatch.setattr(fingerprint, "ANNOUNCE_EVERY", 0.0)  # a progress line per MiB read
    big = tmp_path / "big.dng"
    big.write_bytes(bytes(3 << 20))
    small = tmp_path / "small.dng"
    small.write_bytes(bytes(1 << 20))
    import hashlib

    assert fingerprint.file_sha256(big) == hashlib.sha256(big.read_bytes()).hexdigest()
    fingerprint.file_sha256(small)
    err = capsys.readouterr().err
    assert f"lfgraph: hashing {big} (3 MiB) for the cache key" in err
    assert f"lfgraph: hashing {big}: 100 %" in err and str(small) not in err
