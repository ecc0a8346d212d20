"""A white-image database: a folder of calibration white images and their selection.

Entries (searched recursively under the folder):

* ``NAME.RAW`` + ``NAME.TXT`` (or ``.txt`` / ``.json``): a Lytro white image — the packed raw
  frame and its JSON, shaped like the Illum's ``lenslet_whiteimage.TXT``
  (``master.picture.frameArray[0].frame``: ``privateMetadata.camera.serialNumber``,
  ``metadata.devices.lens.zoomStep`` / ``focusStep``, ``metadata.image.rawDetails`` …).
* ``NAME.png`` / ``.tif`` / ``.tiff`` + ``NAME.json``: a plain image whose sidecar is either
  Lytro-shaped as above or flat: ``{"serialNumber": "...", "zoomStep": 0, "focusStep": 0}``
  (optionally ``"black"``, ``"white"``, ``"bayer_pattern"``).

Selection (as LFToolbox does): the entries of the capture's camera serial, then the nearest
``zoomStep``, then the nearest ``focusStep`` (ties: first by file name). When no entry has the
serial the error names what was looked for and lists what the folder holds.

:func:`write_white_image` writes a Lytro-style ``.RAW`` + ``.TXT`` pair (for synthetic cameras).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from lfgraph.core.objectpath import as_path
from lfgraph.model import ATTR_RAW_BAYER, ATTR_RAW_BLACK, ATTR_RAW_WHITE, ATTR_RAW_WHITE_METADATA
from lfgraph_plugins.lytro.caldata import read_member, scan_caldata
from lfgraph_plugins.lytro.bitpack import pack_raw, unpack_raw
from lfgraph_plugins.lytro.raw import RawFormat, frame_metadata, lookup, raw_format
from lfgraph_plugins.readers.raw_images import read_plain_image

RAW_SUFFIXES = (".raw",)
IMAGE_SUFFIXES = (".png", ".tif", ".tiff")
SIDECARS = (".TXT", ".txt", ".json", ".JSON")


@dataclass(frozen=True)
class WhiteEntry:
    """One white image of the database.

    For an image inside a calibration archive (``caldata-*.tar``, :mod:`.caldata`), ``archive``
    is the tar file and ``path`` / ``sidecar`` are ``archive / member`` (read in place).
    """

    path: Path
    sidecar: Path
    serial: str
    zoom_step: float
    focus_step: float
    metadata: dict
    archive: Path | None = None

    def describe(self) -> str:
        return f"{self.path.name} (serial {self.serial}, zoom {self.zoom_step:g}, focus {self.focus_step:g})"

    def files(self) -> list[Path]:
        """The files on disk this entry reads (for cache keys): the archive, or image + sidecar."""
        return [self.archive] if self.archive is not None else [self.path, self.sidecar]

    def read_bytes(self) -> bytes:
        """The image file's bytes (from the archive when it is in one)."""
        if self.archive is not None:
            return read_member(self.archive, self.path.relative_to(self.archive).as_posix())
        return self.path.read_bytes()


def capture_keys(metadata: Mapping[str, Any], private_metadata: Mapping[str, Any] | None, *,
                 what: str = "capture") -> tuple[str, float, float]:
    """Return ``(serial, zoomStep, focusStep)`` of a capture from its metadata JSON.

    The serial is ``privateMetadata.camera.serialNumber`` (falling back to
    ``camera.serialNumber`` in the metadata); the steps are ``devices.lens.zoomStep`` /
    ``focusStep``. Raises ``ValueError`` naming the missing key path.
    """
    serial = None
    if private_metadata:
        serial = lookup(private_metadata, "camera.serialNumber", required=False)
    if serial is None:
        serial = lookup(metadata, "camera.serialNumber", required=False)
    if serial is None:
        raise ValueError(f"{what}: missing required key 'privateMetadata.camera.serialNumber' "
                         "(the camera serial the white image is chosen by)")
    zoom = lookup(metadata, "devices.lens.zoomStep", what=f"{what} metadata")
    focus = lookup(metadata, "devices.lens.focusStep", what=f"{what} metadata")
    return str(serial).strip(), float(zoom), float(focus)


def _sidecar(path: Path, suffixes) -> Path | None:
    for s in suffixes:
        cand = path.with_suffix(s)
        if cand.is_file():
            return cand
    return None


def _entry(path: Path, sidecar: Path) -> WhiteEntry:
    return entry_from_text(path, sidecar, sidecar.read_text(encoding="utf-8", errors="replace"))


