"""A Lytro calibration archive (``caldata-<serial>.tar``) as a white-image database, read in place.

Layout (the camera's own archive, as PlenoptiCam and LFToolbox read it): a plain tar whose
members include white images ``DIR/MOD_NNNN.RAW`` with their JSON ``DIR/MOD_NNNN.TXT`` (``DIR`` is
``unitdata`` or the camera serial), beside ``cal_file_manifest.json`` and geometry files that are
not used here. Every ``*.RAW`` member with a ``*.TXT`` (or ``.txt`` / ``.json``) member of the same
stem is an entry; :mod:`.white_db` parses its sidecar exactly as a folder's. Nothing is
extracted to disk: the sidecars are read from the archive while scanning and the chosen image's
bytes when it is loaded.
"""

from __future__ import annotations

import tarfile
from pathlib import Path, PurePosixPath

from lfgraph.core.objectpath import ObjectPath, as_path

SIDECAR_SUFFIXES = (".TXT", ".txt", ".json", ".JSON")
#: Largest sidecar read while scanning (real ones are a few kB).
MAX_SIDECAR_BYTES = 4 * 1024 * 1024


def _open(archive: Path) -> tarfile.TarFile:
    try:
        if isinstance(archive, ObjectPath):  # read in place through ranged reads, never downloaded whole
            return tarfile.open(fileobj=archive.open("rb"), mode="r:*")
        return tarfile.open(archive, mode="r:*")
    except (tarfile.TarError, EOFError) as exc:
        first = str(exc).splitlines()[0].rstrip(":") if str(exc) else type(exc).__name__
        raise ValueError(f"{archive}: not a readable tar archive — corrupt, truncated or another kind of file "
                         f"(expected the camera's caldata-*.tar; tarfile: {first})") from None
    except OSError as exc:
        raise ValueError(f"{archive}: cannot read the calibration archive: {exc.strerror or exc}") from None


def unsafe_member(name: str) -> str:
    """Why a member name cannot be taken as a path inside the archive (``""``: it can).

    The camera's archives hold relative names (``unitdata/MOD_0000.RAW``). An absolute name or a
    ``..`` component would point outside the archive: such an archive is refused up front, naming
    the member, rather than later failing on a path that leaves it.
    """
    pure = PurePosixPath(name)
    if pure.is_absolute() or name.startswith(("/", "\\")) or (len(name) > 1 and name[0].isalpha() and name[1] == ":"):
        return "an absolute name"
    if ".." in pure.parts or ".." in name.replace("\\", "/").split("/"):
        return "a '..' component"
    return ""


def _check_names(archive: Path, names) -> None:
    for name in names:
        why = unsafe_member(name)
        if why:
            raise ValueError(f"{archive}: member {name!r} has {why}; a camera's caldata-*.tar holds relative names "
                             f"such as unitdata/MOD_0000.RAW — this archive is not one (refused before any member is read)")


def _json_text(data: bytes) -> str:
    """Sidecar text; Lytro's ``.TXT`` files may carry bytes after the closing brace."""
    text = data.decode("utf-8", errors="replace").strip("\x00 \r\n\t")
    end = text.rfind("}")
    return text[: end + 1] if end >= 0 else text


def scan_caldata(archive: str | Path) -> list[tuple[Path, Path, str]]:
    """Return the white images of a calibration archive (sorted by member name): per image,
    ``(archive / image member, archive / sidecar member, the sidecar's JSON text)``.

    Raises
    ------
    ValueError
        When the file is not a readable tar (corrupt or truncated: the message names it), a
        member name is absolute or holds ``..`` (named), or a sidecar is too large.
    """
    archive = as_path(archive)
    with _open(archive) as tar:
        try:
            every = tar.getmembers()
        except (tarfile.TarError, EOFError, OSError) as exc:
            raise ValueError(f"{archive}: corrupt or truncated tar archive: {exc}") from None
        _check_names(archive, [m.name for m in every])
        members = {m.name: m for m in every if m.isfile()}
        entries = []
        for name in sorted(members):
            pure = PurePosixPath(name)
            if pure.suffix.lower() != ".raw":
                continue
            side = next((str(pure.with_suffix(s)) for s in SIDECAR_SUFFIXES if str(pure.with_suffix(s)) in members), None)
            if side is None:
                continue
            if members[side].size > MAX_SIDECAR_BYTES:
                raise ValueError(f"{archive}: member {side} is {members[side].size} bytes, too large for a white-image sidecar")
            text = _json_text(_read(tar, members[side], archive))
            entries.append((archive / name, archive / side, text))
    return entries


def _read(tar: tarfile.TarFile, member: tarfile.TarInfo, archive: Path) -> bytes:
    try:
        f = tar.extractfile(member)
        data = f.read() if f is not None else b""
    except (tarfile.TarError, EOFError, OSError) as exc:
        raise ValueError(f"{archive}: member {member.name} cannot be read (corrupt or truncated archive): {exc}") from None
    if len(data) != member.size:
        raise ValueError(f"{archive}: member {member.name} is truncated ({len(data)} of {member.size} bytes)")
    return data


def read_member(archive: str | Path, name: str) -> bytes:
    """The bytes of member ``name`` of ``archive``, read in place (no extraction)."""
    archive = as_path(archive)
    _check_names(archive, [name])
    with _open(archive) as tar:
        try:
            member = tar.getmember(name)
        except KeyError:
            raise ValueError(f"{archive}: no member {name!r}") from None
        except (tarfile.TarError, EOFError, OSError) as exc:
            raise ValueError(f"{archive}: corrupt or truncated tar archive: {exc}") from None
        return _read(tar, member, archive)