def entry_from_text(path: Path, sidecar: Path, text: str, *, archive: Path | None = None) -> WhiteEntry:
    """A database entry from the sidecar's JSON text (serial, zoom and focus steps read from it)."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{sidecar}: not valid JSON ({exc})") from None
    md, private = frame_metadata(doc)
    if private is not None or "devices" in md:
        serial, zoom, focus = capture_keys(md, private, what=str(sidecar))
    else:  # flat sidecar
        serial = lookup(doc, ("serialNumber", "serial"), what=str(sidecar))
        zoom = lookup(doc, "zoomStep", what=str(sidecar))
        focus = lookup(doc, "focusStep", what=str(sidecar))
    return WhiteEntry(path, sidecar, str(serial).strip(), float(zoom), float(focus), doc, archive)


def scan_white_images(folder: str | Path) -> list[WhiteEntry]:
    """Return the database entries under ``folder`` (sorted by path).

    ``folder`` may also be a calibration archive (``caldata-<serial>.tar``), read in place by
    :func:`lfgraph_plugins.lytro.caldata.scan_caldata`.

    Raises
    ------
    FileNotFoundError
        When the folder does not exist.
    ValueError
        When a sidecar is not valid JSON or lacks the serial / zoom / focus keys, or the
        archive is not a readable tar file.
    """
    folder = as_path(folder)
    if folder.is_file():
        return [entry_from_text(path, side, text, archive=folder) for path, side, text in scan_caldata(folder)]
    if not folder.is_dir():
        raise FileNotFoundError(f"white-image folder {folder} does not exist")
    entries = []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        suffix = path.suffix.lower()
        if suffix in RAW_SUFFIXES:
            side = _sidecar(path, SIDECARS)
        elif suffix in IMAGE_SUFFIXES:
            side = _sidecar(path, (".json", ".JSON"))
        else:
            continue
        if side is not None:
            entries.append(_entry(path, side))
    return entries


def select_white_image(folder: str | Path, *, serial: str, zoom_step: float, focus_step: float) -> WhiteEntry:
    """Choose the white image of camera ``serial`` nearest in zoom step, then focus step.

    Raises
    ------
    ValueError
        When no entry has the serial: names the serial, zoom and focus looked for and lists
        the white images (serial, zoom, focus) the folder holds.
    """
    entries = scan_white_images(folder)
    wanted = str(serial).strip()
    mine = [e for e in entries if e.serial.lower() == wanted.lower()]
    if not mine:
        if entries:
            held = "; ".join(e.describe() for e in entries[:12])
            more = f"; … {len(entries) - 12} more" if len(entries) > 12 else ""
            serials = ", ".join(sorted({e.serial for e in entries}))
            n = len(entries)
            have = f"it holds {n} white image{'s' if n != 1 else ''} of serial(s) {serials}: {held}{more}"
        elif as_path(folder).is_file():
            have = "it holds no white images (*.RAW + *.TXT members)"
        else:
            have = "it holds no white images (*.RAW + *.TXT, or *.png/*.tif + *.json)"
        raise ValueError(f"no white image for camera serial {wanted} (zoomStep {zoom_step:g}, "
                         f"focusStep {focus_step:g}) in {folder}: {have}")
    dz = min(abs(e.zoom_step - zoom_step) for e in mine)
    near = [e for e in mine if abs(e.zoom_step - zoom_step) == dz]
    return min(near, key=lambda e: (abs(e.focus_step - focus_step), str(e.path)))


def load_white_image(entry: WhiteEntry, *, shape: tuple[int, int] | None = None) -> tuple[np.ndarray, dict]:
    """Load a white image and the attrs describing it.

    Parameters
    ----------
    entry : WhiteEntry
        From :func:`select_white_image`.
    shape : (rows, cols), keyword-only, optional
        The raw frame's size; a white image of another size is an error.

    Returns
    -------
    (numpy.ndarray, dict)
        The ``(rows, cols)`` integer image and JSON-serialisable attrs (file, serial, zoom and
        focus steps, levels when known, and the sidecar JSON as ``white_metadata``).
    """
    fmt: RawFormat | None = None
    if entry.path.suffix.lower() in RAW_SUFFIXES:
        fmt = raw_format(entry.metadata, what=str(entry.sidecar))
        image = unpack_raw(entry.read_bytes(), width=fmt.width, height=fmt.height, bits=fmt.bits,
                           endianness=fmt.endianness, what=str(entry.path))
    elif entry.archive is not None:
        raise ValueError(f"{entry.path}: only .RAW white images are read from a calibration archive")
    else:
        image = read_plain_image(entry.path)
        md, _ = frame_metadata(entry.metadata)
        if "image" in md:
            fmt = raw_format(entry.metadata, what=str(entry.sidecar))
    if shape is not None and tuple(image.shape) != tuple(shape):
        raise ValueError(f"white image {entry.path} is {image.shape[0]}×{image.shape[1]} (rows×cols) but the "
                         f"raw frame is {shape[0]}×{shape[1]}: not a white image of this sensor")
    attrs: dict[str, Any] = {"file": str(entry.path), "serial": entry.serial,
                             "zoomStep": entry.zoom_step, "focusStep": entry.focus_step}
    if fmt is not None:
        attrs.update(fmt.to_attrs())
    else:
        for key in (ATTR_RAW_BLACK, ATTR_RAW_WHITE, ATTR_RAW_BAYER):
            if key in entry.metadata:
                attrs[key] = entry.metadata[key]
    attrs[ATTR_RAW_WHITE_METADATA] = json.dumps(entry.metadata)
    return image, attrs


def write_white_image(folder: str | Path, name: str, *, image: np.ndarray, metadata: dict) -> Path:
    """Write ``NAME.RAW`` (packed per the metadata) and ``NAME.TXT`` into ``folder``.

    ``metadata`` is a white-image document such as
    :func:`lfgraph_plugins.lytro.illum_metadata.illum_white_image_metadata`; its size must match
    ``image``. Returns the ``.RAW`` path.
    """
    fmt = raw_format(metadata, what=f"white image {name} metadata")
    image = np.asarray(image)
    if image.shape != fmt.shape:
        raise ValueError(f"white image {name}: image is {image.shape} but the metadata says {fmt.shape}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    raw_path = folder / f"{name}.RAW"
    raw_path.write_bytes(pack_raw(image, bits=fmt.bits, endianness=fmt.endianness))
    (folder / f"{name}.TXT").write_text(json.dumps(metadata, indent="\t"), encoding="utf-8")
    return raw_path
